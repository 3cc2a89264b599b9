"""Where a receiving hand's fingers go when it closes on an object (handover.hand.closing)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from handover.grasping.matching import matching_transform
from handover.hand import get_hand_model, sample_receiving_hand
from handover.hand.closing import closing_sweep_vertices
from handover.imagery.prior import prior_imagined_hand
from handover.objects import load_object


def _can_in_a_right_hand(seed: int):
    """A receiving right hand and the surface points of a can where the matching puts it
    in that hand (the receiving-pose prior's configuration)."""
    obj = load_object("can")
    real = sample_receiving_hand(seed, side="right", beta=np.zeros(10))
    H = matching_transform(prior_imagined_hand(obj, "right", real.grasp_type).frame_O, real.frame)
    points_O = np.asarray(obj.sample_point_cloud(1024, 0).points_O_m)
    return real, points_O @ H[:3, :3].T + H[:3, 3]


def _touched(hand_points: np.ndarray, object_points: np.ndarray, within_m: float = 0.006) -> int:
    """How many of the object's points lie within ``within_m`` of the hand's."""
    return int((cKDTree(hand_points).query(object_points)[0] < within_m).sum())


@pytest.mark.parametrize("seed", [3, 34])
def test_a_closing_hand_reaches_round_what_it_takes(seed):
    # The open hand touches the can's surface in a patch; closing, its fingers wrap it:
    # the gripper must keep clear of where they go, not only of where they wait.
    real, points = _can_in_a_right_hand(seed)
    seen, _ = get_hand_model("right").pose_hand(real.pose)
    assert _touched(closing_sweep_vertices(real.pose, points), points) >= 2 * _touched(seen, points) + 100


def test_a_hand_meets_an_object_held_a_little_way_off_it():
    # Held 3 cm further out than the matching put it, the can touches the open hand
    # nowhere; the hand moves to meet it and closes on it.
    real, points = _can_in_a_right_hand(34)
    points = points + 0.03 * real.frame.palm_normal
    seen, _ = get_hand_model("right").pose_hand(real.pose)
    assert _touched(seen, points) == 0
    assert _touched(closing_sweep_vertices(real.pose, points), points) >= 100


def test_a_hand_with_nothing_within_reach_closes_where_it_is():
    real, points = _can_in_a_right_hand(34)
    seen, _ = get_hand_model("right").pose_hand(real.pose)
    sweep = closing_sweep_vertices(real.pose, points + np.array([0.0, 0.0, 1.0]))
    # The fingers curl in (they reach no further than the open hand spans): the hand does
    # not move to an object out of its reach.
    centre = seen.mean(axis=0)
    assert np.linalg.norm(sweep - centre, axis=1).max() <= np.linalg.norm(seen - centre, axis=1).max() + 0.001


def test_closing_sweep_refuses_bad_input():
    real, points = _can_in_a_right_hand(34)
    with pytest.raises(ValueError, match="non-empty"):
        closing_sweep_vertices(real.pose, np.zeros((0, 3)))
    with pytest.raises(ValueError, match="closure_share"):
        closing_sweep_vertices(real.pose, points, closure_share=0.0)


def test_a_hand_making_way_straightens_its_fingers_and_the_planner_keeps_clear_of_them():
    from handover.hand.closing import opened_hand_pose
    from handover.hand.limits import theta_to_anatomical_angles
    from handover.planning.handover_grasp import hand_obstacle_spheres, observed_hand_obstacles
    from handover.types import HandObservation

    real, _ = _can_in_a_right_hand(3)
    opened = opened_hand_pose(real.pose)
    seen_angles = theta_to_anatomical_angles(real.pose.theta_rad, "right")
    open_angles = theta_to_anatomical_angles(opened.theta_rad, "right")
    # Flexion halfway back towards straight; abduction and the wrist as seen.
    assert np.all(np.abs(open_angles[1:, 0]) <= np.abs(seen_angles[1:, 0]) + 1e-6)
    assert np.abs(open_angles[1:, 0]).sum() < 0.75 * np.abs(seen_angles[1:, 0]).sum()
    np.testing.assert_allclose(open_angles[:, 1:], seen_angles[:, 1:], atol=1e-6)
    np.testing.assert_allclose(opened.theta_rad[0], real.pose.theta_rad[0])
    # The planner's obstacles hold both postures, the opened fingertips covered.
    model = get_hand_model("right")
    seen_vertices, _ = model.pose_hand(real.pose)
    open_vertices, _ = model.pose_hand(opened)
    observation = HandObservation(found=True, pose=real.pose)
    as_seen, _ = observed_hand_obstacles(observation)
    making_way, _ = observed_hand_obstacles(observation, making_way=True)
    assert len(as_seen) == len(seen_vertices) and len(making_way) == 2 * len(seen_vertices)
    spheres = hand_obstacle_spheres(making_way)
    outside = (np.linalg.norm(making_way[:, None] - spheres[None, :, :3], axis=2) - spheres[None, :, 3]).min(axis=1)
    assert outside.max() <= 0.002 + 1e-9
    assert len(spheres) < 1.5 * len(hand_obstacle_spheres(as_seen))  # the cost the planner's model pays
    assert np.linalg.norm(open_vertices - seen_vertices, axis=1).max() > 0.01  # the fingers did move
    with pytest.raises(ValueError, match="open_share"):
        opened_hand_pose(real.pose, open_share=1.5)
