"""The optional MANO loader, on synthetic files with the official structure."""

import pickle
import sys
import types

import numpy as np
import pytest
import scipy.sparse
import torch

from handover.hand import HandModel, ManoFileError, get_hand_model, mano_pca_to_axis_angle


def _fake_chumpy_class():
    """A class that pickles as ``chumpy.ch.Ch`` (as in the official files), whose state is
    chumpy's: a dict holding the array under 'x'."""

    class Ch:
        def __init__(self, x):
            self.x = x

        def __getstate__(self):
            return {"x": self.x, "_dirty_vars": set()}

    Ch.__module__ = "chumpy.ch"
    Ch.__qualname__ = "Ch"
    return Ch


def _synthetic_mano_dict(model, posedirs_scale=0.0, rng=None):
    """Our template in MANO's layout; a joint regressor solved so J_regressor·v reproduces our
    joints for the template and every shape direction (minimum-norm least squares)."""
    data = model._data
    V = data.v_template.shape[0]
    # Columns: xyz of the template and of each shape direction -> rows of joint coordinates.
    X = np.concatenate([data.v_template[:, :, None], data.shapedirs], axis=2)  # (V, 3, 11)
    Y = np.concatenate([data.j_template[:, :, None], data.j_shapedirs], axis=2)  # (16, 3, 11)
    A = X.transpose(1, 2, 0).reshape(-1, V)  # (33, V)
    B = Y.transpose(1, 2, 0).reshape(-1, 16)  # (33, 16)
    j_regressor = np.linalg.lstsq(A, B, rcond=None)[0].T  # (16, V)
    rng = rng or np.random.default_rng(0)
    posedirs = rng.standard_normal((V, 3, 135)) * posedirs_scale
    parents = np.array(data.parents)
    kintree = np.stack((np.where(parents < 0, 4294967295, parents), np.arange(16)))
    return {
        "v_template": data.v_template,
        "shapedirs": data.shapedirs,
        "posedirs": posedirs,
        "J_regressor": scipy.sparse.csc_matrix(j_regressor),
        "weights": data.weights,
        "kintree_table": kintree,
        "f": data.faces.astype(np.uint32),
        "hands_components": np.eye(45),
        "hands_mean": np.full(45, 0.01),
    }


def _write(path, d, chumpy_keys=("v_template", "shapedirs", "posedirs", "weights")):
    Ch = _fake_chumpy_class()
    modules = {"chumpy": types.ModuleType("chumpy"), "chumpy.ch": types.ModuleType("chumpy.ch")}
    modules["chumpy.ch"].Ch = Ch
    sys.modules.update(modules)
    try:
        payload = {k: (Ch(v) if k in chumpy_keys else v) for k, v in d.items()}
        with open(path, "wb") as fh:
            pickle.dump(payload, fh, protocol=2)
    finally:
        for name in modules:
            del sys.modules[name]  # the loader must work without chumpy importable


def test_synthetic_file_matches_open_model(tmp_path):
    ours = get_hand_model("right")
    path = tmp_path / "MANO_RIGHT.pkl"
    _write(path, _synthetic_mano_dict(ours))
    assert "chumpy" not in sys.modules
    mano = HandModel.from_mano_file(path, fingertip_ids=ours.fingertip_vertex_ids)
    assert mano.side.value == "right" and mano.num_vertices == 778 and mano.parents == ours.parents
    rng = np.random.default_rng(1)
    theta = torch.as_tensor(rng.standard_normal((4, 16, 3)) * 0.4, dtype=torch.float32)
    t = torch.as_tensor(rng.standard_normal((4, 3)) * 0.1, dtype=torch.float32)
    beta = torch.as_tensor(rng.standard_normal((4, 10)), dtype=torch.float32)
    a, b = ours(theta, t, beta), mano(theta, t, beta)
    assert torch.allclose(a.vertices, b.vertices, atol=1e-5)
    assert torch.allclose(a.keypoints, b.keypoints, atol=1e-5)
    np.testing.assert_array_equal(mano.faces, ours.faces)


def test_pose_correctives_follow_mano_formula(tmp_path):
    ours = get_hand_model("right")
    d = _synthetic_mano_dict(ours, posedirs_scale=1e-3)
    path = tmp_path / "hand.pkl"
    _write(path, d)
    mano = HandModel.from_mano_file(path, side="right", fingertip_ids=ours.fingertip_vertex_ids)
    theta = torch.zeros(1, 16, 3, dtype=torch.float64)
    theta[0, 5] = torch.tensor([0.0, -0.8, 0.0], dtype=torch.float64)
    # Only the blend shape differs from our model: with a pure local pose at one joint,
    # check one vertex on the palm (weight 1 on the root, so LBS leaves it in place).
    from handover.hand.rotations import axis_angle_to_matrix

    feature = (axis_angle_to_matrix(theta[0, 1:]) - torch.eye(3, dtype=torch.float64)).reshape(-1).numpy()
    k = int(np.flatnonzero(ours._data.weights[:, 0] == 1.0)[0])
    expected = d["v_template"][k] + d["posedirs"][k] @ feature
    got = mano(theta).vertices[0, k].numpy()
    np.testing.assert_allclose(got, expected, atol=1e-6)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="mano.is.tue.mpg.de"):
        HandModel.from_mano_file(tmp_path / "MANO_RIGHT.pkl")
    d = _synthetic_mano_dict(get_hand_model("right"))
    del d["weights"]
    path = tmp_path / "MANO_LEFT.pkl"
    _write(path, d, chumpy_keys=())
    with pytest.raises(ManoFileError, match="weights"):
        HandModel.from_mano_file(path)
    garbage = tmp_path / "MANO_RIGHT_garbage.pkl"
    garbage.write_bytes(b"not a pickle")
    with pytest.raises(ManoFileError, match="could not read"):
        HandModel.from_mano_file(garbage)
    d = _synthetic_mano_dict(get_hand_model("right"))
    d["posedirs"] = d["posedirs"][:, :, :10]
    _write(path, d)
    with pytest.raises(ManoFileError, match="posedirs"):
        HandModel.from_mano_file(path)
    d = _synthetic_mano_dict(get_hand_model("right"))
    _write(tmp_path / "hand.pkl", d)
    with pytest.raises(ManoFileError, match="side"):
        HandModel.from_mano_file(tmp_path / "hand.pkl", fingertip_ids=[0, 1, 2, 3, 4])


def test_left_file_side_and_pca(tmp_path):
    d = _synthetic_mano_dict(get_hand_model("right"))
    path = tmp_path / "MANO_LEFT.pkl"
    _write(path, d)
    model = HandModel.from_mano_file(path)  # 778 vertices: smplx's fingertip ids apply
    assert model.side.value == "left"
    np.testing.assert_array_equal(model.fingertip_vertex_ids, [744, 320, 443, 554, 671])
    pose = mano_pca_to_axis_angle(path, np.arange(6) * 0.1)
    assert pose.shape == (15, 3)
    np.testing.assert_allclose(pose.reshape(-1)[:6], np.arange(6) * 0.1 + 0.01)
    np.testing.assert_allclose(pose.reshape(-1)[6:], 0.01)
