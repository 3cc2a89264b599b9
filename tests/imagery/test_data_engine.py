"""The data engine makes contact-rich, penetration-free, anatomically valid hands; the
shipped dataset covers every object, side and receiving type."""

import numpy as np

from handover.hand import get_hand_model
from handover.imagery.data_engine import (
    GRASP_TYPES,
    SIDES,
    EngineConfig,
    load_dataset,
    object_fields,
    optimise_case,
)
from handover.imagery.quality import hand_quality
from handover.objects import OBJECT_IDS, load_object
from handover.types import Hand, HandPose, ReceivingGraspType


def test_optimised_hands_touch_the_usage_region_without_penetrating():
    obj = load_object("hammer")
    cfg = EngineConfig(per_case=6, iterations=120)
    theta, trans = optimise_case(obj, object_fields(obj), Hand.RIGHT, ReceivingGraspType.POWER, cfg, np.random.default_rng(3))
    model = get_hand_model(Hand.RIGHT)
    good = 0
    for th, t in zip(theta, trans):
        pose = HandPose(Hand.RIGHT, th, t)
        q = hand_quality(obj, pose, model.pose_hand(pose)[0])
        assert q.joint_limit_violations == 0  # by construction
        good += q.max_penetration_m <= 0.005 and q.contact_vertices > 0 and q.usage_contact_share >= 0.8
    assert good >= 4


def test_shipped_dataset_covers_every_case_and_meets_the_filters():
    ds = load_dataset()
    assert ds.object_ids == OBJECT_IDS
    assert len(ds) > 3000
    for oi in range(len(OBJECT_IDS)):
        for s in range(len(SIDES)):
            for g in range(len(GRASP_TYPES)):
                n = int(((ds.object_index == oi) & (ds.side == s) & (ds.grasp_type == g)).sum())
                assert n >= 5, (OBJECT_IDS[oi], SIDES[s], GRASP_TYPES[g], n)
    # Recheck a random handful against the analytic object.
    rng = np.random.default_rng(0)
    for i in rng.choice(len(ds), 20, replace=False):
        side = SIDES[ds.side[i]]
        obj = load_object(ds.object_ids[ds.object_index[i]])
        pose = HandPose(side, ds.theta[i], ds.translation[i])
        q = hand_quality(obj, pose, get_hand_model(side).pose_hand(pose)[0])
        assert q.max_penetration_m <= 0.0051 and q.usage_contact_share >= 0.79 and q.joint_limit_violations == 0
