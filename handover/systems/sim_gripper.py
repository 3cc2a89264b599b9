"""LeafSystem adapter over handover.control.two_fg7: the simulated 2FG7's servo."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from handover.control import two_fg7
from handover.modelgen.gripper_2fg7 import MountingGeometry


class TwoFG7SimController(LeafSystem):
    """Ports: in `position` (width, m), `force_limit` (N), `finger_state` ([q_l, q_r, v_l, v_r]);
    out `generalized_force` (2, to the plant's gripper actuation) and `state_measured`
    ([width m, width rate m/s]). Its state is the motion profile's target travel, moved
    towards the command at the gripping speed every ``period_s``."""

    def __init__(self, geometry: MountingGeometry, gains: two_fg7.FingerServoGains = two_fg7.FingerServoGains(),
                 period_s: float = 0.002):
        super().__init__()
        self._geometry = geometry
        self._gains = gains
        self._period_s = period_s
        self._width = self.DeclareVectorInputPort("position", 1)
        self._force = self.DeclareVectorInputPort("force_limit", 1)
        self._state = self.DeclareVectorInputPort("finger_state", 4)
        # The profile starts where the fingers are (set when the simulation initialises).
        self._target = self.DeclareDiscreteState([np.nan])
        self.DeclareInitializationDiscreteUpdateEvent(self._start_target)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update_target)
        self.DeclareVectorOutputPort("generalized_force", 2, self._calc_force)
        self.DeclareVectorOutputPort("state_measured", 2, self._calc_measured,
                                     {self.input_port_ticket(self._state.get_index())})

    def _finger_travel(self, context) -> float:
        """The fingers' mean travel now (the profile follows them both)."""
        q = self._state.Eval(context)
        return (float(q[0]) + float(q[1])) / 2.0

    def _target_now(self, context) -> float:
        """The profile's target; where the fingers are before the simulation initialises it."""
        target = context.get_discrete_state(self._target).GetAtIndex(0)
        return self._finger_travel(context) if np.isnan(target) else target

    def _start_target(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._target).SetAtIndex(0, self._finger_travel(context))

    def _update_target(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._target).SetAtIndex(0, two_fg7.profile_travel_m(
            self._target_now(context), self._width.Eval(context)[0], self._period_s, self._geometry,
            self._finger_travel(context), self._force.Eval(context)[0], self._gains))

    def _calc_force(self, context, output: BasicVector):
        x = self._state.Eval(context)
        output.SetFromVector(two_fg7.finger_forces_n(self._width.Eval(context)[0], self._force.Eval(context)[0], x[:2], x[2:],
                                                     self._geometry, self._gains, target_travel_m=self._target_now(context)))

    def _calc_measured(self, context, output: BasicVector):
        x = self._state.Eval(context)
        output.SetFromVector(two_fg7.measured_width_state(x[:2], x[2:], self._geometry))
