"""Rendered receiving hands shared by the perception tests (rendering is the slow part)."""

import numpy as np
import pytest

from handover.bench.perceive import render_views
from handover.hand import sample_receiving_hand
from handover.types import Hand, ReceivingGraspType

# Six seeded hands: both sides, every grasp type.
CASES = [
    (11, Hand.RIGHT, ReceivingGraspType.OPEN_PALM),
    (12, Hand.LEFT, ReceivingGraspType.OPEN_PALM),
    (13, Hand.RIGHT, ReceivingGraspType.PRECISION),
    (14, Hand.LEFT, ReceivingGraspType.PRECISION),
    (15, Hand.RIGHT, ReceivingGraspType.POWER),
    (16, Hand.LEFT, ReceivingGraspType.POWER),
]


@pytest.fixture(scope="session")
def rendered_hands():
    out = []
    for seed, side, grasp in CASES:
        rh = sample_receiving_hand(np.random.default_rng(seed), side=side, grasp_type=grasp)
        out.append((rh, render_views(rh, depth_noise_m_at_1m=0.0015, rng=seed)))
    return out


@pytest.fixture(scope="session")
def empty_table_views():
    return render_views(None)
