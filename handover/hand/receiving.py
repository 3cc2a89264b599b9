"""Receiving hands: how a person holds a hand out to take an object from the robot.

Grasp types by stability (Cutkosky & Howe 1990, as in the paper's Fig. 8) are finger-pose
presets; the wrist has the paper's three DOF with its ranges (Bajaj, Spiers & Dollar 2015,
unaffected wrist): pronation/supination 76°/85°, flexion/extension 75°/75°, radial/ulnar
deviation 20°/45°.

Wrist angles ``(pronation_supination, flexion_extension, radial_ulnar)`` in radians:
* pronation_supination > 0 is supination (palm turning up), < 0 pronation, 0 the neutral
  "thumb up" forearm;
* flexion_extension > 0 bends the palm side towards the forearm (flexion), < 0 extension;
* radial_ulnar > 0 is radial deviation (towards the thumb), < 0 ulnar.

Forearm frame F (origin at the wrist joint, i.e. HandPose.translation_m): x_F along the
forearm towards the hand; at zero wrist angles the hand's rest axes coincide with F's
(so z_F is where the palm faces in the neutral, thumb-up forearm and the thumb lies on −y_F
for the right hand, +y_F for the left). Hand in world: R_WH = R_WF · R_FH(angles),
R_FH = Rx(ps) · Ry(−fe) · Rz(−rd) for the right hand and its mirror image
M R_FH M (M = diag(1, −1, 1)) for the left, so equal angles mean mirror-image motions.

World (the robot's): the UR5e base at the origin on the table top (z = 0), the robot works
along +x; the receiver stands across the table at x ≈ 1.1–1.3 m facing −x. Facing −x, the
person's right is world +y and their left world −y, so a right hand is offered mostly at
y > 0 and a left hand at y < 0 (either may cross the midline a little).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover.hand import limits as hand_limits
from handover.hand import rotations as rot
from handover.hand.frame import compute_hand_frame
from handover.hand.model import get_hand_model
from handover.hand.skeleton import MIRROR_Y, NUM_BETAS, NUM_JOINTS
from handover.types import Hand, HandFrame, HandPose, ReceivingGraspType

WRIST_ANGLE_NAMES: tuple[str, str, str] = ("pronation_supination", "flexion_extension", "radial_ulnar")
# (lower, upper) in degrees, sign convention of the module docstring (paper, Sec. IV).
WRIST_RANGES_DEG: dict[str, tuple[float, float]] = {
    "pronation_supination": (-76.0, 85.0),
    "flexion_extension": (-75.0, 75.0),
    "radial_ulnar": (-45.0, 20.0),
}
WRIST_RANGES_RAD = np.radians(np.array([WRIST_RANGES_DEG[n] for n in WRIST_ANGLE_NAMES]))

# Where a receiver holds the hand out (hand centre c, world, metres) and how far the
# robot can serve it: UR5e reach 0.85 m minus the gripper and a margin.
HAND_REGION_X_M = (0.50, 0.75)
HAND_REGION_Y_M = (-0.30, 0.30)
HAND_REGION_Z_M = (0.12, 0.40)
MAX_REACH_M = 0.75
# A hand offered with the same side's arm rarely crosses the body midline by much.
_SIDE_Y_M = {Hand.RIGHT: (-0.10, 0.30), Hand.LEFT: (-0.30, 0.10)}
MIN_CLEARANCE_ABOVE_TABLE_M = 0.01
# Elbow to wrist ≈ 26 cm for an average adult (Pheasant & Haslegrave, Bodyspace).
FOREARM_LENGTH_M = 0.26

# Finger presets as anatomical angles (flex, abd, twist) in degrees per joint (see
# ``limits`` for the axes); joints not listed are 0. Digit order: MCP/CMC, PIP/MCP, DIP/IP.
_PRESETS_DEG: dict[ReceivingGraspType, dict[str, tuple[tuple[float, float, float], ...]]] = {
    # Flat hand, fingers slightly spread, thumb abducted: an object is laid on the palm.
    ReceivingGraspType.OPEN_PALM: {
        "index": ((5, 8, 0), (5, 0, 0), (3, 0, 0)),
        "middle": ((5, 0, 0), (5, 0, 0), (3, 0, 0)),
        "ring": ((5, -5, 0), (5, 0, 0), (3, 0, 0)),
        "pinky": ((5, -10, 0), (5, 0, 0), (3, 0, 0)),
        "thumb": ((-10, 5, 0), (5, 0, 0), (5, 0, 0)),
    },
    # Pinch ready: thumb opposed to index and middle with a few cm between the pads,
    # ring and little finger further curled out of the way.
    ReceivingGraspType.PRECISION: {
        "index": ((35, 3, 0), (40, 0, 0), (20, 0, 0)),
        "middle": ((35, -2, 0), (45, 0, 0), (20, 0, 0)),
        "ring": ((50, -5, 0), (60, 0, 0), (30, 0, 0)),
        "pinky": ((55, -8, 0), (65, 0, 0), (30, 0, 0)),
        "thumb": ((0, -10, 5), (30, 0, 0), (40, 0, 0)),
    },
    # Curled as around a 3–4 cm handle, thumb wrapped over the fingers' side.
    ReceivingGraspType.POWER: {
        "index": ((55, 3, 0), (75, 0, 0), (40, 0, 0)),
        "middle": ((60, 0, 0), (80, 0, 0), (40, 0, 0)),
        "ring": ((65, -3, 0), (80, 0, 0), (40, 0, 0)),
        "pinky": ((70, -6, 0), (80, 0, 0), (40, 0, 0)),
        "thumb": ((-10, 0, 5), (45, 0, 0), (70, 0, 0)),
    },
}
_DIGIT_FIRST_JOINT = {"index": 1, "middle": 4, "pinky": 7, "ring": 10, "thumb": 13}

# Wrist angles (degrees) a person uses to offer each grasp type, within the paper's ranges:
# palm up needs most of the supination range; pinch and power are offered nearer the
# neutral, thumb-up forearm, palm facing sideways / towards the robot.
_WRIST_SAMPLING_DEG: dict[ReceivingGraspType, tuple[tuple[float, float], ...]] = {
    ReceivingGraspType.OPEN_PALM: ((65.0, 85.0), (-20.0, 10.0), (-15.0, 10.0)),
    ReceivingGraspType.PRECISION: ((0.0, 50.0), (-25.0, 15.0), (-15.0, 10.0)),
    ReceivingGraspType.POWER: ((-10.0, 40.0), (-25.0, 15.0), (-20.0, 10.0)),
}
# Forearm attitude around "pointing at the robot, thumb up": yaw between straight ahead
# and the line to the robot base, pitch (hand up +), and roll the shoulder adds about
# the forearm.
_FOREARM_AIM_SHARE = 0.5
_FOREARM_YAW_NOISE_DEG = 10.0
_FOREARM_PITCH_DEG = (-10.0, 20.0)
_FOREARM_ROLL_DEG = (-10.0, 10.0)
_FINGER_JITTER_DEG = 4.0


@dataclass(frozen=True)
class ReceivingHand:
    """A receiver's hand held out in the world frame W (robot base at the origin)."""

    side: Hand
    grasp_type: ReceivingGraspType
    wrist_angles_rad: np.ndarray  # (3,) pronation_supination, flexion_extension, radial_ulnar
    X_WF: np.ndarray  # (4, 4) forearm frame at the wrist joint
    pose: HandPose  # world-frame hand parameters
    frame: HandFrame
    keypoints_W_m: np.ndarray  # (21, 3)
    vertices_W_m: np.ndarray  # (V, 3)
    forearm_axis_W: np.ndarray  # (3,) unit, from the wrist towards the elbow
    elbow_W_m: np.ndarray  # (3,)
    forearm_length_m: float = FOREARM_LENGTH_M


def finger_preset(grasp_type: ReceivingGraspType | str, side: Hand | str = Hand.RIGHT) -> np.ndarray:
    """(16, 3) axis-angle finger pose of a grasp type (root row zero), for ``side``."""
    angles = np.zeros((NUM_JOINTS, 3))
    for digit, joints in _PRESETS_DEG[ReceivingGraspType(grasp_type)].items():
        first = _DIGIT_FIRST_JOINT[digit]
        angles[first : first + 3] = np.radians(np.array(joints, dtype=float))
    return hand_limits.anatomical_angles_to_theta(angles, side)


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrist_rotation(side: Hand | str, wrist_angles_rad) -> np.ndarray:
    """R_FH: the hand's rest axes in the forearm frame for the given wrist angles."""
    ps, fe, rd = np.asarray(wrist_angles_rad, dtype=float)
    r = _rx(ps) @ _ry(-fe) @ _rz(-rd)
    return MIRROR_Y @ r @ MIRROR_Y if Hand(side) == Hand.LEFT else r


def check_wrist_angles(wrist_angles_rad) -> list[str]:
    """Names and values of wrist angles outside the paper's ranges (empty if fine)."""
    a = np.asarray(wrist_angles_rad, dtype=float)
    out = []
    for k, name in enumerate(WRIST_ANGLE_NAMES):
        lo, hi = WRIST_RANGES_RAD[k]
        if not lo - 1e-9 <= a[k] <= hi + 1e-9:
            out.append(f"{name} {math.degrees(a[k]):.1f} deg not in [{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] deg")
    return out


def neutral_forearm_rotation(side: Hand | str, yaw_rad: float = 0.0, pitch_rad: float = 0.0, roll_rad: float = 0.0):
    """R_WF of a forearm pointing at the robot (−x, turned by yaw about +z, hand raised by
    pitch) in the thumb-up neutral, plus a roll about the forearm's own axis."""
    if Hand(side) == Hand.RIGHT:
        # x_F = −x_W, y_F = −z_W (thumb, on −y_H, points up), z_F = −y_W
        r0 = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]])
    else:
        r0 = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    return _rz(yaw_rad) @ _ry(pitch_rad) @ r0 @ _rx(roll_rad)


def receiving_hand_pose(
    side: Hand | str,
    grasp_type: ReceivingGraspType | str,
    wrist_angles_rad,
    X_WF,
    beta=None,
    finger_theta=None,
    check: bool = True,
) -> HandPose:
    """World-frame HandPose of a hand on a forearm at X_WF (origin = wrist joint).

    ``finger_theta`` (16, 3) overrides the grasp type's preset (its root row is ignored).
    With ``check``, wrist angles outside the paper's ranges or finger joints outside the
    anatomical limits raise ``ValueError`` / ``JointLimitError``."""
    side = Hand(side)
    X = np.asarray(X_WF, dtype=float)
    if check:
        bad = check_wrist_angles(wrist_angles_rad)
        if bad:
            raise ValueError("wrist angles outside the paper's ranges: " + "; ".join(bad))
    theta = finger_preset(grasp_type, side) if finger_theta is None else np.array(finger_theta, dtype=float)
    R_WH = X[:3, :3] @ wrist_rotation(side, wrist_angles_rad)
    theta[0] = rot.matrix_to_axis_angle_np(R_WH)
    if check:
        hand_limits.validate_pose(theta, side, mode="refuse")
    return HandPose(
        side=side,
        theta_rad=theta,
        translation_m=X[:3, 3].copy(),
        beta=np.zeros(NUM_BETAS) if beta is None else np.asarray(beta, dtype=float).copy(),
    )


def sample_receiving_hand(
    rng: np.random.Generator | int | None,
    side: Hand | str | None = None,
    grasp_type: ReceivingGraspType | str | None = None,
    beta=None,
    jitter_fingers: bool = True,
    max_attempts: int = 200,
) -> ReceivingHand:
    """A plausible receiving hand in front of the robot, reproducible from ``rng``.

    Side and grasp type are drawn uniformly unless given; β from N(0, 1) clipped to ±2
    unless given. The hand centre c lies in x ∈ [0.50, 0.75], y ∈ [−0.30, 0.30] (the
    offering side's part of it), z ∈ [0.12, 0.40] m, within 0.75 m of the robot base, with
    every vertex at least 1 cm above the table; the forearm points towards the robot
    (half-way between straight ahead, −x, and the robot base, ±10°)."""
    rng = np.random.default_rng(rng)
    side = Hand(side) if side is not None else (Hand.LEFT, Hand.RIGHT)[int(rng.integers(2))]
    if grasp_type is None:
        grasp_type = tuple(ReceivingGraspType)[int(rng.integers(3))]
    grasp_type = ReceivingGraspType(grasp_type)
    beta = np.clip(rng.standard_normal(NUM_BETAS), -2.0, 2.0) if beta is None else np.asarray(beta, dtype=float)
    model = get_hand_model(side)
    y_lo, y_hi = _SIDE_Y_M[side]

    for _ in range(max_attempts):
        center = np.array([rng.uniform(*HAND_REGION_X_M), rng.uniform(y_lo, y_hi), rng.uniform(*HAND_REGION_Z_M)])
        if np.linalg.norm(center) > MAX_REACH_M:
            continue
        wrist = np.radians([rng.uniform(*r) for r in _WRIST_SAMPLING_DEG[grasp_type]])
        # Half-way between straight ahead (−x, how the arm naturally extends) and aiming
        # at the robot base, plus noise.
        aim = math.atan2(center[1], center[0])
        yaw = _FOREARM_AIM_SHARE * aim + math.radians(rng.uniform(-1.0, 1.0) * _FOREARM_YAW_NOISE_DEG)
        pitch = math.radians(rng.uniform(*_FOREARM_PITCH_DEG))
        roll = math.radians(rng.uniform(*_FOREARM_ROLL_DEG))
        fingers = finger_preset(grasp_type, side)
        if jitter_fingers:
            angles = hand_limits.theta_to_anatomical_angles(fingers, side)
            angles[1:] += np.radians(rng.uniform(-1.0, 1.0, (NUM_JOINTS - 1, 3)) * _FINGER_JITTER_DEG * [1.0, 0.5, 0.25])
            fingers = hand_limits.clamp_pose(hand_limits.anatomical_angles_to_theta(angles, side), side)
        X_WF = np.eye(4)
        X_WF[:3, :3] = neutral_forearm_rotation(side, yaw, pitch, roll)
        pose0 = receiving_hand_pose(side, grasp_type, wrist, X_WF, beta=beta, finger_theta=fingers)
        vertices0, _ = model.pose_hand(pose0)
        X_WF[:3, 3] = center - vertices0.mean(axis=0)  # t shifts every vertex, so c moves by t
        vertices = vertices0 + X_WF[:3, 3]
        if vertices[:, 2].min() < MIN_CLEARANCE_ABOVE_TABLE_M:
            continue
        pose = HandPose(side=side, theta_rad=pose0.theta_rad, translation_m=X_WF[:3, 3].copy(), beta=pose0.beta)
        vertices, keypoints = model.pose_hand(pose)
        forearm_axis = -X_WF[:3, 0]
        return ReceivingHand(
            side=side,
            grasp_type=grasp_type,
            wrist_angles_rad=wrist,
            X_WF=X_WF,
            pose=pose,
            frame=compute_hand_frame(vertices, keypoints, side),
            keypoints_W_m=keypoints,
            vertices_W_m=vertices,
            forearm_axis_W=forearm_axis,
            elbow_W_m=X_WF[:3, 3] + FOREARM_LENGTH_M * forearm_axis,
        )
    raise RuntimeError(f"no receiving hand placement found in {max_attempts} attempts")


def nearest_receiving_type(theta, side: Hand | str) -> ReceivingGraspType:
    """The receiving type whose finger preset is nearest to a hand pose's fingers (in
    anatomical angles, root excluded): how a perceived hand is being held out."""
    angles = hand_limits.theta_to_anatomical_angles(np.asarray(theta, dtype=float), side)[1:]
    best, best_d = None, math.inf
    for gt in ReceivingGraspType:
        ref = hand_limits.theta_to_anatomical_angles(finger_preset(gt, side), side)[1:]
        d = float(np.sum((angles - ref) ** 2))
        if d < best_d:
            best, best_d = gt, d
    return best
