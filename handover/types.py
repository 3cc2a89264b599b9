"""Value types that cross stage boundaries.

Frozen dataclasses with units in field names or docstrings. Inside cores poses are
4x4 homogeneous numpy arrays named Drake's way (``X_OG``: the gripper G in the object
frame O); at LeafSystem boundaries they become ``RigidTransform``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np


class SharedValue:
    """A stage's answer is a value: frozen, and never changed once made (a new answer is a
    new object). Drake copies abstract state and output values at every update; a copy of
    a value is the value itself, so the arrays, meshes and trajectories it carries are not
    duplicated on every tick of the simulation."""

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self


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
class HandObservation(SharedValue):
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
    # (3,) unit, from the wrist towards the elbow, as seen; None: not seen (the forearm is
    # then assumed to run back along the hand's direction).
    forearm_axis_W: np.ndarray | None = None
    latency_s: float = 0.0  # the wall time perceiving took (segmentation, the fits)


@dataclass(frozen=True)
class ImaginedHand(SharedValue):
    """The receiving hand as imagined around the object, in the object's frame O."""

    side: Hand
    pose_O: HandPose  # hand-model parameters expressed in O
    vertices_O_m: np.ndarray  # (V, 3)
    keypoints_O_m: np.ndarray  # (21, 3)
    frame_O: HandFrame  # c1, d1, p1 of the paper's matching
    source: str = "prior"  # "prior" (receiving-pose prior) or "diffusion"


@dataclass(frozen=True)
class Imagination(SharedValue):
    """The imagery stage's answer for one task: K imagined receiving hands around the
    object (its frame O), or why there are none.

    ``hands`` are best first (least penetration, then most contact). ``side`` is the hand
    the task text names, or the perceived hand when the text names none (``side_source``
    says which). ``timings_s`` holds ``text``, ``contact``, ``denoise``, ``refine`` and
    ``total`` wall times."""

    ok: bool
    task: str
    side: Hand | None = None
    side_source: str = ""  # "text" | "perceived"
    grasp_type: ReceivingGraspType | None = None
    hands: tuple[ImaginedHand, ...] = ()
    contact_probability: np.ndarray | None = None  # (K, N) per cloud point, per sample
    timings_s: dict = field(default_factory=dict)
    reason: str = ""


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


class Failure(str, enum.Enum):
    """What ended a failed handover, as the stage that failed knows it (``reason`` says it
    in words). The benchmark's first-failed check follows from it, and from whether the
    robot touched the person, without reading the words."""

    NO_HAND_SEEN = "no_hand_seen"
    REQUEST_NOT_A_TASK = "request_not_a_task"
    IMAGINATION_FAILED = "imagination_failed"
    NO_SELECTION_INPUT = "no_selection_input"  # no hand seen, or none imagined, to select a grasp against
    NO_GRASP_HOLDS = "no_grasp_holds"  # no grasp fits, or those that fit would twist or slide out of the grip
    GRASP_NEAR_HAND = "grasp_near_hand"  # no grasp keeps clear of the receiving hand
    GRASP_OUT_OF_REACH = "grasp_out_of_reach"  # no grasp that holds can be reached at the pick and the handover
    NO_TRAJECTORY = "no_trajectory"
    PROTECTIVE_STOP = "protective_stop"  # too much external force on the flange
    OFF_TRAJECTORY = "off_trajectory"  # the arm fell far behind its command: it hit something
    SLIPPED = "slipped"  # the object left the gripper before the hand
    NO_FORCE_READING = "no_force_reading"  # the receiver's grip cannot be sensed
    NOT_TAKEN = "not_taken"  # the receiver never took the object


@dataclass(frozen=True)
class GraspSelection(SharedValue):
    """The selected grasp for a handover, or why there is none."""

    feasible: bool
    grasp: GraspCandidate | None = None
    terms: GraspObjectiveTerms | None = None
    num_candidates: int = 0
    reason: str = ""  # when infeasible: what ruled every candidate out (width, clearance, reach)
    failure: Failure | None = None  # when infeasible: which of those it was
    rejected: dict = field(default_factory=dict)
    q_handover_rad: np.ndarray | None = None  # UR5e joints at the handover pose, when checked
    q_pick_rad: np.ndarray | None = None  # UR5e joints at the table pick, when checked
    timings_s: dict = field(default_factory=dict)
    # The next feasible grasps in the selection's order, each a feasible GraspSelection of
    # its own (no further fallbacks): the planner turns to them when the selected grasp's
    # motion cannot be planned. Those for another imagined configuration follow, each with
    # the object's pose at the handover that configuration's matching gives.
    fallbacks: tuple = ()
    # Set on a fallback of another imagined configuration only: the object's pose at the
    # handover that configuration's matching gives (None: the selected grasp's).
    other_configuration_X_WO: np.ndarray | None = None


@dataclass(frozen=True)
class HandoverPlacement:
    """Where the matched handover configuration puts things in the world W.

    ``H`` carries the imagined hand frame onto the real one (4x4); the gripper's TCP pose
    at the handover is X_WG = H X_OG, the object's pose X_WO = H (O is the imagery frame)."""

    H: np.ndarray
    X_WG: np.ndarray
    X_WO: np.ndarray


# Where the receiving hand came from: the person's words, the perceived hand, or nowhere.
HandSource = Literal["utterance", "observed", "none"]


@dataclass(frozen=True)
class IntentResult(SharedValue):
    """The intent stage's answer: the paper's task sentence, or a clarification question.

    ``task`` is "Pass the <object> to the <left|right> hand of human" when both the object
    and the hand are known and no clarification is needed, else "". ``object_id`` and
    ``hand`` may still be set while clarifying (the best guess, e.g. the object is known
    but no hand is). ``confidence`` is the probability (0..1) the backend gives its
    object; ``runner_up`` the second most likely object. ``not_in_catalogue`` names an
    object the person asked for that the catalogue lacks ("spoon"). ``latency_s`` is the
    wall time of the inference (speech recognition excluded).
    """

    task: str
    object_id: str | None
    hand: Hand | None
    confidence: float
    runner_up: str | None = None
    runner_up_confidence: float = 0.0
    clarify: str | None = None
    hand_source: HandSource = "none"
    not_in_catalogue: str | None = None
    backend: str = ""
    latency_s: float = 0.0
    utterance: str = ""  # the request text the result answers (after the wake phrase)

    @property
    def ok(self) -> bool:
        """True when the result is a task the robot can execute (no clarification)."""
        return bool(self.task) and self.clarify is None

    @classmethod
    def idle(cls, backend: str = "") -> "IntentResult":
        """No request has been made yet."""
        return cls(task="", object_id=None, hand=None, confidence=0.0, backend=backend)

    def as_dict(self) -> dict:
        return {
            "object": self.object_id,
            "hand": self.hand.value if self.hand is not None else None,
            "task": self.task,
            "confidence": round(float(self.confidence), 4),
            "clarify": self.clarify,
            "runner_up": self.runner_up,
            "runner_up_confidence": round(float(self.runner_up_confidence), 4),
            "hand_source": self.hand_source,
            "not_in_catalogue": self.not_in_catalogue,
            "backend": self.backend,
            "latency_s": round(float(self.latency_s), 4),
            "utterance": self.utterance,
        }


@dataclass(frozen=True)
class Utterance:
    """A request to the intent stage: text, a WAV file, or raw audio samples.

    ``seq`` numbers the requests: the intent system infers again only when it changes, so
    evaluating a port twice never reruns a model. ``seq == 0`` with nothing set means "no
    request yet". Exactly one of ``text``, ``wav_path``, ``samples`` is used, in that order.
    ``text`` is the request itself (no wake phrase needed); audio must contain "Hey robot".
    """

    seq: int = 0
    text: str | None = None
    wav_path: str | Path | None = None
    samples: np.ndarray | None = field(default=None, compare=False)  # mono float in [-1, 1]
    sample_rate_hz: int = 16000

    @property
    def is_empty(self) -> bool:
        return self.text is None and self.wav_path is None and self.samples is None


# Names in the plan's delivery spans that the sequencer acts on: the last approach into
# the receiver's hand (guarded: it stops where the hand pushes back).
FINAL_APPROACH_SEGMENT = "approach the hand"


@dataclass(frozen=True)
class MotionPlanResult(SharedValue):
    """The motion planner's answer: the handover motion plan
    (``handover.planning.handover_motion.HandoverMotionPlan``) or the segment that could
    not be planned and why."""

    ok: bool
    plan: object | None = None
    segment: str = ""
    reason: str = ""
    planning_s: float = 0.0
    grasp: GraspCandidate | None = None  # the grasp the plan carries out
    fallback: int = 0  # 0: the selected grasp; k: the selection's k-th fallback (its own plan failed)


class Stage(str, enum.Enum):
    """The sequencer's stages, in order (``DONE`` and ``FAILED`` end an episode)."""

    LISTENING = "listening"
    PERCEIVING = "perceiving"
    INTENT = "intent"
    IMAGINING = "imagining"
    SELECTING = "selecting"
    PLANNING = "planning"
    DELIVERING = "delivering"
    WAITING_FOR_GRIP = "waiting_for_grip"
    RELEASING = "releasing"
    RETREATING = "retreating"
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True)
class HandoverStatus(SharedValue):
    """Where a handover stands: the stage, and once it has failed, at which stage and why.
    ``stage_times_s`` holds the simulated (or wall, on hardware) time each stage began;
    ``compute_s`` the wall time each computing stage took; ``released`` whether the
    gripper let go of the object in the receiver's hand; ``stopped_short_s`` how far (in
    the plan's time) short of the handover pose the hand stopped the final approach, None
    where it did not."""

    stage: Stage = Stage.LISTENING
    failed_stage: Stage | None = None
    reason: str = ""
    failure: Failure | None = None
    stage_times_s: dict = field(default_factory=dict)
    compute_s: dict = field(default_factory=dict)
    task: str = ""
    object_id: str = ""
    released: bool = False
    stopped_short_s: float | None = None

    @property
    def finished(self) -> bool:
        return self.stage in (Stage.DONE, Stage.FAILED)
