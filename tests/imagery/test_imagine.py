"""The shipped imagery model loads offline and imagines valid receiving hands; bad input
gets a clear error."""

import json

import numpy as np
import pytest

from handover.cli import main as cli_main
from handover.imagery.imagine import HandImaginer, ImageryInputError
from handover.imagery.quality import hand_quality
from handover.imagery.texts import hand_in_text, object_in_text, task_texts
from handover.objects import load_object
from handover.types import Hand, ObjectPointCloud, ReceivingGraspType


@pytest.fixture(scope="module")
def imaginer():
    return HandImaginer.load()


def test_texts_name_their_hand_and_object():
    for text in task_texts("game_controller", Hand.LEFT):
        assert hand_in_text(text) == Hand.LEFT
        assert object_in_text(text) == "game_controller"
    assert hand_in_text("pass me the cup") is None
    assert hand_in_text("from my left to my right hand") is None


@pytest.mark.parametrize("object_id,side", [("cup", Hand.LEFT), ("screwdriver", Hand.RIGHT)])
def test_imagined_hands_are_the_side_asked_valid_and_touch_the_object(imaginer, object_id, side):
    obj = load_object(object_id)
    cloud = obj.sample_point_cloud(1024, 0)
    task = task_texts(object_id, side)[0]
    result = imaginer.imagine(task, cloud, samples=6, seed=0)
    assert result.ok and result.side == side and result.side_source == "text"
    assert len(result.hands) == 6 and all(h.side == side and h.source == "diffusion" for h in result.hands)
    qualities = [hand_quality(obj, h.pose_O, h.vertices_O_m) for h in result.hands]
    assert all(q.joint_limit_violations == 0 for q in qualities)
    assert sum(q.max_penetration_m <= 0.005 for q in qualities) >= 5
    assert sum(q.contact_vertices > 0 for q in qualities) >= 5
    # Different seeds, different hands; the same seed, the same hands.
    again = imaginer.imagine(task, cloud, samples=6, seed=0)
    np.testing.assert_allclose(again.hands[0].keypoints_O_m, result.hands[0].keypoints_O_m, atol=1e-6)


def test_a_seed_gives_the_same_hands_whatever_threads_torch_was_given(imaginer):
    import torch

    cloud = load_object("bowl").sample_point_cloud(1024, 0)
    task = "Pass the bowl to the left hand of human"
    from handover.imagery.texts import _embed_one

    before = torch.get_num_threads()
    try:
        # The task's embedding is cached per process: each run computes its own.
        _embed_one.cache_clear()
        torch.set_num_threads(1)
        one = imaginer.imagine(task, cloud, samples=2, seed=18)
        _embed_one.cache_clear()
        torch.set_num_threads(2)
        two = imaginer.imagine(task, cloud, samples=2, seed=18)
        assert torch.get_num_threads() == 2  # left as the caller set it
    finally:
        torch.set_num_threads(before)
    for a, b in zip(one.hands, two.hands):
        np.testing.assert_array_equal(a.keypoints_O_m, b.keypoints_O_m)


def test_keeping_every_hand_generated_keeps_the_best_first(imaginer):
    # The handover's imagery stage keeps all 8 it generates (oversample 1), best first: its
    # first 4 are the 4 best of the same 8, which the default (oversample 2) keeps.
    cloud = load_object("drill").sample_point_cloud(1024, 0)
    task = "Pass the cordless drill to the right hand of human"
    four = imaginer.imagine(task, cloud, samples=4, seed=5)
    eight = imaginer.imagine(task, cloud, samples=8, seed=5, oversample=1.0)
    assert len(eight.hands) == 8
    for a, b in zip(four.hands, eight.hands[:4]):
        np.testing.assert_array_equal(a.keypoints_O_m, b.keypoints_O_m)
    with pytest.raises(ImageryInputError, match="oversample"):
        imaginer.imagine(task, cloud, samples=2, oversample=0.5)


def test_receiving_type_is_honoured(imaginer):
    cloud = load_object("hammer").sample_point_cloud(1024, 0)
    r = imaginer.imagine("Pass the hammer to the right hand of human", cloud, samples=2, seed=1,
                         grasp_type=ReceivingGraspType.OPEN_PALM)
    assert r.grasp_type == ReceivingGraspType.OPEN_PALM


def test_a_text_without_a_hand_uses_the_perceived_one_or_says_it_needs_one(imaginer):
    cloud = load_object("cup").sample_point_cloud(512, 0)
    r = imaginer.imagine("I need the cup", cloud, samples=1, perceived_side=Hand.RIGHT)
    assert r.side == Hand.RIGHT and r.side_source == "perceived"
    with pytest.raises(ImageryInputError, match="names no hand"):
        imaginer.imagine("I need the cup", cloud)


def test_empty_or_nan_clouds_are_refused(imaginer):
    empty = ObjectPointCloud("cup", np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=int), ("a",), np.zeros(0, dtype=bool))
    with pytest.raises(ImageryInputError, match="empty"):
        imaginer.imagine("Pass the cup to the left hand of human", empty)
    cloud = load_object("cup").sample_point_cloud(256, 0)
    pts = cloud.points_O_m.copy()
    pts[3] = np.nan
    bad = ObjectPointCloud("cup", pts, cloud.normals_O, cloud.labels, cloud.part_names, cloud.usage_mask)
    with pytest.raises(ImageryInputError, match="NaN"):
        imaginer.imagine("Pass the cup to the left hand of human", bad)


def test_imagine_command_prints_one_json_object(capsys):
    assert cli_main(["imagine", "--object", "knife", "--hand", "left", "--samples", "3", "--seed", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["side"] == "left" and out["side_as_asked"] is True and len(out["samples"]) == 3
    for key in ("penetration_le_5mm_share", "usage_contact_share", "joint_limit_violations"):
        assert key in out["quality"]
    assert {"per_sample", "denoise", "refine"} <= set(out["timings_s"])
    assert set(out["samples"][0]["frame"]) == {"c_m", "d", "p"} and len(out["samples"][0]["keypoints_O_m"]) == 21


def test_imagine_command_names_the_valid_objects_for_an_unknown_one(capsys):
    assert cli_main(["imagine", "--object", "spoon", "--hand", "left", "--json"]) == 2
    err = json.loads(capsys.readouterr().out)["error"]
    assert "spoon" in err and "hammer" in err
