"""The motion planning LeafSystem, with fixed inputs (no simulator): it plans the selected
grasp, and turns to the selection's fallback grasps where that cannot be planned."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from handover.diagrams.scenario import HOME_JOINT_POSITIONS_RAD
from handover.grasping.antipodal import same_hold
from handover.grasping.matching import place_handover
from handover.hand import sample_receiving_hand
from handover.imagery.prior import prior_imagined_hand
from handover.objects import load_object
from handover.planning.handover_grasp import select_handover_grasp
from handover.planning.handover_motion import FINGERS_SWAPPED
from handover.planning.trajectory import PlanningError
from handover.planning import handover_motion
from handover.systems.motion_planning_system import MotionPlanningSystem
from handover.types import HandObservation

X_WO_TABLE = np.array([[1, 0, 0, 0.45], [0, 1, 0, -0.15], [0, 0, 1, 0], [0, 0, 0, 1.0]])


# (``hammer_handover``, tests/conftest.py: the hammer lies at X_WO_TABLE.)


@pytest.mark.parametrize("object_id", ["hammer", "screwdriver"])
def test_the_selection_carries_the_next_feasible_grasps_that_hold_it_otherwise_as_fallbacks(object_id):
    # The candidates repeat holds (the screwdriver's list has each about twice, and twins
    # with the fingers swapped): a fallback is another hold, or planning it again is moot.
    obj = load_object(object_id)
    real = sample_receiving_hand(3, side="right", beta=np.zeros(10))
    selection = select_handover_grasp(obj, prior_imagined_hand(obj, "right"), real.frame, "inward", X_WO_TABLE,
                                      real_hand_vertices_W=real.vertices_W_m).selection
    assert selection.feasible and len(selection.fallbacks) == 2
    holds = [selection.grasp.X_OG] + [f.grasp.X_OG for f in selection.fallbacks]
    for fallback in selection.fallbacks:
        assert fallback.feasible and fallback.q_handover_rad is not None and fallback.q_pick_rad is not None
        assert fallback.terms.clearance_to_hand_m >= 0.02
    assert not any(same_hold(holds[a], holds[b]) for a in range(3) for b in range(a + 1, 3))


def test_a_grasp_and_its_twin_with_the_fingers_swapped_are_one_hold():
    X = np.eye(4)
    X[:3, 3] = [0.01, 0.02, 0.03]
    assert same_hold(X, X @ FINGERS_SWAPPED) and same_hold(X, X)
    moved = X.copy()
    moved[0, 3] += 0.01
    turned = X @ np.array([[0.0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])  # a quarter turn about z_G
    assert not same_hold(X, moved) and not same_hold(X, turned)


def _planner_context(obj, imagined, real, selection):
    system = MotionPlanningSystem("inward", HOME_JOINT_POSITIONS_RAD)
    context = system.CreateDefaultContext()
    placement = place_handover(imagined.frame_O, real.frame, selection.grasp.X_OG)
    observation = HandObservation(found=True, side=real.side, frame=real.frame, keypoints_W_m=real.keypoints_W_m, pose=real.pose)
    system.GetInputPort("object_id").FixValue(context, "hammer")
    system.GetInputPort("object_pose_on_table").FixValue(context, RigidTransform(X_WO_TABLE))
    system.GetInputPort("grasp_selection").FixValue(context, selection)
    system.GetInputPort("X_WG").FixValue(context, RigidTransform(placement.X_WG))
    system.GetInputPort("real_hand").FixValue(context, observation)
    system.GetInputPort("ur5e.state_estimated").FixValue(context, np.concatenate([HOME_JOINT_POSITIONS_RAD, np.zeros(6)]))
    system.GetInputPort("request").FixValue(context, [1.0])
    return system, context, placement


def test_a_grasp_whose_motion_cannot_be_planned_gives_way_to_the_first_fallback(hammer_handover, monkeypatch):
    obj, imagined, real, selection = hammer_handover
    real_plan = handover_motion.plan_handover_motion
    refused = selection.grasp.X_OG.tobytes()

    def refuses_the_selected_grasp(**kw):
        if np.asarray(kw["X_OG"]).tobytes() == refused:
            raise PlanningError("carry to the person", "no collision-free trajectory (for the test)")
        return real_plan(**kw)

    monkeypatch.setattr(handover_motion, "plan_handover_motion", refuses_the_selected_grasp)
    system, context, placement = _planner_context(obj, imagined, real, selection)
    system.ExecuteForcedEvents(context)
    result = system.GetOutputPort("motion_plan").Eval(context)
    assert result.ok and result.fallback == 1, result.reason
    fallback = selection.fallbacks[0].grasp
    assert np.allclose(result.grasp.X_OG, fallback.X_OG)
    # Where the matching puts the gripper for the fallback's grasp, the imagined hand on the real one.
    X_WG = result.plan.X_WG_handover
    X_WG = X_WG if not result.plan.fingers_swapped else X_WG @ FINGERS_SWAPPED  # (its own inverse)
    assert np.allclose(X_WG, place_handover(imagined.frame_O, real.frame, fallback.X_OG).X_WG, atol=1e-9)


def test_when_no_grasp_can_be_planned_the_first_reason_is_given(hammer_handover, monkeypatch):
    obj, imagined, real, selection = hammer_handover

    def refuses(**kw):
        raise PlanningError("lift", "the straight line needs a joint flip (for the test)")

    monkeypatch.setattr(handover_motion, "plan_handover_motion", refuses)
    system, context, _ = _planner_context(obj, imagined, real, selection)
    system.ExecuteForcedEvents(context)
    result = system.GetOutputPort("motion_plan").Eval(context)
    assert not result.ok and result.segment == "lift"
    assert "joint flip" in result.reason and "2 fallback grasps" in result.reason


def test_where_the_chosen_configuration_cannot_be_planned_another_configurations_grasp_is(monkeypatch):
    # The selection carries, after its own fallbacks, the grasps of the next imagined
    # configuration with a feasible one, each with that configuration's handover pose of
    # the object; the planner turns to them when nothing at the chosen pose can be planned.
    from handover.planning.handover_grasp import select_over_imagined_hands
    from handover.types import ReceivingGraspType

    obj = load_object("hammer")
    real = sample_receiving_hand(3, side="right", beta=np.zeros(10))
    hands = [prior_imagined_hand(obj, "right", grasp_type) for grasp_type in ReceivingGraspType]
    found, _ = select_over_imagined_hands(obj, hands, real.frame, "inward", X_WO_TABLE, real_hand_vertices_W=real.vertices_W_m)
    selection, chosen_X_WO = found.selection, found.placement.X_WO
    others = [f for f in selection.fallbacks if f.other_configuration_X_WO is not None]
    assert selection.feasible and others, selection.reason
    assert all(not np.allclose(f.other_configuration_X_WO, chosen_X_WO) for f in others)

    def refuses_the_chosen_pose(**kw):
        if np.allclose(kw["X_WG_handover"] @ np.linalg.inv(kw["X_OG"]), chosen_X_WO, atol=1e-9):
            raise PlanningError("pre-handover", "no final approach into the hand (for the test)")
        return kw

    monkeypatch.setattr(handover_motion, "plan_handover_motion", refuses_the_chosen_pose)
    planned, k = handover_motion.plan_over_grasps(selection, found.placement.X_WG, obj)
    assert (selection, *selection.fallbacks)[k] is others[0]
    assert np.allclose(planned["X_WG_handover"], others[0].other_configuration_X_WO @ others[0].grasp.X_OG)
