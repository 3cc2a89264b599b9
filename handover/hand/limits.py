"""Anatomical joint limits of the open hand model, and checking/clamping of poses.

Decomposition
-------------
θ_j (axis-angle) is joint j's local rotation R_j in the rest-pose axes (MANO's
convention). Each joint has a fixed anatomical frame A_j = [e_flex, e_abd, e_twist]
(``skeleton.anatomical_axes``; e_twist along the bone, e_flex the hinge axis of
flexion). The rotation in that frame, A_jᵀ R_j A_j, is split into intrinsic X-Y-Z Euler
angles (flex, abd, twist):  A_jᵀ R_j A_j = R_x(flex) · R_y(abd) · R_z(twist).
abd is the middle angle, so the gimbal singularity (abd = ±90°) lies far outside every
limit, and the decomposition with abd ∈ [−90°, 90°], flex, twist ∈ (−180°, 180°] is
unique — that is what makes clamping round-trip: clamp the angles, rebuild R, and its
decomposition returns the clamped angles.

Signs (right hand): flex > 0 curls the digit towards its pulp (fingers: towards the palm;
negative = hyperextension); abd > 0 moves a finger radially (towards the thumb) and the
thumb away from palm and fingers (opens the first web space); twist > 0 is a right-handed
turn about the bone, distal direction. The left hand is the mirror image: its θ is
mirrored (ω ↦ (−ωx, ωy, −ωz)) before decomposing, so mirrored poses have identical
angles and one table serves both sides. The root (global orientation) has no limits —
the wrist's own ranges live in ``receiving``.

Ranges (degrees; active ranges of motion)
-----------------------------------------
Fingers, from the AAOS "Joint Motion: Method of Measuring and Recording" (1965) normal
values and Hume et al., "Functional range of motion of the joints of the hand",
J Hand Surg 15A:240–243 (1990):
* MCP flexion 90° (Hume: up to 100°), hyperextension up to 45° (AAOS) — 30° used, the
  middle of the commonly reported 20–45°; abduction/adduction ≈ ±20° (little finger a
  little more ulnar); axial twist is passive only, ±15°.
* PIP flexion 100–110° (110° used), extension 0 (5° tolerance);
* DIP flexion 80–90° (90° used), hyperextension ≈ 10–20° (20° used).
* PIP/DIP are hinges: ±10° lateral and twist as tolerance for soft tissue.
Thumb (its zero is the flat rest pose, already ≈ 32° radially abducted and 12° out of
the palm plane, so the tables are shifted from the anatomical-zero values):
* CMC after Cooney et al., "The kinesiology of the thumb trapeziometacarpal joint",
  J Bone Joint Surg 63A:1371–1381 (1981): arcs of ≈ 53° flexion-extension, 42°
  abduction-adduction and 17° axial rotation (more in opposition); here flex
  [−20°, 50°], abd [−15°, 45°], twist [−15°, 35°];
* MCP flexion 50–56° (AAOS 50°, Hume 56°) with ≈ 10° hyperextension; ±10° lateral/twist;
* IP flexion 80° (AAOS; Hume 73° functional), hyperextension 20°; ±10° lateral/twist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from handover.hand import rotations as rot
from handover.hand import skeleton as sk
from handover.types import Hand, HandPose

AXIS_NAMES: tuple[str, str, str] = ("flexion", "abduction", "twist")

_FINGER_MCP = ((-30.0, 90.0), (-20.0, 20.0), (-15.0, 15.0))
_FINGER_PIP = ((-5.0, 110.0), (-10.0, 10.0), (-10.0, 10.0))
_FINGER_DIP = ((-20.0, 90.0), (-10.0, 10.0), (-10.0, 10.0))
# Per joint: ((flex lo, hi), (abd lo, hi), (twist lo, hi)) in degrees; the root has none.
JOINT_LIMITS_DEG: dict[int, tuple[tuple[float, float], ...]] = {
    1: _FINGER_MCP, 2: _FINGER_PIP, 3: _FINGER_DIP,  # index
    4: _FINGER_MCP, 5: _FINGER_PIP, 6: _FINGER_DIP,  # middle
    7: ((-30.0, 90.0), (-25.0, 20.0), (-15.0, 15.0)), 8: _FINGER_PIP, 9: _FINGER_DIP,  # pinky (more ulnar)
    10: _FINGER_MCP, 11: _FINGER_PIP, 12: _FINGER_DIP,  # ring
    13: ((-20.0, 50.0), (-15.0, 45.0), (-15.0, 35.0)),  # thumb CMC
    14: ((-10.0, 55.0), (-10.0, 10.0), (-10.0, 10.0)),  # thumb MCP
    15: ((-20.0, 80.0), (-10.0, 10.0), (-10.0, 10.0)),  # thumb IP
}  # fmt: skip


def _limits_rad() -> np.ndarray:
    """(16, 3, 2) lower/upper bounds in radians; the root row is (−inf, inf)."""
    lim = np.tile(np.array([-np.inf, np.inf]), (sk.NUM_JOINTS, 3, 1))
    for j, axes in JOINT_LIMITS_DEG.items():
        lim[j] = np.radians(np.array(axes))
    return lim


LIMITS_RAD = _limits_rad()
# Each joint's straightest flexion (16,): 0, or its limit where that does not allow
# straight (the root's row is unlimited). A hand opening to make way heads here.
STRAIGHTEST_FLEXION_RAD = np.clip(0.0, LIMITS_RAD[:, 0, 0], LIMITS_RAD[:, 0, 1])


class JointLimitError(ValueError):
    """A hand pose lies outside the anatomical joint limits."""

    def __init__(self, violations: list["JointLimitViolation"]):
        self.violations = violations
        lines = [v.describe() for v in violations]
        super().__init__(f"hand pose outside joint limits at {len(violations)} joint axis/axes: " + "; ".join(lines))


@dataclass(frozen=True)
class JointLimitViolation:
    joint: int
    joint_name: str
    axis: str  # "flexion" | "abduction" | "twist"
    value_rad: float
    lower_rad: float
    upper_rad: float

    def describe(self) -> str:
        return (
            f"{self.joint_name} {self.axis} {math.degrees(self.value_rad):.1f} deg not in "
            f"[{math.degrees(self.lower_rad):.1f}, {math.degrees(self.upper_rad):.1f}] deg"
        )


@lru_cache(maxsize=1)
def _axes() -> np.ndarray:
    return sk.anatomical_axes()


def _euler_xyz_from_matrix(m: np.ndarray) -> np.ndarray:
    """(..., 3, 3) → (..., 3) with M = Rx(a) Ry(b) Rz(c), b ∈ [−π/2, π/2]."""
    b = np.arctan2(m[..., 0, 2], np.hypot(m[..., 0, 0], m[..., 0, 1]))
    a = np.arctan2(-m[..., 1, 2], m[..., 2, 2])
    c = np.arctan2(-m[..., 0, 1], m[..., 0, 0])
    return np.stack((a, b, c), axis=-1)


def _matrix_from_euler_xyz(angles: np.ndarray) -> np.ndarray:
    a, b, c = angles[..., 0], angles[..., 1], angles[..., 2]
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    one, zero = np.ones_like(a), np.zeros_like(a)
    rx = np.stack((one, zero, zero, zero, ca, -sa, zero, sa, ca), -1).reshape(a.shape + (3, 3))
    ry = np.stack((cb, zero, sb, zero, one, zero, -sb, zero, cb), -1).reshape(a.shape + (3, 3))
    rz = np.stack((cc, -sc, zero, sc, cc, zero, zero, zero, one), -1).reshape(a.shape + (3, 3))
    return rx @ ry @ rz


def _as_theta(theta) -> np.ndarray:
    t = np.asarray(theta.detach().cpu().numpy() if hasattr(theta, "detach") else theta, dtype=float)
    if t.shape != (sk.NUM_JOINTS, 3):
        raise ValueError(f"theta must be (16, 3) axis-angle, got {t.shape}")
    return t


def _pose_args(theta, side):
    if isinstance(theta, HandPose):
        return _as_theta(theta.theta_rad), Hand(theta.side)
    return _as_theta(theta), Hand(side)


def theta_to_anatomical_angles(theta, side: Hand | str = Hand.RIGHT) -> np.ndarray:
    """(16, 3) axis-angle → (16, 3) (flex, abd, twist) radians; the root row is 0."""
    t, side = _pose_args(theta, side)
    if side == Hand.LEFT:
        t = t * sk.AXIS_ANGLE_MIRROR  # left θ → the mirror-image right θ
    axes = _axes()
    r_local = rot.axis_angle_to_matrix_np(t)
    r_anat = np.swapaxes(axes, -1, -2) @ r_local @ axes
    angles = _euler_xyz_from_matrix(r_anat)
    angles[0] = 0.0
    return angles


def anatomical_angles_to_theta(angles, side: Hand | str = Hand.RIGHT, root_axis_angle=None) -> np.ndarray:
    """(16, 3) (flex, abd, twist) radians → (16, 3) axis-angle (root row from ``root_axis_angle``,
    default zero, taken as given for this side)."""
    ang = np.asarray(angles, dtype=float)
    if ang.shape != (sk.NUM_JOINTS, 3):
        raise ValueError(f"angles must be (16, 3), got {ang.shape}")
    axes = _axes()
    r_local = axes @ _matrix_from_euler_xyz(ang) @ np.swapaxes(axes, -1, -2)
    theta = rot.matrix_to_axis_angle_np(r_local)
    if Hand(side) == Hand.LEFT:
        theta = theta * sk.AXIS_ANGLE_MIRROR
    theta[0] = 0.0 if root_axis_angle is None else np.asarray(root_axis_angle, dtype=float)
    return theta


def check_pose(theta, side: Hand | str = Hand.RIGHT, tol_rad: float = 1e-6) -> list[JointLimitViolation]:
    """Every (joint, axis) outside its range; empty when the pose is anatomically valid.
    ``theta`` may also be a ``HandPose`` (its side is used)."""
    t, side = _pose_args(theta, side)
    angles = theta_to_anatomical_angles(t, side)
    out = []
    for j in range(1, sk.NUM_JOINTS):
        for k in range(3):
            lo, hi = LIMITS_RAD[j, k]
            v = angles[j, k]
            if v < lo - tol_rad or v > hi + tol_rad:
                out.append(JointLimitViolation(j, sk.JOINT_NAMES[j], AXIS_NAMES[k], float(v), float(lo), float(hi)))
    return out


def clamp_pose(theta, side: Hand | str = Hand.RIGHT) -> np.ndarray:
    """The nearest pose (per anatomical angle) inside the limits. Joints already inside
    are returned bit-for-bit; the root is never changed."""
    t, side = _pose_args(theta, side)
    angles = theta_to_anatomical_angles(t, side)
    clamped = np.clip(angles, LIMITS_RAD[..., 0], LIMITS_RAD[..., 1])
    changed = np.any(clamped != angles, axis=1)
    changed[0] = False
    out = t.copy()
    if changed.any():
        rebuilt = anatomical_angles_to_theta(clamped, side)
        out[changed] = rebuilt[changed]
    return out


def validate_pose(theta, side: Hand | str = Hand.RIGHT, mode: str = "refuse") -> np.ndarray:
    """``mode="refuse"``: return θ unchanged if valid, else raise ``JointLimitError`` naming
    the joints, axes and ranges. ``mode="clamp"``: return ``clamp_pose(θ)``."""
    t, side = _pose_args(theta, side)
    if mode == "clamp":
        return clamp_pose(t, side)
    if mode != "refuse":
        raise ValueError(f"mode must be 'refuse' or 'clamp', got {mode!r}")
    violations = check_pose(t, side)
    if violations:
        raise JointLimitError(violations)
    return t
