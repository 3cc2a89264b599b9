"""The handover's state machine with scripted stage answers: the happy path releases only
when the receiver takes the load; faults end safely with a stated reason."""

from types import SimpleNamespace

from dataclasses import replace

import numpy as np
import pytest
from pydrake.trajectories import PiecewisePolynomial

from handover.control.sequencer import HandoverSequence, SequencerConfig, SequencerInputs
from handover.planning.ur5e_ik import tcp_position_W
from handover.types import Failure, HandObservation, Hand, Imagination, IntentResult, MotionPlanResult, Stage, GraspSelection

BEFORE_THE_PICK = (Stage.LISTENING, Stage.PERCEIVING, Stage.INTENT, Stage.IMAGINING, Stage.SELECTING, Stage.PLANNING)
Q0 = np.zeros(6)
Q1 = np.full(6, 0.2)


def _plan():
    """Q0 -> Q1 in a second, the last 0.4 s the approach into the hand; the retreat is that
    approach reversed (back to 0.6 Q1), then home, as the planner makes it."""
    line = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.column_stack([Q0, Q1]))
    back = PiecewisePolynomial.FirstOrderHold([0.0, 0.4, 1.0], np.column_stack([Q1, 0.6 * Q1, Q0]))
    spans = [("to pre-grasp", 0.0, 0.3), ("close", 0.3, 0.5), ("settle before the hand", 0.5, 0.6), ("approach the hand", 0.6, 1.0)]
    # The handover pose is where the delivery ends (the TCP at Q1), the gripper going in along +x.
    X_WG = np.eye(4)
    X_WG[:3, :3] = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    X_WG[:3, 3] = tcp_position_W(Q1)
    return SimpleNamespace(delivery=line, delivery_s=1.0, delivery_spans=spans, retreat=back, retreat_s=1.0,
                           t_close_start_s=0.3, t_close_end_s=0.5, X_WG_handover=X_WG, withdrawal=None,
                           early_withdrawals=(), prepare_withdrawals=lambda: None, withdrawals_planned=True)


class Script:
    """Answers every request at once, like stages that take one tick."""

    def __init__(self, found=True, intent_ok=True, weight_taken_at=None, width=0.02, plan=None):
        self.found, self.intent_ok, self.weight_taken_at, self.width = found, intent_ok, weight_taken_at, width
        self.plan = plan if plan is not None else _plan()

    def inputs(self, seq: HandoverSequence, t: float, q) -> SequencerInputs:
        o = seq.out
        intent = IntentResult(task="Pass the hammer to the right hand of human" if self.intent_ok else "", object_id="hammer",
                              hand=Hand.RIGHT, confidence=0.9, clarify=None if self.intent_ok else "Which object?")
        # The flange carries the tool (11.8 N; the sensor's tare, read before the pick) and,
        # from the pick until the receiver takes it, the object (5.9 N).
        load = -11.8 - 5.9
        if (self.weight_taken_at is not None and t >= self.weight_taken_at) or seq.status.stage in BEFORE_THE_PICK:
            load = -11.8
        return SequencerInputs(
            t=t, utterance_seq=1,
            perception_answered=o.perception_request,
            hand_observation=HandObservation(found=self.found, reason="no hand in view", latency_s=0.25),
            intent_answered=o.intent_request, intent=intent,
            imagination_answered=o.imagination_request, imagination=Imagination(True, intent.task, timings_s={"total": 0.05}),
            selection_answered=o.selection_request, selection=GraspSelection(True, timings_s={"total_s": 0.02}),
            planning_answered=o.planning_request, motion=MotionPlanResult(True, self.plan, planning_s=0.3),
            q=q, v=np.zeros(6), wrench=np.array([0.0, 0.0, load, 0, 0, 0]), gripper_width_m=self.width,
        )


def _run(script, until=15.0):
    seq = HandoverSequence(Q0, 0.039, 0.001, lambda _: 0.6, lambda _: 100.0)
    t, q, widths = 0.0, Q0.copy(), []
    while t < until and not seq.status.finished:
        out = seq.step(script.inputs(seq, t, q))
        q = out.q_command.copy()  # a perfect arm
        widths.append((t, seq.status.stage, out.gripper_width_m))
        t = round(t + 0.01, 6)
    return seq, widths


def test_happy_path_releases_only_after_the_receiver_takes_the_load():
    seq, widths = _run(Script(weight_taken_at=3.0))
    assert seq.status.stage == Stage.DONE and seq.status.released
    times = seq.status.stage_times_s
    assert list(times)[:6] == ["listening", "perceiving", "intent", "imagining", "selecting", "planning"]
    assert times["releasing"] >= 3.1  # not before the load moved to the hand
    closed_during_wait = [w for t, s, w in widths if s == Stage.WAITING_FOR_GRIP]
    assert closed_during_wait and max(closed_during_wait) < 0.002
    assert seq.status.compute_s["planning"] == 0.3 and seq.status.compute_s["perception"] == 0.25


def test_the_withdrawals_are_planned_once_as_the_gripper_closes_with_the_arm_at_rest():
    """The plan's withdrawals wait for the close at the pick (the arm holds still there),
    once, and the seconds they took are the sequencer's ``PLANNING_AT_THE_CLOSE``."""
    from handover.control.sequencer import PLANNING_AT_THE_CLOSE

    calls = []
    plan = _plan()
    script = Script(weight_taken_at=3.0, plan=plan)
    seq = HandoverSequence(Q0, 0.039, 0.001, lambda _: 0.6, lambda _: 100.0)
    plan.withdrawals_planned = False

    def prepare():
        calls.append((seq.status.stage, seq.m.t_stage, seq.out.q_command.copy()))
        plan.withdrawals_planned = True

    plan.prepare_withdrawals = prepare
    t, q = 0.0, Q0.copy()
    while t < 15.0 and not seq.status.finished:
        q = seq.step(script.inputs(seq, t, q)).q_command.copy()
        if seq.status.stage == Stage.DELIVERING and t - seq.m.t_stage < plan.t_close_start_s:
            assert not calls  # not before the close
        t = round(t + 0.01, 6)
    assert seq.status.stage == Stage.DONE and len(calls) == 1
    stage, t_delivery, q_then = calls[0]
    assert stage == Stage.DELIVERING
    assert np.allclose(q_then, plan.delivery.value(plan.t_close_start_s).ravel(), atol=0.02)  # at the close
    assert PLANNING_AT_THE_CLOSE in seq.status.compute_s and seq.status.compute_s[PLANNING_AT_THE_CLOSE] >= 0.0


def test_a_receiver_that_never_grips_gets_the_object_taken_back():
    seq, widths = _run(Script(weight_taken_at=None))
    assert seq.status.stage == Stage.FAILED and seq.status.failed_stage == Stage.WAITING_FOR_GRIP
    assert "did not take" in seq.status.reason and not seq.status.released
    assert seq.status.failure == Failure.NOT_TAKEN
    # The gripper never opened after closing on the object.
    after_close = [w for t, s, w in widths if s in (Stage.WAITING_FOR_GRIP, Stage.RETREATING)]
    assert max(after_close) < 0.002


def test_a_perception_dropout_fails_before_the_robot_moves():
    seq, widths = _run(Script(found=False))
    assert seq.status.stage == Stage.FAILED and seq.status.failed_stage == Stage.PERCEIVING
    assert "no receiving hand seen after 3 looks" in seq.status.reason and seq.status.failure == Failure.NO_HAND_SEEN
    assert np.allclose(seq.out.q_command, Q0)


def test_an_ambiguous_request_fails_at_the_intent_with_the_question():
    seq, _ = _run(Script(intent_ok=False))
    assert seq.status.failed_stage == Stage.INTENT and "Which object?" in seq.status.reason
    assert seq.status.failure == Failure.REQUEST_NOT_A_TASK
    assert np.allclose(seq.out.q_command, Q0)


def test_a_force_beyond_the_limit_is_a_protective_stop():
    class Pushing(Script):
        def inputs(self, seq, t, q):
            x = super().inputs(seq, t, q)
            if seq.status.stage == Stage.DELIVERING and t - seq.m.t_stage > 0.7:
                x.wrench = np.array([90.0, 0.0, -17.7, 0, 0, 0])
            return x

    seq, _ = _run(Pushing(weight_taken_at=3.0))
    assert seq.status.stage == Stage.FAILED and seq.status.failed_stage == Stage.DELIVERING
    assert "protective stop" in seq.status.reason and not seq.status.released
    assert seq.status.failure == Failure.PROTECTIVE_STOP


def test_away_from_the_person_the_force_limit_is_the_arms_normal_one():
    from handover.control.sequencer import SequencerConfig

    class SqueezingOnTheTable(Script):
        """The close wedges the object into the table: the flange reads ``push_n`` up."""

        def __init__(self, push_n, **kw):
            super().__init__(**kw)
            self.push_n = push_n

        def inputs(self, seq, t, q):
            x = super().inputs(seq, t, q)
            if seq.status.stage == Stage.DELIVERING and 0.3 <= t - seq.m.t_stage < 0.5:
                x.wrench = np.array([0.0, 0.0, self.push_n, 0, 0, 0])
            return x

    cfg = SequencerConfig()
    far = _plan()
    far.X_WG_handover = far.X_WG_handover.copy()
    far.X_WG_handover[:3, 3] += [0.0, 0.0, cfg.person_zone_radius_m + 0.5]  # the person well away from the pick
    # 110 N at the pick, far from the person: past the near limit, within the arm's own.
    seq, _ = _run(SqueezingOnTheTable(110.0, weight_taken_at=3.0, plan=far))
    assert seq.status.stage == Stage.DONE and seq.status.released
    seq, _ = _run(SqueezingOnTheTable(cfg.max_flange_force_away_n + 10.0, weight_taken_at=3.0, plan=far))
    assert seq.status.failure == Failure.PROTECTIVE_STOP and f"limit {cfg.max_flange_force_away_n:.0f} N" in seq.status.reason
    # The same 110 N with the person within reach of the pick stops the arm.
    seq, _ = _run(SqueezingOnTheTable(110.0, weight_taken_at=3.0))
    assert seq.status.failure == Failure.PROTECTIVE_STOP and f"limit {cfg.max_flange_force_n:.0f} N" in seq.status.reason


class _ReceiverAtWork(Script):
    """At the hand the arm never comes to rest: the receiver closes on the object and
    draws it from the first moment (the joints move on), while the flange reads
    ``force_at_hand`` (N, world) besides the tool and the object's weight."""

    def __init__(self, force_at_hand, since_s=0.3):
        super().__init__(weight_taken_at=None)
        self.force_at_hand, self.since_s = np.asarray(force_at_hand, float), since_s

    def inputs(self, seq, t, q):
        x = super().inputs(seq, t, q)
        if seq.status.stage == Stage.WAITING_FOR_GRIP:
            x.v = np.full(6, 0.05)  # jostled by the hand, faster than "settled"
            if t - seq.m.t_stage >= self.since_s:
                x.wrench = x.wrench + np.concatenate([self.force_at_hand, np.zeros(3)])
        return x


def test_the_load_taken_is_judged_against_the_load_at_rest_before_the_hand():
    # The person lifts most of the 0.6 kg object while the arm is still being moved by
    # their hand: the reference is the load in the pause before the hand, so it releases.
    seq, _ = _run(_ReceiverAtWork([0.0, 0.0, 5.5]))
    assert seq.status.stage == Stage.DONE and seq.status.released
    assert seq.status.stage_times_s["releasing"] - seq.status.stage_times_s["waiting_for_grip"] < 1.0


def test_a_hand_pushing_the_object_back_along_the_approach_has_not_taken_it():
    # The hand bears the weight but shoves the object back at the gripper by 10 N: it is
    # meeting the object (or stopped the arm), not holding it. Letting go would drop it.
    seq, _ = _run(_ReceiverAtWork([-10.0, 0.0, 5.9]))
    assert seq.status.failed_stage == Stage.WAITING_FOR_GRIP and not seq.status.released
    assert seq.status.failure == Failure.NOT_TAKEN
    # Pressing on lightly while it takes the weight (a hold) is a take.
    seq, _ = _run(_ReceiverAtWork([-2.0, 0.0, 5.9]))
    assert seq.status.stage == Stage.DONE and seq.status.released


def test_a_hand_shoving_the_object_towards_the_robot_has_not_taken_it():
    # The hand bears the weight but shoves the object 10 N sideways to the gripper's axis,
    # 6 N of it back towards the robot: a palm meeting it from below and in front, not a
    # grip (a person taking an object draws it to themselves). The arm takes it back.
    seq, _ = _run(_ReceiverAtWork([0.0, -10.0, 5.9]))
    assert seq.status.failed_stage == Stage.WAITING_FOR_GRIP and not seq.status.released
    assert seq.status.failure == Failure.NOT_TAKEN
    # Nudged 2 N that way while it takes the weight, it is a take.
    seq, _ = _run(_ReceiverAtWork([0.0, -3.0, 5.9]))
    assert seq.status.stage == Stage.DONE and seq.status.released


class _PressedThenLet(_ReceiverAtWork):
    """The hand bears the load from ``since_s`` after the arrival, for ``for_s``, then the
    arm carries it again (a fingertip that pushed the object up and slid off it)."""

    def __init__(self, force_at_hand, since_s=0.3, for_s=np.inf):
        super().__init__(force_at_hand, since_s)
        self.for_s = for_s

    def inputs(self, seq, t, q):
        x = super().inputs(seq, t, q)
        if seq.status.stage == Stage.WAITING_FOR_GRIP and t - seq.m.t_stage >= self.since_s + self.for_s:
            x.wrench = x.wrench - np.concatenate([self.force_at_hand, np.zeros(3)])
        return x


def test_the_gripper_lets_go_only_once_a_grip_has_had_time_to_form():
    cfg = SequencerConfig()
    # A fingertip pushing the object up bears its whole weight for 0.3 s, then slides off:
    # the load was taken for longer than ``grip_hold_s``, but no grip formed that soon.
    seq, _ = _run(_PressedThenLet([0.0, 0.0, 5.9], for_s=0.3))
    assert seq.status.failed_stage == Stage.WAITING_FOR_GRIP and not seq.status.released
    # Borne on, the object is let go, no sooner than the grip takes to form.
    seq, _ = _run(_PressedThenLet([0.0, 0.0, 5.9]))
    assert seq.status.stage == Stage.DONE and seq.status.released
    waited = seq.status.stage_times_s["releasing"] - seq.status.stage_times_s["waiting_for_grip"]
    assert 0.3 + cfg.grip_forming_s <= waited < 0.3 + cfg.grip_forming_s + cfg.grip_hold_s + 0.05


def _towards_the_person(force_n: float, sideways_n: float = 0.0, down_n: float = 0.0) -> list[float]:
    """A force at the flange: along the horizontal line from the robot's base to the
    handover pose (the person stands beyond it), across it, and down."""
    away = tcp_position_W(Q1)[:2] / np.linalg.norm(tcp_position_W(Q1)[:2])
    across = np.array([-away[1], away[0]])
    return [*(force_n * away + sideways_n * across), -down_n]


def test_fingers_pushing_the_object_sideways_or_down_are_not_a_pull():
    # 18 N drawn towards the person but 12 N down: a thumb closing from above, not a hand
    # holding it.
    seq, _ = _run(_ReceiverAtWork(_towards_the_person(18.0, down_n=12.0)))
    assert seq.status.failed_stage == Stage.WAITING_FOR_GRIP and not seq.status.released
    # 18 N across the way to the person, the load still carried: a thumb shoving the
    # object through the pads before the fingers hold it (letting go drops it).
    seq, _ = _run(_ReceiverAtWork(_towards_the_person(0.0, sideways_n=18.0)))
    assert seq.status.failed_stage == Stage.WAITING_FOR_GRIP and not seq.status.released
    # The same 18 N drawn towards the person, the load still carried, is a pull: let go.
    seq, _ = _run(_ReceiverAtWork(_towards_the_person(18.0, sideways_n=5.0)))
    assert seq.status.stage == Stage.DONE and seq.status.released


def _approach_from_above(plan):
    """The plan with the gripper come down onto the hand (its approach axis pointing down)."""
    X = np.array(plan.X_WG_handover, float)
    X[:3, :3] = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    plan.X_WG_handover = X
    return plan


def test_a_hand_lifting_the_object_up_a_downward_approach_has_taken_it_only_if_it_draws_it_too():
    # The gripper came down onto the hand: the person lifting the object from it pushes back
    # along the approach, as a hand pressing from below does. Drawn towards them as well
    # (the simulated receiver: 21 N up and 13 N towards itself), it is a take.
    lifted = _towards_the_person(10.0)
    lifted[2] = 20.0
    script = _ReceiverAtWork(lifted)
    script.plan = _approach_from_above(_plan())
    seq, _ = _run(script)
    assert seq.status.stage == Stage.DONE and seq.status.released
    # Pushed up alone, nothing drawn, for less than ``lift_taken_after_s``: a hand pressing
    # from below as it meets the object, not a grip. Letting go would drop it.
    cfg = SequencerConfig()
    script = _PressedThenLet([0.0, 0.0, 20.0], for_s=cfg.lift_taken_after_s - 0.2)
    script.plan = _approach_from_above(_plan())
    seq, _ = _run(script)
    assert seq.status.failed_stage == Stage.WAITING_FOR_GRIP and not seq.status.released
    # Lifted on past it: the receiver's fingers have closed on the object and lift it.
    script = _PressedThenLet([0.0, 0.0, 20.0])
    script.plan = _approach_from_above(_plan())
    seq, _ = _run(script)
    assert seq.status.stage == Stage.DONE and seq.status.released
    waited = seq.status.stage_times_s["releasing"] - seq.status.stage_times_s["waiting_for_grip"]
    assert waited >= 0.3 + cfg.lift_taken_after_s


class _PushedOnTheCarry(Script):
    """The tool's own load as the flange reads it (the gripper's 11.8 N at rest, and the
    0.6 kg object's weight once gripped), and a downward push of ``push_n`` between the
    close and the approach."""

    def __init__(self, push_n):
        super().__init__(weight_taken_at=3.0)
        self.push_n = push_n

    def inputs(self, seq, t, q):
        x = super().inputs(seq, t, q)
        tau = t - seq.m.t_stage
        holding = seq.status.stage == Stage.DELIVERING and tau >= 0.5 or seq.status.stage == Stage.WAITING_FOR_GRIP
        load = x.wrench[2] if holding else -11.8
        if seq.status.stage == Stage.DELIVERING and 0.52 <= tau < 0.58:
            load -= self.push_n
        x.wrench = np.array([0.0, 0.0, load, 0, 0, 0])
        return x


def test_the_protective_stop_counts_only_external_force_not_the_tools_own_load():
    # 65 N pushed down on top of the gripper's and the object's 17.7 N reads 82.7 N: the
    # payload is not an external force (the UR compensates it), so the arm goes on.
    seq, _ = _run(_PushedOnTheCarry(push_n=65.0))
    assert seq.status.stage == Stage.DONE and seq.status.released
    seq, _ = _run(_PushedOnTheCarry(push_n=85.0))
    assert seq.status.failed_stage == Stage.DELIVERING and "protective stop: 85 N of external force" in seq.status.reason


def test_an_empty_gripper_stops_the_delivery():
    seq, _ = _run(Script(width=0.0005))
    assert seq.status.failed_stage == Stage.DELIVERING and "slipped" in seq.status.reason
    assert seq.status.failure == Failure.SLIPPED
    seq, _ = _run(Script(width=0.001))  # at the stop: nothing between the fingers
    assert seq.status.failed_stage == Stage.DELIVERING and "slipped" in seq.status.reason


def test_a_grip_on_a_thin_part_is_not_taken_for_an_empty_gripper():
    # Eyeglasses held on a 2.5 mm lens read 2.2 mm, 1.2 mm short of the stop.
    seq, _ = _run(Script(width=0.0022, weight_taken_at=3.0))
    assert seq.status.stage == Stage.DONE and seq.status.released


def test_an_object_drawn_out_of_the_gripper_while_waiting_is_let_go_and_the_arm_retreats():
    class DrawnOut(Script):
        """The receiver pulls the object out of the pads 0.5 s into the wait: the fingers
        close on nothing, and the flange never sees the load change the way it expects."""

        def inputs(self, seq, t, q):
            x = super().inputs(seq, t, q)
            if seq.status.stage == Stage.WAITING_FOR_GRIP and t - seq.m.t_stage > 0.5:
                x.gripper_width_m = 0.0005
            return x

    seq, widths = _run(DrawnOut(weight_taken_at=None))
    assert seq.status.stage == Stage.DONE and seq.status.released
    assert seq.status.stage_times_s["releasing"] < seq.status.stage_times_s["waiting_for_grip"] + 1.0  # not the 6 s timeout
    assert [w for t, s, w in widths if s == Stage.RELEASING][0] == 0.039  # opened


class _HandInTheWay(Script):
    """The hand pushes back on the final approach from 0.85 s of the delivery (0.6-1.0 s),
    30 N: below the protective stop."""

    def inputs(self, seq, t, q):
        x = super().inputs(seq, t, q)
        if seq.status.stage == Stage.DELIVERING and t - seq.m.t_stage >= 0.85:
            x.wrench = x.wrench + np.array([-30.0, 0.0, 0.0, 0, 0, 0])
        return x


def test_the_hand_pushing_back_on_the_approach_stops_the_arm_there_and_the_retreat_starts_from_it():
    seq, _ = _run(_HandInTheWay(weight_taken_at=3.0))
    assert seq.status.stage == Stage.DONE and seq.status.released
    early = seq.m.touched_early_s
    # The push began at 0.85 s and lasted 0.05 s: the arm backs off to 0.80 s of the
    # delivery, 0.2 s short of its planned end, and holds there.
    assert early is not None and abs(early - 0.2) < 0.015
    assert seq.status.stopped_short_s == early  # and the status says so
    # The retreat picks up the reversed approach where the arm stopped: no jump back to Q1.
    stop_q = _plan().delivery.value(1.0 - early).ravel()
    assert np.allclose(_plan().retreat.value(seq.m.retreat_offset_s).ravel(), stop_q, atol=1e-9)


def _with_withdrawal(plan):
    """The plan with a withdrawal after the release: from Q1 out to 1.2 Q1, then home."""
    plan.withdrawal = PiecewisePolynomial.FirstOrderHold([0.0, 0.3, 1.3], np.column_stack([Q1, 1.2 * Q1, Q0]))
    return plan


def test_released_at_the_handover_pose_the_arm_withdraws_along_the_planned_withdrawal():
    seq, _ = _run(Script(weight_taken_at=3.0, plan=_with_withdrawal(_plan())))
    assert seq.status.stage == Stage.DONE and seq.status.released
    assert seq._retreat_path() is seq.m.plan.withdrawal
    assert np.allclose(seq.out.q_command, Q0)


def test_still_holding_the_object_or_stopped_short_the_arm_takes_the_reversed_approach():
    seq, _ = _run(Script(weight_taken_at=None, plan=_with_withdrawal(_plan())))  # never taken: taken back
    assert seq.status.stage == Stage.FAILED and seq._retreat_path() is seq.m.plan.retreat

    seq, _ = _run(_HandInTheWay(weight_taken_at=3.0, plan=_with_withdrawal(_plan())))
    assert seq.status.stage == Stage.DONE and seq.m.touched_early_s is not None
    assert seq._retreat_path() is seq.m.plan.retreat  # the withdrawal starts at the pose it never reached


def test_stopped_short_the_arm_backs_off_to_a_planned_withdrawal_and_slides_off_from_there():
    plan = _with_withdrawal(_plan())
    # Withdrawals from 0.1 s and 0.3 s short of the approach's end (at 0.9 s and 0.7 s of
    # the delivery), each from the delivery's joints there.
    early = []
    for t_w in (0.9, 0.7):
        q_w = plan.delivery.value(t_w).ravel()
        early.append((t_w, PiecewisePolynomial.FirstOrderHold([0.0, 0.3, 1.3], np.column_stack([q_w, 1.1 * q_w, Q0]))))
    plan.early_withdrawals = tuple(early)
    seq, _ = _run(_HandInTheWay(weight_taken_at=3.0, plan=plan))
    assert seq.status.stage == Stage.DONE and seq.status.released
    # The push began at 0.85 s, so the arm backed off to the withdrawal from 0.7 s (the one
    # from 0.9 s lies past where the push began), and after the release followed it home.
    assert seq.status.stopped_short_s == pytest.approx(0.3)
    assert seq._retreat_path() is early[1][1]
    assert np.allclose(seq.out.q_command, Q0)
    # Never taken, the arm takes the object back by the reversed approach.
    seq, _ = _run(_HandInTheWay(weight_taken_at=None, plan=plan))
    assert seq.status.stage == Stage.FAILED and seq._retreat_path() is seq.m.plan.retreat


def test_a_jolt_at_the_start_of_the_approach_is_not_taken_for_the_hand():
    class Jolt(Script):
        def inputs(self, seq, t, q):
            x = super().inputs(seq, t, q)
            tau = t - seq.m.t_stage
            if seq.status.stage == Stage.DELIVERING and (0.62 <= tau < 0.70 or 0.9 <= tau < 0.93):
                x.wrench = x.wrench + np.array([0.0, 30.0, 0.0, 0, 0, 0])
            return x

    seq, _ = _run(Jolt(weight_taken_at=3.0))
    assert seq.status.stage == Stage.DONE and seq.m.touched_early_s is None


def test_the_arm_command_streams_the_plan_with_its_velocity_and_holds_at_rest():
    """Between 10 ms ticks the driver extrapolates along ``q_rate``: the plan's own
    velocity while it is followed, nothing once the arm is to stand still."""
    seq = HandoverSequence(Q0, 0.039, 0.001, lambda _: 0.6, lambda _: 100.0)
    script, t, q, rates = Script(weight_taken_at=3.0), 0.0, Q0.copy(), {}
    while t < 4.0 and not seq.status.finished:
        out = seq.step(script.inputs(seq, t, q))
        q = out.q_command.copy()
        rates.setdefault(seq.status.stage, []).append(None if out.q_rate is None else out.q_rate.copy())
        assert out.t_command == t
        t = round(t + 0.01, 6)
    moving = [r for r in rates[Stage.DELIVERING] if r is not None]
    assert moving and all(np.allclose(r, Q1 / 1.0) for r in moving)  # the line's slope, rad/s
    assert all(r is None for r in rates[Stage.WAITING_FOR_GRIP] + rates[Stage.RELEASING])


def test_the_sequencer_system_ramps_its_command_between_ticks():
    from handover.systems.sequencer_system import SequencerSystem

    system = SequencerSystem("inward", Q0)
    context = system.CreateDefaultContext()
    seq = context.get_mutable_abstract_state(0).get_mutable_value()
    seq.out.q_command, seq.out.q_rate, seq.out.t_command = Q0.copy(), np.full(6, 0.5), 1.0
    port = system.GetOutputPort("ur5e.position")
    context.SetTime(1.004)
    assert np.allclose(port.Eval(context), np.full(6, 0.002))  # 4 ms at 0.5 rad/s
    context.SetTime(1.5)  # a late tick: never extrapolated beyond one period
    assert np.allclose(port.Eval(context), np.full(6, 0.005))
    context.get_mutable_abstract_state(0).get_mutable_value().out.q_rate = None
    assert np.allclose(port.Eval(context), Q0)


QH = np.array([0.3, -1.2, 1.5, -1.8, -1.57, 0.4])  # a handover configuration clear of the arm's singularities


def _plan_to_a_bent_arm():
    """As ``_plan``, the delivery ending at QH, with a withdrawal: out over 0.3 s, then home."""
    plan = _plan()
    plan.delivery = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.column_stack([Q0, QH]))
    plan.retreat = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.column_stack([QH, Q0]))
    plan.X_WG_handover = plan.X_WG_handover.copy()
    plan.X_WG_handover[:3, 3] = tcp_position_W(QH)
    q_out = QH + np.array([0.0, 0.0, -0.05, 0.05, 0.0, 0.0])
    plan.withdrawal = PiecewisePolynomial.FirstOrderHold([0.0, 0.3, 2.3], np.column_stack([QH, q_out, Q0]))
    return plan


class _TakerPressing(Script):
    """Once the gripper begins to open, the object the receiver now holds presses on it with
    ``force_W`` (a receiver lifting it into an open finger), and with ``retreat_force_W``
    (the same unless given) until 0.2 s into the retreat."""

    def __init__(self, force_W, retreat_force_W=None, **kw):
        super().__init__(**kw)
        self.force_W = np.asarray(force_W, float)
        self.retreat_force_W = self.force_W if retreat_force_W is None else np.asarray(retreat_force_W, float)

    def inputs(self, seq, t, q):
        x = super().inputs(seq, t, q)
        s = seq.status.stage
        if s == Stage.RELEASING:
            x.wrench = x.wrench + np.concatenate([self.force_W, np.zeros(3)])
        elif s == Stage.RETREATING and t - seq.m.t_stage < 0.2:
            x.wrench = x.wrench + np.concatenate([self.retreat_force_W, np.zeros(3)])
        return x


def _yield_run(force_W, retreat_force_W=None, cfg=None, plan=None):
    """The TCP's shift from its planned retreat at each tick of the retreat, and the yield's
    joint offset at every tick."""
    seq = HandoverSequence(Q0, 0.039, 0.001, lambda _: 0.6, lambda _: 100.0, cfg or SequencerConfig())
    plan = plan or _plan_to_a_bent_arm()
    script = _TakerPressing(force_W, retreat_force_W, weight_taken_at=3.0, plan=plan)
    t, q, shifts, offsets = 0.0, Q0.copy(), [], []
    while t < 15.0 and not seq.status.finished:
        out = seq.step(script.inputs(seq, t, q))
        q = out.q_command.copy()
        offsets.append(seq.m.yield_dq)
        if seq.status.stage == Stage.RETREATING:
            withdrawal = seq.m.plan.withdrawal
            planned = withdrawal.value(min(t - seq.m.t_stage, withdrawal.end_time())).ravel()
            shifts.append(tcp_position_W(q) - tcp_position_W(planned))
        t = round(t + 0.01, 6)
    return seq, np.array(shifts), np.array(offsets)


def test_released_the_arm_yields_to_the_object_the_receiver_presses_on_it_and_ends_on_its_plan():
    cfg = SequencerConfig()
    seq, shifts, _ = _yield_run([0.0, 0.0, 20.0])  # lifted into the upper finger: across the approach (+x)
    assert seq.status.stage == Stage.DONE and seq.status.released
    # Up, as the object pressed, within the yield's bound, until the retreat leaves the hand.
    first = shifts[0]
    assert first[2] == pytest.approx(cfg.yield_max_offset_m, abs=2e-3) and np.linalg.norm(first[:2]) < 2e-3
    # Along the retreat the same joint offset shifts the TCP a little differently.
    assert np.max(np.linalg.norm(shifts, axis=1)) <= 1.2 * cfg.yield_max_offset_m
    # Walked back once the retreat is away from the hand: home exactly, as planned.
    assert np.linalg.norm(shifts[-1]) < 1e-9 and np.allclose(seq.out.q_command, Q0)


def test_the_arm_does_not_follow_a_force_into_the_hand_the_object_s_weight_or_one_within_the_deadband():
    # Along the approach (+x); down by the 0.6 kg object's weight and less (fingers still
    # bearing it); under the 4 N deadband.
    for force in ([15.0, 0.0, 0.0], [0.0, 0.0, -9.0], [0.0, 3.0, 0.0]):
        seq, shifts, _ = _yield_run(force)
        assert seq.status.stage == Stage.DONE
        assert np.max(np.linalg.norm(shifts, axis=1)) < 1e-9


def test_at_the_yield_s_bound_a_force_across_it_still_moves_the_arm_and_within_it():
    cfg = SequencerConfig()
    # Lifted to the bound as the gripper opens, then drawn sideways (-y) as the fingers slide off.
    seq, shifts, _ = _yield_run([0.0, 0.0, 20.0], retreat_force_W=[0.0, -20.0, 0.0])
    assert seq.status.stage == Stage.DONE
    sideways = shifts[20]  # 0.2 s into the retreat
    assert sideways[1] < -0.01 and np.linalg.norm(sideways) <= 1.2 * cfg.yield_max_offset_m


def test_no_joint_yields_faster_than_its_rate_limit():
    cfg = replace(SequencerConfig(), yield_max_joint_rate_rad_s=0.05)
    seq, shifts, offsets = _yield_run([0.0, 0.0, 40.0], cfg=cfg)
    assert seq.status.stage == Stage.DONE
    assert np.max(np.abs(np.diff(offsets, axis=0))) <= cfg.yield_max_joint_rate_rad_s * 0.01 + 1e-12
    assert 0.005 < np.max(np.linalg.norm(shifts, axis=1)) < cfg.yield_max_offset_m  # it yielded, slower


def test_a_retreat_that_ends_near_the_release_still_walks_the_yield_back_and_finishes():
    plan = _plan_to_a_bent_arm()
    q_out = QH + np.array([0.0, 0.0, -0.01, 0.01, 0.0, 0.0])  # 1-2 cm out, inside the yield's zone
    plan.withdrawal = PiecewisePolynomial.FirstOrderHold([0.0, 0.3], np.column_stack([QH, q_out]))
    seq, shifts, _ = _yield_run([0.0, 0.0, 20.0], plan=plan)
    assert seq.status.stage == Stage.DONE
    assert np.linalg.norm(shifts[-1]) < 1e-9 and not np.any(seq.m.yield_dq)
