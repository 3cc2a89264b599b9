"""Batched, differentiable rotation conversions (torch), with numpy wrappers.

Representations
---------------
* axis-angle ``(..., 3)``: direction = axis, norm = angle in radians (MANO's θ rows).
* rotation matrix ``(..., 3, 3)``: acts on column vectors, ``p' = R @ p``.
* 6D ``(..., 6)`` after Zhou et al., "On the Continuity of Rotation Representations in
  Neural Networks", CVPR 2019: the first two COLUMNS of R, laid out as
  ``(R00, R10, R20, R01, R11, R21)``; Gram–Schmidt turns any 6 numbers with independent
  halves back into a rotation. (pytorch3d keeps the first two *rows* instead; the two
  conventions are transposes of each other, so do not mix them.)

Every function is written so that gradients stay finite at the awkward points: the zero
rotation (where ``sin θ / θ`` is 0/0) and θ = π (where the axis of ``log R`` flips).
"""

from __future__ import annotations

import numpy as np
import torch

# Below this angle the closed forms lose precision (and their gradients divide by ~0),
# so Taylor series take over; 1e-3 rad keeps the truncation error under 1e-13.
_SMALL_ANGLE_RAD = 1e-3


def _skew(v: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 3, 3) cross-product matrix, ``skew(a) @ b == a x b``."""
    x, y, z = v.unbind(-1)
    zero = torch.zeros_like(x)
    return torch.stack(
        (zero, -z, y, z, zero, -x, -y, x, zero),
        dim=-1,
    ).reshape(v.shape[:-1] + (3, 3))


def axis_angle_to_matrix(axis_angle: torch.Tensor) -> torch.Tensor:
    """Rodrigues' formula, R = I + A K + B K², K = skew(ω), A = sin θ/θ, B = (1 − cos θ)/θ².

    Near θ = 0 the coefficients come from their Taylor series so value and gradient are
    exact there (a hand model starts many optimisations at the zero pose)."""
    theta_sq = (axis_angle * axis_angle).sum(-1)
    small = theta_sq < _SMALL_ANGLE_RAD**2
    # A "safe" angle keeps the unused branch of torch.where free of 0/0, whose NaN
    # gradient would otherwise leak through.
    theta_safe = torch.sqrt(torch.where(small, torch.ones_like(theta_sq), theta_sq))
    a_coef = torch.where(small, 1.0 - theta_sq / 6.0 + theta_sq**2 / 120.0, torch.sin(theta_safe) / theta_safe)
    b_coef = torch.where(
        small, 0.5 - theta_sq / 24.0 + theta_sq**2 / 720.0, (1.0 - torch.cos(theta_safe)) / theta_safe**2
    )
    k = _skew(axis_angle)
    eye = torch.eye(3, dtype=axis_angle.dtype, device=axis_angle.device).expand(k.shape)
    return eye + a_coef[..., None, None] * k + b_coef[..., None, None] * (k @ k)


def matrix_to_quaternion(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 4) unit quaternion (w, x, y, z) with w >= 0.

    Shepperd's method: of the four algebraically equivalent formulas, use the one whose
    divisor (|w|, |x|, |y| or |z| times 4) is largest, so no branch divides by a small
    number — this is what keeps the conversion accurate at θ ≈ π where w → 0."""
    m = matrix
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    # 4 q_i^2 for each component; clamp so sqrt never sees a rounding-negative number.
    four_sq = torch.stack(
        (1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22, 1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22), dim=-1
    )
    four_q = 2.0 * torch.sqrt(torch.clamp(four_sq, min=1e-12))  # 4|q_i|
    candidates = torch.stack(
        (
            torch.stack((four_q[..., 0] ** 2 / 4.0, m21 - m12, m02 - m20, m10 - m01), dim=-1) / four_q[..., 0:1],
            torch.stack((m21 - m12, four_q[..., 1] ** 2 / 4.0, m10 + m01, m02 + m20), dim=-1) / four_q[..., 1:2],
            torch.stack((m02 - m20, m10 + m01, four_q[..., 2] ** 2 / 4.0, m12 + m21), dim=-1) / four_q[..., 2:3],
            torch.stack((m10 - m01, m20 + m02, m21 + m12, four_q[..., 3] ** 2 / 4.0), dim=-1) / four_q[..., 3:4],
        ),
        dim=-2,
    )  # (..., 4 candidates, 4)
    best = four_sq.argmax(dim=-1)
    quat = torch.gather(candidates, -2, best[..., None, None].expand(best.shape + (1, 4))).squeeze(-2)
    quat = quat / torch.linalg.norm(quat, dim=-1, keepdim=True)
    # q and -q are the same rotation; w >= 0 picks the angle in [0, π].
    return torch.where(quat[..., :1] < 0, -quat, quat)


def quaternion_to_axis_angle(quat: torch.Tensor) -> torch.Tensor:
    """(..., 4) (w, x, y, z) -> (..., 3); angle = 2 atan2(|v|, w), small-angle series below 1e-3."""
    v = quat[..., 1:]
    v_norm_sq = (v * v).sum(-1)
    v_norm = torch.sqrt(torch.clamp(v_norm_sq, min=1e-30))
    half_angle = torch.atan2(v_norm, quat[..., 0])
    angle = 2.0 * half_angle
    small = angle.abs() < _SMALL_ANGLE_RAD
    angle_safe = torch.where(small, torch.ones_like(angle), angle)
    # ω = v * angle / sin(angle/2); series of angle / sin(angle/2) = 2 + angle²/24.
    scale = torch.where(small, 2.0 + angle**2 / 24.0, angle_safe / torch.sin(angle_safe / 2.0))
    return v * scale[..., None]


def matrix_to_axis_angle(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 3), angle in [0, π]; via the quaternion for stability near π."""
    return quaternion_to_axis_angle(matrix_to_quaternion(matrix))


def matrix_to_rotation_6d(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6): the first two columns, column 0 first (Zhou et al. 2019)."""
    return torch.cat((matrix[..., :, 0], matrix[..., :, 1]), dim=-1)


def rotation_6d_to_matrix(rot6d: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) by Gram–Schmidt: b1 = a1/|a1|, b2 ∝ a2 − (b1·a2) b1, b3 = b1 × b2.

    ``eps`` bounds the normalising divisions so degenerate input (zeros, parallel
    halves) gives a finite, if arbitrary, result instead of NaN."""
    a1, a2 = rot6d[..., :3], rot6d[..., 3:]
    b1 = a1 / torch.clamp(torch.linalg.norm(a1, dim=-1, keepdim=True), min=eps)
    a2_perp = a2 - (b1 * a2).sum(-1, keepdim=True) * b1
    b2 = a2_perp / torch.clamp(torch.linalg.norm(a2_perp, dim=-1, keepdim=True), min=eps)
    b3 = torch.linalg.cross(b1, b2, dim=-1)
    return torch.stack((b1, b2, b3), dim=-1)


def axis_angle_to_rotation_6d(axis_angle: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 6)."""
    return matrix_to_rotation_6d(axis_angle_to_matrix(axis_angle))


def rotation_6d_to_axis_angle(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3)."""
    return matrix_to_axis_angle(rotation_6d_to_matrix(rot6d))


# --- numpy convenience wrappers (float64 in, float64 out) -------------------------------


def _np_call(fn, x) -> np.ndarray:
    return fn(torch.as_tensor(np.asarray(x, dtype=np.float64))).numpy()


def axis_angle_to_matrix_np(axis_angle) -> np.ndarray:
    return _np_call(axis_angle_to_matrix, axis_angle)


def matrix_to_axis_angle_np(matrix) -> np.ndarray:
    return _np_call(matrix_to_axis_angle, matrix)


def matrix_to_rotation_6d_np(matrix) -> np.ndarray:
    return _np_call(matrix_to_rotation_6d, matrix)


def rotation_6d_to_matrix_np(rot6d) -> np.ndarray:
    return _np_call(rotation_6d_to_matrix, rot6d)


def axis_angle_to_rotation_6d_np(axis_angle) -> np.ndarray:
    return _np_call(axis_angle_to_rotation_6d, axis_angle)


def rotation_6d_to_axis_angle_np(rot6d) -> np.ndarray:
    return _np_call(rotation_6d_to_axis_angle, rot6d)
