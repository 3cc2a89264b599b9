"""The house's request protocol for expensive stages (ARCHITECTURE: "expensive stages run
in events"): a stage has a ``request`` input (a sequence number), recomputes in an
unrestricted update only when it changes, and exports the number it answered as
``answered`` so a sequencer knows the result is fresh. Requests are numbered from 1; 0
(the default of an unconnected source or a sequencer that has not asked yet) is none."""

from __future__ import annotations


class RequestGate:
    """Declares the ``request`` input, the answered-request state and its ``answered``
    output on ``system``, and periodic + forced unrestricted updates calling
    ``on_request(context, state, seq)`` once per new request."""

    def __init__(self, system, on_request, period_s: float = 0.05):
        self._on_request = on_request
        self.request = system.DeclareVectorInputPort("request", 1)
        self.seen = system.DeclareDiscreteState([-1.0])
        system.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)
        system.DeclareForcedUnrestrictedUpdateEvent(self._update)
        system.DeclareStateOutputPort("answered", self.seen)

    def _update(self, context, state):
        seq = self.request.Eval(context)[0]
        if seq <= 0 or seq == context.get_discrete_state(self.seen).GetAtIndex(0):
            return
        state.get_mutable_discrete_state(self.seen).SetAtIndex(0, seq)
        self._on_request(context, state, seq)
