"""Small operations on point sets shared by perception and planning."""

from __future__ import annotations

import numpy as np


def farthest_point_indices(points: np.ndarray, count: int, first: int = 0) -> np.ndarray:
    """Indices of ``count`` of ``points`` (N, 3), each the farthest from those picked
    before it, starting at ``first``: an even cover of the set (all of it when
    ``count`` ≥ N)."""
    points = np.asarray(points, float)
    n = len(points)
    if count < 1 or n == 0 or not 0 <= first < n:
        raise ValueError(f"farthest_point_indices: need count >= 1 of a non-empty set and 0 <= first < {n}; "
                         f"got count {count} of {n} points, first {first}")
    if count >= n:
        return np.arange(n)
    return _farthest_points(points, count, first, None)


def farthest_point_cover(points: np.ndarray, within_m: float, max_count: int | None = None, first: int = 0) -> np.ndarray:
    """Indices of the fewest of ``points`` (N, 3) that farthest-point sampling from
    ``first`` picks before every point lies within ``within_m`` of one picked, at most
    ``max_count`` of them (None: as many as that takes)."""
    points = np.asarray(points, float)
    n = len(points)
    max_count = n if max_count is None else max_count
    if not (np.isfinite(within_m) and within_m >= 0) or max_count < 1 or n == 0 or not 0 <= first < n \
            or not np.all(np.isfinite(points)):
        raise ValueError(f"farthest_point_cover: need finite points, within_m >= 0, max_count >= 1, a non-empty set and "
                         f"0 <= first < {n}; got within_m {within_m}, max_count {max_count} of {n} points, first {first}")
    return _farthest_points(points, min(max_count, n), first, within_m)


def _farthest_points(points: np.ndarray, count: int, first: int, within_m: float | None) -> np.ndarray:
    """Farthest-point sampling from ``first``: ``count`` points, or fewer once every point
    lies within ``within_m`` of one picked (None: exactly ``count``)."""
    picked = [first]
    d = np.linalg.norm(points - points[first], axis=1)
    while len(picked) < count and (within_m is None or d.max() > within_m):
        picked.append(int(np.argmax(d)))
        d = np.minimum(d, np.linalg.norm(points - points[picked[-1]], axis=1))
    return np.asarray(picked, int)
