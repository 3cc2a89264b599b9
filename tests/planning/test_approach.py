"""The final approach's line into the hand: along the palm's normal when the fingers leave
it open, around a finger that stands in the way, and never through an enclosing hand."""

import numpy as np
import pytest

from handover.planning.approach import hemisphere_directions, rank_approaches

PALM_NORMAL = np.array([0.0, 0.0, 1.0])


def _grid(x, y, z):
    return np.array(np.meshgrid(x, y, z, indexing="ij")).reshape(3, -1).T


PALM = _grid(np.linspace(-0.05, 0.05, 21), np.linspace(-0.04, 0.04, 17), [0.0])
OBJECT = _grid(np.linspace(-0.02, 0.02, 5), np.linspace(-0.02, 0.02, 5), np.linspace(0.003, 0.04, 6))  # resting on it


def test_directions_cover_the_hemisphere_around_the_axis_axis_first():
    u = hemisphere_directions(np.array([0.0, 1.0, 1.0]), 48)
    axis = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    assert np.allclose(u[0], axis) and np.allclose(np.linalg.norm(u, axis=1), 1.0)
    assert np.all(u @ axis >= -1e-9) and (u @ axis).min() < 0.1  # down to the rim


def test_an_open_palm_takes_the_object_straight_down_its_normal():
    options = rank_approaches(OBJECT, PALM, PALM_NORMAL, gripper_back_W=np.array([1.0, 0.0, 0.0]))
    assert options and options[0].direction_W @ PALM_NORMAL > 0.95
    assert options[0].contact_run_m <= 0.01 and options[0].distance_m == 0.08


def test_a_finger_raised_beside_the_object_turns_lines_towards_it_away():
    finger = _grid([0.032], np.linspace(-0.01, 0.01, 5), np.linspace(0.0, 0.09, 19))  # a post 1.2 cm off its side
    options = rank_approaches(OBJECT, np.vstack([PALM, finger]), PALM_NORMAL, gripper_back_W=np.array([1.0, 0.0, 0.0]))
    assert options and options[0].direction_W @ PALM_NORMAL > 0.95  # still straight in along the palm's normal
    # A line slanting into the post brushes it on the way: ranked below, or dropped.
    into_post = [o for o in options if o.direction_W[0] > 0.5 and abs(o.direction_W[1]) < 0.2]
    assert all(o.contact_run_m > 0.0 and o.preference < options[0].preference for o in into_post)


def test_a_closed_hand_around_the_object_has_no_way_in():
    shell = []
    for axis in range(3):
        for side in (-0.045, 0.045):
            face = _grid(*[np.linspace(-0.045, 0.045, 19) if a != axis else [side] for a in range(3)])
            shell.append(face + np.array([0.0, 0.0, 0.02]))
    assert rank_approaches(OBJECT, np.vstack(shell), PALM_NORMAL, gripper_back_W=np.array([1.0, 0.0, 0.0])) == []


def _cupped_hand(wall_height_m: float) -> np.ndarray:
    """The palm with four walls 1 cm thick round the object, 6 mm off its sides: fingers
    curled up round a bowl."""
    z = np.linspace(0.0, wall_height_m, int(round(wall_height_m / 0.005)) + 1)
    span = np.linspace(-0.036, 0.036, 15)
    walls = [_grid([x], span, z) for x in (-0.036, -0.026, 0.026, 0.036)]
    walls += [_grid(span, [y], z) for y in (-0.036, -0.026, 0.026, 0.036)]
    return np.vstack([PALM, *walls])


def test_an_object_deep_in_a_cupped_hand_comes_straight_down_past_the_fingers_untouched():
    back = np.array([1.0, 0.0, 0.0])
    options = rank_approaches(OBJECT, _cupped_hand(0.07), PALM_NORMAL, gripper_back_W=back)
    # No line runs under 5 cm near the fingers; straight down the palm's normal runs 7 cm
    # past them, never closer than where it ends, and is kept.
    assert options and all(o.contact_run_m > 0.05 for o in options)
    assert options[0].direction_W @ PALM_NORMAL > 0.95 and options[0].contact_run_m <= 0.075
    # Fingers twice as tall: no way in short of 10 cm past them.
    assert rank_approaches(OBJECT, _cupped_hand(0.14), PALM_NORMAL, gripper_back_W=back) == []


def test_no_line_runs_the_object_over_the_forearm():
    # A forearm lying 4 cm above the object along x blocks the lines straight up the palm's
    # normal; the lines kept all keep the object 1 cm off it.
    from handover.planning.approach import capsule_clearance

    forearm = (np.array([-0.2, 0.0, 0.09]), np.array([0.2, 0.0, 0.09]), 0.03)
    options = rank_approaches(OBJECT, PALM, PALM_NORMAL, gripper_back_W=np.array([1.0, 0.0, 0.0]), forearm_W=forearm)
    free = rank_approaches(OBJECT, PALM, PALM_NORMAL, gripper_back_W=np.array([1.0, 0.0, 0.0]))
    assert free[0].direction_W @ PALM_NORMAL > 0.95
    assert options and options[0].direction_W @ PALM_NORMAL < 0.95
    for o in options:
        offsets = np.arange(0.0, o.distance_m + 1e-9, 0.005)
        moved = OBJECT[None] + offsets[:, None, None] * o.direction_W
        assert capsule_clearance(moved, forearm).min() >= 0.01


def test_capsule_clearance_is_the_distance_to_the_capsule():
    from handover.planning.approach import capsule_clearance

    capsule = (np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.1)
    points = np.array([[[0.5, 0.3, 0.0], [1.2, 0.0, 0.0]], [[-0.3, 0.0, 0.4], [0.5, 0.05, 0.0]]])
    assert np.allclose(capsule_clearance(points, capsule), [0.1, -0.05])


@pytest.mark.parametrize("finger_height_m", [0.0, 0.075])  # beside the object; over it, where the lines start
def test_the_lines_are_those_a_sweep_of_every_offset_finds(finger_height_m):
    # rank_approaches searches only the offsets a line's start and run need, and only the
    # object points that can come near the hand; sweeping every point over every offset
    # along every line (the plain way) must give the same lines.
    from scipy.spatial import cKDTree

    from handover.planning.approach import sweep_clearance

    rng = np.random.default_rng(7)
    finger = _grid([0.03], np.linspace(-0.03, 0.03, 13), np.linspace(0.0, 0.05, 11)) + [0.0, 0.0, finger_height_m]
    hand = np.vstack([PALM, finger]) + rng.normal(0.0, 0.002, (len(PALM) + len(finger), 3))
    back = np.array([1.0, 0.0, 0.3])
    got = rank_approaches(OBJECT, hand, PALM_NORMAL, gripper_back_W=back)
    tree, offsets, want = cKDTree(hand), np.arange(0.0, 0.16 + 1e-9, 0.005), []
    for u in np.vstack([hemisphere_directions(PALM_NORMAL, 48), back / np.linalg.norm(back)]):
        clearance = sweep_clearance(tree, OBJECT, u, offsets, up_to_m=0.021)
        for distance in (0.08, 0.12, 0.16):
            on_path = clearance[offsets <= distance + 1e-9]
            if on_path[-1] < 0.02:
                continue
            close = np.flatnonzero(on_path < 0.008)
            run = float(offsets[close[-1]]) if len(close) else 0.0
            if run <= 0.05:
                want.append((tuple(u), distance, run))
            break
    assert len(got) > 5 and any(o.contact_run_m > 0 for o in got)
    assert sorted((tuple(o.direction_W), o.distance_m, o.contact_run_m) for o in got) == sorted(want)
    with pytest.raises(ValueError, match="non-empty"):
        rank_approaches(np.zeros((0, 3)), hand, PALM_NORMAL, gripper_back_W=back)
