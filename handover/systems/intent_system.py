"""LeafSystem adapter over handover.intent: a request (text or audio) + the perceived hand -> task.

Inference is expensive (Whisper, MiniLM, an LLM), so it runs in an unrestricted update
event, only when the request's sequence number changes; the result is kept in abstract
state and the `task` output only reads it. Evaluating the output twice, or advancing the
simulator with the same request, never reruns a model.
"""

from __future__ import annotations

import inspect

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from handover.intent.backend import IntentBackend
from handover.intent.types import IntentResult, Utterance
from handover.types import HandObservation


class IntentSystem(LeafSystem):
    """Ports: in `utterance` (Utterance), `hand_observation` (HandObservation),
    `objects_on_table` (a tuple of catalogue ids: what the robot can pass now; empty:
    nothing; left unconnected: unknown, any catalogue object); out `task` (IntentResult).
    A backend whose ``infer`` takes no ``on_table`` is asked without it (its answer is
    then not grounded on the table).

    ``recognizer`` (a :class:`handover.intent.speech.SpeechRecognizer`) is needed only for
    audio requests. A request that cannot be understood (no wake phrase, silent audio)
    yields an IntentResult with a clarification question, never an exception in the
    simulator. The update runs at every simulator step and on forced events.
    """

    def __init__(self, backend: IntentBackend, recognizer=None):
        super().__init__()
        self._backend = backend
        self._recognizer = recognizer
        self._utterance = self.DeclareAbstractInputPort("utterance", AbstractValue.Make(Utterance()))
        self._hand = self.DeclareAbstractInputPort("hand_observation", AbstractValue.Make(HandObservation(found=False)))
        self._on_table = self.DeclareAbstractInputPort("objects_on_table", AbstractValue.Make(()))
        # A backend written before the table was known takes no ``on_table``.
        self._backend_takes_table = "on_table" in inspect.signature(backend.infer).parameters
        self._seq_index = self.DeclareAbstractState(AbstractValue.Make(0))  # the last request answered
        self._result_index = self.DeclareAbstractState(AbstractValue.Make(IntentResult.idle(backend.name)))
        self.DeclarePerStepUnrestrictedUpdateEvent(self._update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)
        self.DeclareAbstractOutputPort(
            "task",
            lambda: AbstractValue.Make(IntentResult.idle(backend.name)),
            self._calc_task,
            {self.abstract_state_ticket(self._result_index)},
        )
        self.DeclareVectorOutputPort(
            "answered", 1,
            lambda context, output: output.SetFromVector([float(context.get_abstract_state(self._seq_index).get_value())]),
            {self.abstract_state_ticket(self._seq_index)},
        )  # the utterance seq the task answers
        self.inference_count = 0  # how often a model actually ran (for tests and logs)

    def _update(self, context, state):
        utterance: Utterance = self._utterance.Eval(context)
        last_seq = context.get_abstract_state(self._seq_index).get_value()
        if utterance.seq == last_seq or utterance.is_empty:
            return EventStatus.DidNothing()
        observation: HandObservation = self._hand.Eval(context) if self._hand.HasValue(context) else None
        observed_hand = observation.side if observation is not None and observation.found else None
        on_table = frozenset(self._on_table.Eval(context)) if self._on_table.HasValue(context) else None
        result = self._infer(utterance, observed_hand, on_table)
        self.inference_count += 1
        state.get_mutable_abstract_state(self._seq_index).set_value(utterance.seq)
        state.get_mutable_abstract_state(self._result_index).set_value(result)
        return EventStatus.Succeeded()

    def _infer(self, utterance: Utterance, observed_hand, on_table) -> IntentResult:
        from handover.intent.speech import SpeechError

        if utterance.text is not None:
            return self._ask(utterance.text, observed_hand, on_table)
        if self._recognizer is None:
            return _not_understood(self._backend.name, "audio requests need a speech recognizer")
        try:
            if utterance.wav_path is not None:
                heard = self._recognizer.listen_file(utterance.wav_path)
            else:
                heard = self._recognizer.listen(utterance.samples, utterance.sample_rate_hz)
        except SpeechError as exc:
            return _not_understood(self._backend.name, str(exc))
        return self._ask(heard.request, observed_hand, on_table)

    def _ask(self, text: str, observed_hand, on_table) -> IntentResult:
        if on_table is None or not self._backend_takes_table:
            return self._backend.infer(text, observed_hand)
        return self._backend.infer(text, observed_hand, on_table=on_table)

    def _calc_task(self, context, output):
        output.set_value(context.get_abstract_state(self._result_index).get_value())


def _not_understood(backend: str, why: str) -> IntentResult:
    return IntentResult(task="", object_id=None, hand=None, confidence=0.0,
                        clarify=f"Sorry, I didn't catch that ({why}). Please say \"Hey robot\" and your request.",
                        backend=backend)
