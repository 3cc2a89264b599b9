"""A pick from the table in the simulated station: plan, simulate, measure what happened.

`run_pick` wires a planned joint trajectory and gripper schedule to the station's
`ur5e.position`, `gripper.position` and `gripper.force_limit` ports, simulates it, and
reports whether the object came up with the gripper and how far it slipped in the grip.
The measurement uses the sim-only `sim.body_poses` port, as benchmark checks may.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource

from handover.diagrams.scenario import Scenario
from handover.diagrams.station import MakeStation, object_pose_on_table, sim_plant
from handover.objects import load_object
from handover.planning.arm_model import ArmModel
from handover.planning.pick import NoFeasibleGrasp, PickPlan, plan_table_pick


@dataclass(frozen=True)
class PickReport:
    object_id: str
    mounting: str
    success: bool
    reason: str
    grasp_width_m: float = float("nan")
    grasp_quality: float = float("nan")
    lifted_m: float = float("nan")  # rise of the object between grasp and the end of the lift
    slip_m: float = float("nan")  # motion, in the gripper, of the object point held at the TCP
    twist_rad: float = float("nan")  # rotation of the object in the grip during the lift
    max_tracking_error_rad: float = float("nan")
    planning_s: float = float("nan")
    sim_time_s: float = float("nan")
    wall_time_s: float = float("nan")
    record_html: str = ""
    no_fitting_grasp: bool = False  # no grasp fits this object with this mounting

    def as_dict(self) -> dict:
        return asdict(self)


def build_pick_diagram(scenario: Scenario, plan: PickPlan, meshcat: Meshcat | None = None):
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", MakeStation(scenario, meshcat=meshcat))
    arm_source = builder.AddNamedSystem("arm_trajectory", TrajectorySource(plan.arm_trajectory()))
    width_source = builder.AddNamedSystem("gripper_width", TrajectorySource(plan.gripper_trajectory()))
    force_source = builder.AddNamedSystem("gripper_force", ConstantVectorSource([plan.grip_force_n]))
    builder.Connect(arm_source.get_output_port(), station.GetInputPort("ur5e.position"))
    builder.Connect(width_source.get_output_port(), station.GetInputPort("gripper.position"))
    builder.Connect(force_source.get_output_port(), station.GetInputPort("gripper.force_limit"))
    return builder.Build(), station


def run_pick(
    scenario: Scenario,
    *,
    meshcat: Meshcat | None = None,
    record_html: str | Path | None = None,
    avoid_usage_region: bool = False,
) -> PickReport:
    """Plans and simulates one pick-and-lift of the scenario's object."""
    t0 = time.perf_counter()
    obj = load_object(scenario.object.id)
    X_WO = object_pose_on_table(scenario).GetAsMatrix4()
    # The arm's model knows the object where it lies, so the way to it avoids it.
    arm = ArmModel(scenario.mounting, scenario.table.size_m, scenario.table.center_xy_m, obstacles=((obj.sdf_path, X_WO),))
    try:
        plan = plan_table_pick(
            arm, obj, X_WO, scenario.mounting, np.asarray(scenario.initial_joint_positions_rad),
            avoid_usage_region=avoid_usage_region, seed=scenario.seed,
        )
    except NoFeasibleGrasp as e:
        return PickReport(
            obj.id, scenario.gripper_mounting, False, str(e), planning_s=time.perf_counter() - t0,
            no_fitting_grasp=e.no_fit,
        )
    planning_s = time.perf_counter() - t0
    if meshcat is None and record_html:
        meshcat = Meshcat()
    diagram, station = build_pick_diagram(scenario, plan, meshcat)
    plant = sim_plant(station)
    visualizer = station.GetSubsystemByName("meshcat_visualizer") if meshcat is not None else None
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station_context = station.GetMyContextFromRoot(context)
    plant_context = plant.GetMyContextFromRoot(context)
    body = plant.GetBodyByName(f"{obj.id}_body")
    tcp = plant.GetFrameByName("tcp")
    arm_instance = plant.GetModelInstanceByName("ur5e")
    trajectory = plan.arm_trajectory()
    if visualizer is not None and record_html:
        visualizer.StartRecording()
    simulator.Initialize()

    def X_GO():
        return tcp.CalcPoseInWorld(plant_context).inverse() @ body.EvalPoseInWorld(plant_context)

    max_err = 0.0
    t_sim0 = time.perf_counter()
    steps = np.arange(0.0, plan.t_end_s + 1e-9, 0.05)
    X_GO_closed = None
    z_closed = None
    for t in steps:
        simulator.AdvanceTo(float(t))
        q = plant.GetPositions(plant_context, arm_instance)
        max_err = max(max_err, float(np.max(np.abs(q - trajectory.value(t).ravel()))))
        if X_GO_closed is None and t >= plan.t_closed_s:
            X_GO_closed = X_GO()
            z_closed = body.EvalPoseInWorld(plant_context).translation()[2]
    wall = time.perf_counter() - t_sim0
    X_GO_end = X_GO()
    z_end = body.EvalPoseInWorld(plant_context).translation()[2]
    # Slip: how far the object's material point that sat at the TCP when the fingers
    # closed has moved in the gripper; twist: how far the object turned in the grip.
    p_O_tcp = X_GO_closed.inverse().translation()
    slip = float(np.linalg.norm(X_GO_end.multiply(p_O_tcp)))
    twist = float(np.abs((X_GO_closed.rotation().inverse() @ X_GO_end.rotation()).ToAngleAxis().angle()))
    lifted = float(z_end - z_closed)
    html = ""
    if visualizer is not None and record_html:
        visualizer.StopRecording()
        visualizer.PublishRecording()
        Path(record_html).write_text(meshcat.StaticHtml())
        html = str(record_html)
    width = station.GetOutputPort("gripper.state_measured").Eval(station_context)[0]
    success = bool(lifted > 0.9 * plan.lift_height_m and slip < 0.01 and width > 0.0005)
    reason = "" if success else (
        f"object rose {lifted * 100:.1f} cm of {plan.lift_height_m * 100:.0f} cm, slipped {slip * 100:.1f} cm "
        f"and turned {np.degrees(twist):.0f} deg in the grip"
    )
    return PickReport(
        obj.id, scenario.gripper_mounting, success, reason,
        grasp_width_m=plan.grasp.width_m, grasp_quality=plan.grasp.quality,
        lifted_m=lifted, slip_m=slip, twist_rad=twist, max_tracking_error_rad=max_err,
        planning_s=planning_s, sim_time_s=plan.t_end_s, wall_time_s=wall, record_html=html,
    )
