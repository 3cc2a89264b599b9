"""The 2FG7's finger servo as plain numpy: width command and force limit to finger forces.

The real gripper closes its two fingers symmetrically with one motor, at the gripping
speed it is set to, and stops pushing at the commanded grip force; this reproduces that
for the simulated fingers, each a prismatic joint where q = 0 is fully open and q grows
as the finger closes: the servo's target travels towards the command at the gripping
speed (a motion profile), and a PD saturating at the force limit tracks it, so a
blocked finger still squeezes with the force limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handover.modelgen.gripper_2fg7 import FINGER_STROKE_M, GRIP_FORCE_RANGE_N, MountingGeometry


@dataclass(frozen=True)
class FingerServoGains:
    # Saturates at the force limit within 2 mm of the target, so a blocked finger pushes
    # with the commanded grip force, as the 2FG7 does. Stable at a 2 ms step because the
    # fingers carry the drive's reflected inertia (see the URDF's rotor inertia).
    kp_n_per_m: float = 70000.0
    kd_n_s_per_m: float = 500.0
    # The width's rate when the fingers move: the 2FG7's fastest (it takes 16-450 mm/s,
    # set per grip; OnRobot datasheet). Unlimited, the PD slammed the fingers into the
    # object at 1.4 m/s, a 100-330 N jolt on the flange (protective stops at the pick);
    # at this speed a full close of the inward fingers takes 0.09 s.
    gripping_speed_m_s: float = 0.45


def clamp_force_limit_n(force_n: float) -> float:
    """The 2FG7 accepts 20-140 N (OnRobot datasheet); the servo never exceeds that range."""
    low, high = GRIP_FORCE_RANGE_N
    return min(max(float(force_n), low), high)  # np.clip's result, without its overhead at 500 Hz


def width_to_finger_travel_m(width_m: float, geometry: MountingGeometry) -> float:
    """Per-finger joint travel for a commanded width, clamped to the mounting's range."""
    width = min(max(float(width_m), geometry.min_width_m), geometry.max_width_m)
    return min(max((geometry.max_width_m - width) / 2.0, 0.0), FINGER_STROKE_M)


def profile_travel_m(current_target_m: float, width_command_m: float, dt_s: float, geometry: MountingGeometry,
                     finger_travel_m: float, force_limit_n: float, gains: FingerServoGains = FingerServoGains()) -> float:
    """The servo's per-finger target ``dt_s`` later: towards the commanded width's travel
    at the gripping speed (each finger moves at half the width's rate), and never further
    from the fingers (``finger_travel_m``, their mean travel now) than the PD needs to push
    with the force limit, plus a millimetre: a finger blocked on an object squeezes with
    the limit, and lets go as soon as the command opens (the target neither winds up nor
    has to travel back to the fingers first)."""
    goal = width_to_finger_travel_m(width_command_m, geometry)
    if (goal - finger_travel_m) * (current_target_m - finger_travel_m) < 0:
        current_target_m = finger_travel_m  # the command turned round: start from the fingers
    step = 0.5 * gains.gripping_speed_m_s * dt_s
    target = current_target_m + min(max(goal - current_target_m, -step), step)
    lead = clamp_force_limit_n(force_limit_n) / gains.kp_n_per_m + 0.001
    return min(max(float(target), finger_travel_m - lead), finger_travel_m + lead)


def finger_forces_n(
    width_command_m: float,
    force_limit_n: float,
    q_m: np.ndarray,
    v_m_s: np.ndarray,
    geometry: MountingGeometry,
    gains: FingerServoGains = FingerServoGains(),
    target_travel_m: float | None = None,
) -> np.ndarray:
    """Forces on the two finger joints (closing positive), each within the force limit.

    The fingers are coupled (the station adds the linkage as a constraint), so both get
    the same force, computed from their mean travel: a blocked pair squeezes the object
    with the force limit. ``target_travel_m``: the motion profile's target now
    (``profile_travel_m``); None tracks the commanded width directly.
    """
    target = width_to_finger_travel_m(width_command_m, geometry) if target_travel_m is None else target_travel_m
    limit = clamp_force_limit_n(force_limit_n)
    q = (float(q_m[0]) + float(q_m[1])) / 2.0
    v = (float(v_m_s[0]) + float(v_m_s[1])) / 2.0
    force = min(max(gains.kp_n_per_m * (target - q) - gains.kd_n_s_per_m * v, -limit), limit)
    return np.array([force, force])


def measured_width_state(q_m: np.ndarray, v_m_s: np.ndarray, geometry: MountingGeometry) -> np.ndarray:
    """[width between the fingertips (m), its rate (m/s)], as the Compute Box reports it."""
    return np.array([geometry.max_width_m - q_m[0] - q_m[1], -(v_m_s[0] + v_m_s[1])])
