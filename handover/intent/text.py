"""Text handling shared by the intent backends: words, stems, the receiving hand named in
an utterance, lexical object evidence, and the paper's task template (render and strict parse).

Everything here is deterministic rules: it is what keeps every backend's output inside
the schema (a catalogue object and a hand), whatever the utterance or a model says.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from handover.intent.knowledge import KNOWLEDGE, NOT_IN_CATALOGUE, TEMPLATE_NAMES
from handover.objects import OBJECT_IDS
from handover.types import Hand

__all__ = [
    "words",
    "stem",
    "HandParse",
    "parse_hand",
    "strip_hand_words",
    "LexicalEvidence",
    "lexical_evidence",
    "find_not_in_catalogue",
    "render_task",
    "parse_task",
    "TASK_PATTERN",
]

_WORD = re.compile(r"[a-z0-9]+(?:'[a-z]+)?")
_CLAUSE_SPLIT = re.compile(r"[.,;:!?\u2014\u2013()\"]+|\s-\s|\bbut\b|\bso\b|\bbecause\b")


def words(text: str) -> list[str]:
    """Lower-case word tokens; hyphens and slashes separate words ("left-hand" -> left, hand)."""
    text = text.lower().replace("\u2019", "'").replace("\u2018", "'")
    return _WORD.findall(re.sub(r"[-/_]", " ", text))


def stem(word: str) -> str:
    """A light suffix stripper, applied alike to the knowledge base and to utterances.

    It only has to map inflections of one word onto one key (cutting/cuts/cut,
    glasses/glass, slicing/slice); it does not have to produce real words.
    """
    w = word.lower()
    if w.endswith("'s"):
        w = w[:-2]
    for suffix, min_len in (("ies", 5), ("ing", 5), ("ed", 5), ("es", 5), ("s", 4)):
        if w.endswith(suffix) and len(w) >= min_len and not (suffix == "s" and w.endswith("ss")):
            w = w[: -len(suffix)] + ("y" if suffix == "ies" else "")
            break
    if len(w) > 3 and w[-1] == w[-2] and w[-1] not in "aeiou":  # cutt -> cut, drill -> dril (alike)
        w = w[:-1]
    if len(w) > 3 and w.endswith("e"):  # slice / slic(ing)
        w = w[:-1]
    return w


# Words that carry no object evidence; dropped before phrase matching so that
# "brush my teeth" matches "brush teeth".
STOPWORDS = frozenset(
    """a an the my your his her our their its this that these those some any me us you i we it
    is are was be been am to of for with in on at by from into onto and or please thanks thank
    could would can will do does did have has had just now get give pass hand bring need want
    like i'd i'm it's that's there's let's let one ones thing things something stuff over there here
    please okay ok hey robot oh uh um""".split()
)

# ("without" is no negator of need: "I can't start the day without a coffee".)
_NEGATORS = frozenset({"not", "never", "don't", "dont", "cannot", "can't", "cant", "isn't", "isnt",
                       "instead", "aren't", "won't", "doesn't"})


# ----------------------------------------------------------------------------- hands

_SIDE_WORDS = {"left": Hand.LEFT, "right": Hand.RIGHT}
_SIDE_SLANG = {"lefty": Hand.LEFT, "southpaw": Hand.LEFT, "righty": Hand.RIGHT}
_HAND_NOUNS = frozenset({"hand", "hands", "handed", "palm", "arm", "side", "paw", "fist", "mitt"})
_POSSESSIVES = frozenset({"my", "mine"})
_PLACE_PREPS = frozenset({"to", "in", "into", "on", "onto", "the", "at"})
_FILLERS = frozenset({"please", "thanks", "thank", "you", "hand", "one", "side", "then", "now", "ok", "okay"})
# A clause saying a hand is taken ("my left hand is full", "I'm holding the wire in my
# right") points the robot at the other hand.
_BUSY = frozenset({"holding", "full", "busy", "occupied", "hurt", "hurts", "injured", "broken", "sore",
                   "sprained", "bandaged", "cast", "dirty", "wet", "carrying"})


@dataclass(frozen=True)
class HandParse:
    """The hand an utterance names, with the words that said so (for explanations/tests)."""

    side: Hand | None
    evidence: tuple[str, ...] = ()


def _other(side: Hand) -> Hand:
    return Hand.RIGHT if side is Hand.LEFT else Hand.LEFT


def parse_hand(utterance: str) -> HandParse:
    """The receiving hand the utterance names, or None when it names none.

    A side word counts only in a hand context ("left hand", "my right", "to the left" at
    the end of a clause, "lefty", a lone "Left."), so "right now", "all right", "the right
    tool" and "I left it" do not. A negated mention ("not my right hand") or a mention in
    a clause saying that hand is taken ("my left hand is full") votes for the other hand.
    Conflicting mentions are resolved by weight, then by the last one (a self-correction).
    """
    votes = {Hand.LEFT: 0.0, Hand.RIGHT: 0.0}
    last: Hand | None = None
    evidence: list[str] = []
    text = utterance.lower()
    for clause in _CLAUSE_SPLIT.split(text):
        toks = words(clause or "")
        busy = any(t in _BUSY for t in toks)
        for i, tok in enumerate(toks):
            side = None
            if tok in _SIDE_SLANG:
                side = _SIDE_SLANG[tok]
            elif tok in _SIDE_WORDS:
                prev = toks[i - 1] if i > 0 else ""
                nxt = toks[i + 1] if i + 1 < len(toks) else ""
                rest = toks[i + 1 :]
                if prev == "all":
                    continue
                if (
                    nxt in _HAND_NOUNS
                    or prev in _POSSESSIVES
                    or (prev in _PLACE_PREPS and all(t in _FILLERS for t in rest))
                    or all(t in _FILLERS for t in toks[:i] + rest)  # a lone "Left." / "left please"
                ):
                    side = _SIDE_WORDS[tok]
            if side is None:
                continue
            window = toks[max(0, i - 3) : i]
            negated = any(t in _NEGATORS or t.endswith("n't") for t in window) or (
                "rather" in window and "than" in window
            )
            flipped = negated or (busy and not negated)
            voted = _other(side) if flipped else side
            votes[voted] += 0.8 if flipped else 1.0
            last = voted
            evidence.append(" ".join(toks[max(0, i - 3) : i + 2]))
    if votes[Hand.LEFT] == votes[Hand.RIGHT] == 0.0:
        return HandParse(None)
    if votes[Hand.LEFT] == votes[Hand.RIGHT]:
        return HandParse(last, tuple(evidence))
    return HandParse(max(votes, key=votes.get), tuple(evidence))


_HAND_PHRASE = re.compile(
    r"(?:\b(?:give it |put it |pass it )?(?:to|into|in|with|on|onto|for)\s+)?(?:\b(?:my|the)\s+)?"
    r"\b(?:left|right)(?:[\s-]+(?:hand|hands|handed|palm|arm|side|one))?\b(?:[\s,]*(?:please|thanks))?"
    r"|\b(?:lefty|righty|southpaw)\b",
    re.IGNORECASE,
)


def strip_hand_words(utterance: str) -> str:
    """The utterance without its hand phrases ("..., left hand please"), for the object models.

    Only the spans :func:`parse_hand` would read as a hand are removed ("right now" stays):
    "hand" words otherwise pull an embedding towards hand-washing and hot-drink sentences.
    """
    def drop(m: re.Match) -> str:
        return " " if parse_hand(m.group(0)).side is not None else m.group(0)

    text = re.sub(r"\s+", " ", _HAND_PHRASE.sub(drop, utterance))
    return re.sub(r"\s+([,.;!?])", r"\1", text).strip(" ,;")


# ----------------------------------------------------------------------------- objects

_WEIGHTS = {"name": 4.0, "cue": 1.5, "part": 2.0}  # a part unique to one object ("jaws") is telling
# Words that are object names only after a determiner or modifier: "can" is mostly the
# verb ("Can you ..."), "pop" a verb ("popped"), "brush" may be any brush.
_NEEDS_MODIFIER = {"can": None, "pop": None, "tin": None}
_MODIFIERS = frozenset({"the", "a", "that", "this", "my", "one", "another", "soda", "beer", "drink", "cola",
                        "coke", "cold", "empty", "aluminium", "aluminum", "tin", "metal", "some", "of"})


def _key(phrase: str) -> tuple[str, ...]:
    return tuple(stem(w) for w in words(phrase) if w not in STOPWORDS or stem(w) in _NEEDS_MODIFIER)


def _build_lexicon() -> dict[tuple[str, ...], list[tuple[str, str]]]:
    lexicon: dict[tuple[str, ...], dict[str, str]] = {}
    for oid, k in KNOWLEDGE.items():
        for kind, phrases in (("part", k.parts), ("cue", k.cues), ("name", k.names)):  # strongest kind wins
            for phrase in phrases:
                key = _key(phrase)
                if key:
                    lexicon.setdefault(key, {})[oid] = kind
    return {key: list(by_obj.items()) for key, by_obj in lexicon.items()}


_LEXICON = _build_lexicon()
_MAX_PHRASE = max(len(k) for k in _LEXICON)


@dataclass(frozen=True)
class LexicalEvidence:
    scores: dict[str, float]  # object id -> summed weight (negative where negated)
    named: frozenset[str]  # objects named outright (a name or synonym, not negated)
    matches: tuple[tuple[str, str, str], ...]  # (phrase key, object id, kind)


def _content_tokens(utterance: str) -> list[tuple[str, bool]]:
    """(stem, negated) for each content word, in order."""
    out = []
    for clause in _CLAUSE_SPLIT.split(utterance.lower()):
        toks = words(clause or "")
        for i, tok in enumerate(toks):
            if tok in STOPWORDS and stem(tok) not in _NEEDS_MODIFIER:
                continue
            if stem(tok) in _NEEDS_MODIFIER and (i == 0 or toks[i - 1] not in _MODIFIERS):
                continue
            window = toks[max(0, i - 2) : i]
            negated = any(t in _NEGATORS or t.endswith("n't") for t in window)
            out.append((stem(tok), negated))
    return out


def lexical_evidence(utterance: str) -> LexicalEvidence:
    """Sum the knowledge base's names, cues and parts found in the utterance (longest match first).

    A phrase shared by n objects gives each 1/n of its weight.
    """
    toks = _content_tokens(utterance)
    stems = [s for s, _ in toks]
    scores = {oid: 0.0 for oid in OBJECT_IDS}
    named: set[str] = set()
    matches = []
    i = 0
    while i < len(stems):
        for length in range(min(_MAX_PHRASE, len(stems) - i), 0, -1):
            key = tuple(stems[i : i + length])
            entries = _LEXICON.get(key)
            if entries:
                negated = toks[i][1]  # a negator before the phrase, not inside it ("can't see")
                for oid, kind in entries:
                    w = _WEIGHTS[kind] / len(entries)
                    scores[oid] += -w if negated else w
                    if kind == "name" and not negated:
                        named.add(oid)
                    matches.append((" ".join(key), oid, kind))
                i += length
                break
        else:
            i += 1
    return LexicalEvidence(scores, frozenset(named), tuple(matches))


_REQUEST_VERBS = frozenset({"pass", "hand", "give", "bring", "get", "fetch", "grab", "need", "want", "have",
                            "like", "find", "where", "where's", "toss", "throw", "lend"})
_OBJECT_PRONOUNS = frozenset({"me", "us", "him", "her", "over"})
_DETERMINERS = frozenset({"the", "a", "an", "my", "some", "your", "that", "this", "any", "another"})
# What may follow the head noun of the thing asked for: a preposition, a courtesy, the end.
_AFTER_HEAD = frozenset({"of", "for", "with", "from", "please", "thanks", "in", "into", "to", "on", "and", "or",
                         "over", "now", "there", "here", "quickly", "too"})
_FOREIGN = sorted(((tuple(stem(w) for w in words(p)), p) for p in NOT_IN_CATALOGUE), key=lambda kp: -len(kp[0]))
_CATALOGUE_STEMS = frozenset(stem(w) for k in KNOWLEDGE.values() for n in k.names for w in words(n))


def find_not_in_catalogue(utterance: str) -> str | None:
    """The thing asked for, when it is a known non-catalogue object ("pass me the spoon").

    Only the head of the noun phrase a request verb takes counts: "give me a box" and "I
    need the big spoon" do, "I want to open this box" (the box is the scene, "to" ends the
    request) and "hand me the needle-nose pliers" (pliers is the head) do not.
    """
    for clause in _CLAUSE_SPLIT.split(utterance.lower()):
        toks = words(clause or "")
        stems = [stem(t) for t in toks]
        for i, tok in enumerate(toks):
            if tok not in _REQUEST_VERBS:
                continue
            if tok == "like" and not (i > 0 and (toks[i - 1].endswith("'d") or toks[i - 1] == "would")):
                continue  # "feels like sandpaper" is no request
            j = i + 1
            if tok == "hand" and (j >= len(toks) or toks[j] not in _OBJECT_PRONOUNS):
                continue  # "hand" the noun ("my left hand is holding the bag")
            while j < len(toks) and toks[j] in _OBJECT_PRONOUNS:
                j += 1
            while j < len(toks) and toks[j] in _DETERMINERS:
                j += 1
            for modifiers in range(0, 3):  # "the big wooden spoon"
                k = j + modifiers
                between = toks[j:k]
                if any(t in STOPWORDS or stem(t) in _CATALOGUE_STEMS for t in between):
                    break
                for key, phrase in _FOREIGN:
                    end = k + len(key)
                    if tuple(stems[k:end]) == key and (end == len(toks) or toks[end] in _AFTER_HEAD):
                        return phrase
    return None


# ----------------------------------------------------------------------------- template

def render_task(object_id: str, hand: Hand) -> str:
    """The paper's task sentence (Fig. 4), e.g. "Pass the game controller to the right hand of human"."""
    return f"Pass the {TEMPLATE_NAMES[object_id]} to the {Hand(hand).value} hand of human"


_NAME_TO_ID = {name: oid for oid, name in TEMPLATE_NAMES.items()}
TASK_PATTERN = re.compile(
    r"^pass the (?P<object>"
    + "|".join(re.escape(n) for n in sorted(_NAME_TO_ID, key=len, reverse=True))
    + r") to (?:the )?(?P<hand>left|right) hand of (?:the )?human\.?$",
    re.IGNORECASE,
)


def parse_task(reply: str) -> tuple[str, Hand] | None:
    """(object id, hand) when the reply is exactly one template sentence, else None.

    Surrounding whitespace, quotes and markdown emphasis are tolerated; any other text
    (an explanation, a second sentence, an object outside the catalogue) is not.
    """
    text = reply.strip().strip("`*\"' \n\t").strip()
    text = re.sub(r"\s+", " ", text)
    m = TASK_PATTERN.match(text)
    if m is None:
        return None
    return _NAME_TO_ID[m.group("object").lower()], Hand(m.group("hand").lower())
