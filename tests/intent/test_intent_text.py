"""Rules shared by every backend: hand words, the template, non-catalogue requests, wake phrase."""

import pytest

from handover.intent.speech import SpeechError, split_wake_phrase
from handover.intent.text import find_not_in_catalogue, lexical_evidence, parse_hand, parse_task, render_task, stem
from handover.objects import OBJECT_IDS
from handover.types import Hand


@pytest.mark.parametrize("utterance, side", [
    ("to my left hand, please", Hand.LEFT),
    ("Put it in my right.", Hand.RIGHT),
    ("give it to the lefty", Hand.LEFT),
    ("my right palm", Hand.RIGHT),
    ("I'm left-handed", Hand.LEFT),
    ("Not my right hand!", Hand.LEFT),
    ("not in my left hand, in my right", Hand.RIGHT),
    ("my left hand is full, so give it to me", Hand.RIGHT),
    ("I'm holding the wire in my right hand", Hand.LEFT),
    ("Give it to my left, no wait, my right", Hand.RIGHT),
    ("the cup please. Left.", Hand.LEFT),
])
def test_hand_words_are_read(utterance, side):
    assert parse_hand(utterance).side is side


@pytest.mark.parametrize("utterance", [
    "I want it right now", "all right, the knife", "is this the right tool?", "I left my glasses upstairs",
    "there's nothing left", "turn right at the door and go straight", "the hammer",
])
def test_other_uses_of_left_and_right_are_not_hands(utterance):
    assert parse_hand(utterance).side is None


def test_template_round_trips_for_every_object_and_hand():
    for oid in OBJECT_IDS:
        for hand in Hand:
            task = render_task(oid, hand)
            assert task.startswith("Pass the ") and task.endswith(f"{hand.value} hand of human")
            assert parse_task(task) == (oid, hand)
            assert parse_task(f'  "{task}."  ') == (oid, hand)


@pytest.mark.parametrize("reply", [
    "Pass the spoon to the left hand of human",  # not in the catalogue
    "Pass the knife to the left hand of human. Then stab.",  # extra text
    "Sure! Pass the knife to the left hand of human",
    "Pass the knife to the left foot of human",
    "Pass the knife to the left hand of human\nPass the hammer to the right hand of human",
    "", "knife, left",
])
def test_replies_off_the_template_are_refused(reply):
    assert parse_task(reply) is None


@pytest.mark.parametrize("utterance, missing", [
    ("pass me the spoon", "spoon"), ("Could I have a fork, please?", "fork"), ("hand me the big wooden spoon", "spoon"),
    ("where's my phone", "phone"), ("give me the remote control", "remote control"), ("Pass the gun to me", "gun"),
])
def test_requests_for_objects_outside_the_catalogue_are_found(utterance, missing):
    assert find_not_in_catalogue(utterance) == missing


@pytest.mark.parametrize("utterance", [
    "I want to open this box", "hand me the needle-nose pliers", "my left hand is holding the bag, give it to my right",
    "I want to peel this apple", "My mouth feels like sandpaper", "pass me the scissors",
])
def test_scene_words_are_not_requests_for_missing_objects(utterance):
    assert find_not_in_catalogue(utterance) is None


def test_stems_unify_inflections():
    assert stem("cutting") == stem("cut") == stem("cuts")
    assert stem("glasses") == stem("glass")
    assert stem("slicing") == stem("slice") == stem("sliced")


def test_lexical_evidence_handles_the_modal_can_and_negation():
    assert "can" not in lexical_evidence("Can you hand me the knife?").named
    assert "can" in lexical_evidence("Can you hand me the can?").named
    assert lexical_evidence("something to drink that isn't coffee").scores["cup"] < 0
    assert lexical_evidence("I can't see the small print").scores["eyeglasses"] > 0  # the negator is inside the cue


@pytest.mark.parametrize("transcript, expected", [
    ("Hey robot, pass me the knife.", "pass me the knife"),
    ("Hey, Robot. I need to cut this ribbon.", "I need to cut this ribbon"),
    ("A robot, pass the cup.", "pass the cup"),
    ("Hey Robert, give me the hammer", "give me the hammer"),
    ("Um, hey robot, the drill", "the drill"),
    ("Robot, hand me the drill", "hand me the drill"),
])
def test_wake_phrase_is_found_tolerantly(transcript, expected):
    assert split_wake_phrase(transcript) == expected


@pytest.mark.parametrize("transcript", [
    "Pass me the knife", "I built a robot that cuts paper", "Hey rabbit, the knife", "Hey robot", "Thank you.",
])
def test_speech_without_an_opening_wake_phrase_or_request_is_an_error(transcript):
    with pytest.raises(SpeechError):
        split_wake_phrase(transcript)
