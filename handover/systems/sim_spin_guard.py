"""A numerical safeguard of the simulation: the object is braked when it spins faster than
any handled object does.

Drake's discrete step (SAP here) integrates the gyroscopic terms of a free body
explicitly, and an elongated light object spinning fast gains energy from them without
bound. A 20 g toothbrush (principal moments 5.8e-7 and 6.2e-5 kg m^2) flicked to 29 rad/s
about its length as the fingers slid off it went to NaN 2.5 s later at the 2 ms step, and
in free space, at 60 rad/s, within a second; no anisotropy short of none holds at 60
rad/s (moments floored at a third of the largest still blew up). Handled objects turn
well under 10 rad/s; above ``SPIN_GUARD_THRESHOLD_RAD_S`` the object is braked, a torque
against its spin on the excess, at a quarter of the damping the explicit step takes
stably on its smallest moment. Below the threshold the physics is untouched.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

SPIN_GUARD_THRESHOLD_RAD_S = 20.0  # about 3 turns a second


def spin_brake_gain(smallest_moment_kg_m2: float, time_step_s: float, share: float = 0.25) -> float:
    """The brake's damping (N m s/rad): ``share`` of the 1 / (dt / I) that an explicit step
    integrates without overshoot on the object's smallest principal moment I."""
    if not (smallest_moment_kg_m2 > 0.0 and time_step_s > 0.0):
        raise ValueError(f"the smallest moment ({smallest_moment_kg_m2!r} kg m^2) and the time step "
                         f"({time_step_s!r} s) must be positive")
    return share * smallest_moment_kg_m2 / time_step_s


def spin_brake_torque(w_W: np.ndarray, gain_n_m_s: float, threshold_rad_s: float = SPIN_GUARD_THRESHOLD_RAD_S) -> np.ndarray:
    """The braking torque (N m, world) on a body turning at ``w_W`` (rad/s): against the
    spin, ``gain_n_m_s`` times its excess over ``threshold_rad_s``; none below it."""
    w = np.asarray(w_W, float)
    speed = float(np.linalg.norm(w))
    if speed <= threshold_rad_s:
        return np.zeros(3)
    return -gain_n_m_s * (speed - threshold_rad_s) * w / speed


class SpinGuard(LeafSystem):
    """In: ``body_spatial_velocities`` (the plant's); out: ``spin_brake`` (a list with one
    ExternallyAppliedSpatialForce on the body at its centre of mass)."""

    def __init__(self, body_index: int, p_BoBcm_B: np.ndarray, gain_n_m_s: float,
                 threshold_rad_s: float = SPIN_GUARD_THRESHOLD_RAD_S):
        super().__init__()
        self._body_index = int(body_index)
        self._p_BoBcm_B = np.asarray(p_BoBcm_B, float)
        self._gain, self._threshold = float(gain_n_m_s), float(threshold_rad_s)
        self._velocities = self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self.DeclareAbstractOutputPort("spin_brake", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._calc)

    def _calc(self, context, output):
        w_W = self._velocities.Eval(context)[self._body_index].rotational()
        force = ExternallyAppliedSpatialForce()
        force.body_index, force.p_BoBq_B = BodyIndex(self._body_index), self._p_BoBcm_B
        force.F_Bq_W = SpatialForce(spin_brake_torque(w_W, self._gain, self._threshold), np.zeros(3))
        output.set_value([force])
