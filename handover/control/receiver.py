"""The simulated receiver's behaviour as plain numpy: hold the hand out in its receiving
shape, and when the object touches the hand, close the fingers around it the way a person
takes an object (all flexion joints towards full flexion; the joint torque limits decide
the grip, so the fingers stop where they meet the object)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handover.hand import theta_to_anatomical_angles
from handover.hand.limits import LIMITS_RAD
from handover.modelgen.receiver_hand import receiver_joints
from handover.types import Hand


def receiver_joint_positions(theta_rad: np.ndarray, side: Hand | str) -> np.ndarray:
    """The simulated hand's joint positions (flexion, and abduction where modelled) for a
    hand-model pose θ (16, 3); the twist about each bone is not modelled."""
    angles = theta_to_anatomical_angles(np.asarray(theta_rad, float), side)
    return np.array([angles[j.hand_joint, j.dof] for j in receiver_joints()])


def closed_joint_positions(q_receive: np.ndarray, closure: float = 0.85) -> np.ndarray:
    """Where the fingers head when they grip: flexion most of the way to its limit,
    abduction kept as it was (the fingers close in the plane they are in)."""
    q = np.array(q_receive, float)
    for k, j in enumerate(receiver_joints()):
        if j.dof == 0:
            lo, hi = LIMITS_RAD[j.hand_joint, 0]
            q[k] = q[k] + closure * (hi - q[k])
    return q


def digit_of_joint(hand_joint: int) -> str:
    from handover.hand.skeleton import DIGIT_JOINTS

    return next(name for name, ids in DIGIT_JOINTS.items() if hand_joint in ids)


def settle_on_contact(
    targets: np.ndarray, q_now: np.ndarray, touching_digits: set[str], frozen: np.ndarray, squeeze_rad: float = 0.12
) -> np.ndarray:
    """A person's fingers stop where they meet the object and press on: once a digit
    touches, its flexion targets freeze a little past where the joints are now."""
    frozen = np.array(frozen, float)
    for k, j in enumerate(receiver_joints()):
        if np.isnan(frozen[k]) and digit_of_joint(j.hand_joint) in touching_digits:
            frozen[k] = q_now[k] + (squeeze_rad if j.dof == 0 else 0.0)
    return np.where(np.isnan(frozen), targets, frozen), frozen


@dataclass(frozen=True)
class ReceiverGrip:
    """The receiver's joint targets over time: the receiving shape until touched, then a
    smooth closure over `close_duration_s`."""

    q_receive: np.ndarray
    q_closed: np.ndarray
    close_duration_s: float = 0.8

    def target(self, t_s: float, touched_at_s: float | None) -> np.ndarray:
        if touched_at_s is None or t_s <= touched_at_s:
            return self.q_receive
        s = min(1.0, (t_s - touched_at_s) / self.close_duration_s)
        s = s * s * (3.0 - 2.0 * s)  # smoothstep: no jerk at either end
        return self.q_receive + s * (self.q_closed - self.q_receive)


def is_holding(hand_bodies_touching_object: int, palm_touching: bool, digits_touching: set[str] | None = None) -> bool:
    """A hold: the object rests against the palm and a finger, is pinched between the
    thumb and a finger, or lies between three hand segments."""
    digits = set(digits_touching or ()) - {"", "palm"}
    if palm_touching and digits:
        return True
    if "thumb" in digits and len(digits) >= 2:
        return True
    return hand_bodies_touching_object >= 3


OBJECT_STILL_M_S = 0.02  # slower than this the robot is holding the object out, not bringing it in
MEET_PRESS_M = 0.008  # the hand meets the object and presses this far on (its collision capsules sit inside the skin)


def gap_to_object(hand_points_W: np.ndarray, object_points_W: np.ndarray, reach_m: float) -> np.ndarray | None:
    """From the hand's surface to the object (world, m) where they are closest, when the
    object comes within ``reach_m`` of the hand; else None."""
    lo, hi = hand_points_W.min(axis=0) - reach_m, hand_points_W.max(axis=0) + reach_m
    near = object_points_W[np.all((object_points_W >= lo) & (object_points_W <= hi), axis=1)]
    if not len(near):
        return None
    d2 = ((near[:, None, :] - hand_points_W[None]) ** 2).sum(axis=-1)
    i, j = np.unravel_index(np.argmin(d2), d2.shape)
    return near[i] - hand_points_W[j] if d2[i, j] <= reach_m**2 else None


def meet_offset(gap_W: np.ndarray | None, palm_normal_W: np.ndarray, press_m: float = MEET_PRESS_M) -> np.ndarray:
    """How far the hand moves to meet the object: across the gap and a little on (a hand
    presses on what it takes); on a touch, with no gap to measure, along the palm's normal."""
    gap = np.zeros(3) if gap_W is None else np.asarray(gap_W, float)
    norm = float(np.linalg.norm(gap))
    direction = gap / norm if norm > 1e-4 else np.asarray(palm_normal_W, float)
    return gap + press_m * direction
