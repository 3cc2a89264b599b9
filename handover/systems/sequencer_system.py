"""The sequencer as a LeafSystem: ticks ``handover.control.sequencer.HandoverSequence``
and turns its requests and commands into ports.

Inputs: ``utterance_in`` (Utterance), ``hand_observation`` + ``perception_answered``,
``intent`` (IntentResult) + ``intent_answered``, ``imagination`` + ``imagination_answered``,
``grasp_selection`` + ``selection_answered``, ``motion_plan`` + ``planning_answered``, and
the station's ``ur5e.state_estimated``, ``ur5e.tcp_wrench_measured``,
``gripper.state_measured``.
Outputs: the stage requests (``perception_request``, ``imagination_request``,
``selection_request``, ``planning_request``), ``utterance`` (to the intent stage, once the
hand is seen), ``task``, ``object_id``, the station commands (``ur5e.position``,
``gripper.position``, ``gripper.force_limit``) and ``status`` (HandoverStatus).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from handover.control.sequencer import HandoverSequence, SequencerConfig, SequencerInputs
from handover.modelgen import gripper_2fg7
from handover.objects import load_object
from handover.planning.pick import grip_force_for_mass_n
from handover.types import (
    GraspSelection,
    HandObservation,
    HandoverStatus,
    Imagination,
    IntentResult,
    MotionPlanResult,
    Utterance,
)


def _request_id(value) -> int:
    """A stage's ``answered`` reading as a request id; -1 where it is not a number yet."""
    value = float(value)
    return int(round(value)) if math.isfinite(value) else -1


class SequencerSystem(LeafSystem):
    def __init__(self, mounting, q_start, *, config: SequencerConfig = SequencerConfig(), period_s: float = 0.01):
        super().__init__()
        geometry = gripper_2fg7.mounting_geometry(mounting)
        self._make = lambda: HandoverSequence(
            q_start, geometry.max_width_m, geometry.min_width_m,
            lambda oid: load_object(oid).mass_kg, lambda oid: grip_force_for_mass_n(load_object(oid).mass_kg), config)
        a = self.DeclareAbstractInputPort
        self._utterance = a("utterance_in", AbstractValue.Make(Utterance()))
        self._hand = a("hand_observation", AbstractValue.Make(HandObservation(found=False)))
        self._intent = a("intent", AbstractValue.Make(IntentResult.idle()))
        self._imagination = a("imagination", AbstractValue.Make(Imagination(False, "")))
        self._selection = a("grasp_selection", AbstractValue.Make(GraspSelection(False)))
        self._motion = a("motion_plan", AbstractValue.Make(MotionPlanResult(False)))
        v = self.DeclareVectorInputPort
        self._answered = {name: v(f"{name}_answered", 1) for name in ("perception", "intent", "imagination", "selection", "planning")}
        self._arm = v("ur5e.state_estimated", 12)
        self._wrench = v("ur5e.tcp_wrench_measured", 6)
        self._gripper = v("gripper.state_measured", 2)
        self._seq = self.DeclareAbstractState(AbstractValue.Make(self._make()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._tick)
        # The arm holds where it is until a plan moves it: on hardware it may stand anywhere,
        # and commanding the scenario's start pose there would be an unplanned move. (Drake
        # runs this before the drivers' own initialisation, which sends the first command.)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._hold_where_the_arm_is)
        ticket = {self.abstract_state_ticket(self._seq)}
        out = lambda f: (lambda context, output: output.SetFromVector(f(self._get(context))))
        for name in ("perception", "imagination", "selection", "planning"):
            self.DeclareVectorOutputPort(f"{name}_request", 1, out(lambda s, n=name: [float(getattr(s.out, f"{n}_request"))]), ticket)
        self._period_s = period_s
        self.DeclareVectorOutputPort("ur5e.position", 6, self._calc_position, {*ticket, self.time_ticket()})
        self.DeclareVectorOutputPort("gripper.position", 1, out(lambda s: [s.out.gripper_width_m]), ticket)
        self.DeclareVectorOutputPort("gripper.force_limit", 1, out(lambda s: [s.out.grip_force_n]), ticket)
        self.DeclareAbstractOutputPort("utterance", lambda: AbstractValue.Make(Utterance()), self._calc_utterance,
                                       {self.abstract_state_ticket(self._seq), self._utterance.ticket()})
        self.DeclareAbstractOutputPort("task", lambda: AbstractValue.Make(""),
                                       lambda c, o: o.set_value(self._get(c).status.task), ticket)
        self.DeclareAbstractOutputPort("object_id", lambda: AbstractValue.Make(""),
                                       lambda c, o: o.set_value(self._get(c).status.object_id), ticket)
        self.DeclareAbstractOutputPort("status", lambda: AbstractValue.Make(HandoverStatus()),
                                       lambda c, o: o.set_value(self._get(c).status), ticket)

    def _get(self, context) -> HandoverSequence:
        return context.get_abstract_state(self._seq).get_value()

    def _calc_position(self, context, output):
        output.SetFromVector(self._get(context).out.command_at(context.get_time(), self._period_s))

    def _calc_utterance(self, context, output):
        seq = self._get(context)
        u: Utterance = self._utterance.Eval(context)
        output.set_value(u if seq.out.intent_request and seq.out.intent_request == u.seq else Utterance())

    def _hold_where_the_arm_is(self, context, state):
        q = np.asarray(self._arm.Eval(context)[:6], float)
        if np.all(np.isfinite(q)):
            state.get_mutable_abstract_state(self._seq).get_mutable_value().out.hold(q)

    def _tick(self, context, state):
        seq: HandoverSequence = state.get_mutable_abstract_state(self._seq).get_mutable_value()
        if seq.status.finished:
            return
        answered = {n: _request_id(p.Eval(context)[0]) for n, p in self._answered.items()}
        u: Utterance = self._utterance.Eval(context)
        seq.step(SequencerInputs(
            t=context.get_time(),
            utterance_seq=u.seq if not u.is_empty else 0,
            perception_answered=answered["perception"],
            hand_observation=self._hand.Eval(context),
            intent_answered=answered["intent"],
            intent=self._intent.Eval(context),
            imagination_answered=answered["imagination"],
            imagination=self._imagination.Eval(context),
            selection_answered=answered["selection"],
            selection=self._selection.Eval(context),
            planning_answered=answered["planning"],
            motion=self._motion.Eval(context),
            q=self._arm.Eval(context)[:6],
            v=self._arm.Eval(context)[6:],
            wrench=self._wrench.Eval(context),
            gripper_width_m=float(self._gripper.Eval(context)[0]),
        ))
