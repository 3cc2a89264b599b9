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
    picked = np.empty(count, int)
    picked[0] = first
    d = np.linalg.norm(points - points[first], axis=1)
    for k in range(1, count):
        picked[k] = int(np.argmax(d))
        d = np.minimum(d, np.linalg.norm(points - points[picked[k]], axis=1))
    return picked
