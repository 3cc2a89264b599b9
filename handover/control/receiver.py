"""The simulated receiver's behaviour as plain numpy: hold the hand out in its receiving
shape, open it as the object comes near (making way for it), and when the object touches
the hand or is held still in it, close the fingers around it the way a person takes an
object (all flexion joints towards full flexion; the joint torque limits decide the grip,
and each finger stops where it meets the object)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from handover.hand import theta_to_anatomical_angles
from handover.hand.limits import LIMITS_RAD, STRAIGHTEST_FLEXION_RAD
from handover.modelgen.receiver_hand import receiver_joints
from handover.types import Hand


def receiver_joint_positions(theta_rad: np.ndarray, side: Hand | str) -> np.ndarray:
    """The simulated hand's joint positions (flexion, and abduction where modelled) for a
    hand-model pose θ (16, 3); the twist about each bone is not modelled."""
    angles = theta_to_anatomical_angles(np.asarray(theta_rad, float), side)
    return np.array([angles[j.hand_joint, j.dof] for j in receiver_joints()])


def _flexion_towards(q_receive: np.ndarray, share: float, goal_rad: np.ndarray) -> np.ndarray:
    """Each flexion joint ``share`` of the way to its hand joint's ``goal_rad`` (16,);
    abduction kept as it was (the fingers move in the plane they are in)."""
    q = np.array(q_receive, float)
    for k, j in enumerate(receiver_joints()):
        if j.dof == 0:
            q[k] = q[k] + share * (goal_rad[j.hand_joint] - q[k])
    return q


def closed_joint_positions(q_receive: np.ndarray, closure: float = 0.85) -> np.ndarray:
    """Where the fingers head when they grip: flexion most of the way to its limit."""
    return _flexion_towards(q_receive, closure, LIMITS_RAD[:, 0, 1])


def digit_of_joint(hand_joint: int) -> str:
    from handover.hand.skeleton import DIGIT_JOINTS

    return next(name for name, ids in DIGIT_JOINTS.items() if hand_joint in ids)


def settle_on_contact(
    targets: np.ndarray, q_now: np.ndarray, touching_segments: set[int], frozen: np.ndarray, squeeze_rad: float = 0.12
) -> tuple[np.ndarray, np.ndarray]:
    """A person's fingers wrap around what they close on: a flexion joint stops where the
    object blocks it, once the segment it moves or one beyond it on the finger touches,
    and presses on a little past where it is now (closing on, fingers torque-limited
    towards full flexion push a held object out of the palm). The joints beyond a
    touching segment keep closing until their own segments meet the object, so a handle
    met by the proximal phalanx is wrapped by the middle and distal ones, not left
    against one straight finger. ``touching_segments``: the hand joints (1..15) whose
    segment (the link that joint moves) touches the object. Abduction keeps its target: a
    finger pushed sideways by the contact springs back."""
    frozen = np.array(frozen, float)
    for k, segments_on in _flexion_segments_on():
        if np.isnan(frozen[k]) and not segments_on.isdisjoint(touching_segments):
            frozen[k] = q_now[k] + squeeze_rad
    return np.where(np.isnan(frozen), targets, frozen), frozen


@functools.lru_cache(maxsize=1)
def _flexion_segments_on() -> tuple[tuple[int, frozenset[int]], ...]:
    """Each flexion joint's position index with the segments it moves: its own and those
    beyond it on its finger (hand joint ids), for ``settle_on_contact``."""
    from handover.hand.skeleton import DIGIT_JOINTS

    out = []
    for k, j in enumerate(receiver_joints()):
        if j.dof == 0:
            chain = DIGIT_JOINTS[digit_of_joint(j.hand_joint)]
            out.append((k, frozenset(chain[chain.index(j.hand_joint):])))
    return tuple(out)


def opened_joint_positions(q_receive: np.ndarray, opening: float = 0.6) -> np.ndarray:
    """The hand opened to let an object in: flexion this share of the way back to the
    joints' straightest (``limits.STRAIGHTEST_FLEXION_RAD``; ``hand.closing`` opens the
    planner's prediction of the hand the same way)."""
    return _flexion_towards(q_receive, opening, STRAIGHTEST_FLEXION_RAD)


def smoothstep(s):
    """0 to 1 over s in [0, 1] with zero slope at both ends (no jump in speed)."""
    if isinstance(s, float):  # the simulated hand's targets call this every plant step
        s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
        return s * s * (3.0 - 2.0 * s)
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


@dataclass(frozen=True)
class ReceiverGrip:
    """The receiver's joint targets over time: the receiving shape; opened over
    ``open_duration_s`` once the object comes near (a person makes way for what is put
    into their hand, ``q_open``; None: they do not); then, once touched, a smooth closure
    from wherever the fingers were heading over ``close_duration_s``."""

    q_receive: np.ndarray
    q_closed: np.ndarray
    q_open: np.ndarray | None = None
    close_duration_s: float = 0.8
    open_duration_s: float = 0.3

    def _before_closing(self, t_s: float, opened_at_s: float | None) -> np.ndarray:
        if self.q_open is None or opened_at_s is None or t_s <= opened_at_s:
            return self.q_receive
        return self.q_receive + smoothstep((t_s - opened_at_s) / self.open_duration_s) * (self.q_open - self.q_receive)

    def target(self, t_s: float, touched_at_s: float | None, opened_at_s: float | None = None) -> np.ndarray:
        if touched_at_s is None or t_s <= touched_at_s:
            return self._before_closing(t_s, opened_at_s)
        start = self._before_closing(touched_at_s, opened_at_s)
        return start + smoothstep((t_s - touched_at_s) / self.close_duration_s) * (self.q_closed - start)


def finger_targets(grip: ReceiverGrip, t_s: float, touched_at_s: float | None, opened_at_s: float | None,
                   frozen: np.ndarray) -> np.ndarray:
    """The fingers' targets now: the grip's, except where a touching finger has frozen
    (``frozen``, NaN where free; see ``settle_on_contact``)."""
    return np.where(np.isnan(frozen), grip.target(t_s, touched_at_s, opened_at_s), frozen)


def arm_offset(t_s: float, touched_at_s: float | None, meet_W: np.ndarray, meet_s: float,
               held_since_s: float | None, take_W: np.ndarray, take_after_s: float, take_duration_s: float,
               hold_W: np.ndarray | None = None, hold_since_s: float | None = None, ease_s: float = 0.15) -> np.ndarray:
    """Where the person's arm has moved the hand (world, m): to meet the object over
    ``meet_s`` from the touch; from ``hold_since_s`` (the hand holding the object, the
    meeting done) easing over ``ease_s`` to ``hold_W`` (where the hand then was, pressing
    on lightly: see ``hold_offset``); and, ``take_after_s`` into the hold, by ``take_W``
    over ``take_duration_s`` (taking it)."""
    offset = np.zeros(3)
    if touched_at_s is not None:
        offset = offset + np.asarray(meet_W, float) * smoothstep((t_s - touched_at_s) / meet_s)
    if hold_since_s is not None and hold_W is not None and np.all(np.isfinite(hold_W)):
        offset = offset + (np.asarray(hold_W, float) - offset) * smoothstep((t_s - hold_since_s) / ease_s)
    if held_since_s is not None:
        offset = offset + np.asarray(take_W, float) * smoothstep((t_s - held_since_s - take_after_s) / take_duration_s)
    return offset


HOLD_PRESS_M = 0.002  # held, the arm presses on this far past where the hand is (6 N at 3 kN/m)


def hold_offset(arm_now_W: np.ndarray, meet_W: np.ndarray, press_m: float = HOLD_PRESS_M) -> np.ndarray:
    """The arm's target once the hand holds the object and has met it: where the hand is
    now, pressing on lightly along the way it met the object. A person stops pushing once
    their fingers have closed on what they take: the meeting press (``MEET_PRESS_M`` past
    the contact, 20-30 N through the arm's stiffness) kept on would shove the object out
    of the fingers the moment the gripper lets go of it."""
    meet = np.asarray(meet_W, float)
    norm = float(np.linalg.norm(meet))
    return np.asarray(arm_now_W, float) + (press_m * meet / norm if norm > 1e-6 else 0.0)


def is_holding(palm_touching: bool, digits_touching: set[str] | None = None) -> bool:
    """A hold needs opposition: the object rests against the palm and a finger closes on
    it, or it is pinched between the thumb and a finger. Fingertips all on one side of it
    (three segments in a row under a tray) carry it only until it tips."""
    digits = set(digits_touching or ()) - {"", "palm"}
    if palm_touching and digits:
        return True
    return "thumb" in digits and len(digits) >= 2


def still_nearby_since(nearby: bool, since_s: float | None, t_s: float) -> float | None:
    """Since when the object has been held still a little way off the hand (None: it is
    not): a person reaches for it once it has stayed there a moment, not while it may
    still be coming."""
    if not nearby:
        return None
    return t_s if since_s is None else since_s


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


def within_reach(gap_W: np.ndarray | None, reach_m: float) -> np.ndarray | None:
    """A gap found by ``gap_to_object`` out to a wider reach, when it is within ``reach_m``;
    else None. The closest pair does not depend on how far one looks, so one search out to
    the widest reach answers every nearer one."""
    if gap_W is None:
        return None
    gap = np.asarray(gap_W, float)
    return gap if float((gap**2).sum()) <= reach_m**2 else None


def meet_offset(gap_W: np.ndarray | None, palm_normal_W: np.ndarray, press_m: float = MEET_PRESS_M) -> np.ndarray:
    """How far the hand moves to meet the object: across the gap and a little on (a hand
    presses on what it takes); on a touch, with no gap to measure, along the palm's normal."""
    gap = np.zeros(3) if gap_W is None else np.asarray(gap_W, float)
    norm = float(np.linalg.norm(gap))
    direction = gap / norm if norm > 1e-4 else np.asarray(palm_normal_W, float)
    return gap + press_m * direction


@dataclass(frozen=True)
class HoldModel:
    """A person's hold on an object once their fingers have closed on it in opposition.

    The simulated fingers are rigid capsules in point contact: each touches the object at
    one point, so they resist no twist and a flat palm carries it on a single point,
    where a person's soft finger pads and palm grip it over patches. Once a grip has lasted
    ``engage_after_s``, the hand therefore holds the object as a grip does: a stiff,
    damped 6-DoF spring from the palm to the object at the pose it had then (critically
    on its mass; the twist about its easiest axis, so that the explicit step stays stable),
    limited to what a person's grip resists, ``max_force_n`` and ``max_torque_nm``, which
    it reaches as the object is pulled ``max_slip_m`` or turned ``max_turn_rad`` out of
    place (a 1.45 kg drill sags 7 mm in it). Pulled out of place by more than
    ``max_slip_m`` or turned by more than ``max_turn_rad`` (a gripper dragging it away
    harder than the grip resists) the grip gives and the object is left to the fingers'
    contacts alone.

    Grip figures: holding and passing objects, people squeeze with 5-30 N (Westling and
    Johansson 1984, Exp. Brain Res. 53:277-284; Chan, Parker, Van der Loos and Croft 2012,
    IJRR 31(10)) and resist pulls well past that; 40 N and 2 N m are a firm everyday grip,
    far below a maximal one (300-500 N power grip)."""

    engage_after_s: float = 0.10
    damping_ratio: float = 1.0
    max_force_n: float = 40.0
    max_torque_nm: float = 2.0
    max_slip_m: float = 0.02
    max_turn_rad: float = 0.5


def _rotation_vector(R: np.ndarray) -> np.ndarray:
    """The axis times the angle (rad) of a rotation matrix (Drake's, exact near 0 and pi)."""
    from pydrake.math import RotationMatrix

    angle_axis = RotationMatrix(R).ToAngleAxis()
    return angle_axis.axis() * angle_axis.angle()


def hold_gains(mass_kg: float, inertia_kg_m2: float, time_step_s: float, model: HoldModel = HoldModel()
               ) -> tuple[float, float, float, float]:
    """(stiffness N/m, damping N s/m, rotational stiffness N m/rad, rotational damping
    N m s/rad) of the hold: the grip's limits over the slip and turn that reach them,
    damped at ``damping_ratio`` on the object's mass and inertia, and kept within what the
    plant's explicit step of ``time_step_s`` integrates stably (k dt^2 / m <= 1/4,
    d dt / m <= 1/2; a 20 g toothbrush is held less stiffly)."""
    dt2 = time_step_s * time_step_s
    k = min(model.max_force_n / model.max_slip_m, 0.25 * mass_kg / dt2)
    d = min(2.0 * model.damping_ratio * np.sqrt(k * mass_kg), 0.5 * mass_kg / time_step_s)
    k_rot = min(model.max_torque_nm / model.max_turn_rad, 0.25 * inertia_kg_m2 / dt2)
    d_rot = min(2.0 * model.damping_ratio * np.sqrt(k_rot * inertia_kg_m2), 0.5 * inertia_kg_m2 / time_step_s)
    return k, d, k_rot, d_rot


def hold_wrench(X_WP: np.ndarray, V_WP: np.ndarray, X_WO: np.ndarray, V_WO: np.ndarray, p_OOcm: np.ndarray,
                X_PO_held: np.ndarray, gains: tuple[float, float, float, float], model: HoldModel = HoldModel()
                ) -> tuple[np.ndarray, np.ndarray, bool]:
    """The hold's force (N) and torque (N m) on the object at its centre of mass (world),
    each cut to the grip's limits, and whether the grip has given (the object out of
    place past ``max_slip_m`` or ``max_turn_rad``). ``X_WP``/``X_WO`` (4x4) are the
    palm's and the object's poses, ``V_WP``/``V_WO`` their spatial velocities (angular,
    then translational of the frame origins; world); ``X_PO_held`` the object in the
    palm as it was when the grip engaged; ``gains`` from ``hold_gains``. The palm bears
    the opposite."""
    k, d, k_rot, d_rot = gains
    X_WO_held = X_WP @ X_PO_held
    p_held = X_WO_held[:3, :3] @ p_OOcm + X_WO_held[:3, 3]
    p_now = X_WO[:3, :3] @ p_OOcm + X_WO[:3, 3]
    w_P, v_P = V_WP[:3], V_WP[3:]
    w_O, v_O = V_WO[:3], V_WO[3:] + np.cross(V_WO[:3], p_now - X_WO[:3, 3])
    v_held = v_P + np.cross(w_P, p_held - X_WP[:3, 3])
    force = k * (p_held - p_now) + d * (v_held - v_O)
    turn = _rotation_vector(X_WO_held[:3, :3] @ X_WO[:3, :3].T)
    torque = k_rot * turn + d_rot * (w_P - w_O)
    f, t = float(np.linalg.norm(force)), float(np.linalg.norm(torque))
    if f > model.max_force_n:
        force *= model.max_force_n / f
    if t > model.max_torque_nm:
        torque *= model.max_torque_nm / t
    given = float(np.linalg.norm(p_held - p_now)) > model.max_slip_m or float(np.linalg.norm(turn)) > model.max_turn_rad
    return force, torque, given
