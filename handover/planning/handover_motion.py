"""The handover's motion: from the current joints to the object on the table, up, over to
the matched handover pose (the last stretch along the gripper's axis, slowly, away from
the hand), and after the release back along that axis and home.

Plain planning code over ``ArmModel`` and ``trajectory``: the delivery is planned whole
before the robot moves (a failure leaves the robot where it is, with the reason); the
retreat is planned at the same time, so the release is followed at once by a known-safe
motion. The withdrawals (the fingers slid off the object after the release) are planned
while the gripper closes on the object at the pick (``HandoverMotionPlan.prepare_withdrawals``):
the arm is at rest then, and where one cannot be planned the retreat serves instead.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from handover.grasping.antipodal import FINGERS_SWAPPED
from handover.planning.approach import ApproachOption, rank_approaches
from handover.planning.arm_model import ArmModel
from handover.planning.handover_grasp import (
    FOREARM_OBJECT_CLEARANCE_M, FOREARM_RADIUS_M, PREGRASP_DISTANCE_M, WITHDRAW_DISTANCE_M, backed_off, carry_tilt,
    hand_obstacles,
)
from handover.planning.trajectory import (
    MotionLimits,
    PlanningError,
    Segment,
    concatenate,
    direct_transit,
    hold_segment,
    limit_speed_near,
    plan_straight,
    plan_transit,
    rest_to_rest_profile,
    reversed_segment,
)
from handover.types import FINAL_APPROACH_SEGMENT


@dataclass(frozen=True)
class HandoverMotionConfig:
    pregrasp_distance_m: float = PREGRASP_DISTANCE_M
    lift_height_m: float = 0.08
    prehandover_distances_m: tuple[float, ...] = (0.08, 0.12, 0.16)  # the final approach's length
    approach_directions: int = 48  # lines into the hand scored (over the palm's hemisphere)
    approach_tries: int = 6  # of those clear of the fingers, best first, planned until one works
    pick_approach_speed_m_s: float = 0.40  # into the open fingers' straddle, far from the person, nothing held
    lift_speed_m_s: float = 0.30  # holding it: gentler, the grip bears the lift's acceleration
    # The 2FG7 closes at up to 450 mm/s (OnRobot datasheet), 10 mm in about 0.03 s: the
    # rest is the grip force settling on the object (about 0.1 s in the simulated servo).
    close_s: float = 0.3
    carry_acceleration_rad_s2: float = 4.5
    # The carry's inertia dies out at the flange within 0.1 s; then the sequencer reads
    # the load at rest over the pause's last SequencerConfig.touch_baseline_s.
    settle_before_hand_s: float = 0.2
    # The fingers' slide back off the object after the release. The grasp selection checks
    # that slide against the receiver's closing fingers over WITHDRAW_DISTANCE_M: a longer
    # one here is checked only by the planner, against the hand as it waits.
    withdraw_distance_m: float = WITHDRAW_DISTANCE_M
    # Where the hand stops the final approach short of the handover pose, the fingers slide
    # off from there: withdrawals planned from these many seconds short of its end (the
    # sequencer backs off to the nearest one before where the push began).
    early_withdrawal_steps_s: tuple[float, ...] = (0.05, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6)
    limits: MotionLimits = field(default_factory=MotionLimits)


# The final approach into the hand peaks just under the near-hand speed limit (its
# smoothstep profile's peak; the retimed check measures it against the limit).
FINAL_APPROACH_SPEED_SHARE = 0.96

# A person taking an object lifts it off the gripper and draws it to themselves: the
# simulated receiver lifts it 1.5 cm and draws it 1 cm, and a fingertip of the way home
# that passed 1 cm over a can where it had been handed over struck it there. The way home
# keeps off the object raised by this much too.
TAKE_LIFT_M = 0.03

# The planning model's switchable obstacles (ArmModel.view): the object in each place.
ON_THE_TABLE, HANDED_OVER, LIFTED_BY_THE_RECEIVER = "on the table", "handed over", "lifted by the receiver"

# The trajectories a handover plans, in order (keys of HandoverMotionPlan.planning_s).
TRAJECTORIES = ("to_pregrasp", "approach_object", "lift", "final_approach", "carry", "return_home", "withdrawal",
                "early_withdrawals")


def _least_clearance(clearances) -> float:
    """The least of the finite clearances (a move that keeps no margin reports inf); nan
    where there is none."""
    finite = [c for c in clearances if np.isfinite(c)]
    return min(finite) if finite else float("nan")


@dataclass(frozen=True)
class Withdrawals:
    """The moves after a release. ``withdrawal``: at the handover pose, the fingers slid off
    the object along the gripper's own axis, then home (``withdrawal_from_the_object``);
    None where that could not be planned (``failed`` says why), and the retreat is used.
    ``early``: the same from points of the final approach short of the handover pose, for a
    hand that stops the approach there: (time in the delivery, trajectory) pairs, the
    trajectory starting at the delivery's joints at that time and ending home; the fingers
    slide off along the gripper's axis, cross over to where the withdrawal from the pose
    ends, and go home its way. ``moves``: every segment planned for them."""

    withdrawal: PiecewisePolynomial | None = None
    spans: list[tuple[str, float, float]] | None = None
    failed: str = ""
    early: tuple[tuple[float, PiecewisePolynomial], ...] = ()
    moves: tuple[Segment, ...] = ()


@dataclass
class HandoverMotionPlan:
    """``delivery``: from the start to rest at the handover pose (gripper closing during
    the ``close`` span); ``retreat``: from the handover pose back home. The withdrawals
    are planned on the first call of ``prepare_withdrawals`` (the sequencer makes it as
    the gripper closes at the pick, the arm at rest) or the first reading of a figure
    that needs them."""

    delivery: PiecewisePolynomial
    delivery_spans: list[tuple[str, float, float]]
    retreat: PiecewisePolynomial
    retreat_spans: list[tuple[str, float, float]]
    t_close_start_s: float
    t_close_end_s: float
    q_handover: np.ndarray
    X_WG_handover: np.ndarray
    # Seconds: the shared set-up ("models", "ik"), each trajectory (TRAJECTORIES), "total"
    # (all but the withdrawals'; theirs are added as they are planned).
    planning_s: dict
    # Of the delivery and the retreat: the least clearance and the fastest TCP near the hand.
    planned_min_clearance_m: float
    planned_max_tcp_speed_near_hand_m_s: float
    plan_withdrawals: object = field(repr=False)  # () -> Withdrawals: plans them (None once they are)
    fingers_swapped: bool = False  # the grasp taken with the fingers swapped (see FINGERS_SWAPPED)
    # How many trajectories each of ``planning_s``'s TRAJECTORIES entries planned, where
    # not one (the way home through a detour, the withdrawals' parts).
    trajectory_counts: dict = field(default_factory=dict)
    _withdrawals: Withdrawals | None = field(default=None, repr=False)

    def prepare_withdrawals(self) -> None:
        """Plans the withdrawals, once (each later call returns at once)."""
        if self._withdrawals is None:
            self._withdrawals = self.plan_withdrawals()
            self.plan_withdrawals = None  # (it holds the robot models)

    @property
    def withdrawals_planned(self) -> bool:
        return self._withdrawals is not None

    @property
    def withdrawals(self) -> Withdrawals:
        self.prepare_withdrawals()
        return self._withdrawals

    @property
    def withdrawal(self) -> PiecewisePolynomial | None:
        return self.withdrawals.withdrawal

    @property
    def withdrawal_spans(self) -> list[tuple[str, float, float]] | None:
        return self.withdrawals.spans

    @property
    def withdrawal_failed(self) -> str:
        """Why there is no withdrawal from the handover pose ("" where there is one)."""
        return self.withdrawals.failed

    @property
    def early_withdrawals(self) -> tuple[tuple[float, PiecewisePolynomial], ...]:
        return self.withdrawals.early

    @property
    def min_clearance_m(self) -> float:
        """The least clearance of every planned motion, the withdrawals' too."""
        return _least_clearance([self.planned_min_clearance_m, *(s.min_clearance_m for s in self.withdrawals.moves)])

    @property
    def max_tcp_speed_near_hand_m_s(self) -> float:
        """The fastest TCP near the hand over every planned motion, the withdrawals' too."""
        return max([self.planned_max_tcp_speed_near_hand_m_s, *(s.max_tcp_speed_near_hand_m_s for s in self.withdrawals.moves)])

    @property
    def delivery_s(self) -> float:
        return float(self.delivery.end_time())

    @property
    def retreat_s(self) -> float:
        return float(self.retreat.end_time())


# The same grasp with the fingers swapped (grasping.antipodal.FINGERS_SWAPPED) is wrist 3
# turned by pi with the other joints, the gripper and the object where they were.
WRIST_3 = 5
# The move home comes after the handover (the person has the object): it counts for less.
RETURN_HOME_WEIGHT = 0.5


def wrist_turn_for_shorter_moves(q_start, q_home, q_pregrasp, q_handover, limits: MotionLimits, q_lower, q_upper,
                                 margin_rad: float = 0.2) -> float:
    """0, pi or -pi: the turn of wrist 3, at every pose from the pre-grasp to the handover,
    that makes the move to the pre-grasp plus (at ``RETURN_HOME_WEIGHT``) the move home
    from the handover quickest, within the joint's limits. The carry between them is the
    same path with wrist 3 turned, so it takes as long."""

    def cost(turn: float) -> float:
        e = np.zeros(6)
        e[WRIST_3] = turn
        pre, hand = np.asarray(q_pregrasp, float) + e, np.asarray(q_handover, float) + e
        for q in (pre, hand):
            if not (q_lower[WRIST_3] + margin_rad <= q[WRIST_3] <= q_upper[WRIST_3] - margin_rad):
                return np.inf
        return (rest_to_rest_profile(q_start, pre, limits).end_time()
                + RETURN_HOME_WEIGHT * rest_to_rest_profile(hand, q_home, limits).end_time())

    costs = {turn: cost(turn) for turn in (0.0, np.pi, -np.pi)}
    best = min(costs, key=costs.get)
    return best if costs[best] < costs[0.0] - 1e-3 else 0.0


def _approach_options(object_model, X_WO_handover, X_WG_handover, hand_vertices_W, palm_normal_W, forearm_W, config):
    """The final approach's candidate lines (approach.rank_approaches), the object kept off
    the forearm (``forearm_W``: its axis' ends, or None); without a seen hand the gripper's
    own axis backwards, the classic back-off."""
    back = -np.asarray(X_WG_handover, float)[:3, 2]
    if hand_vertices_W is None or palm_normal_W is None:
        return [ApproachOption(back, config.prehandover_distances_m[0], float("inf"), 0.0)]
    points_W = object_model.mesh_vertices_O() @ X_WO_handover[:3, :3].T + X_WO_handover[:3, 3]
    forearm = None if forearm_W is None else (forearm_W[0], forearm_W[1], FOREARM_RADIUS_M)
    return rank_approaches(points_W, np.asarray(hand_vertices_W, float), palm_normal_W, back,
                           distances_m=config.prehandover_distances_m, directions=config.approach_directions,
                           forearm_W=forearm, forearm_clearance_m=FOREARM_OBJECT_CLEARANCE_M)


def _waypoints(arm: ArmModel, poses, q_seed, raise_m: float = 0.15) -> list[np.ndarray]:
    """IK waypoints ``raise_m`` above each pose (same orientation): detours over obstacles."""
    out = []
    for X in poses:
        Xr = np.array(X, float)
        Xr[2, 3] += raise_m
        r = arm.solve_ik(Xr, q_seed, min_distance_m=0.02)
        if r.success:
            out.append(r.q)
    return out


def plan_return_home(arm_carry: ArmModel, q_from: np.ndarray, q_home: np.ndarray, limits: MotionLimits, carry_tilt,
                     carried: Segment, q_lift: np.ndarray) -> list[Segment]:
    """From the pre-handover pose home, planned holding the object (a failed handover takes
    it back): straight home; or, when that cannot be planned, back along ``carried`` (the
    carry to the person, from ``q_lift`` to ``q_from``: clear, the same path with the same
    object) and home from above the table, the easier problem. The carry's tilt limit is
    kept where it can be, and the segment's notes say where it is not."""

    def home_from(q: np.ndarray) -> Segment:
        try:
            return plan_transit(arm_carry, "return home", q, q_home, limits, tilt=carry_tilt)
        except PlanningError:
            if carry_tilt is None:
                raise
            # Home is mostly travelled empty (after a handover); only a failed one carries the
            # object back, and then it may twist in the grip.
            seg = plan_transit(arm_carry, "return home", q, q_home, limits)
            seg.notes["tilt"] = "not kept: a failed handover's object may twist in the grip on the way home"
            return seg

    try:
        return [home_from(q_from)]
    except PlanningError as direct:
        try:
            return [reversed_segment(carried, "return home: the carry reversed"), home_from(q_lift)]
        except PlanningError:
            raise direct from None


def _towards_base(X_WG: np.ndarray, moves_m=((0.15, 0.10), (0.10, 0.0), (0.0, 0.08))) -> list[np.ndarray]:
    """The gripper pose moved horizontally towards the robot's base (the world origin) and
    up, by each (towards, up) of ``moves_m``: detour waypoints within the arm's reach."""
    X_WG = np.asarray(X_WG, float)
    p = X_WG[:2, 3]
    towards = -p / max(float(np.linalg.norm(p)), 1e-6)
    out = []
    for along, up in moves_m:
        X = X_WG.copy()
        X[:2, 3] += along * towards
        X[2, 3] += up
        out.append(X)
    return out


def _slide_off(arm_empty: ArmModel, q: np.ndarray, X_WG: np.ndarray, limits: MotionLimits, distance_m: float) -> Segment:
    """The open fingers slid ``distance_m`` straight back along the gripper's axis from
    ``q`` (the TCP at ``X_WG``), at the final approach's speed. (Each pose's IK
    unconstrained, the whole line then checked densely for clearance: with a distance
    constraint SNOPT failed on lines that clear everything by 4 cm.)"""
    return plan_straight(arm_empty, "withdraw the fingers", q, backed_off(X_WG, distance_m), limits,
                         tcp_speed_m_s=FINAL_APPROACH_SPEED_SHARE * limits.near_hand_tcp_speed_m_s, min_distance_m=None)


def withdrawals_from_the_approach(arm_empty: ArmModel, arm_home: ArmModel, delivery: PiecewisePolynomial, approach_span,
                                  q_out: np.ndarray, home: Segment, limits: MotionLimits, hand_center_W,
                                  distance_m: float, steps_s) -> tuple[tuple[tuple[float, PiecewisePolynomial], ...], list[Segment]]:
    """``HandoverMotionPlan.early_withdrawals``: from the delivery's joints ``steps_s``
    short of the final approach's end (``approach_span``, in the delivery), the fingers
    slide ``distance_m`` off along the gripper's axis, cross straight over to ``q_out``
    (where the withdrawal from the handover pose ends) and go ``home`` from there. A hand
    that stopped the approach short had the arm run the approach backwards instead, along
    the palm's normal, and the open fingers dragged the object out of its grip (a can at
    0.1 s short). Points from which either move cannot be made are left out. Returns
    them, and the moves planned for them (the slides off and crossings). ``arm_home``: the
    robot model ``home`` was planned against; the crossings keep off the same."""
    start, end = approach_span
    out, moves = [], []
    for step in steps_s:
        t = end - step
        if t <= start:
            break
        q = delivery.value(t).ravel()
        try:
            slide = _slide_off(arm_empty, q, arm_empty.tcp_pose(q), limits, distance_m)
        except PlanningError:
            continue
        across = direct_transit(arm_home, "return home", slide.trajectory.value(slide.trajectory.end_time()).ravel(),
                                q_out, limits)
        if across is None:
            continue
        limited = [limit_speed_near(arm_empty, seg, hand_center_W, limits) for seg in (slide, across)]
        trajectory, _ = concatenate(limited + [home])
        out.append((float(t), trajectory))
        moves += limited
    return tuple(out), moves


def withdrawal_from_the_object(arm_empty: ArmModel, arm_by_object, X_WG_handover, q_handover, q_home,
                               limits: MotionLimits, hand_center_W, distance_m: float,
                               arm_by_lifted_object=None) -> tuple[list[Segment], ArmModel]:
    """After the release, the person holding the object where it was handed over: the
    fingers slide off it straight back along the gripper's own axis, the one line on which
    open fingers cannot catch it between them, then the arm goes home clear of the hand,
    the forearm and the object. The retreat instead runs the final approach backwards,
    which came in along the palm's normal: an open finger then swept sideways into the
    object (a cup dragged 15 cm out of the receiver's grip at 20 N). Returns the two
    segments and the robot model the way home was planned against; raises
    ``PlanningError`` where either part cannot be planned. ``arm_empty``: the robot with the
    hand and forearm as obstacles; ``arm_by_object`` (made when needed): with the object
    too, where it was handed over; ``arm_by_lifted_object`` (likewise, optional): with it
    there and ``TAKE_LIFT_M`` above, where a person taking it lifts it to."""
    out = _slide_off(arm_empty, q_handover, X_WG_handover, limits, distance_m)
    q_out = out.trajectory.value(out.trajectory.end_time()).ravel()
    # Home straight, or over a detour when that does not converge: from where the fingers
    # came off, drawn back towards the robot's base and up (straight up or further along
    # the gripper's axis is often out of the arm's reach there). Clear of the object where
    # the person may have lifted it by then (``arm_by_lifted_object``), or, where that
    # cannot be planned, of it where it was handed over.
    failures = []
    for make in ((arm_by_lifted_object,) if arm_by_lifted_object is not None else ()) + (arm_by_object,):
        arm = make()
        try:
            home = plan_transit(arm, "return home", q_out, q_home, limits,
                                via_candidates=lambda: (None, *_waypoints(arm, _towards_base(backed_off(X_WG_handover, distance_m)),
                                                                          q_out, 0.0)))
        except PlanningError as e:
            failures.append(e)
            continue
        return [limit_speed_near(arm_empty, seg, hand_center_W, limits) for seg in (out, home)], arm
    raise failures[-1]


def plan_handover_motion(
    *,
    mounting,
    q_start: np.ndarray,
    q_home: np.ndarray,
    object_model,
    X_WO_table: np.ndarray,
    X_OG: np.ndarray,
    X_WG_handover: np.ndarray,
    hand_vertices_W: np.ndarray | None,
    forearm_W: tuple[np.ndarray, np.ndarray] | None,
    hand_center_W: np.ndarray,
    palm_normal_W: np.ndarray | None = None,
    table_size_m=(1.4, 1.2, 0.05),
    table_center_xy_m=(0.35, 0.0),
    q_handover_seed: np.ndarray | None = None,
    config: HandoverMotionConfig = HandoverMotionConfig(),
    carry_tilt=None,
    q_pick_seed: np.ndarray | None = None,
    shared_models: dict | None = None,
) -> HandoverMotionPlan:
    """Raises ``PlanningError`` (segment and reason) when any part cannot be planned.
    ``carry_tilt`` (``pick.CarryTiltLimit``): the orientations the carries with the
    object keep to (the grip holds it only in those); None: any. ``q_pick_seed``: the
    selection's joints at the table pick; the pre-grasp is solved on its arm branch first.
    The grasp may be taken with the fingers swapped (``wrist_turn_for_shorter_moves``;
    the plan's ``fingers_swapped`` and ``X_WG_handover`` say so): the same hold on the
    object, wrist 3 half a turn round. ``shared_models``: a dict kept across calls with the
    same ``mounting``, ``object_model``, ``X_WO_table``, table, ``hand_vertices_W`` and
    ``forearm_W`` (``plan_over_grasps``' fallbacks), for what is built from those alone:
    the hand's obstacle spheres, and the robot model every world of the handover is a view
    of (for each place the object is handed over in). "models" in ``planning_s``: building
    that model where not reused, and its views of the object on the table and carried."""
    t_all = time.perf_counter()
    lim = config.limits
    models = {} if shared_models is None else shared_models
    if "common" not in models:
        models["common"] = dict(table_size_m=table_size_m, table_center_xy_m=table_center_xy_m,
                                **hand_obstacles(hand_vertices_W, forearm_W))
    common = models["common"]
    timings: dict[str, float] = {}
    X_OG = np.asarray(X_OG, float)
    X_WG_handover = np.asarray(X_WG_handover, float)
    # Where the object is handed over (the same whichever way round the fingers hold it),
    # and where the receiver lifts it to as they take it.
    X_WO_handover = X_WG_handover @ np.linalg.inv(X_OG)
    X_WO_lifted = X_WO_handover.copy()
    X_WO_lifted[2, 3] += TAKE_LIFT_M
    t0 = time.perf_counter()
    # One robot model for every world the handover passes through (each a view of it):
    # the gripper empty with the object on the table, handed over, and lifted by the
    # receiver; and the gripper carrying it (below, the view holding it where this grasp
    # does). A fallback grasp handing the object over in the same place reuses it, and the
    # view of the object on the table.
    key = ("robot", np.round(X_WO_handover, 9).tobytes())
    if key not in models:
        sdf = object_model.sdf_path
        robot = ArmModel(mounting, switchable_obstacles=(
            (ON_THE_TABLE, sdf, X_WO_table), (HANDED_OVER, sdf, X_WO_handover), (LIFTED_BY_THE_RECEIVER, sdf, X_WO_lifted)),
            attached_object=(sdf, None), **common)
        models[key] = robot, robot.view(ON_THE_TABLE)
    robot, arm_free = models[key]
    arm_empty = robot  # (the model's own context has none of the switchable obstacles)
    timings["models"] = time.perf_counter() - t0

    X_WG_grasp = X_WO_table @ X_OG
    X_pre = backed_off(X_WG_grasp, config.pregrasp_distance_m)

    t0 = time.perf_counter()
    ik = {}
    if q_pick_seed is not None:
        # The closed-form solution on the pick's branch, nearest it: the pick's straight
        # approach then stays on that branch (the numerical IK below may find another).
        q_pick = np.asarray(q_pick_seed, float)
        branch = arm_free.branch(q_pick)
        r = arm_free.solve_ik_nearest(X_pre, q_pick, min_distance_m=lim.min_clearance_m,
                                      branches=None if branch is None else (branch,))
        if r.success:
            ik["pre-grasp"] = r.q
    for name, arm, X, seed, clearance in (
        ("pre-grasp", arm_free, X_pre, arm_free.seed_towards(q_start, X_pre[:3, 3]), lim.min_clearance_m),
        ("handover", arm_empty, X_WG_handover, q_handover_seed if q_handover_seed is not None else q_start, 0.005),
    ):
        if name in ik:
            continue
        r = arm.solve_ik(X, seed, min_distance_m=clearance)
        if not r.success:
            raise PlanningError(name, f"no collision-free IK ({r.reason})")
        ik[name] = r.q
    turn = wrist_turn_for_shorter_moves(q_start, q_home, ik["pre-grasp"], ik["handover"], lim, arm_free.q_lower,
                                        arm_free.q_upper)
    if turn:
        # Every gripper frame turns about its own z (the pre-grasp's back-off along it stays).
        X_OG, X_WG_handover, X_WG_grasp, X_pre = (X @ FINGERS_SWAPPED for X in (X_OG, X_WG_handover, X_WG_grasp, X_pre))
        if carry_tilt is not None:  # its axis is in the gripper frame, which turned
            carry_tilt = dataclasses.replace(carry_tilt, u_G=FINGERS_SWAPPED[:3, :3] @ np.asarray(carry_tilt.u_G, float))
        ik = {name: q + turn * np.eye(6)[WRIST_3] for name, q in ik.items()}
    timings["ik"] = time.perf_counter() - t0
    X_lift = X_WG_grasp.copy()
    X_lift[2, 3] += config.lift_height_m
    t0 = time.perf_counter()
    arm_carry = robot.view(holding=np.linalg.inv(X_OG))
    timings["models"] += time.perf_counter() - t0

    segments: list[Segment] = []
    t0 = time.perf_counter()
    segments.append(plan_transit(arm_free, "to pre-grasp", q_start, ik["pre-grasp"], lim,
                                 via_candidates=lambda: (None, *_waypoints(arm_free, [X_pre], ik["pre-grasp"]))))
    timings["to_pregrasp"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    # Into the object: the open fingers straddle it, so the approach keeps no margin; but
    # the gripper must not strike it. The grasp was judged on the object's point cloud;
    # here its collision model has the last word, and a pick that would run the gripper
    # into it is refused before the arm moves (at speed, that is a protective stop).
    approach = plan_straight(arm_free, "approach the object", ik["pre-grasp"], X_WG_grasp,
                             dataclasses.replace(lim, check_clearance_m=0.0),
                             tcp_speed_m_s=config.pick_approach_speed_m_s, min_distance_m=None, gentle_stop=True)
    approach.min_clearance_m = float("inf")  # the fingers straddle the object: no margin to report
    timings["approach_object"] = time.perf_counter() - t0
    segments.append(approach)
    q_grasp = approach.trajectory.value(approach.trajectory.end_time()).ravel()
    segments.append(hold_segment("close", q_grasp, config.close_s))
    t0 = time.perf_counter()
    lift = plan_straight(arm_carry, "lift", q_grasp, X_lift, lim, tcp_speed_m_s=config.lift_speed_m_s,
                         check=False, min_distance_m=None)
    timings["lift"] = time.perf_counter() - t0
    segments.append(lift)
    q_lift = lift.trajectory.value(lift.trajectory.end_time()).ravel()
    # The pre-handover pose: out along the line the object should come into the hand by
    # (approach.rank_approaches: clear of the fingers, nearest the palm's normal first),
    # where the robot and the carried object clear everything (IK seeded from the handover
    # solution, so the same arm branch), and from which the straight final approach works.
    t0 = time.perf_counter()
    options = _approach_options(object_model, X_WO_handover, X_WG_handover, hand_vertices_W, palm_normal_W, forearm_W,
                                config)
    r, final, tried = None, None, []
    handover_branch = arm_carry.branch(ik["handover"])
    handover_branch = None if handover_branch is None else (handover_branch,)
    # Every line's start is tried in closed form (cheap); the numerical IK and the
    # straight-line plan, which cost tens of milliseconds each, only for the first
    # ``approach_tries`` lines that get that far: the best-ranked lines often share one
    # unreachable region (all along the palm's normal, into the person's forearm).
    numerical, planned = 0, 0
    for option in options:
        if planned >= config.approach_tries:
            break
        X_prehand = np.array(X_WG_handover, float)
        X_prehand[:3, 3] += option.direction_W * option.distance_m
        # Closed-form on the handover's arm branch first (so the final approach is a short
        # move on one branch), then the numerical IK from the handover's joints.
        r = arm_carry.solve_ik_nearest(X_prehand, ik["handover"], min_distance_m=lim.min_clearance_m,
                                       branches=handover_branch)
        if not r.success and numerical < config.approach_tries:
            numerical += 1
            r = arm_carry.solve_ik(X_prehand, ik["handover"], min_distance_m=lim.min_clearance_m)
        if not r.success:
            tried.append("no IK at its start")
            continue
        # The carry comes from the lift: the wrist joints on the turns nearest it (the
        # handover's solution was chosen nearest another seed; a whole turn of wrist 1 in
        # the carry swings the object through the table).
        r = dataclasses.replace(r, q=arm_carry.nearest_turn(r.q, q_lift))
        planned += 1
        try:
            # Into the hand: the object enters the receiver's grasp, so only the robot
            # itself is checked against the hand (arm_empty).
            final = plan_straight(arm_empty, FINAL_APPROACH_SEGMENT, r.q, X_WG_handover, lim,
                                  tcp_speed_m_s=FINAL_APPROACH_SPEED_SHARE * lim.near_hand_tcp_speed_m_s, min_distance_m=0.003)
            break
        except PlanningError as e:
            tried.append(e.reason)
            r = None
    if final is None:
        why = (f"{len(options)} lines clear of the fingers; the first {len(tried)} failed: " + "; ".join(sorted(set(tried)))
               if options else "every line into the hand runs the object through the fingers or into the forearm")
        raise PlanningError("pre-handover", f"no final approach into the hand ({why})")
    timings["final_approach"] = time.perf_counter() - t0
    t0 = time.perf_counter()

    def carry_via_candidates():
        # Over the middle of the way, and above the lift: detours for the optimiser's seeds.
        mid = np.array(X_prehand)
        mid[:3, 3] = 0.5 * (X_lift[:3, 3] + X_prehand[:3, 3])
        mid[2, 3] = max(X_lift[2, 3], X_prehand[2, 3]) + 0.10
        # (Above the lift from the lift's own joints: from the far end the local solver
        # often finds none.)
        return (None, *_waypoints(arm_carry, [mid], r.q), *_waypoints(arm_carry, [X_lift], q_lift))

    # Carrying: gentler accelerations, so the grip does not have to fight the object's inertia.
    carry_limits = dataclasses.replace(lim, acceleration_rad_s2=config.carry_acceleration_rad_s2)
    carry = plan_transit(arm_carry, "carry to the person", q_lift, r.q, carry_limits, via_candidates=carry_via_candidates,
                         tilt=carry_tilt)
    timings["carry"] = time.perf_counter() - t0
    carry_index = len(segments)
    segments.append(carry)
    # A pause before the hand: the arm settles, so the guarded approach starts from a
    # still load on the flange (the carry's inertia shows there for a moment).
    segments.append(hold_segment("settle before the hand", r.q, config.settle_before_hand_s))
    segments.append(final)
    segments = [limit_speed_near(arm_carry if s.name in ("lift", "carry to the person") else arm_empty, s, hand_center_W, lim)
                for s in segments]
    delivery, spans = concatenate(segments)
    q_handover = final.trajectory.value(final.trajectory.end_time()).ravel()

    # The retreat goes back the way the object came in: the final approach reversed (so a
    # guarded approach that stops early at first touch retreats from where it stopped, by
    # starting the retreat part-way in), then home.
    t0 = time.perf_counter()
    back = reversed_segment(segments[-1], "retreat from the hand")
    # Home as if still carrying the object: a failed handover takes it back this way.
    home_segments = plan_return_home(arm_carry, r.q, q_home, lim, carry_tilt, segments[carry_index], q_lift)
    home_segments = [limit_speed_near(arm_carry, seg, hand_center_W, lim) for seg in home_segments]
    timings["return_home"] = time.perf_counter() - t0
    retreat, retreat_spans = concatenate([back, *home_segments])
    # The robot with the object where it was handed over (and as lifted): made when needed.
    arm_by_object = functools.cache(lambda: robot.view(HANDED_OVER))
    arm_by_lifted_object = lambda: robot.view(HANDED_OVER, LIFTED_BY_THE_RECEIVER)  # noqa: E731
    approach_span = next(((a, b) for name, a, b in spans if name == FINAL_APPROACH_SEGMENT), None)
    counts = {"return_home": len(home_segments)}

    def plan_withdrawals() -> Withdrawals:
        t0 = time.perf_counter()
        withdrawal, withdrawal_spans, withdrawal_failed, withdrawal_segments = None, None, "", []
        early_withdrawals, early_moves = (), []
        try:
            withdrawal_segments, arm_home = withdrawal_from_the_object(
                arm_empty, arm_by_object, X_WG_handover, q_handover, q_home, lim, hand_center_W, config.withdraw_distance_m,
                arm_by_lifted_object)
            withdrawal, withdrawal_spans = concatenate(withdrawal_segments)
        except PlanningError as e:  # the retreat serves instead
            withdrawal_failed = f"{e.segment}: {e.reason}"
        timings["withdrawal"] = time.perf_counter() - t0  # the slide off and the way home from it
        t0 = time.perf_counter()
        if withdrawal_segments and approach_span is not None:
            slide_out, home_from_out = withdrawal_segments
            # Across to the way home clear of what that way home keeps off (its own model).
            early_withdrawals, early_moves = withdrawals_from_the_approach(
                arm_empty, arm_home, delivery, approach_span,
                slide_out.trajectory.value(slide_out.trajectory.end_time()).ravel(), home_from_out, lim, hand_center_W,
                config.withdraw_distance_m, config.early_withdrawal_steps_s)
        timings["early_withdrawals"] = time.perf_counter() - t0
        counts.update(withdrawal=max(1, len(withdrawal_segments)), early_withdrawals=len(early_moves))
        return Withdrawals(withdrawal, withdrawal_spans, withdrawal_failed, early_withdrawals,
                           tuple(withdrawal_segments) + tuple(early_moves))

    close = next(s for s in spans if s[0] == "close")
    # limit_speed_near measured each segment after retiming; the plan's figure is their max.
    moves = segments + [back, *home_segments]
    near_speed = max(s.max_tcp_speed_near_hand_m_s for s in moves)
    timings["total"] = time.perf_counter() - t_all
    return HandoverMotionPlan(
        delivery=delivery, delivery_spans=spans, retreat=retreat, retreat_spans=retreat_spans,
        t_close_start_s=close[1], t_close_end_s=close[2], q_handover=q_handover, X_WG_handover=X_WG_handover,
        planning_s=timings, planned_min_clearance_m=_least_clearance([s.min_clearance_m for s in moves]),
        planned_max_tcp_speed_near_hand_m_s=near_speed, plan_withdrawals=plan_withdrawals, fingers_swapped=bool(turn),
        trajectory_counts=counts,
    )


def plan_over_grasps(selection, X_WG_selected: np.ndarray, object_model, **plan_kwargs) -> tuple[HandoverMotionPlan, int]:
    """The selected grasp's handover motion, or where it cannot be planned, the first of
    the selection's fallbacks (``GraspSelection.fallbacks``) that can: the plan and which
    (0 the selected grasp, k the k-th fallback). The object's pose at the handover is the
    matching's whichever grasp holds it, so a fallback's TCP pose there is that pose
    times its own X_OG (``X_WG_selected``: the selected grasp's), or, for a fallback of
    another imagined configuration, its own ``other_configuration_X_WO`` times it. Raises the selected
    grasp's ``PlanningError`` when none can be planned, its reason saying the fallbacks
    failed too. ``plan_kwargs``: the rest of ``plan_handover_motion``'s arguments."""
    X_WO_selected = np.asarray(X_WG_selected, float) @ np.linalg.inv(selection.grasp.X_OG)
    first_error = None
    shared_models: dict = {}
    for k, option in enumerate((selection, *selection.fallbacks)):
        # A fallback for another imagined configuration carries its own handover pose.
        X_WO_handover = X_WO_selected if option.other_configuration_X_WO is None else np.asarray(option.other_configuration_X_WO, float)
        try:
            plan = plan_handover_motion(
                object_model=object_model, X_OG=option.grasp.X_OG, X_WG_handover=X_WO_handover @ option.grasp.X_OG,
                carry_tilt=carry_tilt(option.grasp, object_model), q_handover_seed=option.q_handover_rad,
                q_pick_seed=option.q_pick_rad, shared_models=shared_models, **plan_kwargs)
            return plan, k
        except PlanningError as e:
            first_error = first_error or e
    others = f" (and for the {len(selection.fallbacks)} fallback grasps)" if selection.fallbacks else ""
    raise PlanningError(first_error.segment, first_error.reason + others)
