"""The UR5e model: parses offline, matches Universal Robots' DH table, has the published limits."""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from handover.bench.station_checks import dh_agreement
from handover.modelgen import ur5e
from handover.paths import make_parser, models_dir


@pytest.fixture(scope="module")
def plant_and_instance():
    plant = MultibodyPlant(0.0)
    instance = make_parser(plant).AddModels(str(models_dir() / "ur5e" / "ur5e.urdf"))[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", instance))
    plant.Finalize()
    return plant, instance


def test_tool0_matches_dh_table_at_random_configurations():
    figures = dh_agreement(num_configurations=100)
    assert figures["max_position_error_m"] < 1e-6
    assert figures["max_rotation_error"] < 1e-6


def test_base_frame_is_base_link_turned_pi(plant_and_instance):
    plant, instance = plant_and_instance
    context = plant.CreateDefaultContext()
    X = plant.CalcRelativeTransform(
        context, plant.GetFrameByName("base_link", instance), plant.GetFrameByName("base", instance)
    ).GetAsMatrix4()
    assert np.allclose(X[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)


def test_zero_configuration_is_the_published_outstretched_pose(plant_and_instance):
    plant, instance = plant_and_instance
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, np.zeros(6))
    p = plant.CalcRelativeTransform(
        context, plant.GetFrameByName("base", instance), plant.GetFrameByName("tool0", instance)
    ).translation()
    # UR's DH at q = 0: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
    assert np.allclose(p, [-0.425 - 0.3922, -(0.1333 + 0.0996), 0.1625 - 0.0997], atol=1e-9)


def test_joint_limits_velocities_and_efforts(plant_and_instance):
    plant, instance = plant_and_instance
    lower = plant.GetPositionLowerLimits()
    upper = plant.GetPositionUpperLimits()
    expected = np.array([2 * math.pi, 2 * math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi])
    assert np.allclose(upper, expected) and np.allclose(lower, -expected)
    assert np.allclose(plant.GetVelocityUpperLimits(), math.pi)
    efforts = [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices(instance)]
    assert efforts == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]


def test_masses_match_the_published_table(plant_and_instance):
    plant, instance = plant_and_instance
    masses = [plant.GetBodyByName(name, instance).default_mass() for name in ur5e.LINK_NAMES]
    assert masses == list(ur5e.LINK_MASSES_KG)
    for name in ur5e.LINK_NAMES:
        inertia = plant.GetBodyByName(name, instance).default_spatial_inertia()
        assert inertia.IsPhysicallyValid()


def test_every_model_parses_offline_and_generated_files_are_current(tmp_path):
    from handover.modelgen import gripper_2fg7, receiver_hand

    written = ur5e.write(tmp_path) + gripper_2fg7.write(tmp_path) + receiver_hand.write(tmp_path)
    for path in written:
        committed = models_dir() / path.relative_to(tmp_path)
        assert committed.read_bytes() == path.read_bytes(), f"{committed} is stale: run python -m handover.modelgen"
    for mounting in ("inward", "outward"):
        plant = MultibodyPlant(0.0)
        make_parser(plant).AddModels(str(gripper_2fg7.urdf_path(models_dir(), mounting)))
        plant.Finalize()
        assert plant.num_actuators() == 2
    for side in ("left", "right"):
        plant = MultibodyPlant(0.0)
        make_parser(plant).AddModels(str(receiver_hand.urdf_path(models_dir(), side)))
        plant.Finalize()
