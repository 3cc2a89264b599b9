"""An object's symmetries, and an imagined hand carried with the object as it turns."""

import numpy as np

from handover.grasping.matching import turned_imagined_hand
from handover.hand import get_hand_model
from handover.imagery.prior import prior_imagined_hand
from handover.objects import load_object
from handover.objects.symmetry import object_symmetries


def _axis_and_angle(X):
    R = X[:3, :3]
    angle = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
    w, v = np.linalg.eig(R)
    axis = np.real(v[:, np.argmin(np.abs(w - 1.0))])
    return np.abs(axis), round(angle)


def test_a_can_turns_about_its_axis_a_screwdriver_about_its_shaft_and_a_hammer_not_at_all():
    can = [_axis_and_angle(X) for X in object_symmetries(load_object("can"))]
    assert sorted(a for _, a in can) == [90, 90, 180] and all(np.allclose(axis, [0, 0, 1], atol=1e-6) for axis, _ in can)
    (axis, angle), = [_axis_and_angle(X) for X in object_symmetries(load_object("screwdriver"))]
    assert angle == 180 and np.allclose(axis, [1, 0, 0], atol=1e-6)
    # ... about the shaft itself, not the frame's x axis on the table.
    X = object_symmetries(load_object("screwdriver"))[0]
    shaft_point = np.array([0.15, 0.0, 0.014])
    assert np.allclose(X[:3, :3] @ shaft_point + X[:3, 3], shaft_point, atol=1e-6)
    assert object_symmetries(load_object("hammer")) == ()  # its head has a face and a claw
    assert object_symmetries(load_object("scissors")) == ()  # the two finger loops differ


def test_a_hand_turned_with_the_object_holds_it_as_before():
    obj = load_object("screwdriver")
    hand = prior_imagined_hand(obj, "left", "power")
    X = object_symmetries(obj)[0]
    turned = turned_imagined_hand(hand, X)
    # Its pose, posed by the hand model, is its surface; its frame turned with it.
    vertices, keypoints = get_hand_model(turned.side).pose_hand(turned.pose_O)
    assert np.allclose(vertices, turned.vertices_O_m, atol=1e-9) and np.allclose(keypoints, turned.keypoints_O_m, atol=1e-9)
    assert np.allclose(turned.frame_O.palm_normal, X[:3, :3] @ hand.frame_O.palm_normal)
    assert not np.allclose(turned.vertices_O_m, hand.vertices_O_m, atol=0.01)  # it did move
    # The same distances to the object's surface: the same hold, from the other side.
    surface = obj.sample_point_cloud(20000, 0).points_O_m

    def gaps(v):
        return np.sort(np.min(np.linalg.norm(v[::25, None] - surface[None], axis=-1), axis=1))

    assert np.abs(gaps(turned.vertices_O_m) - gaps(hand.vertices_O_m)).max() < 0.002
