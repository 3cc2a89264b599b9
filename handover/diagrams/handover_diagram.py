"""The whole handover as one Drake Diagram, wired by port name:

    station (sim or hardware) ─ cameras ─▶ hand perception ─▶ intent ─▶ imagination
      ▲                                                         │
      └── ur5e/gripper commands ◀── sequencer ◀── motion planning ◀── matching ◀── grasp selection

``MakeHandoverDiagram(scenario, hardware=False)`` builds it; the same call with
``hardware=True`` builds it against the robot's ports. The request comes in on the
diagram's ``utterance`` input (an ``Utterance``: text or audio); ``status`` reports the
stage, and why an episode failed.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from handover.diagrams.scenario import Scenario
from handover.diagrams.station import STATION_PORTS_IN, STATION_PORTS_OUT, MakeStation, object_pose_on_table
from handover.systems.grasp_systems import GraspSelectionSystem, HandMatchingSystem
from handover.systems.hand_perception_system import HandPerceptionSystem
from handover.systems.imagination_system import ImaginationSystem
from handover.systems.intent_system import IntentSystem
from handover.systems.motion_planning_system import MotionPlanningSystem
from handover.systems.object_cloud_system import CatalogueCloudSystem
from handover.systems.sequencer_system import SequencerSystem



def known_object_box_W(scenario: Scenario, margin_m: float = 0.02):
    """The box the scenario's object occupies on the table (world frame), with a margin."""
    from handover.objects import load_object

    obj = load_object(scenario.object.id)
    X = object_pose_on_table(scenario).GetAsMatrix4()
    lo, hi = obj.bounds_O_m
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    c_W = corners @ X[:3, :3].T + X[:3, 3]
    return tuple(c_W.min(axis=0) - margin_m), tuple(c_W.max(axis=0) + margin_m)


def perception_config(scenario: Scenario):
    """Hand perception that knows where the object lies, so it never takes it for a hand."""
    import dataclasses

    from handover.perception.hand_perception import HandPerceptionConfig

    base = HandPerceptionConfig()
    seg = dataclasses.replace(base.segmentation, exclude_boxes_W=(known_object_box_W(scenario),))
    return dataclasses.replace(base, segmentation=seg)


def check_timing(motion_config, sequencer_config) -> None:
    """The plan's pause before the hand must hold the sequencer's load-at-rest window, and
    the settling before it: the reference the receiver's taking and the hand's push are
    measured against is read there, and a window reaching back into the carry would hold
    its inertia (a false touch, or a load the receiver seems to take)."""
    settle_s = motion_config.settle_before_hand_s
    window_s = sequencer_config.touch_baseline_s
    if not settle_s > window_s:
        raise ValueError(f"HandoverMotionConfig.settle_before_hand_s ({settle_s} s) must exceed "
                         f"SequencerConfig.touch_baseline_s ({window_s} s): the load at rest is read in that pause")


def MakeHandoverDiagram(scenario: Scenario, *, meshcat=None, hardware: bool = False, intent_backend=None,
                        imaginer=None, recognizer=None, hardware_clients=None, imagination_samples: int = 8,
                        imagination_oversample: float = 1.0,
                        selection=None, avoid_usage_region: bool = True, motion_config=None, sequencer_config=None):
    """The end-to-end handover Diagram for ``scenario``. ``intent_backend`` defaults to the
    embedded (offline) one, ``imaginer`` to the shipped diffusion model. The imagery stage
    keeps ``imagination_samples`` hands, best first, of ``imagination_samples *
    imagination_oversample`` generated (by default all 8: the selection tries them in
    order; an imaginer that takes no oversample generates as it does). ``motion_config``
    (``HandoverMotionConfig``) and ``sequencer_config`` (``SequencerConfig``) default to
    the shipped ones; they are checked against each other (``check_timing``)."""
    from handover.control.sequencer import SequencerConfig
    from handover.planning.handover_motion import HandoverMotionConfig

    motion_config = motion_config or HandoverMotionConfig()
    sequencer_config = sequencer_config or SequencerConfig()
    check_timing(motion_config, sequencer_config)
    if intent_backend is None:
        from handover.intent.backend import make_backend

        intent_backend = make_backend("embedded")
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", MakeStation(scenario, meshcat, hardware=hardware, hardware_clients=hardware_clients))
    q_start = np.asarray(scenario.initial_joint_positions_rad, float)

    perception = builder.AddNamedSystem("perception", HandPerceptionSystem(scenario.cameras, perception_config(scenario)))
    intent = builder.AddNamedSystem("intent", IntentSystem(intent_backend, recognizer))
    clouds = builder.AddNamedSystem("object_cloud", CatalogueCloudSystem(seed=scenario.seed))
    from handover.imagery.imagine import takes_oversample

    oversample = imagination_oversample if imaginer is None or takes_oversample(imaginer) else None
    imagination = builder.AddNamedSystem("imagination", ImaginationSystem(imaginer, samples=imagination_samples,
                                                                          oversample=oversample, seed=scenario.seed))
    from handover.grasping.selection import SelectionConfig

    selector = builder.AddNamedSystem("grasp_selection", GraspSelectionSystem(
        scenario.mounting, seed=scenario.seed, selection=selection or SelectionConfig(seed=scenario.seed),
        avoid_usage_region=avoid_usage_region))
    matching = builder.AddNamedSystem("matching", HandMatchingSystem())
    planner = builder.AddNamedSystem("motion_planning", MotionPlanningSystem(
        scenario.mounting, q_start, table_size_m=scenario.table.size_m, table_center_xy_m=scenario.table.center_xy_m,
        config=motion_config))
    sequencer = builder.AddNamedSystem("sequencer", SequencerSystem(scenario.mounting, q_start, config=sequencer_config))
    if hardware:
        X_WO = builder.AddNamedSystem("object_pose_on_table", ConstantValueSource(AbstractValue.Make(object_pose_on_table(scenario))))
    else:  # where the object has settled (see systems.sim_object_pose)
        from handover.diagrams.station import sim_plant
        from handover.systems.sim_object_pose import SimulatedObjectPose

        body = sim_plant(station).GetBodyByName(f"{scenario.object.id}_body")
        X_WO = builder.AddNamedSystem("object_pose_on_table", SimulatedObjectPose(int(body.index())))
        builder.Connect(station.GetOutputPort("sim.body_poses"), X_WO.get_input_port())

    c = builder.Connect
    for camera in scenario.cameras:
        for port in ("color_image", "depth_image"):
            c(station.GetOutputPort(f"{camera.name}.{port}"), perception.GetInputPort(f"{camera.name}.{port}"))
    c(sequencer.GetOutputPort("perception_request"), perception.GetInputPort("request"))
    c(sequencer.GetOutputPort("utterance"), intent.GetInputPort("utterance"))
    c(perception.GetOutputPort("hand_observation"), intent.GetInputPort("hand_observation"))
    # What the robot can pass: the scenario's object on the table (the same declaration
    # the object's pose on hardware comes from; there is no object detector yet).
    on_table = builder.AddNamedSystem("objects_on_table", ConstantValueSource(AbstractValue.Make((scenario.object.id,))))
    c(on_table.get_output_port(), intent.GetInputPort("objects_on_table"))
    c(sequencer.GetOutputPort("object_id"), clouds.GetInputPort("object_id"))
    c(sequencer.GetOutputPort("imagination_request"), imagination.GetInputPort("request"))
    c(sequencer.GetOutputPort("task"), imagination.GetInputPort("task"))
    c(clouds.GetOutputPort("object_cloud"), imagination.GetInputPort("object_cloud"))
    c(perception.GetOutputPort("hand_observation"), imagination.GetInputPort("real_hand"))
    c(sequencer.GetOutputPort("selection_request"), selector.GetInputPort("request"))
    c(sequencer.GetOutputPort("object_id"), selector.GetInputPort("object_id"))
    c(imagination.GetOutputPort("imagination"), selector.GetInputPort("imagination"))
    c(perception.GetOutputPort("hand_observation"), selector.GetInputPort("real_hand"))
    c(X_WO.get_output_port(), selector.GetInputPort("object_pose_on_table"))
    c(selector.GetOutputPort("imagined_hand"), matching.GetInputPort("imagined_hand"))
    c(perception.GetOutputPort("hand_observation"), matching.GetInputPort("real_hand"))
    c(selector.GetOutputPort("grasp_selection"), matching.GetInputPort("grasp_selection"))
    c(sequencer.GetOutputPort("planning_request"), planner.GetInputPort("request"))
    c(sequencer.GetOutputPort("object_id"), planner.GetInputPort("object_id"))
    c(X_WO.get_output_port(), planner.GetInputPort("object_pose_on_table"))
    c(selector.GetOutputPort("grasp_selection"), planner.GetInputPort("grasp_selection"))
    c(matching.GetOutputPort("X_WG"), planner.GetInputPort("X_WG"))
    c(perception.GetOutputPort("hand_observation"), planner.GetInputPort("real_hand"))
    c(station.GetOutputPort("ur5e.state_estimated"), planner.GetInputPort("ur5e.state_estimated"))
    # The sequencer hears what every stage answered, and commands the station.
    c(perception.GetOutputPort("hand_observation"), sequencer.GetInputPort("hand_observation"))
    c(perception.GetOutputPort("answered"), sequencer.GetInputPort("perception_answered"))
    c(intent.GetOutputPort("task"), sequencer.GetInputPort("intent"))
    c(intent.GetOutputPort("answered"), sequencer.GetInputPort("intent_answered"))
    c(imagination.GetOutputPort("imagination"), sequencer.GetInputPort("imagination"))
    c(imagination.GetOutputPort("answered"), sequencer.GetInputPort("imagination_answered"))
    c(selector.GetOutputPort("grasp_selection"), sequencer.GetInputPort("grasp_selection"))
    c(selector.GetOutputPort("answered"), sequencer.GetInputPort("selection_answered"))
    c(planner.GetOutputPort("motion_plan"), sequencer.GetInputPort("motion_plan"))
    c(planner.GetOutputPort("answered"), sequencer.GetInputPort("planning_answered"))
    for port in STATION_PORTS_OUT:
        c(station.GetOutputPort(port), sequencer.GetInputPort(port))
    for port in STATION_PORTS_IN:
        c(sequencer.GetOutputPort(port), station.GetInputPort(port))
    builder.ExportInput(sequencer.GetInputPort("utterance_in"), "utterance")
    builder.ExportOutput(sequencer.GetOutputPort("status"), "status")
    builder.ExportOutput(perception.GetOutputPort("hand_observation"), "hand_observation")
    builder.ExportOutput(intent.GetOutputPort("task"), "intent")
    builder.ExportOutput(imagination.GetOutputPort("imagination"), "imagination")
    builder.ExportOutput(selector.GetOutputPort("grasp_selection"), "grasp_selection")
    # The matched TCP pose of the selected grasp; the motion plan's X_WG_handover is the
    # one carried out (a fallback grasp's, where the selected one's motion failed).
    builder.ExportOutput(matching.GetOutputPort("X_WG"), "X_WG_handover")
    builder.ExportOutput(planner.GetOutputPort("motion_plan"), "motion_plan")
    diagram = builder.Build()
    diagram.set_name(f"handover[{scenario.name}{', hardware' if hardware else ''}]")
    return diagram
