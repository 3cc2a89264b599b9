"""The simulated receiver: a Drake model of the open hand that closes on an object."""

import numpy as np
import pytest
import torch
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from handover.control.receiver import receiver_joint_positions
from handover.diagrams.scenario import load_scenario, scenario_path
from handover.diagrams.station import MakeStation, hold_station_still, sim_plant
from handover.hand import finger_preset, get_hand_model
from handover.hand.skeleton import JOINT_NAMES
from handover.modelgen import receiver_hand
from handover.paths import make_parser, models_dir


def _palm_up(scenario, seed) -> float:
    from handover.diagrams.station import sample_receiver_hand

    scenario.receiver.seed = seed
    return float(sample_receiver_hand(scenario).frame.palm_normal[2])


@pytest.mark.parametrize("side", ["left", "right"])
def test_receiver_model_follows_the_hand_model(side):
    plant = MultibodyPlant(0.0)
    instance = make_parser(plant).AddModels(str(receiver_hand.urdf_path(models_dir(), side)))[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm", instance))
    plant.Finalize()
    assert plant.num_actuators() == len(receiver_hand.receiver_joints())
    context = plant.CreateDefaultContext()
    for grasp in ("open_palm", "precision", "power"):
        theta = finger_preset(grasp, side)
        plant.SetPositions(context, instance, receiver_joint_positions(theta, side))
        joints = get_hand_model(side).forward(torch.tensor(theta)[None]).joints[0].detach().numpy()
        for j in range(1, 16):
            p = plant.GetBodyByName(f"seg_{JOINT_NAMES[j]}", instance).EvalPoseInWorld(context).translation()
            # Twist about the bones is not modelled: a few millimetres at most.
            assert np.linalg.norm(p - joints[j]) < 0.004


def test_receiver_closes_on_a_cup_placed_in_its_palm_and_holds_it_for_1_s():
    station, simulator, context, plant, plant_context, cup = _cup_in_an_open_palm("grip")
    hand = station.GetOutputPort("sim.receiver.true_hand").Eval(context)
    assert hand.frame.palm_normal[2] > 0.5  # an open palm held up
    holding = station.GetOutputPort("sim.receiver.holding")
    simulator.AdvanceTo(1.0)
    assert holding.Eval(context)[0] == 1.0, "the receiver did not close on the cup"
    p_held = cup.EvalPoseInWorld(plant_context).translation()
    simulator.AdvanceTo(2.0)
    assert holding.Eval(context)[0] == 1.0
    p_end = cup.EvalPoseInWorld(plant_context).translation()
    assert np.linalg.norm(p_end - p_held) < 0.01  # held still, not sliding out
    assert p_end[2] > 0.05  # not on the table


def _cup_in_an_open_palm(grip_model: str):
    """A station whose receiver holds an open palm up, with a cup set upright just above
    the middle of the palm (wrist and knuckles)."""
    scenario = load_scenario(scenario_path("default"))
    scenario.cameras = []
    scenario.object.id = "cup"
    scenario.receiver.enabled = True
    scenario.receiver.side = "right"
    scenario.receiver.grasp_type = "open_palm"
    scenario.receiver.grip_model = grip_model
    # A palm held level enough to carry a mug (the first such seed): on a palm tilted by
    # 30 degrees a mug slides off before anyone's fingers close.
    scenario.receiver.seed = next(s for s in range(100) if _palm_up(scenario, s) > 0.9)
    station = MakeStation(scenario)
    plant = sim_plant(station)
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    hold_station_still(station, context, scenario)
    hand = station.GetOutputPort("sim.receiver.true_hand").Eval(context)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    cup = plant.GetBodyByName("cup_body")
    kp = hand.keypoints_W_m
    palm_centre = (kp[0] + kp[1] + kp[4] + kp[7] + kp[10]) / 5
    plant.SetFreeBodyPose(plant_context, cup, RigidTransform(palm_centre + hand.frame.palm_normal * 0.035))
    return station, simulator, context, plant, plant_context, cup


def test_a_closed_grip_holds_the_cup_until_it_is_torn_out_of_the_hand():
    station, simulator, context, plant, plant_context, cup = _cup_in_an_open_palm("grip")
    hold = station.GetSubsystemByName("receiver.controller").GetOutputPort("hold_force")
    controller_context = station.GetSubsystemByName("receiver.controller").GetMyContextFromRoot(context)
    simulator.AdvanceTo(1.0)
    assert len(hold.Eval(controller_context)) == 2  # on the cup, and back on the palm
    # Torn 5 cm out of the hand (a gripper dragging it off): the grip gives.
    X = cup.EvalPoseInWorld(plant_context)
    plant.SetFreeBodyPose(plant_context, cup, RigidTransform(X.rotation(), X.translation() + [0.0, 0.0, 0.05]))
    simulator.AdvanceTo(1.05)
    assert hold.Eval(controller_context) == []
    # With the fingers' contacts alone there is no such hold.
    station, simulator, context, *_ = _cup_in_an_open_palm("fingers")
    simulator.AdvanceTo(1.0)
    controller = station.GetSubsystemByName("receiver.controller")
    assert controller.GetOutputPort("hold_force").Eval(controller.GetMyContextFromRoot(context)) == []


def test_the_receiver_starts_closing_when_the_object_comes_within_reach_of_its_hand():
    from handover.control.receiver import ReceiverGrip
    from handover.systems.sim_receiver import SimulatedReceiverController

    q = np.zeros(len(receiver_hand.receiver_joints()))
    hand_P = np.array([[0.0, 0.0, 0.0], [0.08, 0.0, 0.0]])  # two points on the hand, palm frame
    object_O = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.02]])
    controller = SimulatedReceiverController(ReceiverGrip(q, q), [], [], [], proximity=(0, hand_P, 1, object_O), reach_m=0.015)
    context = controller.CreateDefaultContext()
    from pydrake.multibody.math import SpatialVelocity

    for gap, speed, expected in ((0.010, 0.0, True), (0.030, 0.0, False), (0.010, 0.2, False)):
        controller.GetInputPort("body_poses").FixValue(context, [RigidTransform([0.5, 0.0, 0.2]), RigidTransform([0.58, 0.0, 0.2 + gap])])
        controller.GetInputPort("body_spatial_velocities").FixValue(
            context, [SpatialVelocity(np.zeros(3), np.zeros(3)), SpatialVelocity(np.zeros(3), np.array([0.0, 0.0, -speed]))])
        # Within reach and held still: the hand moves to meet it by the gap.
        gap_W = controller._gap_to_object(context)
        assert (gap_W is not None) == expected, (gap, speed)
        if expected:
            assert np.allclose(gap_W, [0.0, 0.0, gap])


def test_an_object_held_still_a_little_way_off_is_reached_for_after_a_moment():
    """The robot stopped 5 cm short of the fingers: the person waits half a second (it
    may still be coming), then reaches across the gap and starts to close."""
    from pydrake.geometry import SceneGraph
    from pydrake.multibody.math import SpatialVelocity
    from pydrake.systems.framework import DiagramBuilder

    from handover.control.receiver import MEET_PRESS_M, ReceiverGrip
    from handover.systems.sim_receiver import SimulatedReceiverController

    n = len(receiver_hand.receiver_joints())
    q = np.zeros(n)
    hand_P = np.array([[0.0, 0.0, 0.0], [0.08, 0.0, 0.0]])
    object_O = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.02]])
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    controller = builder.AddSystem(SimulatedReceiverController(
        ReceiverGrip(q, q), [], [], [], proximity=(0, hand_P, 1, object_O), reach_m=0.015, open_reach_m=0.10,
        reach_out_after_s=0.5))
    builder.Connect(scene_graph.get_query_output_port(), controller.GetInputPort("query_object"))
    for name in ("body_poses", "body_spatial_velocities", "hand_state"):
        builder.ExportInput(controller.GetInputPort(name), name)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("body_poses").FixValue(context, [RigidTransform([0.5, 0.0, 0.2]), RigidTransform([0.58, 0.0, 0.25])])
    diagram.GetInputPort("body_spatial_velocities").FixValue(context, [SpatialVelocity(np.zeros(6))] * 2)
    diagram.GetInputPort("hand_state").FixValue(context, np.zeros(2 * (n + 3)))
    state = controller.GetMyContextFromRoot(context)
    simulator.AdvanceTo(0.4)
    assert controller.touched_at_s(state) is None  # not yet: it may still be coming
    simulator.AdvanceTo(0.7)
    assert 0.5 <= controller.touched_at_s(state) <= 0.6
    # The move to meet it: across the gap and pressing on.
    assert np.allclose(controller.meeting_move_W(state), [0.0, 0.0, 0.05 + MEET_PRESS_M], atol=1e-9)


def test_the_grip_on_a_toothbrush_is_stable_about_its_long_axis():
    # The hold's twist gains are capped by the object's smallest moment of inertia: about
    # its length a 20 g toothbrush has ~1e-6 kg m^2, and gains set by its largest moment
    # blew the simulation up (a NaN pose) once the receiver gripped it.
    from handover.control.receiver import hold_gains
    from handover.diagrams.station import _hold_of

    scenario = load_scenario(scenario_path("default"))
    scenario.cameras = []
    scenario.object.id = "toothbrush"
    scenario.receiver.enabled = True
    station = MakeStation(scenario)
    plant = sim_plant(station)
    body = plant.GetBodyByName("toothbrush_body")
    model, mass, com, inertia, dt = _hold_of(scenario.receiver, body, plant)
    M = body.default_spatial_inertia()
    smallest = float(np.min(M.Shift(M.get_com()).CalcRotationalInertia().CalcPrincipalMomentsOfInertia()))
    assert np.isclose(inertia, smallest) and inertia < 1e-5
    _, _, k_rot, d_rot = hold_gains(mass, inertia, dt, model)
    assert k_rot * dt**2 / smallest <= 0.25 + 1e-12 and d_rot * dt / smallest <= 0.5 + 1e-12
