"""Where a receiving hand's fingers go when it closes on an object held out to it.

A person takes an object by opening the hand a little to make way for it, then flexing
the fingers until they wrap it. The robot's gripper must keep clear of where the fingers
will go, not only of where they are while the hand waits: the fingers of a hand wrapping
a can sweep round to the gripper's fingertips. This predicts that sweep from the
perceived hand pose and the object's pose: the flexion joints open by ``OPEN_SHARE``
back towards straight, then close in steps towards most of their anatomical range; a
joint stops once the segment it moves, or one beyond it on the finger, touches the
object, and the joints beyond keep closing until their own segments meet it (a handle
met by the proximal phalanx is wrapped by the middle and distal ones).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import torch
from scipy.spatial import cKDTree

from handover.hand.limits import LIMITS_RAD, STRAIGHTEST_FLEXION_RAD, anatomical_angles_to_theta, theta_to_anatomical_angles
from handover.hand.skeleton import DIGIT_JOINTS
from handover.types import Hand, HandPose

# A gripping hand heads for most of its flexion range (the share a power grip reaches
# before the fingers meet the object or each other); it first opens this share of the
# way back to straight to let the object in.
CLOSURE_SHARE = 0.85
OPEN_SHARE = 0.5
CLOSING_STEPS = 8
# A segment within this of the object's surface has met it; the fingers then press on
# this much further (a grip squeezes: the finger pads give).
CONTACT_DISTANCE_M = 0.004
SQUEEZE_RAD = 0.12
# The hand meets the object as it closes: the arm carries it across the gap between them
# and presses this far on (a person's hand meets what is held out to it), palm first when
# the palm is within a hand's breadth of it (a power grip), else where the hand is nearest,
# when that is within reach; an object farther off is not taken.
MEET_PRESS_M = 0.008
PALM_MEET_REACH_M = 0.08
MEET_REACH_M = 0.10
# Every VERTEX_STRIDE-th vertex of each part is posed: the sweep is judged against a
# margin of a centimetre or more, and the mesh's vertices lie a few millimetres apart.
VERTEX_STRIDE = 2


@functools.lru_cache(maxsize=2)
def _posed_vertex_ids(side: Hand) -> tuple[np.ndarray, np.ndarray, dict[int, np.ndarray]]:
    """The vertices posed (ids into the hand mesh), and, as indices into those, the palm's
    and each finger segment's (by the hand joint that moves it, 1..15): a vertex belongs
    to the part that moves it most (largest skinning weight)."""
    from handover.hand import get_hand_model

    owner = get_hand_model(side).lbs_weights.numpy().argmax(axis=1)
    joints = [j for chain in DIGIT_JOINTS.values() for j in chain]
    parts = [np.flatnonzero(owner == j)[::VERTEX_STRIDE] for j in [0, *joints]]
    bounds = np.cumsum([0] + [len(p) for p in parts])
    segments = {j: np.arange(bounds[k + 1], bounds[k + 2]) for k, j in enumerate(joints)}
    return np.concatenate(parts), np.arange(bounds[0], bounds[1]), segments


def _opened_flexion(angles: np.ndarray, open_share: float) -> np.ndarray:
    """The flexion joints ``open_share`` of the way back to their straightest
    (``limits.STRAIGHTEST_FLEXION_RAD``), from anatomical ``angles`` (16, 3)."""
    return angles[1:, 0] + open_share * (STRAIGHTEST_FLEXION_RAD[1:] - angles[1:, 0])


def opened_hand_pose(pose: HandPose, open_share: float = OPEN_SHARE) -> HandPose:
    """The hand as it makes way for an object coming into it: its flexion opened
    ``open_share`` of the way back to straight, everything else as seen."""
    if not 0.0 <= open_share <= 1.0:
        raise ValueError(f"opened_hand_pose needs 0 <= open_share <= 1, got {open_share}")
    side = Hand(pose.side)
    angles = theta_to_anatomical_angles(pose.theta_rad, side)
    angles[1:, 0] = _opened_flexion(angles, open_share)
    theta = anatomical_angles_to_theta(angles, side, root_axis_angle=pose.theta_rad[0])
    return dataclasses.replace(pose, theta_rad=theta)


def closing_sweep_vertices(pose: HandPose, object_points: np.ndarray, *, closure_share: float = CLOSURE_SHARE,
                           open_share: float = OPEN_SHARE, steps: int = CLOSING_STEPS,
                           contact_m: float = CONTACT_DISTANCE_M, squeeze_rad: float = SQUEEZE_RAD,
                           meet_press_m: float = MEET_PRESS_M) -> np.ndarray:
    """Points of the hand as seen, and of its fingers at every step of opening to let the
    object in and closing on ``object_points`` (M, 3; the frame of ``pose``), then
    squeezing ``squeeze_rad`` past where each joint met it; the hand meanwhile moves across
    the gap to the object and ``meet_press_m`` on. (Every ``VERTEX_STRIDE``-th mesh vertex.)"""
    from handover.hand import get_hand_model

    if not 0.0 < closure_share <= 1.0 or not 0.0 <= open_share <= 1.0 or steps < 1:
        raise ValueError("closing_sweep_vertices needs 0 < closure_share <= 1, 0 <= open_share <= 1 and steps >= 1, got "
                         f"{closure_share}, {open_share} and {steps}")
    points = np.asarray(object_points, float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError(f"object_points must be a non-empty (M, 3) array, got shape {points.shape}")
    side = Hand(pose.side)
    model = get_hand_model(side)
    ids, palm, segments = _posed_vertex_ids(side)
    vertex_ids = torch.as_tensor(ids)
    tree = cKDTree(points)
    angles = theta_to_anatomical_angles(pose.theta_rad, side)
    upper = LIMITS_RAD[1:, 0, 1]

    def posed(flexion_rad, offset_W):
        a = angles.copy()
        if flexion_rad is not None:
            a[1:, 0] = flexion_rad
        theta = anatomical_angles_to_theta(a, side, root_axis_angle=pose.theta_rad[0])
        with torch.no_grad():
            out = model.forward(torch.as_tensor(theta, dtype=torch.float32),
                                torch.as_tensor(pose.translation_m + offset_W, dtype=torch.float32),
                                torch.as_tensor(pose.beta, dtype=torch.float32), vertex_ids=vertex_ids)
        return out.vertices[0].numpy().astype(float)

    seen = posed(None, np.zeros(3))
    # The hand's move to meet the object: across the palm's gap (or the hand's nearest
    # point's) and a little on.
    distance, nearest = tree.query(seen)
    mover = palm[int(np.argmin(distance[palm]))]
    if distance[mover] > PALM_MEET_REACH_M:
        mover = int(np.argmin(distance))
    gap = points[nearest[mover]] - seen[mover]
    meet = np.zeros(3)
    if distance[mover] <= MEET_REACH_M:
        meet = gap + meet_press_m * gap / max(float(np.linalg.norm(gap)), 1e-9)

    flexion = _opened_flexion(angles, open_share)  # opened: where the closing starts
    step = (angles[1:, 0] + closure_share * (upper - angles[1:, 0]) - flexion) / steps
    moving = np.ones(15, dtype=bool)
    fingers = np.concatenate(list(segments.values()))
    kept = [seen]
    for k in range(steps + 1):
        offset = meet * min(1.0, k / max(1, steps // 2))  # met halfway through the closing
        vertices = posed(flexion, offset)
        kept.append(vertices[fingers])
        touching = {j for j, at in segments.items()
                    if tree.query(vertices[at], distance_upper_bound=contact_m)[0].min() <= contact_m}
        for chain in DIGIT_JOINTS.values():
            for i, j in enumerate(chain):
                if not touching.isdisjoint(chain[i:]):
                    moving[j - 1] = False
        if not moving.any() or k == steps:
            break
        flexion = flexion + np.where(moving, step, 0.0)
    # Every finger stopped before the hand had met the object: the hand goes on across the
    # gap with them as they are (a person's arm completes the move).
    half = max(1, steps // 2)
    for k_rest in range(k + 1, half + 1):
        kept.append(posed(flexion, meet * k_rest / half)[fingers])
    kept.append(posed(np.minimum(flexion + np.where(moving, 0.0, squeeze_rad), upper), meet)[fingers])
    return np.concatenate(kept)
