"""Rotation conversions: round trips on random batches and at the awkward angles 0 and π."""

import numpy as np
import pytest
import torch

from handover.hand import rotations as rot


def _random_axis_angle(n, rng, max_angle=np.pi):
    axis = rng.standard_normal((n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return torch.as_tensor(axis * rng.uniform(0, max_angle, (n, 1)))


def test_matrix_is_a_rotation():
    aa = _random_axis_angle(500, np.random.default_rng(0))
    R = rot.axis_angle_to_matrix(aa)
    eye = torch.eye(3, dtype=R.dtype)
    assert torch.allclose(R @ R.transpose(-1, -2), eye.expand_as(R), atol=1e-12)
    assert torch.allclose(torch.linalg.det(R), torch.ones(500, dtype=R.dtype), atol=1e-12)


def test_axis_angle_matrix_round_trip_random():
    aa = _random_axis_angle(1000, np.random.default_rng(1), max_angle=np.pi - 1e-3)
    back = rot.matrix_to_axis_angle(rot.axis_angle_to_matrix(aa))
    assert torch.allclose(back, aa, atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 1e-3, np.pi - 1e-6, np.pi - 1e-9, np.pi])
def test_round_trip_at_zero_and_pi(angle):
    rng = np.random.default_rng(2)
    axis = rng.standard_normal((50, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    aa = torch.as_tensor(axis * angle)
    R = rot.axis_angle_to_matrix(aa)
    back = rot.matrix_to_axis_angle(R)
    assert torch.isfinite(back).all()
    # At exactly π, ω and −ω are the same rotation: compare matrices, and the vectors up to sign.
    assert torch.allclose(rot.axis_angle_to_matrix(back), R, atol=1e-7)
    if angle < np.pi - 1e-3:
        assert torch.allclose(back, aa, atol=1e-9)
    else:
        same = torch.minimum((back - aa).norm(dim=-1), (back + aa).norm(dim=-1))
        assert same.max() < 1e-4


def test_6d_round_trips():
    rng = np.random.default_rng(3)
    aa = _random_axis_angle(300, rng, max_angle=np.pi - 1e-3)
    R = rot.axis_angle_to_matrix(aa)
    six = rot.matrix_to_rotation_6d(R)
    assert six.shape == (300, 6)
    # Zhou et al.: the first two columns.
    assert torch.equal(six[:, :3], R[:, :, 0]) and torch.equal(six[:, 3:], R[:, :, 1])
    assert torch.allclose(rot.rotation_6d_to_matrix(six), R, atol=1e-12)
    assert torch.allclose(rot.rotation_6d_to_axis_angle(rot.axis_angle_to_rotation_6d(aa)), aa, atol=1e-9)
    # Gram–Schmidt accepts any (non-degenerate) 6 numbers and returns a rotation.
    M = rot.rotation_6d_to_matrix(torch.as_tensor(rng.standard_normal((100, 6))))
    assert torch.allclose(M @ M.transpose(-1, -2), torch.eye(3, dtype=M.dtype).expand_as(M), atol=1e-12)
    assert torch.allclose(torch.linalg.det(M), torch.ones(100, dtype=M.dtype), atol=1e-12)
    assert torch.isfinite(rot.rotation_6d_to_matrix(torch.zeros(6))).all()


def test_gradients_finite_at_zero_and_near_pi():
    for angle in (0.0, np.pi - 1e-7):
        aa = torch.tensor([[angle, 0.0, 0.0], [0.0, angle / np.sqrt(2), angle / np.sqrt(2)]], requires_grad=True)
        rot.axis_angle_to_matrix(aa).sum().backward()
        assert torch.isfinite(aa.grad).all()
        R = rot.axis_angle_to_matrix(aa.detach()).requires_grad_()
        rot.matrix_to_axis_angle(R).sum().backward()
        assert torch.isfinite(R.grad).all()
    # At zero the derivative of R w.r.t. ω is the skew generator: dR/dωx = [e_x]×.
    jac = torch.autograd.functional.jacobian(rot.axis_angle_to_matrix, torch.zeros(3, dtype=torch.float64))
    assert torch.allclose(jac[..., 0], rot._skew(torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64)))


def test_numpy_wrappers():
    aa = np.array([[0.1, -0.2, 0.3], [0.0, 0.0, 0.0]])
    R = rot.axis_angle_to_matrix_np(aa)
    assert R.dtype == np.float64 and R.shape == (2, 3, 3)
    np.testing.assert_allclose(rot.matrix_to_axis_angle_np(R), aa, atol=1e-12)
    np.testing.assert_allclose(rot.rotation_6d_to_axis_angle_np(rot.axis_angle_to_rotation_6d_np(aa)), aa, atol=1e-12)
    np.testing.assert_allclose(rot.rotation_6d_to_matrix_np(rot.matrix_to_rotation_6d_np(R)), R, atol=1e-12)
