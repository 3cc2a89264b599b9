"""Hand matching: identity, exact recovery of rigid motions, stability under noise."""

import numpy as np
from scipy.spatial.transform import Rotation

from handover.grasping.matching import (
    hand_frame_from_vectors,
    matching_transform,
    place_handover,
    transform_position_and_quaternion,
)


def _random_frame(rng):
    d = rng.normal(size=3)
    p = rng.normal(size=3)
    return hand_frame_from_vectors(rng.normal(size=3) * 0.3, d, p)


def test_identity_when_the_hands_coincide():
    rng = np.random.default_rng(0)
    frame = _random_frame(rng)
    assert np.allclose(matching_transform(frame, frame), np.eye(4), atol=1e-12)


def test_random_rigid_motions_are_recovered_to_1e_9():
    rng = np.random.default_rng(1)
    for _ in range(100):
        imagined = _random_frame(rng)
        X = np.eye(4)
        X[:3, :3] = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
        X[:3, 3] = rng.normal(size=3)
        real = hand_frame_from_vectors(
            X[:3, :3] @ imagined.center_m + X[:3, 3], X[:3, :3] @ imagined.direction, X[:3, :3] @ imagined.palm_normal
        )
        H = matching_transform(imagined, real)
        assert np.max(np.abs(H - X)) < 1e-9
        # The gripper goes with the object: X_WG = H X_OG.
        X_OG = np.eye(4)
        X_OG[:3, 3] = [0.05, -0.02, 0.1]
        placement = place_handover(imagined, real, X_OG)
        assert np.allclose(placement.X_WG, X @ X_OG, atol=1e-9)
        # The paper's position formula and the world-frame quaternion agree with H.
        p_hat, q_hat = transform_position_and_quaternion(H, X_OG[:3, 3], np.array([1.0, 0, 0, 0]))
        assert np.allclose(p_hat, placement.X_WG[:3, 3], atol=1e-9)
        R_hat = Rotation.from_quat([q_hat[1], q_hat[2], q_hat[3], q_hat[0]]).as_matrix()
        assert np.allclose(R_hat, placement.X_WG[:3, :3], atol=1e-9)


def test_stable_under_noisy_and_non_perpendicular_directions():
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(200):
        imagined = _random_frame(rng)
        noise_rad = np.radians(2.0)
        d = imagined.direction + rng.normal(size=3) * noise_rad / np.sqrt(3)
        p = imagined.palm_normal + rng.normal(size=3) * noise_rad / np.sqrt(3) + 0.3 * imagined.direction  # not perpendicular
        real = hand_frame_from_vectors(imagined.center_m, d, p)
        H = matching_transform(imagined, real)
        assert np.allclose(H[:3, :3].T @ H[:3, :3], np.eye(3), atol=1e-12) and np.linalg.det(H[:3, :3]) > 0
        angle = np.degrees(Rotation.from_matrix(H[:3, :3]).magnitude())
        worst = max(worst, angle)
    # The tilt of p towards d is removed by the orthonormalisation; what is left is the noise.
    assert worst < 8.0


def test_degenerate_frame_is_reported_not_nan():
    frame = hand_frame_from_vectors(np.zeros(3), [1.0, 0, 0], [1.0, 0, 0])
    assert frame.degenerate and frame.note
    assert np.all(np.isfinite(frame.R))
