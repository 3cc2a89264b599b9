"""The simulated receiver's plain core: when the object is within reach, and how the hand
moves to meet it."""

import numpy as np

from handover.control.receiver import MEET_PRESS_M, gap_to_object, meet_offset

HAND = np.array([[0.0, 0.0, 0.0], [0.08, 0.0, 0.0], [0.04, 0.02, 0.0]])


def test_the_gap_runs_from_the_nearest_hand_point_to_the_nearest_object_point():
    obj = np.array([[0.08, 0.0, 0.010], [0.08, 0.0, 0.03]])
    assert np.allclose(gap_to_object(HAND, obj, reach_m=0.015), [0.0, 0.0, 0.010])


def test_an_object_beyond_reach_has_no_gap():
    assert gap_to_object(HAND, np.array([[0.08, 0.0, 0.03]]), reach_m=0.015) is None
    assert gap_to_object(HAND, np.array([[0.5, 0.5, 0.5]]), reach_m=0.015) is None  # outside the hand's box


def test_the_hand_crosses_the_gap_and_presses_on():
    gap = np.array([0.0, 0.0, 0.010])
    assert np.allclose(meet_offset(gap, np.array([1.0, 0.0, 0.0])), [0.0, 0.0, 0.010 + MEET_PRESS_M])
    # On a touch (no gap to measure) it presses along the palm's normal.
    assert np.allclose(meet_offset(None, np.array([0.0, 1.0, 0.0])), [0.0, MEET_PRESS_M, 0.0])
