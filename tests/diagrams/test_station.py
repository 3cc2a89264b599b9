"""The simulated station: ports, joint tracking, cameras, bad scenarios."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from handover.diagrams.scenario import Scenario, ScenarioError, load_scenario, scenario_path
from handover.diagrams.station import (
    MakeStation,
    exported_port_names,
    hardware_port_names,
    object_pose_on_table,
    sim_plant,
    station_port_names,
)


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
    builder = DiagramBuilder()
    station = builder.AddSystem(MakeStation(scenario))
    q0 = np.asarray(scenario.initial_joint_positions_rad)
    q1 = q0 + np.array([0.5, -0.3, 0.4, 0.6, -0.5, 0.8])
    trajectory = PiecewisePolynomial.CubicShapePreserving([0.0, 2.0], np.column_stack([q0, q1]), True)
    source = builder.AddSystem(TrajectorySource(trajectory))
    builder.Connect(source.get_output_port(), station.GetInputPort("ur5e.position"))
    builder.Connect(builder.AddSystem(ConstantVectorSource([0.039])).get_output_port(), station.GetInputPort("gripper.position"))
    builder.Connect(builder.AddSystem(ConstantVectorSource([40.0])).get_output_port(), station.GetInputPort("gripper.force_limit"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station_context = station.GetMyContextFromRoot(context)
    simulator.Initialize()
    worst = 0.0
    for t in np.linspace(0.0, 2.0, 41):
        simulator.AdvanceTo(t)
        q = station.GetOutputPort("ur5e.state_estimated").Eval(station_context)[:6]
        worst = max(worst, float(np.max(np.abs(q - trajectory.value(t).ravel()))))
    assert worst < 5e-3, f"worst tracking error {worst * 1000:.2f} mrad"


def test_both_cameras_see_the_object_with_depth_on_its_surface(scenario):
    from handover.objects import load_object

    station = MakeStation(scenario)
    context = station.CreateDefaultContext()
    station.GetInputPort("ur5e.position").FixValue(context, scenario.initial_joint_positions_rad)
    station.GetInputPort("gripper.position").FixValue(context, [0.039])
    station.GetInputPort("gripper.force_limit").FixValue(context, [40.0])
    obj = load_object(scenario.object.id)
    X_OW = object_pose_on_table(scenario).inverse()
    for camera in scenario.cameras:
        cloud = station.GetOutputPort(f"{camera.name}.point_cloud").Eval(context)
        xyz = cloud.xyzs().T
        xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
        p_O = (X_OW.GetAsMatrix4()[:3, :3] @ xyz.T).T + X_OW.translation()
        near = np.abs(obj.signed_distance(p_O)) < 0.03
        on_object = p_O[near & (p_O[:, 2] > 0.005)]  # not the table under it
        assert len(on_object) > 200, f"{camera.name} sees {len(on_object)} object points"
        errors = np.abs(obj.signed_distance(on_object))
        assert np.median(errors) < 0.005
        assert np.percentile(errors, 95) < 0.01, f"{camera.name}: 95th percentile {np.percentile(errors, 95):.4f} m"
        depth = station.GetOutputPort(f"{camera.name}.depth_image").Eval(context)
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
