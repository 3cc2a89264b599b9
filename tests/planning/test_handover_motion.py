"""The whole handover's motion plan: the pick's approach into the object is checked; the
grasp is taken with whichever finger assignment moves the arm less."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from handover.diagrams.scenario import HOME_JOINT_POSITIONS_RAD
from handover.grasping.matching import place_handover
from handover.planning.handover_grasp import carry_tilt
from handover.planning.handover_motion import FINGERS_SWAPPED, TAKE_LIFT_M, _towards_base, plan_handover_motion, wrist_turn_for_shorter_moves
from handover.planning.trajectory import MotionLimits, PlanningError

X_WO_TABLE = np.array([[1, 0, 0, 0.45], [0, 1, 0, -0.15], [0, 0, 1, 0], [0, 0, 0, 1.0]])


@pytest.fixture(scope="module")
def handover(hammer_handover):  # (tests/conftest.py; the hammer lies at X_WO_TABLE)
    return hammer_handover


def _plan(obj, imagined, real, sel, X_OG, seed_turn_rad=0.0):
    q_home = np.asarray(HOME_JOINT_POSITIONS_RAD)
    turn = np.array([0, 0, 0, 0, 0, seed_turn_rad])
    return plan_handover_motion(
        mounting="inward", q_start=q_home, q_home=q_home, object_model=obj, X_WO_table=X_WO_TABLE, X_OG=X_OG,
        X_WG_handover=place_handover(imagined.frame_O, real.frame, X_OG).X_WG, hand_vertices_W=real.vertices_W_m,
        forearm_W=(real.pose.translation_m, real.elbow_W_m), hand_center_W=real.frame.center_m,
        palm_normal_W=real.frame.palm_normal, carry_tilt=carry_tilt(sel.grasp, obj),
        q_handover_seed=sel.q_handover_rad + turn, q_pick_seed=sel.q_pick_rad + turn)


def test_a_pick_whose_approach_runs_the_gripper_into_the_object_is_refused_before_the_arm_moves(handover):
    obj, imagined, real, sel = handover
    plan = _plan(obj, imagined, real, sel, sel.grasp.X_OG)  # the selected grasp: planned
    assert plan.delivery_s > 0 and np.isfinite(plan.min_clearance_m) and plan.min_clearance_m > 0.0
    # The same grasp 3 cm further in along its approach: the gripper ends inside the object.
    X_deep = np.array(sel.grasp.X_OG, float)
    X_deep[:3, 3] += X_deep[:3, 2] * 0.03
    with pytest.raises(PlanningError) as e:
        _plan(obj, imagined, real, sel, X_deep)
    assert e.value.segment == "approach the object" and "mm into the world" in e.value.reason


def test_after_the_release_the_fingers_slide_off_along_the_gripper_axis_then_go_home(handover):
    # The retreat runs the final approach backwards (it came in along the palm's normal);
    # with the person holding the object, that swept an open finger into it.
    from handover.planning.arm_model import ArmModel

    obj, imagined, real, sel = handover
    plan = _plan(obj, imagined, real, sel, sel.grasp.X_OG)
    # Planned when asked (the sequencer asks as the gripper closes at the pick), not with
    # the delivery: the robot moves sooner.
    assert not plan.withdrawals_planned and "withdrawal" not in plan.planning_s
    plan.prepare_withdrawals()
    assert plan.withdrawals_planned and {"withdrawal", "early_withdrawals"} <= set(plan.planning_s)
    assert plan.withdrawal is not None
    names = [n for n, _, _ in plan.withdrawal_spans]
    assert names == ["withdraw the fingers", "return home"]
    arm = ArmModel("inward")
    w = plan.withdrawal
    assert np.allclose(w.value(0.0).ravel(), plan.q_handover, atol=1e-9)  # from where the delivery ends
    assert np.allclose(w.value(w.end_time()).ravel(), HOME_JOINT_POSITIONS_RAD, atol=1e-6)
    X0 = arm.tcp_pose(plan.q_handover)
    end_out = plan.withdrawal_spans[0][2]
    for t in np.linspace(0.0, end_out, 7):
        X = arm.tcp_pose(w.value(t).ravel())
        # Along -z_G only (the orientation held): the pads slide off along their length.
        back = X0[:3, 3] - X[:3, 3]
        assert np.linalg.norm(back - (back @ X0[:3, 2]) * X0[:3, 2]) < 2e-3  # sideways: well inside the 10 mm the open pads clear
        assert np.allclose(X[:3, :3], X0[:3, :3], atol=0.02)  # about 1 degree: the IK tolerance
    out = X0[:3, 3] - arm.tcp_pose(w.value(end_out).ravel())[:3, 3]
    assert out @ X0[:3, 2] == pytest.approx(0.06, abs=1e-3)
    # The way home keeps off the object where the person may have lifted it, as well as
    # where it was handed over (a fingertip passing over it struck it there).
    X_OG = sel.grasp.X_OG @ FINGERS_SWAPPED if plan.fingers_swapped else sel.grasp.X_OG
    X_WO_lifted = plan.X_WG_handover @ np.linalg.inv(X_OG)
    X_WO_lifted[2, 3] += TAKE_LIFT_M
    by_lifted = ArmModel("inward", obstacles=((obj.sdf_path, X_WO_lifted),))
    home = [w.value(t).ravel() for t in np.linspace(end_out, w.end_time(), 80)]
    assert min(by_lifted.min_distance_m(q) for q in home) >= MotionLimits().check_clearance_m
    # From points short of the handover pose on the final approach (a hand that stops it
    # there): each starts at the delivery's joints at its time, slides the fingers off
    # along the gripper's axis, and ends home.
    assert plan.early_withdrawals
    for t_w, early in plan.early_withdrawals:
        q_w = plan.delivery.value(t_w).ravel()
        assert np.allclose(early.value(0.0).ravel(), q_w, atol=1e-9)
        assert np.allclose(early.value(early.end_time()).ravel(), HOME_JOINT_POSITIONS_RAD, atol=1e-6)
        X_w = arm.tcp_pose(q_w)
        X = arm.tcp_pose(early.value(0.5 * end_out).ravel())
        back = X_w[:3, 3] - X[:3, 3]
        assert back @ X_w[:3, 2] > 0.01 and np.linalg.norm(back - (back @ X_w[:3, 2]) * X_w[:3, 2]) < 2e-3
    # Their moves are planned trajectories like the rest: counted, and within the plan's figures.
    assert plan.trajectory_counts["withdrawal"] == 2 and plan.trajectory_counts["early_withdrawals"] == 2 * len(plan.early_withdrawals)
    assert plan.max_tcp_speed_near_hand_m_s <= MotionLimits().near_hand_tcp_speed_m_s + 1e-6


def _span_s(plan, name):
    return next(b - a for n, a, b in plan.delivery_spans if n == name)


def test_the_same_grasp_is_planned_with_the_fingers_that_reach_it_sooner(handover):
    obj, imagined, real, sel = handover
    given = _plan(obj, imagined, real, sel, sel.grasp.X_OG)
    # The fingers swapped: the same grasp, as the selection would give it (wrist 3 half a
    # turn round in its joints).
    twin = _plan(obj, imagined, real, sel, sel.grasp.X_OG @ FINGERS_SWAPPED, seed_turn_rad=np.pi)
    # Given either, the planner takes the same one: the same gripper pose at the
    # handover, as quick a move to the pick.
    assert given.fingers_swapped != twin.fingers_swapped
    np.testing.assert_allclose(given.X_WG_handover, twin.X_WG_handover, atol=1e-9)
    assert _span_s(given, "to pre-grasp") == pytest.approx(_span_s(twin, "to pre-grasp"), abs=0.02)
    assert _span_s(given, "carry to the person") == pytest.approx(_span_s(twin, "carry to the person"), abs=0.05)


def test_wrist_3_turns_by_half_a_turn_only_when_that_shortens_the_moves_within_its_limits():
    limits, lower, upper = MotionLimits(), -2 * np.pi * np.ones(6), 2 * np.pi * np.ones(6)
    home = np.zeros(6)
    far = np.array([0.3, -0.2, 0.2, 0.1, 0.0, 2.9])  # the pick 2.9 rad of wrist 3 away
    assert wrist_turn_for_shorter_moves(home, home, far, far, limits, lower, upper) == pytest.approx(-np.pi)
    near = np.array([0.3, -0.2, 0.2, 0.1, 0.0, 0.4])
    assert wrist_turn_for_shorter_moves(home, home, near, near, limits, lower, upper) == 0.0
    # Past the joint's limit the turn is not taken, however much it would save: from 6.0
    # rad, a pick at 3.5 would be 0.64 rad away turned by +pi, but at 6.64 rad.
    start = np.array([0, 0, 0, 0, 0, 6.0])
    below = np.array([0.3, -0.2, 0.2, 0.1, 0.0, 3.5])
    assert wrist_turn_for_shorter_moves(start, start, below, below, limits, lower, upper) == 0.0


def test_the_way_home_after_the_withdrawal_detours_towards_the_base_within_reach():
    # Straight up or further out along the gripper's axis is often beyond the arm's reach
    # where the fingers came off the object: the detours draw the gripper in towards the
    # base, keeping its orientation, and never lower it.
    X = np.eye(4)
    X[:3, :3] = RotationMatrix.MakeXRotation(2.0).matrix()
    X[:3, 3] = [0.6, -0.2, 0.3]
    detours = _towards_base(X)
    assert len(detours) >= 2
    for D in detours:
        assert np.allclose(D[:3, :3], X[:3, :3])
        assert np.linalg.norm(D[:2, 3]) <= np.linalg.norm(X[:2, 3]) + 1e-12 and D[2, 3] >= X[2, 3]
        assert abs(D[0, 3] * X[1, 3] - D[1, 3] * X[0, 3]) < 1e-12  # on the line to the base
    assert any(np.linalg.norm(D[:2, 3]) < np.linalg.norm(X[:2, 3]) - 0.05 for D in detours)
