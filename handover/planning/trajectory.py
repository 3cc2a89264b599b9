"""Joint trajectories for the UR5e: Drake's KinematicTrajectoryOptimization for free
transits, inverse kinematics along straight lines for approaches, and a retiming that
keeps the tool centre point slow near the person.

Every segment is checked densely after solving (joint limits, clearance to the world) and
a failure raises ``PlanningError`` naming the segment and why.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.inverse_kinematics import AngleBetweenVectorsConstraint, MinimumDistanceLowerBoundConstraint
from pydrake.planning import KinematicTrajectoryOptimization
from pydrake.solvers import SnoptSolver
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial

from handover.modelgen.ur5e import JOINT_VELOCITY_LIMIT_RAD_S
from handover.planning.arm_model import ArmModel


class PlanningError(RuntimeError):
    """No acceptable trajectory for a segment; ``segment`` names it, the message says why."""

    def __init__(self, segment: str, reason: str):
        super().__init__(f"{segment}: {reason}")
        self.segment = segment
        self.reason = reason


@dataclass(frozen=True)
class MotionLimits:
    """Limits the planner keeps to. Joint speed: the UR5e's 180 deg/s on every joint
    (Universal Robots, UR5e technical specifications) scaled to a share; acceleration: a
    comfortable value for a co-worker. The TCP keeps under ``max_tcp_speed_m_s``
    everywhere (the UR e-Series' default tool speed limit is 1.5 m/s in normal mode) and
    near the person under ISO/TS 15066's speed-and-separation idea, the common 0.25 m/s
    reduced speed within 0.3 m of the hand. (At a 0.6 share the carries' TCP peaks at about
    0.9 m/s. A 0.8 share was tried: over seeds 1-3 of the benchmark the faster carries
    made grips creep 5-6 cm, and the faster withdrawals knocked objects out of the
    receiver's hand, 13 fewer successes in 288; at 0.6 with the rest alike they held.)"""

    velocity_share: float = 0.6
    acceleration_rad_s2: float = 6.0
    max_tcp_speed_m_s: float = 1.0
    near_hand_tcp_speed_m_s: float = 0.25
    near_hand_radius_m: float = 0.30
    min_clearance_m: float = 0.01
    check_clearance_m: float = 0.002  # the dense check after solving tolerates a little less
    approach_tcp_speed_m_s: float = 0.20

    @property
    def velocity_rad_s(self) -> np.ndarray:
        return self.velocity_share * np.asarray(JOINT_VELOCITY_LIMIT_RAD_S)


@dataclass
class Segment:
    name: str
    trajectory: PiecewisePolynomial  # arm joints (6) over [0, duration]
    solve_s: float = 0.0
    min_clearance_m: float = math.inf
    max_tcp_speed_near_hand_m_s: float = 0.0
    notes: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return float(self.trajectory.end_time() - self.trajectory.start_time())


def dense_samples(traj, dt: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    t0, t1 = traj.start_time(), traj.end_time()
    n = max(2, int(math.ceil((t1 - t0) / dt)) + 1)
    ts = np.linspace(t0, t1, n)
    return ts, np.column_stack([traj.value(t).ravel()[:6] for t in ts])


def path_clearances(arm: ArmModel, qs: np.ndarray, tilt=None) -> tuple[float, float, float, np.ndarray | None]:
    """Along the arm configurations ``qs`` (6, N): the smallest clearance to the world, the
    smallest between wrist 1 and the gripper, the carried object's worst |cos| against
    ``tilt`` (a ``pick.CarryTiltLimit``; 0 without one): the dense check's figures; and
    the (first) configuration with that smallest clearance."""
    clear, fold, worst, q_least = math.inf, math.inf, 0.0, None
    for q in np.asarray(qs, float).T:
        distance, folded, X_WG = arm.clearances_and_tcp(q)
        if distance < clear:
            clear, q_least = distance, q
        fold = min(fold, folded)
        if tilt is not None:
            worst = max(worst, abs(float(X_WG[2, :3] @ tilt.u_G)))
    return clear, fold, worst, q_least


def check_segment(arm: ArmModel, name: str, traj, limits: MotionLimits, tilt=None) -> float:
    """Dense check: joint limits, clearance and the carried object's tilt
    (``tilt``: a ``pick.CarryTiltLimit``, or None); returns the smallest clearance (m)."""
    ts, qs = dense_samples(traj)
    lo, hi = arm.q_lower[:6], arm.q_upper[:6]
    if np.any(qs < lo[:, None] - 1e-6) or np.any(qs > hi[:, None] + 1e-6):
        raise PlanningError(name, "joint limits exceeded")
    clear, fold, worst, q_least = path_clearances(arm, qs, tilt)
    if clear < limits.check_clearance_m:
        a, b, _ = arm.closest_pairs(q_least, 1)[0]
        where = f"{clear * 1000:.1f} mm from" if clear >= 0.0 else f"{-clear * 1000:.1f} mm into"
        raise PlanningError(name, f"the dense check found the robot {where} the world ({a} and {b}; "
                                  f"needs {limits.check_clearance_m * 1000:.0f} mm)")
    if fold < limits.check_clearance_m:
        raise PlanningError(name, f"wrist 1 folds onto the gripper ({fold * 1000:.1f} mm apart)")
    if tilt is not None and worst > tilt.max_cos + 0.02:  # the sparse constraints hold to the solver's tolerance
        raise PlanningError(name, f"the dense check found the object tilted past what the grip holds "
                                  f"(|cos| {worst:.2f}, at most {tilt.max_cos:.2f})")
    return clear


def plan_transit(
    arm: ArmModel,
    name: str,
    q_start: np.ndarray,
    q_goal: np.ndarray,
    limits: MotionLimits = MotionLimits(),
    *,
    via_candidates=(None,),
    num_control_points: int = 10,
    collision_samples: tuple[int, ...] = (20, 40),
    max_duration_s: float = 6.0,
    tilt=None,
) -> Segment:
    """A collision-free, short transit from rest to rest: the straight joint path when it
    is clear (``direct_transit``); else KTO + SNOPT seeded by the straight joint path;
    else the straight paths through an IK waypoint of ``via_candidates`` (or of what it
    returns, when it is a function: waypoints cost an IK solve each, spent only when
    needed), resting there (``via_transit``); else KTO + SNOPT seeded through each one;
    collision constraints at ``collision_samples`` path points, more when the dense check
    after solving finds the sparse ones missed something. ``tilt`` (a
    ``pick.CarryTiltLimit``): the TCP keeps to the orientations in which the grip holds
    the carried object, at the same path points."""
    t0 = time.perf_counter()
    for label, q in (("start", q_start), ("goal", q_goal)):
        d = arm.min_distance_m(q)
        if d < limits.min_clearance_m:
            a, b, dist = arm.closest_pairs(q, 1)[0]
            raise PlanningError(name, f"the {label} configuration is only {dist * 1000:.1f} mm from the world "
                                      f"({a} and {b}; needs {limits.min_clearance_m * 1000:.0f} mm)")
    direct = direct_transit(arm, name, q_start, q_goal, limits, tilt)
    if direct is not None:
        direct.solve_s = time.perf_counter() - t0
        return direct
    failures = []
    vias = list(via_candidates() if callable(via_candidates) else via_candidates)

    def optimised(q_via) -> Segment | None:
        warm = None
        for samples in collision_samples:
            try:
                traj, warm = _solve_transit(arm, q_start, q_goal, limits, q_via, num_control_points, samples, max_duration_s, warm,
                                            tilt)
            except _SolveFailed as e:
                failures.append(str(e))
                return None
            try:
                clear = check_segment(arm, name, traj, limits, tilt)
            except PlanningError as e:
                failures.append(e.reason)
                continue
            return Segment(name, traj, time.perf_counter() - t0, clear, notes={"attempts": len(failures) + 1})
        return None

    def detour(q_via) -> Segment | None:
        seg = via_transit(arm, name, q_start, q_via, q_goal, limits, tilt)
        if seg is None:
            failures.append("the straight paths through a waypoint are blocked")
            return None
        seg.solve_s = time.perf_counter() - t0
        seg.notes["attempts"] = len(failures) + 1
        return seg

    # The optimiser from the straight path first; when SNOPT does not converge from it
    # (kSolverSpecificError or its iteration limit, on some carries whose straight path
    # is blocked), the straight joint paths to a detour waypoint and on from it, resting
    # there: slower by the stop, but checked as densely as the direct path, and found in
    # milliseconds where each optimiser run through a waypoint costs up to seconds, which
    # come last.
    waypoints = [q for q in vias if q is not None]
    tries = [(optimised, None)] * (len(waypoints) < len(vias)) + [(detour, q) for q in waypoints] + \
        [(optimised, q) for q in waypoints]
    for attempt, q_via in tries:
        seg = attempt(q_via)
        if seg is not None:
            return seg
    raise PlanningError(name, "no collision-free trajectory: " + "; ".join(dict.fromkeys(failures)))


def via_transit(arm: ArmModel, name: str, q_start: np.ndarray, q_via: np.ndarray, q_goal: np.ndarray,
                limits: MotionLimits = MotionLimits(), tilt=None) -> Segment | None:
    """Two ``direct_transit`` legs, to ``q_via`` and on to ``q_goal``, each from rest to
    rest, as one segment; None when either leg is blocked."""
    first = direct_transit(arm, name, q_start, q_via, limits, tilt)
    second = direct_transit(arm, name, q_via, q_goal, limits, tilt) if first is not None else None
    if second is None:
        return None
    traj, _ = concatenate([first, second])
    return Segment(name, traj, 0.0, min(first.min_clearance_m, second.min_clearance_m),
                   notes={"path": "direct through a waypoint"})


def rest_to_rest_profile(q_start: np.ndarray, q_goal: np.ndarray, limits: MotionLimits) -> PiecewisePolynomial:
    """The straight joint path from rest to rest in the least time the limits allow: a
    trapezoidal (or triangular) speed profile along it, as the UR controller's own joint
    moves are; each piece is a quadratic, reproduced exactly by a cubic Hermite."""
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    dq = q_goal - q_start
    span = np.maximum(np.abs(dq), 1e-12)
    v = float(np.min(limits.velocity_rad_s / span))  # of the path parameter s in [0, 1]
    a = float(np.min(limits.acceleration_rad_s2 / span))
    if v * v / a >= 1.0:  # never reaches full speed
        t1 = math.sqrt(1.0 / a)
        times, s, s_dot = [0.0, t1, 2.0 * t1], [0.0, 0.5, 1.0], [0.0, a * t1, 0.0]
    else:
        t1 = v / a
        s1 = 0.5 * a * t1 * t1
        t2 = t1 + (1.0 - 2.0 * s1) / v
        times, s, s_dot = [0.0, t1, t2, t2 + t1], [0.0, s1, 1.0 - s1, 1.0], [0.0, v, v, 0.0]
    s, s_dot = np.asarray(s), np.asarray(s_dot)
    return PiecewisePolynomial.CubicHermite(times, q_start[:, None] + dq[:, None] * s, dq[:, None] * s_dot)


def direct_transit(arm: ArmModel, name: str, q_start: np.ndarray, q_goal: np.ndarray, limits: MotionLimits = MotionLimits(),
                   tilt=None, max_step_rad: float = 0.01) -> Segment | None:
    """The straight joint path (``rest_to_rest_profile``) when it needs no optimising: it
    keeps ``min_clearance_m`` from the world (the margin the optimiser keeps), and the
    carried object's tilt limit, at every ``max_step_rad`` of joint travel (about a
    centimetre at the tool). Most transits over an open table are such a path, and
    checking it costs tens of milliseconds where the trajectory optimisation costs a
    second. None when it does not."""
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    travel = float(np.max(np.abs(q_goal - q_start)))
    if travel < 1e-9:
        return None
    s = np.linspace(0.0, 1.0, int(math.ceil(travel / max_step_rad)) + 1)
    clear, fold, worst, _ = path_clearances(arm, q_start[:, None] + np.outer(q_goal - q_start, s), tilt)
    if min(clear, fold) < limits.min_clearance_m or (tilt is not None and worst > tilt.max_cos):
        return None
    return Segment(name, rest_to_rest_profile(q_start, q_goal, limits), 0.0, clear, notes={"attempts": 1, "path": "direct"})


KTO_MAJOR_ITERATIONS = 100  # per SNOPT solve (see _solve_transit)


class _SolveFailed(RuntimeError):
    pass


def _solve_transit(arm, q_start, q_goal, limits, q_via, num_control_points, collision_samples, max_duration_s, warm, tilt=None):
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    plant = arm.plant
    n = plant.num_positions()
    trajopt = KinematicTrajectoryOptimization(n, num_control_points, spline_order=4, duration=2.0)
    prog = trajopt.get_mutable_prog()
    trajopt.AddDurationCost(1.0)
    trajopt.AddPathLengthCost(0.5)
    lo, hi = arm.q_lower.copy(), arm.q_upper.copy()
    lo[6:] = hi[6:] = arm.finger_open
    trajopt.AddPositionBounds(lo, hi)
    vmax = np.concatenate([limits.velocity_rad_s, np.full(n - 6, 1e-3)])
    trajopt.AddVelocityBounds(-vmax, vmax)
    amax = np.full(n, limits.acceleration_rad_s2)
    trajopt.AddAccelerationBounds(-amax, amax)
    trajopt.AddDurationConstraint(0.2, max_duration_s)
    qs, qg = arm.full_q(q_start), arm.full_q(q_goal)
    trajopt.AddPathPositionConstraint(qs, qs, 0.0)
    trajopt.AddPathPositionConstraint(qg, qg, 1.0)
    zero = np.zeros(n)
    trajopt.AddPathVelocityConstraint(zero, zero, 0.0)
    trajopt.AddPathVelocityConstraint(zero, zero, 1.0)
    if warm is not None:
        guess, duration_guess = warm
    else:
        s = np.linspace(0.0, 1.0, num_control_points)
        if q_via is None:
            guess = qs[:, None] + (qg - qs)[:, None] * s[None]
        else:
            qv = arm.full_q(q_via)
            guess = np.where(s[None] < 0.5, qs[:, None] + (qv - qs)[:, None] * (2 * s[None]),
                             qv[:, None] + (qg - qv)[:, None] * (2 * s[None] - 1))
        dist = float(np.max(np.abs(qg - qs)[:6] / limits.velocity_rad_s))
        duration_guess = max(0.5, 2.0 * dist)
    trajopt.SetInitialGuess(BsplineTrajectory(trajopt.basis(), guess))
    prog.SetInitialGuess(trajopt.duration(), duration_guess)
    path_points = np.linspace(0.0, 1.0, collision_samples)[1:-1]
    collision = MinimumDistanceLowerBoundConstraint(plant, limits.min_clearance_m, arm.plant_context, None, 0.05)
    for si in path_points:
        trajopt.AddPathPositionConstraint(collision, float(si))
    if tilt is not None:
        # The angle between the world's up and u_G within acos(+-max_cos) of a right angle.
        half = float(np.arccos(np.clip(tilt.max_cos, 0.0, 1.0)))
        upright = AngleBetweenVectorsConstraint(plant, plant.world_frame(), np.array([0.0, 0.0, 1.0]), arm.tcp_frame,
                                                np.asarray(tilt.u_G, float), half, np.pi - half, arm.plant_context)
        for si in path_points:
            trajopt.AddPathPositionConstraint(upright, float(si))
    solver = SnoptSolver()
    # Most solves converge in well under a second; a few crawl on for most of a minute (a
    # carry ending at the hand, its 120 collision spheres at every path point, 0.1 s an
    # iteration) to "accuracy not achieved": the limit cuts those to seconds, and the
    # detours in ``plan_transit`` take over when they fail.
    prog.SetSolverOption(solver.solver_id(), "Major iterations limit", KTO_MAJOR_ITERATIONS)
    result = solver.Solve(prog)
    if not result.is_success():
        raise _SolveFailed(f"trajectory optimisation did not converge ({result.get_solution_result().name}"
                           f"{', through a waypoint' if q_via is not None else ''})")
    bspline = trajopt.ReconstructTrajectory(result)
    ts, q = dense_samples(bspline, 0.02)
    traj = PiecewisePolynomial.CubicShapePreserving(ts - ts[0], q, zero_end_point_derivatives=True)
    warm = (np.asarray(result.GetSolution(trajopt.control_points())), float(result.GetSolution(trajopt.duration())))
    return traj, warm


def plan_straight(
    arm: ArmModel,
    name: str,
    q_start: np.ndarray,
    X_WG_goal: np.ndarray,
    limits: MotionLimits = MotionLimits(),
    *,
    tcp_speed_m_s: float | None = None,
    knots: int = 5,
    min_distance_m: float | None = 0.0,
    check: bool = True,
    gentle_stop: bool = False,
) -> Segment:
    """The TCP along a straight line (orientation fixed) from its pose at ``q_start`` to
    ``X_WG_goal``, by IK at evenly spaced poses, each seeded by the last; timed with a
    smooth speed profile whose peak is ``tcp_speed_m_s``. ``gentle_stop``: a profile whose
    deceleration fades out to none at the end (a quintic), with more poses along the line's end, for
    a stop a millimetre or two off a surface: in the simulation the arm tracking the cubic
    profile's abrupt stop from 0.4 m/s ran 2.0 mm past the end of a pick's approach, and
    the fingertips into the table (1.4 mm past with this one, none at 0.1 m/s).
    It takes a quarter longer for the same peak speed."""
    t0 = time.perf_counter()
    q_start = np.asarray(q_start, float)
    X0 = arm.tcp_pose(q_start)
    X1 = np.asarray(X_WG_goal, float)
    length = float(np.linalg.norm(X1[:3, 3] - X0[:3, 3]))
    # Where along the line each pose is (shares of it); a gentle stop adds poses at its end,
    # where the spline must follow the profile's slow tail.
    s = np.linspace(0.0, 1.0, knots)
    if gentle_stop:
        s = np.union1d(s, 1.0 - np.array([0.15, 0.08, 0.04, 0.015]))
        s = s[np.r_[True, np.diff(s) > 1e-6]]  # one pose where a share is already a knot's
    qs, q_prev = [q_start], q_start
    for share in s[1:]:
        X = X1.copy()
        X[:3, 3] = X0[:3, 3] + (X1[:3, 3] - X0[:3, 3]) * share
        r = arm.solve_ik(X, q_prev, min_distance_m=min_distance_m)
        if not r.success:
            raise PlanningError(name, f"no IK along the straight line at {100 * share:.0f}% ({r.reason})")
        if np.max(np.abs(r.q - q_prev)) > 0.5:
            raise PlanningError(name, "the straight line needs a joint flip (a singularity or the limits)")
        qs.append(r.q)
        q_prev = r.q
    speed = tcp_speed_m_s or limits.approach_tcp_speed_m_s
    # A smoothstep s(u) = 3u^2 - 2u^3 has peak speed 1.5 L / T; the quintic
    # 10u^3 - 15u^4 + 6u^5, which starts and ends with no acceleration, 1.875 L / T.
    u = np.linspace(0, 1, 400)
    if gentle_stop:
        duration, s_of_u = max(0.3, 1.875 * length / speed), 10 * u**3 - 15 * u**4 + 6 * u**5
    else:
        duration, s_of_u = max(0.3, 1.5 * length / speed), 3 * u**2 - 2 * u**3
    times = np.interp(s, s_of_u, u) * duration  # the knots' times: the profile inverted
    traj = PiecewisePolynomial.CubicShapePreserving(times, np.column_stack(qs), zero_end_point_derivatives=True)
    seg = Segment(name, traj, time.perf_counter() - t0)
    if check:
        seg.min_clearance_m = check_segment(arm, name, traj, limits)
    return seg


def reversed_segment(seg: Segment, name: str) -> Segment:
    """The same path travelled backwards in the same time: each cubic piece is reproduced
    exactly by a Hermite cubic through its ends with the velocities negated."""
    traj = seg.trajectory
    t = np.asarray(traj.get_segment_times())
    q = np.column_stack([traj.value(ti).ravel() for ti in t])
    v = np.column_stack([traj.EvalDerivative(ti, 1).ravel() for ti in t])
    rev = PiecewisePolynomial.CubicHermite(t[-1] - t[::-1], q[:, ::-1], -v[:, ::-1])
    return Segment(name, rev, 0.0, seg.min_clearance_m, seg.max_tcp_speed_near_hand_m_s, notes=dict(seg.notes))


def hold_segment(name: str, q: np.ndarray, duration_s: float) -> Segment:
    q = np.asarray(q, float)
    return Segment(name, PiecewisePolynomial.FirstOrderHold([0.0, duration_s], np.column_stack([q, q])))


def limit_speed_near(arm: ArmModel, seg: Segment, p_W_hand: np.ndarray, limits: MotionLimits = MotionLimits()) -> Segment:
    """Retime a segment so the TCP moves at most ``near_hand_tcp_speed_m_s`` while within
    ``near_hand_radius_m`` of the receiving hand, and at most ``max_tcp_speed_m_s``
    elsewhere (the path is unchanged)."""
    ts, qs = dense_samples(seg.trajectory, 0.01)
    if np.allclose(qs, qs[:, :1]):  # a pause: nothing to slow down
        return seg
    p = np.stack([arm.tcp_pose(q)[:3, 3] for q in qs.T])
    near = np.linalg.norm(p - np.asarray(p_W_hand)[None], axis=1) <= limits.near_hand_radius_m
    dt = np.diff(ts)
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    cap = np.where(near[1:] | near[:-1], limits.near_hand_tcp_speed_m_s, limits.max_tcp_speed_m_s)
    # The cubic through the retimed samples overshoots the chord speed a little: the pace
    # is set for a share of the limit, and lowered where the result still exceeds it.
    share = 0.9
    for _ in range(4):
        new_dt = np.maximum(dt, step / (share * cap))
        if np.array_equal(new_dt, dt):  # nowhere too fast: the segment as it was
            traj, fastest = seg.trajectory, _fastest_near(step / dt, 0.5 * (p[1:] + p[:-1]), p_W_hand, limits)
            break
        # Smooth the change of pace over a few samples so the acceleration stays bounded.
        kernel = np.ones(7) / 7.0
        new_dt = np.maximum(new_dt, np.convolve(new_dt, kernel, mode="same"))
        new_t = np.concatenate([[0.0], np.cumsum(new_dt)])
        # A C2 spline: continuous accelerations (a shape-preserving cubic through the samples
        # has steps in them). (The 15-25 N the flange once read during the approach came from
        # the sequencer's stepped command, since streamed: see SequencerOutputs.q_rate.)
        v0 = np.zeros(qs.shape[0])
        traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(new_t, qs, v0, v0)
        v, mid = _tcp_speeds(arm, traj)  # one pass of forward kinematics for both figures
        fastest, overall = _fastest_near(v, mid, p_W_hand, limits), float(v.max())
        if fastest <= limits.near_hand_tcp_speed_m_s and overall <= limits.max_tcp_speed_m_s:
            break
        share *= 0.97 * min(limits.near_hand_tcp_speed_m_s / max(fastest, 1e-9), limits.max_tcp_speed_m_s / overall, 1.0)
    out = Segment(seg.name, traj, seg.solve_s, seg.min_clearance_m, notes=dict(seg.notes))
    out.max_tcp_speed_near_hand_m_s = fastest
    return out


def _tcp_speeds(arm: ArmModel, traj) -> tuple[np.ndarray, np.ndarray]:
    """The TCP's speed between 0.01 s samples of ``traj``, and the samples' midpoints."""
    ts, qs = dense_samples(traj, 0.01)
    p = np.stack([arm.tcp_pose(q)[:3, 3] for q in qs.T])
    return np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(ts), 0.5 * (p[1:] + p[:-1])


def max_tcp_speed(arm: ArmModel, traj) -> float:
    return float(_tcp_speeds(arm, traj)[0].max())


def max_tcp_speed_near(arm: ArmModel, traj, p_W_hand: np.ndarray, limits: MotionLimits = MotionLimits()) -> float:
    return _fastest_near(*_tcp_speeds(arm, traj), p_W_hand, limits)


def _fastest_near(v: np.ndarray, mid: np.ndarray, p_W_hand: np.ndarray, limits: MotionLimits) -> float:
    """The fastest of the TCP speeds ``v`` whose midpoints ``mid`` lie near the hand; 0 if none."""
    near = np.linalg.norm(mid - np.asarray(p_W_hand)[None], axis=1) <= limits.near_hand_radius_m
    return float(v[near].max()) if near.any() else 0.0


def concatenate(segments: list[Segment]) -> tuple[PiecewisePolynomial, list[tuple[str, float, float]]]:
    """One arm trajectory from consecutive segments (their own cubic pieces, shifted in
    time, so velocities stay continuous), and (name, start, end) of each."""
    pieces, spans, t = [], [], 0.0
    for seg in segments:
        traj = seg.trajectory
        if traj.get_number_of_segments() == 0 or seg.duration_s <= 1e-9:
            continue
        shifted = traj.Clone()
        shifted.shiftRight(t - traj.start_time())
        pieces.append(shifted)
        spans.append((seg.name, t, t + seg.duration_s))
        t += seg.duration_s
    out = pieces[0]
    for p in pieces[1:]:
        out.ConcatenateInTime(p)
    return out, spans
