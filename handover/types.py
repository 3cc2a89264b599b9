"""Value types that cross stage boundaries.

Frozen dataclasses with units in field names or docstrings. Inside cores poses are
4x4 homogeneous numpy arrays named Drake's way (``X_OG``: the gripper G in the object
frame O); at LeafSystem boundaries they become ``RigidTransform``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class Hand(str, enum.Enum):
    """Which of the receiver's hands."""

    LEFT = "left"
    RIGHT = "right"


class FingerMounting(str, enum.Enum):
    """How the 2FG7's fingers are mounted on their carriages.

    OnRobot 2FG7 datasheet: with the fingertips facing outward the external grip
    covers about 35-73 mm, facing inward about 1-39 mm. Both share the 38 mm stroke.
    """

    OUTWARD = "outward"
    INWARD = "inward"


@dataclass(frozen=True)
class ObjectPointCloud:
    """Points sampled on an object's surface, in the object's canonical frame O.

    ``labels[i]`` is the index of the part that point ``i`` lies on (into
    ``part_names``); ``usage_mask[i]`` is True where that part is the human-usage
    region, i.e. where the receiver should hold the object.
    """

    object_id: str
    points_O_m: np.ndarray  # (N, 3)
    normals_O: np.ndarray  # (N, 3), unit, pointing out of the object
    labels: np.ndarray  # (N,) int
    part_names: tuple[str, ...]
    usage_mask: np.ndarray  # (N,) bool

    def __post_init__(self):
        n = len(self.points_O_m)
        for name in ("normals_O", "labels", "usage_mask"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"ObjectPointCloud.{name} has {len(getattr(self, name))} rows, points have {n}")


@dataclass(frozen=True)
class GraspCandidate:
    """A 2FG7 grasp on an object.

    ``X_OG``: the gripper's tool-centre point G in the object frame O (4x4). G's z axis
    is the approach direction (out of the flange, towards the object), G's x axis is
    the closing direction (finger to finger). ``width_m`` is the distance between the
    two contacts across the object; ``quality`` grows with how well the contacts sit
    inside their friction cones (1 = both normals along the closing axis).
    """

    X_OG: np.ndarray
    width_m: float
    quality: float
    contact_points_O_m: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))  # +x pad, -x pad
    contact_support: int = 0  # sampled surface points under the less-loaded pad
    contact_patch_radius_m: float = 0.0  # RMS radius of the smaller pad contact patch


class ReceivingGraspType(str, enum.Enum):
    """How the receiver's hand is shaped, by grasp stability (Cutkosky & Howe 1990)."""

    OPEN_PALM = "open_palm"
    PRECISION = "precision"
    POWER = "power"


@dataclass(frozen=True)
class HandPose:
    """MANO-compatible hand parameters of one hand.

    ``theta_rad`` (16, 3) axis-angle: the root's global orientation first, then three
    joints per finger, proximal to distal, in MANO's finger order: index, middle, pinky,
    ring, thumb. ``translation_m`` (3,) is added to every posed vertex and joint, as in
    MANO (the root rotates about the root joint of the shaped template). ``beta`` (10,)
    shape coefficients.
    """

    side: Hand
    theta_rad: np.ndarray
    translation_m: np.ndarray
    beta: np.ndarray = field(default_factory=lambda: np.zeros(10))

    def __post_init__(self):
        if np.shape(self.theta_rad) != (16, 3):
            raise ValueError(f"HandPose.theta_rad must be (16, 3) axis-angle, got {np.shape(self.theta_rad)}")
        if np.shape(self.translation_m) != (3,):
            raise ValueError(f"HandPose.translation_m must be (3,), got {np.shape(self.translation_m)}")
        if np.shape(self.beta) != (10,):
            raise ValueError(f"HandPose.beta must be (10,), got {np.shape(self.beta)}")


@dataclass(frozen=True)
class HandFrame:
    """The paper's hand frame: centre c (mean of the hand's vertices), direction d (wrist
    to the tip of the middle finger), palm normal p (out of the palm), and
    R = [d, p x d, p] after making p orthogonal to d. ``degenerate`` is True when d and p
    were (nearly) parallel, in which case R is a best effort and ``note`` says so."""

    center_m: np.ndarray
    direction: np.ndarray
    palm_normal: np.ndarray
    R: np.ndarray
    degenerate: bool = False
    note: str = ""

    def as_matrix(self) -> np.ndarray:
        X = np.eye(4)
        X[:3, :3] = self.R
        X[:3, 3] = self.center_m
        return X


@dataclass(frozen=True)
class HandObservation:
    """What hand perception reports from one RGB-D frame (world frame)."""

    found: bool
    side: Hand | None = None
    frame: HandFrame | None = None
    keypoints_W_m: np.ndarray | None = None  # (21, 3)
    pose: HandPose | None = None
    fit_rmse_m: float = float("nan")
    fit_quality: float = 0.0  # 0..1, share of observed points within 1 cm of the fitted hand
    num_points: int = 0
    reason: str = ""


@dataclass(frozen=True)
class ImaginedHand:
    """The receiving hand as imagined around the object, in the object's frame O."""

    side: Hand
    pose_O: HandPose  # hand-model parameters expressed in O
    vertices_O_m: np.ndarray  # (V, 3)
    keypoints_O_m: np.ndarray  # (21, 3)
    frame_O: HandFrame  # c1, d1, p1 of the paper's matching
    source: str = "prior"  # "prior" (receiving-pose prior) or "diffusion"


@dataclass(frozen=True)
class GraspObjectiveTerms:
    """The paper's selection objective for one grasp: f = cos(v_g, v_h) - w |p_g - p_h| / L.

    ``cos_approach_hand`` is the cosine between the gripper's approach v_g and the hand's
    direction v_h (wrist to middle fingertip), towards -1 is better; ``centre_distance_m``
    is |p_g - p_h| between the grasp centre and the hand centre; L the object's size."""

    cos_approach_hand: float
    centre_distance_m: float
    objective: float
    clearance_to_hand_m: float


@dataclass(frozen=True)
class GraspSelection:
    """The selected grasp for a handover, or why there is none."""

    feasible: bool
    grasp: GraspCandidate | None = None
    terms: GraspObjectiveTerms | None = None
    num_candidates: int = 0
    reason: str = ""  # when infeasible: what ruled every candidate out (width, clearance, reach)
    rejected: dict = field(default_factory=dict)
    q_handover_rad: np.ndarray | None = None  # UR5e joints at the handover pose, when checked
    q_pick_rad: np.ndarray | None = None  # UR5e joints at the table pick, when checked
    timings_s: dict = field(default_factory=dict)


@dataclass(frozen=True)
class HandoverPlacement:
    """Where the matched handover configuration puts things in the world W.

    ``H`` carries the imagined hand frame onto the real one (4x4); the gripper's TCP pose
    at the handover is X_WG = H X_OG, the object's pose X_WO = H (O is the imagery frame)."""

    H: np.ndarray
    X_WG: np.ndarray
    X_WO: np.ndarray
