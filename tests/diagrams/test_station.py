"""The simulated station: ports, joint tracking, cameras, bad scenarios."""

import pytest

from handover.bench.station_checks import camera_depth, joint_tracking
from handover.diagrams.scenario import Scenario, ScenarioError, load_scenario, scenario_path
from handover.diagrams.station import MakeStation, exported_port_names, hardware_port_names, station_port_names


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(scenario_path("default"))


def test_sim_station_exports_the_hardware_port_names_and_sim_only_extras(scenario):
    station = MakeStation(scenario)
    ins, outs = exported_port_names(station)
    expected_in, expected_out = station_port_names(scenario)
    assert ins == set(expected_in)
    assert hardware_port_names(outs) == set(expected_out)
    assert {"sim.query_object", "sim.body_poses", "sim.contact_results"} <= outs


def test_two_second_joint_trajectory_is_tracked_within_5_mrad(scenario):
    figures = joint_tracking(scenario, duration_s=2.0)
    assert figures["max_tracking_error_rad"] < 5e-3, figures


def test_both_cameras_see_the_object_with_depth_on_its_surface(scenario):
    figures = camera_depth(scenario)
    assert set(figures) == {c.name for c in scenario.cameras}
    for name, f in figures.items():
        assert f["object_points"] > 200, (name, f)
        assert f["median_error_m"] < 0.005 and f["p95_error_m"] < 0.01, (name, f)
    station = MakeStation(scenario)
    context = station.CreateDefaultContext()
    depth = station.GetOutputPort("camera_top.depth_image").Eval(context)
    assert (depth.width(), depth.height()) == (640, 480)


def test_bad_scenario_field_is_named(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\nobject:\n  idd: bottle\n")
    with pytest.raises(ScenarioError, match="idd"):
        load_scenario(path)
    path.write_text("name: bad\ngripper_mounting: sideways\n")
    with pytest.raises(ScenarioError, match="gripper_mounting.*inward"):
        load_scenario(path)


def test_unknown_object_id_lists_the_valid_ids():
    with pytest.raises(ScenarioError, match="valid ids: bottle, bowl"):
        Scenario(object=type(Scenario().object)(id="spoon")).validate()


def test_the_gripper_closes_at_its_gripping_speed(scenario):
    # Unlimited, the servo slammed the fingers into objects at over 1 m/s (a 200-300 N jolt
    # on the flange); the 2FG7 moves them at the gripping speed it is set to.
    import numpy as np
    from pydrake.systems.analysis import Simulator

    from handover.control.two_fg7 import FingerServoGains
    from handover.diagrams.station import hold_station_still
    from handover.modelgen import gripper_2fg7

    station = MakeStation(scenario)
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    hold_station_still(station, context, scenario)
    geometry = gripper_2fg7.mounting_geometry(scenario.mounting)
    station.GetInputPort("gripper.position").FixValue(context, [geometry.min_width_m])  # close on nothing
    simulator.Initialize()
    rates, widths = [], []
    while context.get_time() < 0.6:
        simulator.AdvanceTo(context.get_time() + 0.01)
        width, rate = station.GetOutputPort("gripper.state_measured").Eval(context)
        rates.append(rate)
        widths.append(width)
    speed = FingerServoGains().gripping_speed_m_s
    assert max(abs(r) for r in rates) <= 1.05 * speed
    stroke_s = (geometry.max_width_m - geometry.min_width_m) / speed
    assert widths[int(stroke_s / 0.01) + 5] == pytest.approx(geometry.min_width_m, abs=1e-3)


def test_the_ready_pose_is_outside_the_slow_zone_of_every_hand_the_receiver_can_hold_out():
    # The arm starts and ends each handover at its ready pose; with the tool there more
    # than the near-hand radius from any receiving hand centre the sampler can produce
    # (its box of centres), the move to the pick starts at full speed.
    import numpy as np

    from handover.diagrams.scenario import HOME_JOINT_POSITIONS_RAD
    from handover.hand.receiving import HAND_REGION_X_M, HAND_REGION_Y_M, HAND_REGION_Z_M
    from handover.planning.arm_model import ArmModel
    from handover.planning.trajectory import MotionLimits

    arm = ArmModel()
    q_home = np.asarray(HOME_JOINT_POSITIONS_RAD)
    p = arm.tcp_pose(q_home)[:3, 3]
    box = np.array([HAND_REGION_X_M, HAND_REGION_Y_M, HAND_REGION_Z_M])
    nearest = np.clip(p, box[:, 0], box[:, 1])
    assert np.linalg.norm(p - nearest) > MotionLimits().near_hand_radius_m
    assert arm.tcp_pose(q_home)[2, 2] < -0.99  # the tool points down at the table
    assert arm.min_distance_m(q_home) > 0.05


@pytest.mark.parametrize("object_id", ["knife", "screwdriver"])
def test_a_flat_object_lies_still_on_the_table(object_id):
    # Rigid on rigid, a single contact point per pair: the knife rocked on a corner and
    # sank 6 mm into the table top before the robot reached it.
    import numpy as np
    from pydrake.systems.analysis import Simulator

    from handover.diagrams.station import hold_station_still, sim_plant

    scenario = load_scenario(scenario_path("handover"))
    scenario.object.id = object_id
    scenario.validate()
    station = MakeStation(scenario)
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    hold_station_still(station, context, scenario)
    plant = sim_plant(station)
    body = plant.GetBodyByName(f"{object_id}_body")
    simulator.AdvanceTo(0.5)
    plant_context = plant.GetMyContextFromRoot(context)
    X = body.EvalPoseInWorld(plant_context)
    V = body.EvalSpatialVelocityInWorld(plant_context)
    assert X.translation()[2] > -0.2e-3  # resting on the top, not in it
    assert np.linalg.norm(X.translation()[:2] - [scenario.object.x_m, scenario.object.y_m]) < 0.2e-3
    assert np.linalg.norm(V.rotational()) < 0.01 and np.linalg.norm(V.translational()) < 1e-3


def test_the_simulated_object_is_braked_when_it_spins_faster_than_a_handled_object_does():
    # With the receiver's hold force on the same port (the "handover" scenario): the two
    # reach the plant through one multiplexer.
    import numpy as np
    from pydrake.math import RigidTransform
    from pydrake.multibody.math import SpatialVelocity
    from pydrake.systems.analysis import Simulator

    from handover.diagrams.station import hold_station_still, sim_plant
    from handover.systems.sim_spin_guard import SPIN_GUARD_THRESHOLD_RAD_S

    scenario = load_scenario(scenario_path("handover"))
    scenario.object.id = "toothbrush"
    scenario.validate()
    station = MakeStation(scenario)
    assert scenario.receiver.enabled and station.HasSubsystemNamed("object.spin_guard")
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    hold_station_still(station, context, scenario)
    plant = sim_plant(station)
    body = plant.GetBodyByName("toothbrush_body")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    X = body.EvalPoseInWorld(plant_context)
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(X.rotation(), X.translation() + [0.0, 0.0, 0.4]))  # in the air
    plant.SetFreeBodySpatialVelocity(context=plant_context, body=body, V_JpJc=SpatialVelocity([60.0, 18.0, 12.0], np.zeros(3)))
    simulator.AdvanceTo(0.2)  # falling freely, braked
    w = np.linalg.norm(body.EvalSpatialVelocityInWorld(plant.GetMyContextFromRoot(context)).rotational())
    assert np.isfinite(w) and w < SPIN_GUARD_THRESHOLD_RAD_S + 5.0
