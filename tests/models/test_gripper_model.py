"""The 2FG7 model: the datasheet's stroke, widths, sizes and mass; a TCP between the fingertips."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from handover.control import two_fg7
from handover.modelgen import gripper_2fg7
from handover.paths import make_parser, models_dir


@pytest.mark.parametrize("mounting,range_mm", [("outward", (35, 73)), ("inward", (1, 39))])
def test_width_range_and_stroke(mounting, range_mm):
    plant = MultibodyPlant(0.0)
    instance = make_parser(plant).AddModels(str(gripper_2fg7.urdf_path(models_dir(), mounting)))[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("gripper_base", instance))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    left = plant.GetFrameByName("left_finger", instance)
    right = plant.GetFrameByName("right_finger", instance)
    tip = gripper_2fg7.FINGERTIP_SIZE_M
    geom = gripper_2fg7.mounting_geometry(mounting)
    tip_x = geom.max_width_m / 2 + tip[0] / 2

    def width(q):
        plant.SetPositions(context, instance, [q, q])
        pl = plant.CalcRelativeTransform(context, plant.world_frame(), left).multiply([tip_x, 0, 0])
        pr = plant.CalcRelativeTransform(context, plant.world_frame(), right).multiply([-tip_x, 0, 0])
        return (pl[0] - pr[0]) - tip[0]  # inner faces

    assert width(0.0) * 1000 == pytest.approx(range_mm[1], abs=1e-6)
    assert width(gripper_2fg7.FINGER_STROKE_M) * 1000 == pytest.approx(range_mm[0], abs=1e-6)
    assert plant.GetPositionUpperLimits().tolist() == [0.019, 0.019]
    total_mass = sum(plant.get_body(b).default_mass() for b in plant.GetBodyIndices(instance))
    assert 1.1 <= total_mass <= 1.3


def test_tcp_lies_between_the_fingertips_and_fingertip_reach_is_162_mm():
    plant = MultibodyPlant(0.0)
    instance = make_parser(plant).AddModels(str(gripper_2fg7.urdf_path(models_dir(), "inward")))[0]
    plant.Finalize()
    context = plant.CreateDefaultContext()
    X = plant.CalcRelativeTransform(context, plant.GetFrameByName("gripper_base", instance), plant.GetFrameByName("tcp", instance))
    assert np.allclose(X.translation(), [0, 0, 0.1395])
    assert gripper_2fg7.FLANGE_TO_FINGERTIP_M == pytest.approx(0.162)


def test_servo_respects_force_limit_and_width_range():
    geom = gripper_2fg7.mounting_geometry("outward")
    forces = two_fg7.finger_forces_n(0.0, 500.0, np.zeros(2), np.zeros(2), geom)
    assert np.allclose(forces, 140.0)  # clamped to the 2FG7's maximum
    forces = two_fg7.finger_forces_n(0.0, 5.0, np.zeros(2), np.zeros(2), geom)
    assert np.allclose(forces, 20.0)  # and its minimum
    # A width below the mounting's minimum is clamped to the minimum, never beyond the stroke.
    assert two_fg7.width_to_finger_travel_m(0.0, geom) == pytest.approx(0.019)
    assert two_fg7.width_to_finger_travel_m(1.0, geom) == pytest.approx(0.0)
    # The motion profile moves the target at the gripping speed; a finger blocked short of
    # it (on an object) still squeezes with the force limit.
    gains = two_fg7.FingerServoGains()
    assert two_fg7.profile_travel_m(0.0, 0.0, 0.002, geom, 0.0, 60.0, gains) == pytest.approx(0.5 * gains.gripping_speed_m_s * 0.002)
    assert two_fg7.profile_travel_m(0.0185, 0.0, 0.01, geom, 0.0185, 60.0, gains) == pytest.approx(0.019)
    target = 0.005
    for _ in range(100):  # blocked at 5 mm of travel while commanded closed: no wind-up
        target = two_fg7.profile_travel_m(target, 0.0, 0.01, geom, 0.005, 60.0, gains)
    assert target - 0.005 < 60.0 / gains.kp_n_per_m + 0.0011
    blocked = two_fg7.finger_forces_n(0.0, 60.0, np.full(2, 0.005), np.zeros(2), geom, target_travel_m=target)
    assert np.allclose(blocked, 60.0)
    # ... and the command to open turns the push around within a few milliseconds.
    opening = two_fg7.profile_travel_m(target, geom.max_width_m, 0.03, geom, 0.005, 60.0, gains)
    assert two_fg7.finger_forces_n(geom.max_width_m, 60.0, np.full(2, 0.005), np.zeros(2), geom, target_travel_m=opening)[0] < 0
    state = two_fg7.measured_width_state(np.array([0.01, 0.01]), np.array([0.1, 0.1]), geom)
    assert state[0] == pytest.approx(0.053) and state[1] == pytest.approx(-0.2)


def test_unknown_mounting_lists_valid_ones():
    with pytest.raises(ValueError, match="valid mountings: outward, inward"):
        gripper_2fg7.mounting_geometry("sideways")
