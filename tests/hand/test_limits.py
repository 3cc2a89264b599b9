"""Anatomical joint limits: decomposition round trip, presets valid, refuse and clamp."""

import numpy as np
import pytest

from handover.hand import (
    JOINT_LIMITS_DEG,
    JointLimitError,
    anatomical_angles_to_theta,
    check_pose,
    clamp_pose,
    finger_preset,
    mirror_axis_angle,
    theta_to_anatomical_angles,
    validate_pose,
)
from handover.hand.limits import LIMITS_RAD
from handover.types import Hand, HandPose, ReceivingGraspType


def _random_valid_angles(rng):
    lo, hi = LIMITS_RAD[1:, :, 0], LIMITS_RAD[1:, :, 1]
    angles = np.zeros((16, 3))
    angles[1:] = rng.uniform(lo, hi)
    return angles


def test_decomposition_round_trip():
    rng = np.random.default_rng(0)
    for side in Hand:
        for _ in range(20):
            angles = _random_valid_angles(rng)
            theta = anatomical_angles_to_theta(angles, side)
            np.testing.assert_allclose(theta_to_anatomical_angles(theta, side), angles, atol=1e-9)
            assert check_pose(theta, side) == []


def test_finger_flexion_curls_towards_palm():
    from handover.hand import get_hand_model

    angles = np.zeros((16, 3))
    angles[4] = np.radians([45.0, 0.0, 0.0])  # middle MCP flexion
    for side in Hand:
        kp0 = get_hand_model(side).pose_hand(HandPose(side, np.zeros((16, 3)), np.zeros(3)))[1]
        kp = get_hand_model(side).pose_hand(HandPose(side, anatomical_angles_to_theta(angles, side), np.zeros(3)))[1]
        assert kp[18, 2] > kp0[18, 2] + 0.05  # the middle tip moved towards +z (palm side)


def test_left_and_right_share_angles_for_mirrored_poses():
    theta_r = finger_preset(ReceivingGraspType.POWER, Hand.RIGHT)
    theta_l = finger_preset(ReceivingGraspType.POWER, Hand.LEFT)
    np.testing.assert_allclose(theta_l, mirror_axis_angle(theta_r), atol=1e-12)
    np.testing.assert_allclose(theta_to_anatomical_angles(theta_l, "left"), theta_to_anatomical_angles(theta_r), atol=1e-12)


@pytest.mark.parametrize("grasp", list(ReceivingGraspType))
@pytest.mark.parametrize("side", list(Hand))
def test_presets_within_limits(grasp, side):
    assert check_pose(finger_preset(grasp, side), side) == []


def test_refuse_names_joint_and_range():
    theta = finger_preset(ReceivingGraspType.OPEN_PALM)
    angles = theta_to_anatomical_angles(theta)
    angles[5, 0] = np.radians(140.0)  # middle PIP flexed past 110°
    angles[1, 1] = np.radians(-35.0)  # index MCP adducted past −20°
    bad = anatomical_angles_to_theta(angles)
    violations = check_pose(bad)
    assert {(v.joint_name, v.axis) for v in violations} == {("middle_pip", "flexion"), ("index_mcp", "abduction")}
    with pytest.raises(JointLimitError) as err:
        validate_pose(bad, mode="refuse")
    message = str(err.value)
    assert "middle_pip flexion 140.0 deg not in [-5.0, 110.0] deg" in message
    assert "index_mcp abduction" in message and "[-20.0, 20.0]" in message
    assert isinstance(err.value, ValueError)
    # A HandPose carries its own side.
    with pytest.raises(JointLimitError):
        validate_pose(HandPose(Hand.LEFT, mirror_axis_angle(bad), np.zeros(3)))


def test_clamp_round_trips():
    rng = np.random.default_rng(1)
    for side in Hand:
        for _ in range(20):
            theta = rng.standard_normal((16, 3)) * 0.8
            clamped = validate_pose(theta, side, mode="clamp")
            assert check_pose(clamped, side) == []
            np.testing.assert_array_equal(clamped[0], theta[0])  # the root is never limited
            # Clamping is idempotent, and angles already inside stay unchanged.
            np.testing.assert_allclose(clamp_pose(clamped, side), clamped, atol=1e-12)
            a, c = theta_to_anatomical_angles(theta, side), theta_to_anatomical_angles(clamped, side)
            inside = (a >= LIMITS_RAD[..., 0]) & (a <= LIMITS_RAD[..., 1])
            np.testing.assert_allclose(c[inside], a[inside], atol=1e-9)
    valid = finger_preset(ReceivingGraspType.PRECISION)
    assert np.array_equal(clamp_pose(valid), valid)
    assert validate_pose(valid) is not None


def test_limits_table_is_complete_and_ordered():
    assert sorted(JOINT_LIMITS_DEG) == list(range(1, 16))
    for axes in JOINT_LIMITS_DEG.values():
        assert len(axes) == 3 and all(lo < 0 < hi for lo, hi in axes)
    with pytest.raises(ValueError):
        validate_pose(np.zeros((16, 3)), mode="ignore")
    with pytest.raises(ValueError):
        check_pose(np.zeros((15, 3)))
