"""The intent LeafSystem: inference only in events, only when the request's seq changes."""

import pytest
from pydrake.systems.analysis import Simulator

from handover.intent.types import IntentResult, Utterance
from handover.systems.intent_system import IntentSystem
from handover.types import Hand, HandObservation


class CountingBackend:
    """Wraps a backend and counts its inferences."""

    name = "counting"

    def __init__(self, inner):
        self.inner, self.calls = inner, []

    def infer(self, utterance, observed_hand=None):
        self.calls.append((utterance, observed_hand))
        return self.inner.infer(utterance, observed_hand)


@pytest.fixture
def setup(embedded):
    backend = CountingBackend(embedded)
    system = IntentSystem(backend)
    context = system.CreateDefaultContext()
    return backend, system, context


def test_output_is_idle_before_any_request(setup):
    backend, system, context = setup
    system.GetInputPort("utterance").FixValue(context, Utterance())
    system.GetInputPort("hand_observation").FixValue(context, HandObservation(found=False))
    system.ExecuteForcedEvents(context)
    result = system.GetOutputPort("task").Eval(context)
    assert isinstance(result, IntentResult) and result.task == "" and backend.calls == []


def test_forced_event_infers_once_per_request(setup):
    backend, system, context = setup
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=1, text="I need to cut this ribbon"))
    system.GetInputPort("hand_observation").FixValue(context, HandObservation(found=True, side=Hand.LEFT))
    system.ExecuteForcedEvents(context)
    system.ExecuteForcedEvents(context)  # same seq: no new inference
    task = system.GetOutputPort("task")
    assert task.Eval(context).task == "Pass the scissors to the left hand of human"
    task.Eval(context)
    assert len(backend.calls) == 1 and backend.calls[0][1] is Hand.LEFT
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=2, text="my throat is dry, right hand"))
    assert task.Eval(context).object_id == "scissors"  # the output only reads the state
    system.ExecuteForcedEvents(context)
    assert task.Eval(context).task == "Pass the bottle to the right hand of human" and len(backend.calls) == 2


def test_simulator_steps_infer_only_on_a_new_seq(setup):
    backend, system, context = setup
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=7, text="I want to play games now"))
    system.GetInputPort("hand_observation").FixValue(context, HandObservation(found=True, side=Hand.RIGHT))
    simulator = Simulator(system, context)
    simulator.Initialize()
    simulator.AdvanceTo(0.5)
    result = system.GetOutputPort("task").Eval(simulator.get_context())
    assert result.task == "Pass the game controller to the right hand of human" and result.hand_source == "observed"
    assert len(backend.calls) == 1


def test_unfound_hand_is_not_used_and_audio_without_recognizer_asks_again(setup):
    backend, system, context = setup
    system.GetInputPort("hand_observation").FixValue(context, HandObservation(found=False, side=Hand.RIGHT))
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=1, text="pass me the hammer"))
    system.ExecuteForcedEvents(context)
    assert "left or right" in system.GetOutputPort("task").Eval(context).clarify
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=2, wav_path="/nonexistent.wav"))
    system.ExecuteForcedEvents(context)
    result = system.GetOutputPort("task").Eval(context)
    assert result.task == "" and "didn't catch" in result.clarify


def test_audio_request_through_the_recognizer(embedded, recognizer, speak):
    system = IntentSystem(embedded, recognizer=recognizer)
    context = system.CreateDefaultContext()
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=1, wav_path=speak("Hey robot, pass me the knife, right hand.")))
    system.GetInputPort("hand_observation").FixValue(context, HandObservation(found=False))
    system.ExecuteForcedEvents(context)
    assert system.GetOutputPort("task").Eval(context).task == "Pass the knife to the right hand of human"


class TableAwareBackend(CountingBackend):
    def infer(self, utterance, observed_hand=None, on_table=None):
        self.calls.append((utterance, observed_hand, on_table))
        return self.inner.infer(utterance, observed_hand, on_table=on_table)


def test_the_objects_on_the_table_reach_the_backend(embedded):
    backend = TableAwareBackend(embedded)
    system = IntentSystem(backend)
    context = system.CreateDefaultContext()
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=1, text="I can't see the players from these seats."))
    system.GetInputPort("hand_observation").FixValue(context, HandObservation(found=True, side=Hand.RIGHT))
    system.GetInputPort("objects_on_table").FixValue(context, ("binoculars",))
    system.ExecuteForcedEvents(context)
    assert backend.calls[-1][2] == frozenset({"binoculars"})
    assert system.GetOutputPort("task").Eval(context).task == "Pass the binoculars to the right hand of human"


def test_a_backend_without_on_table_is_still_asked(setup):
    backend, system, context = setup  # CountingBackend.infer takes no on_table
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=1, text="I need to cut this ribbon"))
    system.GetInputPort("hand_observation").FixValue(context, HandObservation(found=True, side=Hand.LEFT))
    system.GetInputPort("objects_on_table").FixValue(context, ("bottle",))
    system.ExecuteForcedEvents(context)  # with a table it cannot ground on: answered without it
    assert system.GetOutputPort("task").Eval(context).object_id == "scissors" and len(backend.calls) == 1


def test_an_empty_table_is_nothing_to_pass_not_an_unknown_one(embedded):
    system = IntentSystem(TableAwareBackend(embedded))
    context = system.CreateDefaultContext()
    system.GetInputPort("utterance").FixValue(context, Utterance(seq=1, text="I need to cut this ribbon"))
    system.GetInputPort("hand_observation").FixValue(context, HandObservation(found=True, side=Hand.LEFT))
    system.GetInputPort("objects_on_table").FixValue(context, ())
    system.ExecuteForcedEvents(context)
    result = system.GetOutputPort("task").Eval(context)
    assert not result.ok and "There is nothing on the table I can pass." in result.clarify
