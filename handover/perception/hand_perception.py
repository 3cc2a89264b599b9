"""Hand perception from RGB-D views: segment → fit both sides → the paper's hand frame.

``perceive_hand(views)`` takes one or several ``RgbdView``s (colour + aligned depth +
intrinsics + X_WC) and returns a ``HandObservation`` in the world frame. No hand in view
gives ``found=False`` with a reason; corrupt input raises ``ValueError`` naming the problem.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from handover.hand.frame import compute_hand_frame
from handover.perception.forearm import ForearmConfig, fit_forearm
from handover.perception.hand_fitting import FitConfig, fit_hand
from handover.perception.hand_segmentation import RgbdView, SegmentationConfig, scene_points, segment_hand, validate_view
from handover.types import HandObservation


@dataclass(frozen=True)
class HandPerceptionConfig:
    """All tunables of hand perception. ``min_points``: fewer segmented points than this
    means no hand in view. ``max_fit_rmse_m`` / ``min_fit_quality``: a fit worse than this is
    reported as not found (something skin-coloured that is not a hand). ``inlier_m``: the
    distance for ``fit_quality`` (share of observed points this close to the fitted surface).
    ``forearm``: the search for the forearm behind the fitted wrist."""

    segmentation: SegmentationConfig = field(default_factory=SegmentationConfig)
    fit: FitConfig = field(default_factory=FitConfig)
    forearm: ForearmConfig = field(default_factory=ForearmConfig)
    min_points: int = 150
    max_fit_rmse_m: float = 0.02
    min_fit_quality: float = 0.5
    inlier_m: float = 0.01
    max_quality_points: int = 3000


def _surface_distances(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest vertex or face centroid of the mesh (an upper
    bound on the distance to the surface, within ~2 mm for this mesh's density)."""
    samples = np.concatenate((vertices, vertices[faces].mean(1)))
    d, _ = cKDTree(samples).query(points)
    return d


def perceive_hand(views: list[RgbdView] | RgbdView, config: HandPerceptionConfig = HandPerceptionConfig()) -> HandObservation:
    """The receiving hand seen in ``views`` (fused), as a world-frame HandObservation
    (``latency_s``: the wall time it took)."""
    t0 = time.perf_counter()
    observation = _perceive_hand(views, config)
    return dataclasses.replace(observation, latency_s=time.perf_counter() - t0)


def _perceive_hand(views, config: HandPerceptionConfig) -> HandObservation:
    from handover.hand.model import get_hand_model

    if isinstance(views, RgbdView):
        views = [views]
    views = list(views)
    if not views:
        raise ValueError("perceive_hand needs at least one RgbdView, got none")
    for i, v in enumerate(views):
        if not isinstance(v, RgbdView):
            raise ValueError(f"perceive_hand: views[{i}] is a {type(v).__name__}, not an RgbdView")
        validate_view(v)
    seg = segment_hand(views, config.segmentation)
    n = len(seg.points_W_m)
    if n < config.min_points:
        per_view = ", ".join(f"{v.name or i}: {int(m.sum())} px" for i, (v, m) in enumerate(zip(views, seg.masks)))
        return HandObservation(
            found=False,
            num_points=n,
            reason=f"no hand in view: {n} skin-coloured points above the table (need {config.min_points}; {per_view})",
        )
    fit = fit_hand(seg.points_W_m, seg.camera_positions_W_m, config.fit)
    faces = get_hand_model(fit.side).faces
    pts = seg.points_W_m
    if len(pts) > config.max_quality_points:
        pts = pts[np.random.default_rng(0).choice(len(pts), config.max_quality_points, replace=False)]
    d = _surface_distances(pts, fit.vertices_W_m, faces)
    rmse = float(np.sqrt(np.mean(d**2)))
    quality = float(np.mean(d < config.inlier_m))
    frame = compute_hand_frame(fit.vertices_W_m, fit.keypoints_W_m, fit.side)
    if rmse > config.max_fit_rmse_m or quality < config.min_fit_quality:
        return HandObservation(
            found=False,
            fit_rmse_m=rmse,
            fit_quality=quality,
            num_points=n,
            reason=(
                f"no hand in view: {n} skin-coloured points, but the best hand fit is poor "
                f"(rmse {rmse * 1000:.1f} mm > {config.max_fit_rmse_m * 1000:.0f} mm or "
                f"{quality:.0%} within {config.inlier_m * 100:.0f} cm < {config.min_fit_quality:.0%})"
            ),
        )
    other = [c for s, c in fit.cost_by_side.items() if s != fit.side]
    margin = (other[0] - fit.cost) / max(fit.cost, 1e-12) if other else float("nan")
    scene = np.concatenate([scene_points(v, m) for v, m in zip(views, seg.scene_masks)])
    forearm = fit_forearm(scene, fit.keypoints_W_m[0], frame.direction, config.forearm)
    return HandObservation(
        found=True,
        side=fit.side,
        frame=frame,
        keypoints_W_m=fit.keypoints_W_m,
        pose=fit.pose,
        fit_rmse_m=rmse,
        fit_quality=quality,
        num_points=n,
        forearm_axis_W=None if forearm is None else forearm.axis_W,
        reason=f"{fit.side.value} hand fitted to {n} points from {len(views)} view(s); "
        f"the other side's fit costs {margin:+.0%} more; "
        + ("no forearm seen (assumed along the hand)" if forearm is None else f"forearm seen ({forearm.num_points} points)"),
    )
