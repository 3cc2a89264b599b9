"""Quality figures of an imagined receiving hand against its catalogue object: the issue's
targets (penetration, contact on the human-usage region, joint limits) and diversity."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from handover.hand import check_pose
from handover.imagery.geometry import CONTACT_DISTANCE_M
from handover.types import HandPose

# A touching hand vertex is "on the usage region" when the usage part's surface is
# within this distance (the contact band plus the point's own offset).
USAGE_MATCH_DISTANCE_M = 0.010
PENETRATION_TARGET_M = 0.005


@dataclass(frozen=True)
class HandQuality:
    max_penetration_m: float  # deepest hand vertex inside the object (0 when none)
    contact_vertices: int  # hand vertices within CONTACT_DISTANCE_M of the surface
    usage_contact_share: float  # share of those on the human-usage region (nan without contact)
    joint_limit_violations: int

    def as_dict(self) -> dict:
        return asdict(self)


def hand_quality(object_model, pose: HandPose, vertices_O_m: np.ndarray) -> HandQuality:
    v = np.asarray(vertices_O_m, dtype=float)
    sd = object_model.signed_distance(v)
    touching = sd <= CONTACT_DISTANCE_M
    n = int(touching.sum())
    share = float(object_model.is_usage_point(v[touching], USAGE_MATCH_DISTANCE_M).mean()) if n else float("nan")
    return HandQuality(
        max_penetration_m=float(max(0.0, -sd.min())),
        contact_vertices=n,
        usage_contact_share=share,
        joint_limit_violations=len(check_pose(pose.theta_rad, pose.side)),
    )


def diversity_m(keypoint_sets: list[np.ndarray]) -> float:
    """Mean pairwise distance between samples' keypoints (mean over the 21 points), m."""
    if len(keypoint_sets) < 2:
        return 0.0
    k = np.stack(keypoint_sets)
    d = np.linalg.norm(k[:, None] - k[None], axis=-1).mean(-1)
    iu = np.triu_indices(len(k), 1)
    return float(d[iu].mean())


def summarise(qualities: list[HandQuality]) -> dict:
    """The issue's figures over a set of samples."""
    if not qualities:
        return {"samples": 0}
    pen = np.array([q.max_penetration_m for q in qualities])
    shares = np.array([q.usage_contact_share for q in qualities])
    with_contact = np.isfinite(shares)
    # Contact share over all touching vertices of all samples (a sample without contact
    # contributes nothing to it, and is counted separately).
    total = sum(q.contact_vertices for q in qualities)
    on_usage = sum(q.contact_vertices * q.usage_contact_share for q in qualities if q.contact_vertices)
    return {
        "samples": len(qualities),
        "penetration_le_5mm_share": float((pen <= PENETRATION_TARGET_M).mean()),
        "max_penetration_mm_median": float(np.median(pen) * 1000),
        "max_penetration_mm_p95": float(np.percentile(pen, 95) * 1000),
        "usage_contact_share": float(on_usage / total) if total else float("nan"),
        "samples_with_contact_share": float(with_contact.mean()),
        "joint_limit_violations": int(sum(q.joint_limit_violations for q in qualities)),
    }
