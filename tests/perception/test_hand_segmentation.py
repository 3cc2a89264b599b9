import dataclasses

import numpy as np
import pytest
from scipy.spatial import cKDTree

from handover.bench.perceive import SLEEVE_RGBA, TABLE_RGBA
from handover.hand import get_hand_model
from handover.perception import SKIN_RGBA, RgbdView, perceive_hand, segment_hand, skin_mask


def _pixel(rgba, k=1.0):
    return (np.array(rgba[:3]) * 255 * k).astype(np.uint8).reshape(1, 1, 3)


def test_skin_gate_accepts_shaded_skin_and_rejects_the_sleeve():
    for k in (1.0, 0.7, 0.4):
        assert skin_mask(_pixel(SKIN_RGBA, k))[0, 0], k
    assert not skin_mask(_pixel(SLEEVE_RGBA))[0, 0]
    assert not skin_mask(_pixel((0.5, 0.5, 0.5)))[0, 0]  # grey robot


def test_segmentation_of_a_rendered_hand(rendered_hands):
    rh, views = rendered_hands[0]
    seg = segment_hand(views)
    assert len(seg.masks) == 2 and all(m.sum() > 500 for m in seg.masks)
    pts = seg.points_W_m
    assert len(pts) > 2000
    assert pts[:, 2].min() > 0.005  # nothing from the table (it has the same hue as skin)
    model = get_hand_model(rh.side)
    v = rh.vertices_W_m
    surface = np.concatenate((v, v[model.faces].mean(1)))
    d, _ = cKDTree(surface).query(pts)
    assert np.median(d) < 0.003 and np.percentile(d, 95) < 0.008
    # and most of the visible hand is found: true vertices facing a camera have a point near them
    d_back, _ = cKDTree(pts).query(v)
    assert np.mean(d_back < 0.01) > 0.5


def test_no_hand_in_view(empty_table_views):
    obs = perceive_hand(empty_table_views)
    assert not obs.found
    assert obs.reason.startswith("no hand in view")
    assert obs.side is None and obs.frame is None


def _view(views, **changes):
    return dataclasses.replace(views[0], **changes)


def test_bad_inputs_raise_clear_errors(empty_table_views):
    v = empty_table_views[0]
    with pytest.raises(ValueError, match="all NaN"):
        _view(empty_table_views, depth_m=np.full_like(v.depth_m, np.nan))
    with pytest.raises(ValueError, match="aligned"):
        _view(empty_table_views, depth_m=v.depth_m[:-1])
    with pytest.raises(ValueError, match="color_rgba must be"):
        _view(empty_table_views, color_rgba=v.color_rgba[..., 0])
    with pytest.raises(ValueError, match="uint8"):
        _view(empty_table_views, color_rgba=v.color_rgba.astype(np.float32))
    with pytest.raises(ValueError, match="X_WC"):
        _view(empty_table_views, X_WC=np.eye(3))
    with pytest.raises(ValueError, match="rotation"):
        _view(empty_table_views, X_WC=np.diag([1.0, 1.0, 2.0, 1.0]))
    with pytest.raises(ValueError, match="fx"):
        _view(empty_table_views, fx=-1.0)
    with pytest.raises(ValueError, match="at least one"):
        perceive_hand([])
    with pytest.raises(ValueError, match="not an RgbdView"):
        perceive_hand([np.zeros((4, 4))])
    # an RGB (3-channel) image is fine
    assert isinstance(_view(empty_table_views, color_rgba=v.color_rgba[..., :3].copy()), RgbdView)
