"""The receiver's forearm from the depth images: the axis of the cylinder of points that
runs back from the perceived wrist.

The planner keeps the robot and the carried object off the forearm. Taken as the hand's
own direction reversed, it was off by 28° (median; 47° at the 90th percentile) over 30
simulated receivers (``handover perceive --trials 30 --seed 0``), whose wrists bend and
turn: over 12 cm at the elbow, and objects carried into the hand struck the real forearm. Here the forearm is looked for: every valid point
above the table that is not the hand (skin) nor a known object, within reach behind the
wrist, votes for the directions (within ``max_angle_deg`` of the hand's direction reversed)
whose cylinder it lies in; a finer search around the best-supported direction, and a line
through the centroids of slices across the points it holds, refine it. A sleeve of any colour works: colour is not used, only that the points are
not the hand's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ForearmConfig:
    """``radius_m``: a forearm's radius near the wrist with a margin for depth noise (the
    points counted lie within it of the axis). ``start_m`` / ``reach_m``: the stretch behind
    the wrist joint where the forearm is looked for (it starts a few centimetres behind it;
    a forearm is about 26 cm long). ``max_angle_deg``: how far the wrist may bend the hand
    off the forearm's line (flexion or deviation, with a margin). ``min_points``: fewer
    points in the best cylinder than this and the forearm is not seen (then None: the
    caller assumes the hand's direction). ``directions`` / ``max_points``: the search's
    resolution and the points it uses (a seeded subsample)."""

    radius_m: float = 0.05
    start_m: float = 0.04
    reach_m: float = 0.30
    max_angle_deg: float = 70.0
    min_points: int = 150
    directions: int = 600
    refine_deg: float = 8.0
    refine_directions: int = 250
    plateau_share: float = 0.97
    slice_m: float = 0.02
    max_points: int = 1500


    def __post_init__(self):
        if min(self.radius_m, self.reach_m, self.max_angle_deg, self.refine_deg, self.slice_m) <= 0 or \
                self.start_m >= self.reach_m or min(self.directions, self.refine_directions, self.max_points, self.min_points) < 1 \
                or not 0.0 < self.plateau_share <= 1.0:
            raise ValueError(f"ForearmConfig: lengths and angles must be positive with start_m < reach_m, counts >= 1 and "
                             f"0 < plateau_share <= 1; got {self}")


@dataclass(frozen=True)
class ForearmEstimate:
    axis_W: np.ndarray  # (3,) unit, from the wrist towards the elbow
    num_points: int  # points in the best cylinder (of the subsample)


def _directions_in_cone(axis: np.ndarray, half_angle_rad: float, count: int) -> np.ndarray:
    """About ``count`` unit vectors spread evenly (a Fibonacci spiral) over the cone of
    ``half_angle_rad`` around ``axis``, the axis itself first."""
    k = np.arange(count) + 0.5
    cos_t = 1.0 - (1.0 - np.cos(half_angle_rad)) * k / count  # even in solid angle
    sin_t = np.sqrt(1.0 - cos_t**2)
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    local = np.column_stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t])
    z = axis / np.linalg.norm(axis)
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.vstack([z, local @ np.vstack([x, y, z])])


def fit_forearm(points_W: np.ndarray, wrist_W: np.ndarray, hand_direction_W: np.ndarray,
                config: ForearmConfig = ForearmConfig()) -> ForearmEstimate | None:
    """The forearm's axis among ``points_W`` (N, 3: scene points that are not the hand),
    behind ``wrist_W`` opposite ``hand_direction_W`` (wrist to fingers); None when too few
    points support any direction (no forearm in view)."""
    points_W = np.asarray(points_W, float).reshape(-1, 3)
    wrist_W = np.asarray(wrist_W, float)
    back = -np.asarray(hand_direction_W, float)
    back /= np.linalg.norm(back)
    rel = points_W - wrist_W
    dist = np.linalg.norm(rel, axis=1)
    rel = rel[(dist > config.start_m) & (dist < np.hypot(config.reach_m, config.radius_m))]
    rel = rel[rel @ back > np.cos(np.radians(config.max_angle_deg + 15.0)) * np.linalg.norm(rel, axis=1)]
    if len(rel) < config.min_points:
        return None
    if len(rel) > config.max_points:
        rel = rel[np.random.default_rng(0).choice(len(rel), config.max_points, replace=False)]
    def support(dirs):
        along = rel @ dirs.T  # (N, D)
        perp2 = np.sum(rel**2, axis=1)[:, None] - along**2
        return ((along > config.start_m) & (along < config.reach_m) & (perp2 < config.radius_m**2)).sum(axis=0)

    coarse = _directions_in_cone(back, np.radians(config.max_angle_deg), config.directions)
    coarse_support = support(coarse)
    best = int(np.argmax(coarse_support))
    if coarse_support[best] < config.min_points:
        return None
    # Then finely around the best: the cylinder, wider than the forearm, holds all of it
    # over a plateau of directions a few degrees across.
    fine = _directions_in_cone(coarse[best], np.radians(config.refine_deg), config.refine_directions)
    fine_support = support(fine)
    plateau = fine[fine_support >= config.plateau_share * fine_support.max()]
    axis = plateau.mean(axis=0)
    axis /= np.linalg.norm(axis)
    # The plateau leans towards the side in view (points there stay in the cylinder
    # longer as it turns towards them). The centroids of slices across the forearm do
    # not: each is off the axis by the same amount, so the line through them is parallel
    # to it. (The principal axis of the points themselves is not, where little of the
    # forearm is in view and the patch seen is wider than it is long.)
    along = rel @ axis
    inside = (along > config.start_m) & (along < config.reach_m) & (np.sum(rel**2, axis=1) - along**2 < config.radius_m**2)
    slices = np.floor(along[inside] / config.slice_m).astype(int)
    centroids = [rel[inside][slices == k].mean(axis=0) for k in np.unique(slices) if np.sum(slices == k) >= 10]
    if len(centroids) >= 4:
        c = np.asarray(centroids)
        line = np.linalg.svd(c - c.mean(axis=0), full_matrices=False)[2][0]
        line = line if line @ axis > 0 else -line
        if line @ axis > np.cos(np.radians(config.refine_deg)):  # a line along the cylinder, not across it
            axis = line
    return ForearmEstimate(axis_W=axis / np.linalg.norm(axis), num_points=int(fine_support.max()))
