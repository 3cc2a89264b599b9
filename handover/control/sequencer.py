"""The handover's sequence as a plain state machine (the LeafSystem in
``systems.sequencer_system`` ticks it):

listening → perceiving → intent → imagining → selecting (and matching) → planning →
delivering (pick, carry, approach) → waiting for the receiver's grip → releasing →
retreating → done; or failed, with the stage and the reason.

The hand is perceived before the request is interpreted: the intent stage needs the
perceived hand when the person names none ("pass me the scissors").

Safety: until a plan exists the robot holds where it started; a failure after the object
is in the gripper retreats along the planned (collision-checked) path with the gripper
closed, so nothing is dropped on the person; the gripper opens only when the receiver has
taken the load, which the flange's force sensing shows (the load the robot carries drops,
or the person pulls).
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field, replace

import numpy as np

from handover.planning.pick import GRAVITY_M_S2
from handover.planning.ur5e_ik import joint_offset_for_tcp_shift, tcp_position_W
from handover.types import FINAL_APPROACH_SEGMENT, Failure, HandoverStatus, Stage

# The ``HandoverStatus.compute_s`` entry for the planning done while the gripper closes at
# the pick (the plan's withdrawals): the arm waits on it only where it outlasts the close.
PLANNING_AT_THE_CLOSE = "planning_at_the_close"


@dataclass(frozen=True)
class SequencerConfig:
    perception_attempts: int = 3
    grip_timeout_s: float = 6.0  # the receiver never took the object: retreat holding it
    # The carried load at rest is read in the pause before the hand; without that pause,
    # it is averaged this long once the arm has settled at the hand.
    grip_baseline_s: float = 0.15
    settled_speed_rad_s: float = 0.02
    # The receiver carries most of the weight, and at least this much (the flange reading
    # holds within 1 N at rest, with the command streamed smoothly).
    grip_load_share: float = 0.8
    grip_min_force_n: float = 2.0
    grip_hold_s: float = 0.10  # for this long
    # and no sooner than this after the hand first moved the object (the reading
    # ``grip_touch_force_n`` off the load at rest): a grip takes time to form, and a hand
    # meeting the object presses on it before its fingers close. A fingertip pushing a bowl
    # up 5 N bore all its weight 0.2 s after the touch, and the gripper let go into a hand
    # still closing (the simulated receiver's fingers close over 0.8 s). Over three seeds
    # of `handover bench`, 0.5 s handed over 16 objects that had been dropped and lost 6.
    grip_forming_s: float = 0.5
    grip_touch_force_n: float = 2.0
    # or pulls it towards themselves this hard: a person taking it draws it 1-2 cm against
    # the arm. Only the pull's share away from the robot counts (the person stands across
    # from it: ``_away_from_robot``): fingers and a thumb closing on the object shove it
    # 5-25 N sideways before they hold it, and letting go then drops it.
    pull_force_n: float = 15.0
    # A load taken while the hand pushes the object back along the approach by more than
    # this (beyond the weight it bears) is the hand meeting the object, or the arm stopped
    # on it, not a grip: a fingertip pressing on the object from below relieves the load
    # the flange carries as a grip does, and letting go then drops it.
    push_tolerance_n: float = 4.0
    pull_max_press_n: float = 1.0  # the reading's noise at rest: more than this down is a push
    # (A load taken while the hand shoves the object towards the robot by more than
    # ``push_tolerance_n``, across the approach or along it, is not a grip either: a person
    # taking an object draws it to themselves. A palm meeting a screwdriver from below and
    # the front bore 5 N of its 1 N weight while it pushed 10 N towards the robot, 0.5 s
    # after the touch, and the gripper let go into fingers still closing.)
    # The load taken off the flange with the object drawn this hard towards the person is a
    # take, whatever the push along the approach (a person lifting it from a gripper that
    # came down onto their hand).
    lift_and_draw_force_n: float = 8.0
    # A lift that still bears the load this long after the hand first moved the object is
    # the receiver's, though it pushes back along a downward approach: a hand meeting the object
    # presses on it until its fingers have closed, then lifts it. A receiver holding light
    # eyeglasses lifted them 24 N from a gripper that had come down onto its hand, drew
    # them only 6 N, and the arm took them back after 6 s. (Seeds 1-3: 4 gained, 1 lost.)
    lift_taken_after_s: float = 1.0
    # Opening before the retreat: the fingers clear the object by this much a side, or the
    # gripper is fully open, or this long has passed (the retreat drags pads that still
    # brush the object out of the receiver's hand); and at least ``release_min_s`` (the
    # 2FG7 opens 2 cm in about 0.05 s at its 450 mm/s; a fixed 0.4 s, from when the
    # release was timed, held the arm at the hand a quarter of a second longer).
    release_clearance_m: float = 0.01
    release_min_s: float = 0.1
    release_timeout_s: float = 1.5
    # From the release until the fingers are clear of the object, the arm yields to what
    # the object presses on the gripper, as a person handing something over lets the taker
    # move it: a receiver lifting and drawing the object they now hold pressed it 10-26 N
    # into an open finger (4.5 mm off a bottle's cap), and sliding the fingers off then
    # dragged it out of their hand (14 of 288 episodes). The TCP moves along the external
    # force beyond ``yield_deadband_n`` at (force beyond it) / ``yield_damping_n_s_m``, at
    # most ``yield_max_speed_m_s`` and ``yield_max_offset_m`` in all; a force that draws the
    # gripper on along its approach (the friction of the fingers sliding off), or down by
    # up to the object's weight, is not followed; no joint moves faster than
    # ``yield_max_joint_rate_rad_s`` for it. The arm yields while the planned retreat is
    # within ``yield_zone_m`` of where the release began (the fingers slide 6 cm off,
    # ``handover_grasp.WITHDRAW_DISTANCE_M``), and the offset is walked back at
    # ``yield_return_m_s`` beyond it, so the arm goes home on its planned path, clear of
    # the person.
    yield_deadband_n: float = 4.0
    yield_damping_n_s_m: float = 150.0
    yield_max_speed_m_s: float = 0.10
    yield_max_offset_m: float = 0.04
    yield_max_joint_rate_rad_s: float = 0.5
    yield_zone_m: float = 0.08
    yield_return_m_s: float = 0.05
    yield_singular_damping: float = 0.03  # of the Jacobian's inverse (m): the yield fades near a singular arm
    settle_s: float = 0.3  # after the retreat, before "done"
    # Closed this near the stop: nothing in the gripper. Closing on nothing, the fingers
    # reach the stop; a grip on a thin part stops them short of it (eyeglasses held on a
    # 2.5 mm lens read 2.2 mm, and a 2 mm margin called that an empty gripper).
    empty_grip_margin_m: float = 0.0005
    max_tracking_error_rad: float = 0.25  # beyond this the arm has hit something: stop
    # A protective stop on the external force at the flange, as the UR controller's force
    # limit does (on the reading with the payload compensated: the tool's load at rest
    # before the motion, and the carried object's weight once it is gripped, are not
    # external); below ISO/TS 15066's 140 N quasi-static limit for the hand and fingers.
    max_flange_force_n: float = 80.0
    # That limit holds within ``person_zone_radius_m`` of where the gripper meets the hand
    # (and all through the wait for the grip). Farther off the limit is the arm's normal
    # one, as a UR's safety system keeps its reduced-mode limits to a zone around people
    # (a trigger plane or input; the normal-mode limits are the integrator's choice, UR
    # e-Series manual, "Normal and Reduced Mode"): 150 N here. Closing on a curved or
    # bevelled part of an object on the table wedges it into the table by the slope's share
    # of the grip force: 85-110 N on a can's lid, a controller's grips and a glasses frame
    # in the simulation, the gripper's own squeeze against the table, not a collision.
    max_flange_force_away_n: float = 150.0
    person_zone_radius_m: float = 0.40  # the 0.3 m reduced-speed zone, and the hand's and object's extent
    tare_smoothing: float = 0.1  # the tool's load at rest, averaged: this share of each new reading
    # The last approach into the hand is guarded: when the hand pushes back (the flange
    # force departs this far from the carried load at rest) the arm stops there and waits
    # for the grip. The approach's own motion (smooth, streamed) moves the reading by under
    # 1 N in the simulation; this sits well above that and far below the protective stop.
    touch_force_n: float = 10.0
    touch_ignore_s: float = 0.10  # the approach's start; the hand is still centimetres away
    touch_hold_s: float = 0.03  # a push, not a jolt: it lasts
    touch_back_off_s: float = 0.05  # then back along the approach to where it was this long before the push
    touch_baseline_s: float = 0.10  # the load at rest, at the end of the pause before the hand


@dataclass
class SequencerInputs:
    t: float
    utterance_seq: int
    perception_answered: int
    hand_observation: object
    intent_answered: int
    intent: object
    imagination_answered: int
    imagination: object
    selection_answered: int
    selection: object
    planning_answered: int
    motion: object
    q: np.ndarray
    v: np.ndarray
    wrench: np.ndarray
    gripper_width_m: float


@dataclass
class SequencerOutputs:
    perception_request: int = 0
    intent_request: int = 0  # forward the utterance with this seq to the intent stage
    imagination_request: int = 0
    selection_request: int = 0
    planning_request: int = 0
    q_command: np.ndarray | None = None
    # The command's joint velocity at ``t_command`` (rad/s): the arm driver extrapolates the
    # command with it between ticks, so a plan streams as a smooth ramp, not a staircase
    # whose steps shake the arm, the grip and the flange sensor. None: hold q_command.
    q_rate: np.ndarray | None = None
    t_command: float = 0.0
    gripper_width_m: float = 0.0
    grip_force_n: float = 40.0

    def hold(self, q) -> None:
        """Stand still at q."""
        self.q_command, self.q_rate = np.asarray(q, float).copy(), None

    def follow(self, trajectory, tau: float) -> None:
        """Follow a joint trajectory, now at tau: its position and, until it ends, its velocity."""
        self.q_command = trajectory.value(min(tau, trajectory.end_time())).ravel()
        self.q_rate = _rate(trajectory, tau)

    def command_at(self, t_s: float, max_hold_s: float) -> np.ndarray:
        """The arm command at t_s: q_command carried along q_rate since t_command (a
        first-order hold, as a servo interpolator streams a trajectory), for at most
        ``max_hold_s`` (a late tick does not run the arm on)."""
        if self.q_rate is None:
            return self.q_command
        return self.q_command + self.q_rate * min(max(t_s - self.t_command, 0.0), max_hold_s)


@dataclass
class _Memory:
    request: int = 0
    perception_tries: int = 0
    t_stage: float = 0.0
    t_grip_start: float | None = None
    width_at_release: float | None = None
    t_settled: float | None = None
    wrench_samples: list = field(default_factory=list)
    wrench_base: np.ndarray | None = None
    plan: object = None
    failed_after_pick: bool = False
    approach_span: tuple | None = None  # (start, end) of the final approach in the delivery
    approach_samples: list = field(default_factory=list)
    retreat_offset_s: float = 0.0  # where the retreat starts: later when the hand stopped the approach
    t_touch_start: float | None = None
    t_hand_touched: float | None = None  # waiting: when the hand first moved the object
    early_withdrawal: object = None  # the plan's withdrawal from where the hand stopped the approach
    wrench_tare: np.ndarray | None = None  # the tool's load at rest before the motion (zeroing the sensor)
    q_released_at: np.ndarray | None = None  # the arm's command when the gripper began to open
    # The yield: the TCP's commanded shift (m), and the joint offset that makes it (rad);
    # replaced, never mutated in place (the memory is copied shallowly).
    yield_offset_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yield_dq: np.ndarray = field(default_factory=lambda: np.zeros(6))
    t_yield: float | None = None  # when the yield was last updated

    @property
    def touched_early_s(self) -> float | None:
        """How far short of its planned end the hand stopped the approach (None: it did not)."""
        return self.retreat_offset_s if self.retreat_offset_s > 0.0 else None


def _away_from_robot(X_WG_handover) -> np.ndarray:
    """The horizontal unit vector from the robot's base (the world origin) to the handover
    pose: the way a person standing across from the robot draws the object to themselves."""
    p = np.asarray(X_WG_handover, float)[:2, 3]
    norm = float(np.linalg.norm(p))
    return p / norm if norm > 1e-6 else np.array([1.0, 0.0])


def _rate(trajectory, tau: float) -> np.ndarray | None:
    """The trajectory's joint velocity at tau; None once it has ended (hold its end)."""
    if tau >= trajectory.end_time():
        return None
    return trajectory.EvalDerivative(max(tau, trajectory.start_time()), 1).ravel()


class HandoverSequence:
    """One episode's state machine. ``step`` is called every tick with what the stages
    and the station report; it returns the requests and the commands."""

    def __init__(self, q_start, open_width_m: float, closed_width_m: float, object_mass_of, grip_force_of,
                 config: SequencerConfig = SequencerConfig()):
        self.cfg = config
        self.open_width_m = float(open_width_m)
        self.closed_width_m = float(closed_width_m)
        self._mass_of = object_mass_of
        self._force_of = grip_force_of
        self.status = HandoverStatus(stage_times_s={Stage.LISTENING.value: 0.0})
        self.out = SequencerOutputs(q_command=np.asarray(q_start, float).copy(), gripper_width_m=open_width_m)
        self.m = _Memory()

    def __deepcopy__(self, memo) -> "HandoverSequence":
        """Drake copies abstract state at every update; the plan (immutable once made) and
        the callables are shared, the small mutable parts copied."""
        new = object.__new__(HandoverSequence)
        new.__dict__.update(self.__dict__)
        new.out = copy.copy(self.out)
        new.out.q_command = None if self.out.q_command is None else self.out.q_command.copy()
        new.out.q_rate = None if self.out.q_rate is None else self.out.q_rate.copy()
        new.m = copy.copy(self.m)
        new.m.wrench_samples = list(self.m.wrench_samples)
        new.m.approach_samples = list(self.m.approach_samples)
        return new

    # ------------------------------------------------------------------ helpers
    def _enter(self, stage: Stage, t: float) -> None:
        times = dict(self.status.stage_times_s)
        times[stage.value] = t
        self.status = replace(self.status, stage=stage, stage_times_s=times)
        self.m.t_stage = t

    def _weight_n(self) -> float:
        """The object's weight (N), from the mass the stage answers named it with."""
        return GRAVITY_M_S2 * float(self._mass_of(self.status.object_id))

    def _external_force(self, force: np.ndarray, holding: bool) -> np.ndarray:
        """The flange force (3) less the tool's own load at rest (taken before the motion, as
        a force sensor is zeroed) and, while the gripper holds the object, its weight."""
        if self.m.wrench_tare is not None:
            force = force - self.m.wrench_tare
        if holding:
            force = force - np.array([0.0, 0.0, -self._weight_n()])
        return force

    def _force_limit_n(self, stage: Stage, q) -> float:
        """The protective stop's force limit where the arm is: ``max_flange_force_n`` near
        the person (the TCP within ``person_zone_radius_m`` of its pose at the handover, or
        waiting for the grip), ``max_flange_force_away_n`` elsewhere."""
        plan = self.m.plan
        if stage != Stage.DELIVERING or plan is None:
            return self.cfg.max_flange_force_n
        near = np.linalg.norm(tcp_position_W(q) - np.asarray(plan.X_WG_handover, float)[:3, 3]) <= self.cfg.person_zone_radius_m
        return self.cfg.max_flange_force_n if near else self.cfg.max_flange_force_away_n

    def _holding_object(self, stage: Stage, t: float) -> bool:
        """Whether the gripper has closed on the object (its weight then hangs on the flange;
        counted from the close to the release, so the external force errs high, by up to
        the object's weight, while it is still on the table or already in the hand)."""
        if stage == Stage.WAITING_FOR_GRIP:
            return True
        return stage == Stage.DELIVERING and self.m.plan is not None and t - self.m.t_stage >= self.m.plan.t_close_end_s

    def _gripper_empty(self, x: SequencerInputs) -> bool:
        """The fingers closed to their stop: nothing is between them."""
        return x.gripper_width_m < self.closed_width_m + self.cfg.empty_grip_margin_m

    def _fail(self, t: float, reason: str, failure: Failure | None) -> None:
        failed = self.status.stage
        if self.m.plan is not None and failed == Stage.WAITING_FOR_GRIP:
            # At the handover pose with the object: take it back along the planned
            # retreat, gripper closed.
            self.m.failed_after_pick = True
            self.status = replace(self.status, failed_stage=failed, reason=reason, failure=failure)
            self._enter(Stage.RETREATING, t)
            return
        if failed == Stage.DELIVERING:
            self.out.hold(self._q_now)  # stop where it is
        self.status = replace(self.status, failed_stage=failed, reason=reason, failure=failure)
        self._enter(Stage.FAILED, t)

    def _compute(self, name: str, seconds: float) -> None:
        c = dict(self.status.compute_s)
        c[name] = c.get(name, 0.0) + float(seconds)
        self.status = replace(self.status, compute_s=c)

    def _next_request(self) -> int:
        self.m.request += 1
        return self.m.request

    def _yield(self, x: SequencerInputs, active: bool) -> bool:
        """Command the arm ``SequencerOutputs.q_command`` (and ``q_rate``: the plan's) moved
        by the yield (``SequencerConfig.yield_*``), updated from this tick's flange force:
        followed while ``active``, walked back otherwise. The yield is kept as a joint
        offset, grown each tick by the joints' share of that tick's TCP motion (damped near
        a singular arm and capped in rate, so a stretched elbow yields less, never
        lurches). The command is this tick's offset with the rate that reaches the next
        tick's, so the driver ramps it between ticks as it does a plan. Returns whether the
        command is the plan's own (no offset now or next)."""
        m, cfg, o = self.m, self.cfg, self.out
        q_path, before = o.q_command, m.yield_dq
        dt = 0.0 if m.t_yield is None else max(x.t - m.t_yield, 0.0)
        m.t_yield = x.t
        force = np.asarray(x.wrench, float)[:3]
        if active and np.all(np.isfinite(force)):
            f = self._external_force(force, holding=False)
            approach = np.asarray(m.plan.X_WG_handover, float)[:3, 2]
            f = f - max(float(f @ approach), 0.0) * approach  # not drawn on into the hand
            # Nor down by the object's weight: fingers still bearing some of it as they open
            # are not the taker moving it, and following them would lower it onto the hand.
            f = f + np.array([0.0, 0.0, min(max(-float(f[2]), 0.0), self._weight_n())])
            excess = float(np.linalg.norm(f)) - cfg.yield_deadband_n
            if excess > 0.0 and dt > 0.0:
                step = min(excess / cfg.yield_damping_n_s_m, cfg.yield_max_speed_m_s) * dt * f / np.linalg.norm(f)
                # Kept within the bound, not stopped at it: a force back from it is followed.
                to = m.yield_offset_W + step
                step = to * min(1.0, cfg.yield_max_offset_m / float(np.linalg.norm(to))) - m.yield_offset_W
                dq = joint_offset_for_tcp_shift(q_path + m.yield_dq, step, damping=cfg.yield_singular_damping)
                share = min(1.0, cfg.yield_max_joint_rate_rad_s * dt / max(float(np.max(np.abs(dq))), 1e-12))
                m.yield_dq = m.yield_dq + share * dq
                m.yield_offset_W = m.yield_offset_W + share * step
        elif not active and np.any(m.yield_dq):
            # Walked back along the joint offset, at the TCP's return speed and within the joints' rate.
            norm = float(np.linalg.norm(m.yield_offset_W))
            keep = max(norm - cfg.yield_return_m_s * dt, 0.0) / norm if norm > 0.0 else 0.0
            keep = max(keep, 1.0 - cfg.yield_max_joint_rate_rad_s * dt / float(np.max(np.abs(m.yield_dq))))
            m.yield_dq, m.yield_offset_W = m.yield_dq * keep, m.yield_offset_W * keep
        o.q_command = q_path + before
        if dt > 0.0 and np.any(m.yield_dq != before):
            rate = (m.yield_dq - before) / dt
            o.q_rate = rate if o.q_rate is None else o.q_rate + rate
        return not np.any(before) and not np.any(m.yield_dq)

    def _retreat_path(self):
        """Released, the person holding the object: the plan's withdrawal (the fingers
        slide off it along the gripper's axis), from the handover pose or from where the
        hand stopped the approach short of it (``early_withdrawals``). Still holding it, or
        with no withdrawal from where the arm is: the retreat, the final approach reversed
        from there."""
        m = self.m
        if self.status.released and not m.failed_after_pick:
            withdrawal = m.plan.withdrawal if m.retreat_offset_s == 0.0 else m.early_withdrawal
            if withdrawal is not None:
                return withdrawal
        return m.plan.retreat

    def _stopped_by_the_hand(self, tau: float, wrench: np.ndarray) -> bool:
        """On the final approach: has the hand pushed back? Then command the arm back to
        where the push began and let the retreat (that approach reversed) start there."""
        m, span = self.m, self.m.approach_span
        w = np.asarray(wrench, float)[:3]
        if span is None or not np.all(np.isfinite(w)):
            return False
        if span[0] - self.cfg.touch_baseline_s <= tau < span[0]:  # the arm at rest before the hand
            m.approach_samples.append(w)
            return False
        if not (span[0] + self.cfg.touch_ignore_s <= tau < span[1]) or not m.approach_samples:
            return False
        if np.linalg.norm(w - np.mean(m.approach_samples, axis=0)) < self.cfg.touch_force_n:
            m.t_touch_start = None
            return False
        m.t_touch_start = tau if m.t_touch_start is None else m.t_touch_start
        if tau - m.t_touch_start < self.cfg.touch_hold_s:
            return False
        # Back off to where the push began (the reversed approach is clear of the hand), so
        # the hand is not left pressed on while it takes the object.
        back_to = max(span[0], m.t_touch_start - self.cfg.touch_back_off_s)
        # Or to the nearest point before the push began that the plan has a withdrawal
        # from, if any: after the release the fingers slide off from there along the
        # gripper's axis.
        behind = [(t_w, w) for t_w, w in m.plan.early_withdrawals if span[0] <= t_w <= m.t_touch_start + 1e-9]
        if behind:
            back_to, m.early_withdrawal = max(behind, key=lambda tw: tw[0])
        self.out.hold(self.m.plan.delivery.value(back_to).ravel())
        m.retreat_offset_s = span[1] - back_to
        self.status = replace(self.status, stopped_short_s=m.retreat_offset_s)
        return True

    # ------------------------------------------------------------------ the machine
    def step(self, x: SequencerInputs) -> SequencerOutputs:
        s, o, m, t = self.status.stage, self.out, self.m, x.t
        self._q_now = x.q
        o.q_rate, o.t_command = None, t  # held unless a plan is being followed below
        force = np.asarray(x.wrench, float)[:3]
        if s not in (Stage.DELIVERING, Stage.WAITING_FOR_GRIP, Stage.RELEASING, Stage.RETREATING) and np.all(np.isfinite(force)):
            # At rest, the gripper empty: the tool's own load, smoothed over about 0.1 s of
            # ticks (a real sensor's reading is noisy).
            m.wrench_tare = force.copy() if m.wrench_tare is None else m.wrench_tare + self.cfg.tare_smoothing * (force - m.wrench_tare)
        if s == Stage.LISTENING:
            if x.utterance_seq > 0:
                o.perception_request = self._next_request()
                m.perception_tries = 1
                self._enter(Stage.PERCEIVING, t)
        elif s == Stage.PERCEIVING:
            if x.perception_answered == o.perception_request:
                obs = x.hand_observation
                self._compute("perception", obs.latency_s)
                if obs.found:
                    o.intent_request = x.utterance_seq
                    self._enter(Stage.INTENT, t)
                elif m.perception_tries < self.cfg.perception_attempts:
                    o.perception_request = self._next_request()
                    m.perception_tries += 1
                else:
                    self._fail(t, f"no receiving hand seen after {m.perception_tries} looks ({obs.reason or 'no observation'})",
                               Failure.NO_HAND_SEEN)
        elif s == Stage.INTENT:
            if x.intent_answered == o.intent_request:
                r = x.intent
                self._compute("intent", r.latency_s)
                if not r.ok:
                    why = r.clarify or "the request was not understood"
                    self._fail(t, f"the request is not a task the robot can do: {why}", Failure.REQUEST_NOT_A_TASK)
                else:
                    self.status = replace(self.status, task=r.task, object_id=r.object_id)
                    o.imagination_request = self._next_request()
                    self._enter(Stage.IMAGINING, t)
        elif s == Stage.IMAGINING:
            if x.imagination_answered == o.imagination_request:
                r = x.imagination
                self._compute("imagination", r.timings_s.get("total", 0.0))
                if not r.ok:
                    self._fail(t, f"imagination: {r.reason}", Failure.IMAGINATION_FAILED)
                else:
                    o.selection_request = self._next_request()
                    self._enter(Stage.SELECTING, t)
        elif s == Stage.SELECTING:
            if x.selection_answered == o.selection_request:
                r = x.selection
                self._compute("selection", r.timings_s.get("total_s", 0.0))
                if not r.feasible:
                    self._fail(t, r.reason or "no feasible grasp", r.failure)
                else:
                    o.planning_request = self._next_request()
                    self._enter(Stage.PLANNING, t)
        elif s == Stage.PLANNING:
            if x.planning_answered == o.planning_request:
                r = x.motion
                self._compute("planning", r.planning_s)
                if not r.ok:
                    self._fail(t, f"no collision-free trajectory ({r.segment}: {r.reason})", Failure.NO_TRAJECTORY)
                else:
                    m.plan = r.plan
                    m.approach_span = next(((a, b) for name, a, b in r.plan.delivery_spans if name == FINAL_APPROACH_SEGMENT), None)
                    o.grip_force_n = float(self._force_of(self.status.object_id))
                    self._enter(Stage.DELIVERING, t)
        elif s in (Stage.DELIVERING, Stage.WAITING_FOR_GRIP) and np.all(np.isfinite(force)) \
                and (external_n := float(np.linalg.norm(self._external_force(force, self._holding_object(s, t))))) \
                > min(self.cfg.max_flange_force_n, self.cfg.max_flange_force_away_n) \
                and external_n > (limit := self._force_limit_n(s, x.q)):  # where the arm is: only past the lower limit
            o.hold(x.q)  # stop where it is, gripper as it is
            self.status = replace(self.status, failed_stage=s, failure=Failure.PROTECTIVE_STOP,
                                  reason=f"protective stop: {external_n:.0f} N of external force on the flange "
                                         f"(limit {limit:.0f} N)")
            self._enter(Stage.FAILED, t)
        elif s == Stage.DELIVERING:
            tau = t - m.t_stage
            plan = m.plan
            error = float(np.max(np.abs(np.asarray(x.q) - o.q_command))) if tau > 0 else 0.0
            if error > self.cfg.max_tracking_error_rad:
                self._fail(t, f"the arm is {error:.2f} rad off its trajectory (a collision or a fault); stopped",
                           Failure.OFF_TRAJECTORY)
                return o
            o.follow(plan.delivery, tau)
            o.gripper_width_m = self.open_width_m if tau < plan.t_close_start_s else self.closed_width_m
            if tau >= plan.t_close_start_s and not plan.withdrawals_planned:
                # The arm is at rest while the fingers close: the plan's withdrawals are
                # planned now, not before the robot moved (``PLANNING_AT_THE_CLOSE``).
                t0 = time.perf_counter()
                plan.prepare_withdrawals()
                self._compute(PLANNING_AT_THE_CLOSE, time.perf_counter() - t0)
            if tau > plan.t_close_end_s + 0.2 and self._gripper_empty(x):
                self._fail(t, f"the object slipped out of the gripper (it closed to {x.gripper_width_m * 1000:.0f} mm); stopped",
                           Failure.SLIPPED)
                return o
            if self._stopped_by_the_hand(tau, x.wrench) or tau >= plan.delivery_s:
                m.wrench_samples, m.wrench_base, m.t_hand_touched = [], None, None
                self._enter(Stage.WAITING_FOR_GRIP, t)
        elif s == Stage.WAITING_FOR_GRIP:
            tau = t - m.t_stage
            w = np.asarray(x.wrench, float)[:3]
            if not np.all(np.isfinite(w)):
                self._fail(t, "the flange force reading is not available, so the receiver's grip cannot be sensed",
                           Failure.NO_FORCE_READING)
            elif self._gripper_empty(x):
                # The fingers closed on nothing: the object has left the gripper (drawn out
                # by the receiver, or dropped). Nothing is left to hand over: open, retreat.
                o.gripper_width_m = self.open_width_m
                self._enter(Stage.RELEASING, t)
            elif m.wrench_base is None and m.approach_samples:
                # The load carried at rest in the pause before the hand, nobody touching it:
                # the reference the receiver's taking is measured against. (At the hand the
                # arm may never come to rest: the receiver is already closing on the object
                # and drawing it, and a reference taken then would hold part of their pull.)
                m.wrench_base = np.mean(m.approach_samples, axis=0)
            elif m.wrench_base is None and (np.max(np.abs(x.v)) > self.cfg.settled_speed_rad_s or tau < 0.05):
                m.wrench_samples = []  # the arm still settles: its own dynamics load the sensor
                m.t_settled = None
            elif m.wrench_base is None and (m.t_settled is None or t - m.t_settled < self.cfg.grip_baseline_s):
                m.t_settled = t if m.t_settled is None else m.t_settled
                m.wrench_samples.append(w)
            else:
                if m.wrench_base is None:
                    m.wrench_base = np.mean(m.wrench_samples, axis=0) if m.wrench_samples else w
                weight = self._weight_n()
                threshold = max(self.cfg.grip_min_force_n, self.cfg.grip_load_share * weight)
                # The receiver takes the load: the weight the flange carries drops (Fz,
                # negative down, rises), or the person pulls the object away. A pull does not
                # press the object down: fingers closing on it from above push it sideways
                # and down at once, and letting go then drops it out of the hand.
                change = w - m.wrench_base
                towards_person = float(change[:2] @ _away_from_robot(m.plan.X_WG_handover))
                pulled = towards_person >= max(self.cfg.pull_force_n, weight) and change[2] >= -self.cfg.pull_max_press_n
                # A push back along the approach beyond the weight it bears is the hand
                # meeting the object (or the arm stopped by it), not a grip taking it.
                z_G = np.asarray(m.plan.X_WG_handover, float)[:3, 2]
                excess = change - np.array([0.0, 0.0, min(max(change[2], 0.0), weight)])
                push = float(-excess @ z_G)
                pushed = push > self.cfg.push_tolerance_n
                # Of that push, what the lift explains (the gripper came down onto the hand).
                pushed_besides_lift = push - max(excess[2], 0.0) * max(-z_G[2], 0.0) > self.cfg.push_tolerance_n
                # Lifted and drawn towards the person at once is a grip taking it, even where
                # the lift runs back along a downward approach: a hand pressing from below
                # only pushes, it does not draw the object to the person.
                drawn = towards_person >= self.cfg.lift_and_draw_force_n
                if m.t_hand_touched is None and float(np.linalg.norm(change)) >= self.cfg.grip_touch_force_n:
                    m.t_hand_touched = t
                since_touch = t - m.t_hand_touched if m.t_hand_touched is not None else -np.inf
                lifted_on = since_touch >= self.cfg.lift_taken_after_s and not pushed_besides_lift
                shoved_back = towards_person < -self.cfg.push_tolerance_n
                taken = since_touch >= self.cfg.grip_forming_s and not shoved_back and (
                    (change[2] >= threshold and (not pushed or drawn or lifted_on)) or pulled)
                if taken:
                    m.t_grip_start = t if m.t_grip_start is None else m.t_grip_start
                    if t - m.t_grip_start >= self.cfg.grip_hold_s:
                        o.gripper_width_m = self.open_width_m
                        self._enter(Stage.RELEASING, t)
                else:
                    m.t_grip_start = None
                if self.status.stage == Stage.WAITING_FOR_GRIP and tau > self.cfg.grip_timeout_s:
                    self._fail(t, f"the receiver did not take the object within {self.cfg.grip_timeout_s:.0f} s", Failure.NOT_TAKEN)
        elif s == Stage.RELEASING:
            o.gripper_width_m = self.open_width_m
            if m.width_at_release is None:
                m.width_at_release = x.gripper_width_m
                m.q_released_at = o.q_command.copy()
            if not m.failed_after_pick:
                o.q_command = m.q_released_at
                self._yield(x, active=True)
            clear = min(self.open_width_m - 1e-4, m.width_at_release + 2.0 * self.cfg.release_clearance_m)
            waited = t - m.t_stage
            if (x.gripper_width_m >= clear and waited >= self.cfg.release_min_s) or waited >= self.cfg.release_timeout_s:
                self.status = replace(self.status, released=True)
                self._enter(Stage.RETREATING, t)
        elif s == Stage.RETREATING:
            path = self._retreat_path()
            tau = t - m.t_stage + (m.retreat_offset_s if path is m.plan.retreat else 0.0)
            o.follow(path, tau)
            if self.status.released and not m.failed_after_pick:
                # Yielding while the fingers slide off; beyond, and at the path's end, walked back.
                near = tau < path.end_time() and np.linalg.norm(tcp_position_W(o.q_command) - tcp_position_W(m.q_released_at)) \
                    <= self.cfg.yield_zone_m
                on_plan = self._yield(x, active=near)
            else:
                on_plan = True
            if tau >= path.end_time() + self.cfg.settle_s and on_plan:  # home, the yield walked back
                self._enter(Stage.FAILED if m.failed_after_pick else Stage.DONE, t)
        return o

