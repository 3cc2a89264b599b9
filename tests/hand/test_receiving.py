"""Receiving hands: presets, wrist conventions, and the seeded world-frame sampler."""

import numpy as np
import pytest

from handover.hand import check_pose, get_hand_model, receiving_hand_pose, sample_receiving_hand, wrist_rotation
from handover.hand.frame import palm_normal_from_keypoints
from handover.hand.receiving import MAX_REACH_M, WRIST_RANGES_RAD, check_wrist_angles, neutral_forearm_rotation
from handover.types import Hand, ReceivingGraspType

SEEDS = range(24)


@pytest.fixture(scope="module")
def samples():
    return [sample_receiving_hand(seed) for seed in SEEDS]


def test_reproducible():
    a, b = sample_receiving_hand(123), sample_receiving_hand(np.random.default_rng(123))
    assert a.side == b.side and a.grasp_type == b.grasp_type
    for name in ("wrist_angles_rad", "X_WF", "keypoints_W_m", "vertices_W_m"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.pose.theta_rad, b.pose.theta_rad)
    c = sample_receiving_hand(124)
    assert not np.array_equal(a.keypoints_W_m, c.keypoints_W_m)


def test_sampled_hands_in_workspace_and_ranges(samples):
    sides, grasps = set(), set()
    for h in samples:
        sides.add(h.side)
        grasps.add(h.grasp_type)
        c = h.frame.center_m
        np.testing.assert_allclose(c, h.vertices_W_m.mean(0), atol=1e-9)
        assert 0.50 <= c[0] <= 0.75 and -0.30 <= c[1] <= 0.30 and 0.12 <= c[2] <= 0.40, c
        assert np.linalg.norm(c) <= MAX_REACH_M
        assert h.vertices_W_m[:, 2].min() > 0.0  # above the table top
        assert check_wrist_angles(h.wrist_angles_rad) == []
        assert np.all(h.wrist_angles_rad >= WRIST_RANGES_RAD[:, 0]) and np.all(h.wrist_angles_rad <= WRIST_RANGES_RAD[:, 1])
        assert check_pose(h.pose) == []
        assert h.pose.side == h.side
        # The HandPose reproduces the stored geometry, and the wrist sits at the forearm origin.
        v, kp = get_hand_model(h.side).pose_hand(h.pose)
        np.testing.assert_allclose(kp, h.keypoints_W_m, atol=1e-9)
        np.testing.assert_allclose(kp[0], h.X_WF[:3, 3], atol=1e-9)
        # The forearm comes from the person's side (+x) and the fingers point towards the robot.
        assert h.forearm_axis_W[0] > 0.7
        np.testing.assert_allclose(h.elbow_W_m, kp[0] + h.forearm_length_m * h.forearm_axis_W)
        # In plan view (the hand may be above or below the robot's base height).
        towards_robot = -c[:2] / np.linalg.norm(c[:2])
        hand_axis = kp[4, :2] - kp[0, :2]  # wrist → middle MCP
        assert hand_axis @ towards_robot > 0.6 * np.linalg.norm(hand_axis)
        if h.grasp_type == ReceivingGraspType.OPEN_PALM:  # curled grasps bend d towards the palm
            assert h.frame.direction[:2] @ towards_robot > 0.6 * np.linalg.norm(h.frame.direction[:2])
        # The same side's arm: right hands mostly at y > 0 (the person's right, facing −x).
        assert (c[1] > -0.10) if h.side == Hand.RIGHT else (c[1] < 0.10)
        palm = palm_normal_from_keypoints(kp, h.side)
        palm /= np.linalg.norm(palm)
        if h.grasp_type == ReceivingGraspType.OPEN_PALM:
            assert palm[2] > 0.6  # palm up
        else:
            assert palm[2] > -0.5  # sideways or up, never turned down
    assert sides == set(Hand) and grasps == set(ReceivingGraspType)


@pytest.mark.parametrize("grasp", list(ReceivingGraspType))
@pytest.mark.parametrize("side", list(Hand))
def test_requested_side_and_grasp(side, grasp):
    h = sample_receiving_hand(7, side=side, grasp_type=grasp)
    assert h.side == side and h.grasp_type == grasp
    assert check_pose(h.pose) == []


def test_wrist_conventions():
    z = np.zeros(3)
    for side in Hand:
        np.testing.assert_allclose(wrist_rotation(side, z), np.eye(3))
        R_WF = neutral_forearm_rotation(side)
        thumb_dir = np.array([0.0, -1.0, 0.0]) if side == Hand.RIGHT else np.array([0.0, 1.0, 0.0])
        np.testing.assert_allclose(R_WF @ thumb_dir, [0.0, 0.0, 1.0], atol=1e-12)  # neutral: thumb up
        np.testing.assert_allclose(R_WF @ [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], atol=1e-12)  # fingers at the robot
        # Full supination turns the palm (+z of the hand) up, for either side.
        palm_up = R_WF @ wrist_rotation(side, [np.pi / 2, 0.0, 0.0]) @ [0.0, 0.0, 1.0]
        np.testing.assert_allclose(palm_up, [0.0, 0.0, 1.0], atol=1e-12)
        # Flexion moves the fingers towards the palm side; radial deviation towards the thumb.
        np.testing.assert_allclose(wrist_rotation(side, [0.0, 0.3, 0.0]) @ [1.0, 0, 0] @ [0, 0, 1.0], np.sin(0.3))
        np.testing.assert_allclose(wrist_rotation(side, [0.0, 0.0, 0.3]) @ [1.0, 0, 0] @ thumb_dir, np.sin(0.3))


def test_receiving_hand_pose_refuses_out_of_range_wrist():
    X = np.eye(4)
    X[:3, :3] = neutral_forearm_rotation("right")
    with pytest.raises(ValueError, match="pronation_supination"):
        receiving_hand_pose("right", "open_palm", np.radians([95.0, 0.0, 0.0]), X)
    pose = receiving_hand_pose("right", "open_palm", np.radians([80.0, -10.0, 5.0]), X)
    assert pose.theta_rad.shape == (16, 3)
