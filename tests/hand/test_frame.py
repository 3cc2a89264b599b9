"""The paper's hand frame: c, d, p and R = [d, p×d, p]."""

import numpy as np
import pytest
import torch

from handover.hand import compute_hand_frame, finger_preset, frame_from_vectors, get_hand_model, rotations
from handover.types import Hand, HandPose, ReceivingGraspType


def _assert_rotation(R):
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("side", [Hand.RIGHT, Hand.LEFT])
def test_open_palm_facing_up(side):
    model = get_hand_model(side)
    pose = HandPose(side=side, theta_rad=finger_preset(ReceivingGraspType.OPEN_PALM, side), translation_m=np.array([0.6, 0.1, 0.2]))
    v, kp = model.pose_hand(pose)
    frame = model.hand_frame(v, kp)
    _assert_rotation(frame.R)
    assert not frame.degenerate
    np.testing.assert_allclose(frame.center_m, v.mean(0), atol=1e-12)
    d = (kp[18] - kp[0]) / np.linalg.norm(kp[18] - kp[0])
    np.testing.assert_allclose(frame.R[:, 0], d, atol=1e-9)  # d: wrist → middle fingertip
    np.testing.assert_allclose(frame.R[:, 2], frame.palm_normal)
    np.testing.assert_allclose(frame.R[:, 1], np.cross(frame.palm_normal, frame.direction), atol=1e-12)
    assert frame.palm_normal @ [0.0, 0.0, 1.0] > 0.9  # the palm (+z at rest) faces up
    # "Out of the palm": the palm-centre vertices lie on the +p side of the centre.
    assert ((v[model.palm_center_ids] - frame.center_m) @ frame.palm_normal).min() > 0


@pytest.mark.parametrize("side", [Hand.RIGHT, Hand.LEFT])
def test_frame_follows_root_rotation(side):
    model = get_hand_model(side)
    root = np.array([0.4, -1.1, 2.0])
    theta = finger_preset(ReceivingGraspType.PRECISION, side)
    frame0 = model.hand_frame(*model.pose_hand(HandPose(side, theta, np.zeros(3))))
    theta[0] = root
    frame1 = model.hand_frame(*model.pose_hand(HandPose(side, theta, np.zeros(3))))
    R = rotations.axis_angle_to_matrix_np(root)
    np.testing.assert_allclose(frame1.R, R @ frame0.R, atol=1e-5)


def test_palm_down_hand_has_palm_normal_down():
    # Rotating the right hand by π about its finger axis turns the palm to face −z.
    model = get_hand_model("right")
    theta = np.zeros((16, 3))
    theta[0] = [np.pi, 0.0, 0.0]
    frame = model.hand_frame(*model.pose_hand(HandPose(Hand.RIGHT, theta, np.zeros(3))))
    assert frame.palm_normal[2] < -0.99


def test_frame_from_vectors_orthonormalises():
    f = frame_from_vectors([1.0, 2.0, 3.0], [2.0, 0.0, 0.0], [0.3, 0.0, 1.0])
    np.testing.assert_allclose(f.R, np.eye(3), atol=1e-12)
    assert not f.degenerate and f.note == ""
    np.testing.assert_allclose(f.as_matrix()[:3, 3], [1.0, 2.0, 3.0])


@pytest.mark.parametrize(
    "d, p, expected_note",
    [
        ([1.0, 0.0, 0.0], [1.0, 1e-4, 0.0], "parallel"),
        ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], "zero length"),
        ([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], "zero length"),
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], "zero length"),
        ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0], "parallel"),
    ],
)
def test_degenerate_vectors_reported_and_finite(d, p, expected_note):
    f = frame_from_vectors(np.zeros(3), d, p)
    assert f.degenerate and expected_note in f.note
    assert np.isfinite(f.R).all()
    _assert_rotation(f.R)


def test_degenerate_hand_uses_palm_fallback():
    # Middle fingertip moved onto the palm normal through the wrist: d ∥ p.
    model = get_hand_model("right")
    v, kp = model.pose_hand(HandPose(Hand.RIGHT, np.zeros((16, 3)), np.zeros(3)))
    kp = kp.copy()
    kp[18] = kp[0] + np.array([0.0, 0.0, 0.05])
    f = compute_hand_frame(v, kp, Hand.RIGHT)
    assert f.degenerate and "fallback" in f.note
    _assert_rotation(f.R)
    mcp_dir = (kp[4] - kp[0]) / np.linalg.norm(kp[4] - kp[0])
    np.testing.assert_allclose(f.direction, mcp_dir, atol=1e-9)
    assert f.palm_normal[2] > 0.99


def test_batched_model_output_accepted():
    model = get_hand_model("left")
    out = model(torch.zeros(1, 16, 3))
    f = model.hand_frame(out.vertices[0].numpy(), out.keypoints[0].numpy())
    np.testing.assert_allclose(f.R, np.eye(3), atol=2e-3)  # rest frame of either side is ≈ I
