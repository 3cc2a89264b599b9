"""The interface every intent backend implements, the registry, and the shared decision
rules that turn a backend's object probabilities into an :class:`IntentResult`.

The rules are the same for every backend, so no backend can emit anything but a
catalogue object and a hand in the template, or a clarification question:

* the hand comes from the utterance's words when it names one, else from the perceived
  receiving hand, else the robot asks which hand;
* two objects about equally likely -> "Do you want the A or the B?";
* nothing fits -> "I don't know which object you mean - could you name it?";
* a named object the catalogue lacks -> ``not_in_catalogue`` and a question;
* given the objects on the table, the choice is among them (a co-worker passes what is
  there): the probabilities are renormalised over them, unless the request points
  elsewhere so strongly that it is more likely about an object that is not there
  (``ON_TABLE_PRIOR``), or names objects none of which is there; then the robot says it
  does not see that object.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import Callable, Protocol, runtime_checkable

from handover.intent.knowledge import TEMPLATE_NAMES
from handover.intent.text import HandParse, find_not_in_catalogue, parse_hand, render_task
from handover.intent.types import IntentResult
from handover.types import Hand

__all__ = [
    "IntentBackend",
    "BACKEND_NAMES",
    "make_backend",
    "decide",
    "AMBIGUITY_RATIO",
    "AMBIGUITY_MAX_TOP",
    "NONE_FITS_QUESTION",
    "ON_TABLE_PRIOR",
    "ground_on_table",
]

BACKEND_NAMES = ("embedded", "openai", "smollm2")

# Ask "A or B?" when the runner-up is at least this fraction of the top object's probability
# and the top one is below AMBIGUITY_MAX_TOP: the two are about equally likely.
AMBIGUITY_RATIO = 0.6
AMBIGUITY_MAX_TOP = 0.5
# Two objects named outright ("the knife ... the hammer") are a question unless one clearly wins.
NAMED_AMBIGUITY_RATIO = 0.3
# Below this the top object is a guess: ask rather than act.
LOW_CONFIDENCE = 0.35
NONE_FITS_QUESTION = "I don't know which object you mean \u2014 could you name it?"
# How likely a request is about an object on the table before its words are weighed: the
# person asks for what they see. With it, the request counts as one for the objects there
# when P(on the table | words) >= 1/2, i.e. when their probability mass m has
# ON_TABLE_PRIOR m >= (1 - ON_TABLE_PRIOR)(1 - m). Chosen on the intent development
# set's "dev" split (`handover intent-bench --split dev --on-table`): 0.95 hands over the
# object alone on the table for 98.2 % of its requests and, with one other object there
# instead, wrongly hands that for 1.6 % (with the rule for named objects below); the
# "heldout" split gives 97.9 % and 2.4 %.
ON_TABLE_PRIOR = 0.95


class RecentAnswers:
    """A bounded memo of a backend's costly step per request (its object probabilities,
    keyed by the request): the same request grounded on several tables, as
    ``intent-bench --on-table`` asks 16 times, or heard again, is inferred once."""

    def __init__(self, size: int = 256):
        if size < 1:
            raise ValueError(f"RecentAnswers needs room for at least one answer, got size {size}")
        self._size = size
        self._items: OrderedDict = OrderedDict()

    def get(self, key, compute: Callable[[], object]):
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key]
        value = compute()
        self._items[key] = value
        if len(self._items) > self._size:
            self._items.popitem(last=False)
        return value


@runtime_checkable
class IntentBackend(Protocol):
    name: str

    def infer(self, utterance: str, observed_hand: Hand | None = None,
              on_table: frozenset[str] | None = None) -> IntentResult:
        """``on_table``: the catalogue objects the robot can pass now (None: any); pass
        it on to ``decide``."""
        ...


def _catalogue_list() -> str:
    return _names_list(list(TEMPLATE_NAMES))


def _names_list(object_ids: list[str]) -> str:
    names = [TEMPLATE_NAMES[o] for o in object_ids]
    if len(names) <= 1:
        return "".join(names)
    return ", ".join(names[:-1]) + " or " + names[-1]


def ground_on_table(probs: dict[str, float], on_table) -> tuple[dict[str, float], str | None]:
    """The probabilities given that the request is about an object on the table
    (renormalised over ``on_table``; the others 0), and None; or, when the request is
    more likely about an object that is not there (``ON_TABLE_PRIOR``), the
    probabilities unchanged and the most likely object, which is not on the table."""
    unknown = set(on_table) - set(probs)
    if unknown:
        raise ValueError(f"objects on the table not in the catalogue: {sorted(unknown)}; valid: {', '.join(probs)}")
    mass = sum(p for o, p in probs.items() if o in on_table)
    if ON_TABLE_PRIOR * mass < (1.0 - ON_TABLE_PRIOR) * (1.0 - mass) or mass <= 0.0:
        return probs, max(probs, key=probs.get)
    return {o: (p / mass if o in on_table else 0.0) for o, p in probs.items()}, None


def decide(
    probs: dict[str, float],
    utterance: str,
    observed_hand: Hand | None,
    backend: str,
    started_s: float,
    fits: bool = True,
    hand_parse: HandParse | None = None,
    not_in_catalogue: str | None = "auto",
    named: frozenset[str] = frozenset(),
    on_table: frozenset[str] | None = None,
) -> IntentResult:
    """Apply the shared rules to a backend's object probabilities (summing to 1).

    ``fits`` False: nothing in the catalogue matches the request. ``named``: the objects
    the utterance names outright. ``not_in_catalogue``: "auto" looks for a requested
    non-catalogue object in the utterance; None skips that. ``on_table``: the objects
    the robot can pass (None: any in the catalogue).
    """
    absent_top = None
    if on_table is not None:
        asked = dict(probs)
        probs, absent_top = ground_on_table(probs, on_table)
        if absent_top is None and named and named.isdisjoint(on_table):
            # The person named what they want and it is not there: never pass another.
            absent_top = max(named, key=lambda o: asked.get(o, 0.0))
    ranked = sorted(probs.items(), key=lambda kv: -kv[1])
    (top, p1), (second, p2) = ranked[0], ranked[1]
    hand_parse = hand_parse if hand_parse is not None else parse_hand(utterance)
    if hand_parse.side is not None:
        hand, hand_source = hand_parse.side, "utterance"
    elif observed_hand is not None:
        hand, hand_source = Hand(observed_hand), "observed"
    else:
        hand, hand_source = None, "none"
    missing = find_not_in_catalogue(utterance) if not_in_catalogue == "auto" else not_in_catalogue

    def result(task="", object_id=None, clarify=None, **kw):
        return IntentResult(
            task=task, object_id=object_id, hand=hand, confidence=float(p1), runner_up=second,
            runner_up_confidence=float(p2), clarify=clarify, hand_source=hand_source, backend=backend,
            latency_s=time.perf_counter() - started_s, utterance=utterance, **kw,
        )

    if missing:
        passable = _catalogue_list() if on_table is None else _names_list(sorted(on_table))
        could = fits and p1 >= 0.5 and absent_top is None
        hint = f" Would the {TEMPLATE_NAMES[top]} do?" if could else f" I can pass you the {passable}." if passable else ""
        return result(clarify=f"The {missing} isn't among the objects I can pass.{hint}", not_in_catalogue=missing)
    if not fits:
        return result(clarify=NONE_FITS_QUESTION)
    if absent_top is not None:
        there = _names_list(sorted(on_table))
        offer = f" I can pass you the {there}." if there else " There is nothing on the table I can pass."
        return result(clarify=f"I don't see the {TEMPLATE_NAMES[absent_top]} here.{offer}")
    either = f"Do you want the {TEMPLATE_NAMES[top]} or the {TEMPLATE_NAMES[second]}?"
    if p2 >= AMBIGUITY_RATIO * p1 and p1 < AMBIGUITY_MAX_TOP:
        return result(object_id=top, clarify=either)
    if {top, second} <= named and p2 >= NAMED_AMBIGUITY_RATIO * p1:
        return result(object_id=top, clarify=either)
    if p1 < LOW_CONFIDENCE:
        return result(object_id=top, clarify=f"I'm not sure what you need — do you mean the {TEMPLATE_NAMES[top]}?")
    if hand is None:
        return result(object_id=top, clarify=f"Which hand should I pass the {TEMPLATE_NAMES[top]} to \u2014 left or right?")
    return result(task=render_task(top, hand), object_id=top)


def make_backend(name: str, **options) -> IntentBackend:
    """Build a backend by name: ``embedded`` (default, offline), ``openai`` (a chat server), ``smollm2``."""
    if name == "embedded":
        from handover.intent.embedded import EmbeddedBackend

        return EmbeddedBackend(**options)
    if name == "openai":
        from handover.intent.openai_backend import OpenAIChatBackend

        return OpenAIChatBackend(**options)
    if name == "smollm2":
        from handover.intent.smollm2 import SmolLM2Backend

        return SmolLM2Backend(**options)
    raise ValueError(f"unknown intent backend {name!r}; choose one of {', '.join(BACKEND_NAMES)}")
