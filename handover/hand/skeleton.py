"""The template skeleton of the project's open hand model, from published anthropometry.

Rest-pose frame (RIGHT hand, the frame MANO would call the template's)
----------------------------------------------------------------------
* origin: the wrist joint (root, joint 0), placed on the distal wrist crease, midway
  across the wrist; it stays at the origin for every β (all shape effects are anchored
  there), so ``HandPose.translation_m`` is exactly the wrist's position.
* +x: along the middle finger, wrist → fingertips (the flat, MANO-like rest pose); the
  middle finger's ray lies on the x axis (y = z = 0).
* +z: the palm normal, out of the palm (palmar side +z, back of the hand −z).
* +y = z × x: towards the little finger; the thumb is on the −y side.
With these axes the paper's hand frame R = [d, p×d, p] of the rest hand is the identity.

The LEFT hand is the exact mirror through the x–z plane (the plane containing the finger
direction and the palm normal): positions get y → −y, and an axis-angle ω maps to
(−ωx, ωy, −ωz), because for the reflection M = diag(1, −1, 1),
M R(ω) M = R(det(M)·Mω) = R(−Mω). Its rest frame is therefore also the identity (thumb on +y).

Joints, in MANO's order and kinematic tree (smplx / MANO ``kintree_table``)::

    0 wrist
    1 index MCP   2 index PIP   3 index DIP
    4 middle MCP  5 middle PIP  6 middle DIP
    7 pinky MCP   8 pinky PIP   9 pinky DIP
    10 ring MCP   11 ring PIP   12 ring DIP
    13 thumb CMC  14 thumb MCP  15 thumb IP

Numbers (all at β = 0, an average adult; rounded)
-------------------------------------------------
* Hand length (distal wrist crease → tip of the middle finger) 185 mm and hand breadth
  across the metacarpal heads 85 mm: between the adult male and female means of ANSUR II
  (Gordon et al. 2014: 193/178 mm, 90/80 mm) and Pheasant & Haslegrave, *Bodyspace*
  (3rd ed. 2006, British adults: 190/175 mm, 87/76 mm). One standard deviation of hand
  length is ≈ 9–10 mm ≈ 5 %, which is what β0 = ±1 means.
* Phalanx lengths (joint centre to joint centre) follow bone lengths reported in
  phalanx-proportion studies (Buryanov & Kotiuk 2010, Int. J. Morphol. 28(3):755–758;
  Alexander & Viktor 2010, "Proportions of hand segments", Int. J. Morphol. 28(3)):
  proximal : middle : distal ≈ 0.49 : 0.31 : 0.20 for the middle finger; the distal
  segment here also carries ≈ 3.5 mm of fingertip pulp beyond the bone.
* Segment half-widths from finger breadths at the joints (≈ 20 mm at the PIP of the
  middle finger, ≈ 16–17 mm at the little finger's, Pheasant & Haslegrave); the
  dorso-volar half-thickness is 90 % of the half-width.
* Thumb: metacarpal ≈ 46 mm, proximal ≈ 32 mm, distal ≈ 24 mm + pulp; the CMC joint sits
  ≈ 22 mm distal of the wrist crease and ≈ 14 mm radial of the hand's axis, its ray 32° off the
  middle finger's axis and 12° out of the palm plane, as in a relaxed flat hand.
The MCP heads form the usual arch: the middle finger's is the most distal, the ring's
≈ 4 mm and the little finger's ≈ 11 mm more proximal.

Shape space β ∈ R¹⁰ (linear, anchored at the wrist; ±1 ≈ ±1 population std)
--------------------------------------------------------------------------
====  ==========================================================================
β0    overall scale, ±5 % on every length (hand length ±9 mm)
β1    palm breadth, ±5.3 % across (±4.5 mm, ANSUR II std ≈ 4–5 mm); fingers keep
      their widths and move apart
β2    finger length relative to the palm: fingers ±4 %, palm shortened to keep the
      hand length fixed
β3    thumb length, ±5 %
β4    finger thickness, ±6 % on finger and thumb radii
β5    palm thickness, ±6 % on the palm's dorso-volar size
β6    rest spread of the fingers, ±2° of fan per unit
β7    fingertip taper, ±5 % on the distal radii
β8    thumb base position, ±4 mm along the hand (CMC more distal for +)
β9    little-finger length, ±4 %
====  ==========================================================================
The basis is linear by construction: the model takes the central difference of the
parametric template (``mesh.build_template``) at ±1 step of each parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

NUM_JOINTS = 16
NUM_BETAS = 10

JOINT_NAMES: tuple[str, ...] = (
    "wrist",
    "index_mcp", "index_pip", "index_dip",
    "middle_mcp", "middle_pip", "middle_dip",
    "pinky_mcp", "pinky_pip", "pinky_dip",
    "ring_mcp", "ring_pip", "ring_dip",
    "thumb_cmc", "thumb_mcp", "thumb_ip",
)  # fmt: skip

# MANO's kintree_table[0]: the wrist is the parent of each digit's first joint.
PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)

# Digits in MANO's joint order (joints 1-3, 4-6, 7-9, 10-12, 13-15).
DIGIT_NAMES: tuple[str, ...] = ("index", "middle", "pinky", "ring", "thumb")
DIGIT_JOINTS: dict[str, tuple[int, int, int]] = {
    "index": (1, 2, 3),
    "middle": (4, 5, 6),
    "pinky": (7, 8, 9),
    "ring": (10, 11, 12),
    "thumb": (13, 14, 15),
}
# Fingertips in the order smplx's MANO layer appends them to the 16 joints.
TIP_ORDER: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky")

SHAPE_NAMES: tuple[str, ...] = (
    "scale",
    "palm_breadth",
    "finger_length",
    "thumb_length",
    "finger_thickness",
    "palm_thickness",
    "finger_spread",
    "tip_taper",
    "thumb_position",
    "pinky_length",
)

MIRROR_Y = np.diag([1.0, -1.0, 1.0])  # the reflection that turns a right hand into a left one
AXIS_ANGLE_MIRROR = np.array([-1.0, 1.0, -1.0])  # ω_left = ω_right * AXIS_ANGLE_MIRROR

MM = 1e-3

# Segment lengths (joint centre to next joint centre; the last one to the fingertip
# pulp), metres; bone lengths after Buryanov & Kotiuk 2010 / Alexander & Viktor 2010,
# + 3.5 mm pulp on the distal segment.
SEGMENT_LENGTHS_M: dict[str, tuple[float, float, float]] = {
    "index": (39.8 * MM, 22.4 * MM, 19.3 * MM),
    "middle": (44.6 * MM, 28.2 * MM, 22.4 * MM),
    "pinky": (32.7 * MM, 18.1 * MM, 19.4 * MM),
    "ring": (41.3 * MM, 26.7 * MM, 20.9 * MM),
    "thumb": (46.0 * MM, 32.0 * MM, 27.5 * MM),
}
# Half-widths at the first joint, second joint, third joint, and near the tip.
SEGMENT_RADII_M: dict[str, tuple[float, float, float, float]] = {
    "index": (10.0 * MM, 9.5 * MM, 8.3 * MM, 7.5 * MM),
    "middle": (10.2 * MM, 9.7 * MM, 8.5 * MM, 7.6 * MM),
    "pinky": (8.6 * MM, 8.0 * MM, 7.2 * MM, 6.6 * MM),
    "ring": (9.6 * MM, 9.0 * MM, 8.0 * MM, 7.2 * MM),
    "thumb": (12.0 * MM, 11.0 * MM, 10.0 * MM, 9.0 * MM),
}
# MCP heads: lateral position (y, + towards the little finger) and how far proximal of
# the middle finger's MCP each lies (the metacarpal arch).
# The middle finger's ray (3rd metacarpal, in line with the capitate and the wrist's centre)
# is the hand's long axis, so it lies on y = 0 and the palm's midline is ≈ 9.5 mm ulnar of it.
MCP_Y_M: dict[str, float] = {"index": -20.0 * MM, "middle": 0.0, "ring": 20.0 * MM, "pinky": 39.0 * MM}
PALM_CENTER_Y_M = 9.5 * MM
MCP_SETBACK_M: dict[str, float] = {"index": 3.0 * MM, "middle": 0.0, "ring": 4.0 * MM, "pinky": 11.0 * MM}
# Rest fan of the fingers about +z (degrees, + towards the little finger).
FAN_DEG: dict[str, float] = {"index": -3.0, "middle": 0.0, "ring": 3.0, "pinky": 7.0}
FAN_PER_SPREAD_DEG: dict[str, float] = {"index": -1.0, "middle": 0.0, "ring": 1.0, "pinky": 2.0}

HAND_LENGTH_M = 185.0 * MM
HAND_BREADTH_M = 85.0 * MM
THUMB_CMC_M = np.array([22.0 * MM, -14.0 * MM, 3.0 * MM])
THUMB_RAY_DEG = 32.0  # in the palm plane, away from +x towards −y (radial)
THUMB_ELEVATION_DEG = 12.0  # out of the palm plane, towards +z (palmar)
THUMB_PAD_TILT_DEG = 45.0  # the thumb pulp faces this far from the palm normal towards the fingers
FINGER_THICKNESS_RATIO = 0.9  # dorso-volar half-thickness / half-width


@dataclass(frozen=True)
class ShapeParams:
    """The physical parameters behind β (see the module docstring). Multiplicative ones are
    factors around 1; the others are offsets around 0."""

    scale: float = 1.0
    palm_breadth: float = 1.0
    finger_length: float = 1.0
    thumb_length: float = 1.0
    finger_thickness: float = 1.0
    palm_thickness: float = 1.0
    finger_spread_deg: float = 0.0
    tip_taper: float = 1.0
    thumb_position_m: float = 0.0
    pinky_length: float = 1.0


# One unit of β_i moves ShapeParams.<field> by this much (≈ one population std).
BETA_STEPS: tuple[tuple[str, float], ...] = (
    ("scale", 0.05),
    ("palm_breadth", 0.053),
    ("finger_length", 0.04),
    ("thumb_length", 0.05),
    ("finger_thickness", 0.06),
    ("palm_thickness", 0.06),
    ("finger_spread_deg", 2.0),
    ("tip_taper", 0.05),
    ("thumb_position_m", 4.0 * MM),
    ("pinky_length", 0.04),
)


def shape_params_step(index: int, amount: float) -> ShapeParams:
    """ShapeParams with β_index = amount and all other β zero."""
    name, step = BETA_STEPS[index]
    return replace(ShapeParams(), **{name: getattr(ShapeParams(), name) + amount * step})


@dataclass(frozen=True)
class Digit:
    """One finger or the thumb of the shaped, unscaled-by-β0 template (right hand)."""

    name: str
    joint_ids: tuple[int, int, int]
    base_m: np.ndarray  # (3,) first joint (MCP or CMC)
    axis: np.ndarray  # (3,) unit, along the digit at rest
    pad_normal: np.ndarray  # (3,) unit, ⟂ axis: the direction the pulp faces (+z for fingers)
    joint_s_m: tuple[float, float, float]  # distance of each joint from base along axis (0, ...)
    tip_s_m: float  # distance of the fingertip from base
    radii_m: tuple[float, float, float, float]


@dataclass(frozen=True)
class Skeleton:
    joints_m: np.ndarray  # (16, 3)
    tips_m: np.ndarray  # (5, 3) in TIP_ORDER
    digits: dict[str, Digit]
    palm_half_breadth_m: float
    palm_center_y_m: float  # the palm's midline at the knuckles (the wrist's is y = 0)
    palm_distal_x_m: dict[str, float]  # x of each finger's MCP (the palm's distal edge follows it)
    palm_thickness_scale: float
    scale: float


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def thumb_axes(ray_deg: float = THUMB_RAY_DEG, elevation_deg: float = THUMB_ELEVATION_DEG):
    """The thumb's rest axis and the direction its pulp faces (both unit, right hand)."""
    a, e = math.radians(ray_deg), math.radians(elevation_deg)
    axis = np.array([math.cos(e) * math.cos(a), -math.cos(e) * math.sin(a), math.sin(e)])
    towards_fingers = _unit(np.cross([0.0, 0.0, 1.0], axis))  # in-plane, ⟂ axis, towards +y
    palmar = _unit(np.array([0.0, 0.0, 1.0]) - axis[2] * axis)
    towards_fingers = _unit(towards_fingers - towards_fingers.dot(palmar) * palmar)
    tilt = math.radians(THUMB_PAD_TILT_DEG)
    pad = _unit(math.cos(tilt) * palmar + math.sin(tilt) * towards_fingers)
    return axis, pad


def build_skeleton(params: ShapeParams = ShapeParams()) -> Skeleton:
    """Joint centres and digit geometry of the right hand for the given shape parameters."""
    p = params
    s = p.scale
    middle_total = sum(SEGMENT_LENGTHS_M["middle"])
    # β2 lengthens the fingers and shortens the palm by the same amount, so the hand
    # length (wrist crease to middle tip) stays fixed.
    palm_length = HAND_LENGTH_M - middle_total * p.finger_length
    breadth_factor = p.palm_breadth
    joints = np.zeros((NUM_JOINTS, 3))
    digits: dict[str, Digit] = {}
    distal_x: dict[str, float] = {}
    for name in ("index", "middle", "pinky", "ring"):
        lengths = np.array(SEGMENT_LENGTHS_M[name]) * p.finger_length
        if name == "pinky":
            lengths = lengths * p.pinky_length
        fan = math.radians(FAN_DEG[name] + FAN_PER_SPREAD_DEG[name] * p.finger_spread_deg)
        axis = np.array([math.cos(fan), math.sin(fan), 0.0])
        base = np.array([palm_length - MCP_SETBACK_M[name], MCP_Y_M[name] * breadth_factor, 0.0])
        radii = np.array(SEGMENT_RADII_M[name]) * p.finger_thickness
        radii[2:] *= p.tip_taper
        digits[name] = _make_digit(name, base, axis, np.array([0.0, 0.0, 1.0]), lengths, radii)
        distal_x[name] = base[0]
    t_axis, t_pad = thumb_axes()
    t_base = THUMB_CMC_M * np.array([1.0, breadth_factor, 1.0]) + np.array([p.thumb_position_m, 0.0, 0.0])
    t_lengths = np.array(SEGMENT_LENGTHS_M["thumb"]) * p.thumb_length
    t_radii = np.array(SEGMENT_RADII_M["thumb"]) * p.finger_thickness
    t_radii[2:] *= p.tip_taper
    digits["thumb"] = _make_digit("thumb", t_base, t_axis, t_pad, t_lengths, t_radii)

    # β0 scales everything about the wrist (the origin).
    digits = {k: _scale_digit(d, s) for k, d in digits.items()}
    for d in digits.values():
        for jid, js in zip(d.joint_ids, d.joint_s_m):
            joints[jid] = d.base_m + js * d.axis
    tips = np.stack([digits[n].base_m + digits[n].tip_s_m * digits[n].axis for n in TIP_ORDER])
    return Skeleton(
        joints_m=joints,
        tips_m=tips,
        digits=digits,
        palm_half_breadth_m=0.5 * HAND_BREADTH_M * breadth_factor * s,
        palm_center_y_m=PALM_CENTER_Y_M * breadth_factor * s,
        palm_distal_x_m={k: v * s for k, v in distal_x.items()},
        palm_thickness_scale=p.palm_thickness * s,
        scale=s,
    )


def _make_digit(name, base, axis, pad_normal, lengths, radii) -> Digit:
    cum = np.concatenate(([0.0], np.cumsum(lengths)))
    return Digit(
        name=name,
        joint_ids=DIGIT_JOINTS[name],
        base_m=np.asarray(base, dtype=float),
        axis=_unit(np.asarray(axis, dtype=float)),
        pad_normal=_unit(np.asarray(pad_normal, dtype=float)),
        joint_s_m=(float(cum[0]), float(cum[1]), float(cum[2])),
        tip_s_m=float(cum[3]),
        radii_m=tuple(float(r) for r in radii),
    )


def _scale_digit(d: Digit, s: float) -> Digit:
    return replace(
        d,
        base_m=d.base_m * s,
        joint_s_m=tuple(x * s for x in d.joint_s_m),
        tip_s_m=d.tip_s_m * s,
        radii_m=tuple(r * s for r in d.radii_m),
    )


def anatomical_axes() -> np.ndarray:
    """(16, 3, 3) per-joint anatomical frames of the right rest hand, as columns
    [e_flex, e_abd, e_twist] in the rest frame (root row: identity).

    * e_twist: along the bone that the joint moves (the digit's axis at rest).
    * e_flex = e_twist × pad: a positive rotation about it curls the digit towards the
      side its pulp faces (palm for the fingers; across the palm for the thumb).
      For the fingers e_flex = −y.
    * e_abd = e_twist × e_flex (so [e_flex, e_abd, e_twist] is right-handed): a positive
      rotation about it swings the tip towards +e_flex — radially (towards the thumb, −y)
      for the fingers; for the thumb away from the palm and the fingers (opening the
      first web space).
    """
    sk = build_skeleton()
    axes = np.tile(np.eye(3), (NUM_JOINTS, 1, 1))
    for d in sk.digits.values():
        e_twist = d.axis
        e_flex = _unit(np.cross(e_twist, d.pad_normal))
        e_abd = np.cross(e_twist, e_flex)
        for jid in d.joint_ids:
            axes[jid] = np.stack((e_flex, e_abd, e_twist), axis=1)
    return axes
