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
    contact_points_O_m: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
