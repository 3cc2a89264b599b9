"""Farthest-point sampling (handover.pointsets)."""

import numpy as np
import pytest

from handover.pointsets import farthest_point_cover, farthest_point_indices


def test_the_cover_picks_until_every_point_is_near_one_picked():
    points = np.random.default_rng(0).uniform(-0.05, 0.05, (2000, 3))
    picked = farthest_point_cover(points, 0.02, max_count=1000)
    nearest = np.linalg.norm(points[:, None] - points[picked][None], axis=2).min(axis=1)
    assert nearest.max() <= 0.02
    # The same picks as farthest-point sampling of that many, and no more than needed.
    np.testing.assert_array_equal(picked, farthest_point_indices(points, len(picked)))
    fewer = farthest_point_indices(points, len(picked) - 1)
    assert np.linalg.norm(points[:, None] - points[fewer][None], axis=2).min(axis=1).max() > 0.02
    assert len(farthest_point_cover(points, 0.0, max_count=50)) == 50


def test_the_cover_refuses_bad_input():
    with pytest.raises(ValueError, match="within_m >= 0"):
        farthest_point_cover(np.zeros((3, 3)), -1.0, 10)
    with pytest.raises(ValueError, match="non-empty"):
        farthest_point_cover(np.zeros((0, 3)), 0.01, 10)
