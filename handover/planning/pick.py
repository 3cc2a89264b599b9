"""Planning a pick from the table: a fitting antipodal grasp, IK waypoints, a joint trajectory.

The arm goes home -> pre-grasp (above/behind the grasp along the approach axis) ->
grasp (a straight approach) -> closes -> lifts straight up. This is the station-level
pick used by the foundation's demo and tests; the handover's motion planner (trajectory
optimisation) builds on the same grasp and IK pieces.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from handover.grasping.antipodal import GraspSearchConfig, GripperGeometry, sample_antipodal_grasps
from handover.planning.arm_model import IK_POSITION_TOLERANCE_M, ArmModel
from handover.types import FingerMounting, GraspCandidate


class NoFeasibleGrasp(RuntimeError):
    """No grasp fits the object, or none that fits is reachable; the message says why."""

    def __init__(self, message: str, reasons: dict[str, int] | None = None, *, no_fit: bool = False):
        super().__init__(message)
        self.reasons = reasons or {}
        self.no_fit = no_fit  # True: no grasp fits at all; False: fitting grasps are unreachable


@dataclass(frozen=True)
class PickTiming:
    to_pregrasp_s: float = 2.5
    approach_s: float = 1.5
    close_s: float = 1.0
    lift_s: float = 2.0
    hold_s: float = 1.0


@dataclass(frozen=True)
class PickPlan:
    grasp: GraspCandidate
    X_WG_grasp: np.ndarray
    times_s: np.ndarray  # knot times of the arm trajectory
    q_knots: np.ndarray  # (6, K)
    gripper_times_s: np.ndarray
    gripper_widths_m: np.ndarray
    grip_force_n: float
    t_closed_s: float  # when the fingers have closed on the object
    t_end_s: float
    lift_height_m: float
    candidates_considered: int
    rejected: dict[str, int] = field(default_factory=dict)

    def arm_trajectory(self) -> PiecewisePolynomial:
        return PiecewisePolynomial.CubicShapePreserving(self.times_s, self.q_knots, zero_end_point_derivatives=True)

    def gripper_trajectory(self) -> PiecewisePolynomial:
        return PiecewisePolynomial.FirstOrderHold(self.gripper_times_s, self.gripper_widths_m.reshape(1, -1))


def grip_force_for_mass_n(mass_kg: float) -> float:
    """A grip force for the object's weight and the twist of an off-centre grasp: the
    2FG7's least, 20 N, plus 300 N per kilogram, up to its 140 N from 0.4 kg (OnRobot
    datasheet: 20-140 N). Light objects are not squeezed hard: at 60 N a 20 g toothbrush
    worked its way out of the pads in 5 of 5 picks in the handover simulation, at 26 N
    it stayed in 4 of 5."""
    return float(np.clip(20.0 + 300.0 * mass_kg, 20.0, 140.0))


GRAVITY_M_S2 = 9.81

# The IK of a table pick keeps the gripper this far off the table: the grasp evaluator left
# the open gripper's lowest corner ``support_clearance_m`` over it, and a numerical IK
# solution (``plan_table_pick``) may lie its position tolerance lower. The grasp
# selection's closed-form IK is exact; it keeps the same clearance, so both picks agree.
TABLE_PICK_IK_CLEARANCE_M = GraspSearchConfig.support_clearance_m - IK_POSITION_TOLERANCE_M

# Pad (rubber, 1.0) on a typical object (0.6): Drake combines friction as 2ab/(a+b).
GRIP_FRICTION = 0.75


def twist_capacity_nm(grip_force_n: float, patch_radius_m: float) -> float:
    """The twist two pads resist about the closing axis: two patches of RMS radius r
    squeezed with F, uniform-pressure disks, resist 2 * (2/3) mu F r."""
    return 2.0 * (2.0 / 3.0) * GRIP_FRICTION * grip_force_n * patch_radius_m


def gravity_torque_margin(g: GraspCandidate, X_WO: np.ndarray, com_O: np.ndarray, mass_kg: float, grip_force_n: float) -> float:
    """Holding torque over the gravity torque about the closing axis (> 1 holds).

    Two patches of RMS radius r squeezed with F resist about 2 * (2/3) mu F r of twist
    (uniform-pressure disks); the object's weight twists it by m g times the lever of
    its centre of mass about the grasp axis.
    """
    return float(gravity_torque_margins([g], X_WO, com_O, mass_kg, grip_force_n)[0])


def gravity_torque_margins(candidates, X_WO: np.ndarray, com_O: np.ndarray, mass_kg: float, grip_force_n: float,
                           patch_cap_m: float = np.inf) -> np.ndarray:
    """``gravity_torque_margin`` of each grasp, (K,); each patch counted at most
    ``patch_cap_m``."""
    X_WO = np.asarray(X_WO, float)
    X_OG = np.stack([g.X_OG for g in candidates])
    p_OG, x_OG = X_OG[:, :3, 3], X_OG[:, :3, 0]
    # In O, gravity is the world's -z turned into the object's frame (rotation-invariant).
    weight_O = X_WO[2, :3] * (-GRAVITY_M_S2 * mass_kg)
    torque = np.abs(np.einsum("kj,kj->k", np.cross(np.asarray(com_O, float) - p_OG, weight_O), x_OG))
    capacity = twist_capacity_nm(grip_force_n, np.minimum([g.contact_patch_radius_m for g in candidates], patch_cap_m))
    return capacity / np.maximum(torque, 1e-9)


# The simulated pads are stiff (a thin rubber face on aluminium): on a curved or split
# surface their contact patches measured 0.3-2 cm^2 in the handover simulation (RMS
# radius 3-8 mm), smaller than the point-cloud band suggests. With the arm's command
# streamed smoothly, grasps within this cap and margin crept at most 6 mm over the carry
# (`handover bench`, grip_creep_m); a drill grasp allowed a 2 cm patch crept 2.4 cm.
CARRY_PATCH_RADIUS_CAP_M = 0.005


def carry_torque_margin(g: GraspCandidate, com_O: np.ndarray, mass_kg: float, grip_force_n: float) -> float:
    """Holding torque over the worst gravity torque about the closing axis in any
    orientation (> 1 holds): the weight's full lever, the centre of mass's distance from
    the closing axis, against the patch counted at most ``CARRY_PATCH_RADIUS_CAP_M``.
    Below 1 the grasp holds only in some tilts, and the carry keeps to them
    (``carry_tilt_limit``): left free to turn the object, the trajectory optimiser let
    grasps through that held at the table and the handover poses but crept 2-7 cm."""
    return float(carry_torque_margins([g], com_O, mass_kg, grip_force_n)[0])


def carry_torque_margins(candidates, com_O: np.ndarray, mass_kg: float, grip_force_n: float) -> np.ndarray:
    """``carry_torque_margin`` of each grasp, (K,)."""
    X_OG = np.stack([g.X_OG for g in candidates])
    axis, r = X_OG[:, :3, 0], np.asarray(com_O, float) - X_OG[:, :3, 3]
    lever = np.linalg.norm(r - axis * np.einsum("kj,kj->k", r, axis)[:, None], axis=1)
    patch = np.minimum([g.contact_patch_radius_m for g in candidates], CARRY_PATCH_RADIUS_CAP_M)
    return twist_capacity_nm(grip_force_n, patch) / np.maximum(GRAVITY_M_S2 * mass_kg * lever, 1e-9)


@dataclass(frozen=True)
class CarryTiltLimit:
    """The orientations in which a grasp holds the object against gravity's twist with a
    margin: |z_W . R_WG u_G| <= max_cos. Gravity twists the object about the closing axis
    (the TCP's x) by m g L |z_W . R_WG u_G|, where u_G is the unit vector of x_G cross the
    centre of mass's offset in the gripper frame and L that offset's distance from the
    axis; the grip resists ``twist_capacity_nm``. The carry keeps to this cone."""

    u_G: np.ndarray  # (3,) unit, in the TCP frame
    max_cos: float  # in (0, 1)

    def allows(self, R_WG: np.ndarray) -> bool:
        return bool(abs(float(np.asarray(R_WG)[2, :3] @ self.u_G)) <= self.max_cos + 1e-9)


def carry_tilt_limit(g: GraspCandidate, com_O: np.ndarray, mass_kg: float, grip_force_n: float,
                     margin: float) -> CarryTiltLimit | None:
    """The tilts a carry holding ``g`` may take (holding torque over gravity's at least
    ``margin``, the patch counted at most ``CARRY_PATCH_RADIUS_CAP_M``); None when every
    orientation holds."""
    # The worst tilt's margin over the one asked: the cosine the limit allows at most.
    max_cos = carry_torque_margin(g, com_O, mass_kg, grip_force_n) / margin
    if max_cos >= 1.0:
        return None
    R_OG, p_OG = np.asarray(g.X_OG)[:3, :3], np.asarray(g.X_OG)[:3, 3]
    v_G = np.cross([1.0, 0.0, 0.0], R_OG.T @ (np.asarray(com_O, float) - p_OG))
    return CarryTiltLimit(v_G / np.linalg.norm(v_G), float(max_cos))


def _table_pick_score(g: GraspCandidate, X_WO: np.ndarray, com_O: np.ndarray, torque_margin: float) -> float:
    """Prefer grasps from above, near the centre of mass, that resist twisting well."""
    X_WG = X_WO @ g.X_OG
    downward = -X_WG[2, 2]  # 1 for a top-down approach
    com_W = X_WO[:3, :3] @ com_O + X_WO[:3, 3]
    lever = float(np.linalg.norm((X_WG[:3, 3] - com_W)[:2]))
    return g.quality + 0.3 * downward - 4.0 * lever + 0.5 * min(torque_margin, 4.0) / 4.0


def _flip_about_approach(X: np.ndarray) -> np.ndarray:
    """The same parallel grasp with the fingers swapped (rotated pi about z)."""
    F = np.diag([-1.0, -1.0, 1.0, 1.0])
    return X @ F


def plan_table_pick(
    arm: ArmModel,
    object_model,
    X_WO: np.ndarray,
    mounting: FingerMounting | str,
    q_start: np.ndarray,
    *,
    lift_height_m: float = 0.20,
    pregrasp_distance_m: float = 0.10,
    grip_force_n: float | None = None,
    avoid_usage_region: bool = False,
    num_points: int = 2048,
    seed: int = 0,
    timing: PickTiming = PickTiming(),
    max_ik_attempts: int = 40,
    hover_height_m: float = 0.12,
    min_torque_margin: float = 1.5,
) -> PickPlan:
    """A pick of `object_model` lying at X_WO; raises NoFeasibleGrasp with the reasons."""
    gripper = GripperGeometry.for_mounting(mounting)
    if grip_force_n is None:
        grip_force_n = grip_force_for_mass_n(object_model.mass_kg)
    cloud = object_model.sample_point_cloud(num_points, seed)
    config = GraspSearchConfig(
        avoid_usage_region=avoid_usage_region, max_approach_up_component=0.3, seed=seed
    )
    candidates, rejected = sample_antipodal_grasps(cloud, gripper, config, X_SO=X_WO)
    if not candidates:
        top = ", ".join(f"{r} ({n})" for r, n in sorted(rejected.items(), key=lambda kv: -kv[1])[:3])
        raise NoFeasibleGrasp(
            f"no fitting grasp for {object_model.id} with the {FingerMounting(mounting).value} mounting "
            f"({gripper.min_width_m * 1000:.0f}-{gripper.max_width_m * 1000:.0f} mm): {top}",
            rejected,
            no_fit=True,
        )
    com_O = np.asarray(object_model.com_O_m)
    object_height_m = float(object_model.extents_m[2])
    margins = gravity_torque_margins(candidates, X_WO, com_O, object_model.mass_kg, grip_force_n)
    holding = [(g, m) for g, m in zip(candidates, margins) if m >= min_torque_margin]
    if not holding:
        raise NoFeasibleGrasp(
            f"{len(candidates)} grasps fit {object_model.id} but none holds it against twisting "
            f"(best torque margin {max(margins):.2f}, need {min_torque_margin})",
            {"too little twist resistance": len(candidates)},
        )
    ranked = [g for g, m in sorted(holding, key=lambda gm: -_table_pick_score(gm[0], X_WO, com_O, gm[1]))]
    q_start = np.asarray(q_start, float)
    failures: dict[str, int] = {}
    for g in ranked[:max_ik_attempts]:
        for X_OG in (g.X_OG, _flip_about_approach(g.X_OG)):
            X_WG = X_WO @ X_OG
            approach = X_WG[:3, 2]
            X_pre = X_WG.copy()
            X_pre[:3, 3] -= approach * pregrasp_distance_m
            X_lift = X_WG.copy()
            X_lift[2, 3] += lift_height_m
            pre = arm.solve_ik(X_pre, q_start, min_distance_m=0.01)
            if not pre.success:
                failures["pre-grasp unreachable"] = failures.get("pre-grasp unreachable", 0) + 1
                continue
            # Reach the pre-grasp without sweeping through the object: straight in joint
            # space if that is clear, else through a hover pose above it.
            transit = [q_start, pre.q]
            if arm.path_min_distance_m(q_start, pre.q) < 0.005:
                X_hover = X_pre.copy()
                X_hover[2, 3] = max(X_pre[2, 3], X_WO[2, 3] + object_height_m) + hover_height_m
                hover = arm.solve_ik(X_hover, q_start, min_distance_m=0.01)
                if not (hover.success and arm.path_min_distance_m(q_start, hover.q) >= 0.005
                        and arm.path_min_distance_m(hover.q, pre.q) >= 0.005):
                    failures["no collision-free way to the pre-grasp"] = failures.get("no collision-free way to the pre-grasp", 0) + 1
                    continue
                transit = [q_start, hover.q, pre.q]
            # A straight approach: IK along the line, each seeded by the last.
            approach_qs, q_prev, ok = [], pre.q, True
            for s in (0.5, 1.0):
                X_s = X_WG.copy()
                X_s[:3, 3] -= approach * pregrasp_distance_m * (1 - s)
                r = arm.solve_ik(X_s, q_prev, min_distance_m=TABLE_PICK_IK_CLEARANCE_M)
                if not r.success or np.max(np.abs(r.q - q_prev)) > 0.6:
                    ok = False
                    break
                approach_qs.append(r.q)
                q_prev = r.q
            if not ok:
                failures["grasp unreachable along a straight approach"] = failures.get("grasp unreachable along a straight approach", 0) + 1
                continue
            lift = arm.solve_ik(X_lift, q_prev, min_distance_m=0.005)
            if not lift.success or np.max(np.abs(lift.q - q_prev)) > 0.8:
                failures["lift unreachable"] = failures.get("lift unreachable", 0) + 1
                continue
            transit_times = [timing.to_pregrasp_s / (len(transit) - 1)] * (len(transit) - 1)
            t = np.cumsum([0.0, *transit_times, timing.approach_s / 2, timing.approach_s / 2, timing.close_s, timing.lift_s, timing.hold_s])
            q_knots = np.column_stack([*transit, approach_qs[0], approach_qs[1], approach_qs[1], lift.q, lift.q])
            geometry = gripper
            t_grasp = t[len(transit) + 1]
            t_close_end = t[len(transit) + 2]
            g_times = np.array([0.0, t_grasp + 0.1, t_grasp + 0.4, t[-1]])
            # Command the closed end of the range: the force limit, not the width, ends the squeeze.
            g_widths = np.array([geometry.max_width_m, geometry.max_width_m, geometry.min_width_m, geometry.min_width_m])
            flipped = X_OG is not g.X_OG
            grasp = dataclasses.replace(
                g, X_OG=X_OG, contact_points_O_m=g.contact_points_O_m[::-1] if flipped else g.contact_points_O_m
            )
            return PickPlan(
                grasp=grasp,
                X_WG_grasp=X_WG,
                times_s=t,
                q_knots=q_knots,
                gripper_times_s=g_times,
                gripper_widths_m=g_widths,
                grip_force_n=grip_force_n,
                t_closed_s=t_close_end,
                t_end_s=float(t[-1]),
                lift_height_m=lift_height_m,
                candidates_considered=len(candidates),
                rejected=rejected,
            )
    why = ", ".join(f"{r} ({n})" for r, n in failures.items())
    raise NoFeasibleGrasp(f"{len(candidates)} grasps fit {object_model.id} but none is reachable: {why}", failures)


__all__ = ["NoFeasibleGrasp", "PickPlan", "PickTiming", "plan_table_pick"]
