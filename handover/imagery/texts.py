"""Task texts for the imagery model: the paper's template (Fig. 4) and paraphrases of it,
reading the hand (and the object) back out of a text, and the MiniLM embeddings."""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np

from handover.intent.knowledge import TEMPLATE_NAMES
from handover.intent.text import render_task
from handover.types import Hand

# Paraphrases the model is trained on besides the template; {o} the object's name, {h} the hand.
PARAPHRASES: tuple[str, ...] = (
    "Pass the {o} to the {h} hand of human",
    "Hand the {o} to my {h} hand",
    "Give the {o} to the person's {h} hand",
    "Put the {o} in my {h} hand",
    "Could you pass me the {o}? My {h} hand is ready",
    "Deliver the {o} into the human's {h} hand",
    "The {o}, please, to my {h} hand",
    "I'll take the {o} with my {h} hand",
)

_SIDE_WORD_RE = re.compile(r"\b(left|right)\b", re.IGNORECASE)


def task_texts(object_id: str, side: Hand | str) -> list[str]:
    name = TEMPLATE_NAMES[object_id]
    h = Hand(side).value
    return [render_task(object_id, Hand(side))] + [p.format(o=name, h=h) for p in PARAPHRASES[1:]]


def hand_in_text(text: str) -> Hand | None:
    """The hand a task text names ("... left hand ..."), or None when it names none or
    mentions both sides (ambiguous: the caller falls back to the perceived hand or asks)."""
    words = {m.group(1).lower() for m in _SIDE_WORD_RE.finditer(text)}
    if len(words) != 1:
        return None
    return Hand(words.pop())


def object_in_text(text: str) -> str | None:
    """The catalogue object a text names (longest name first), or None."""
    low = text.lower()
    for object_id, name in sorted(TEMPLATE_NAMES.items(), key=lambda kv: -len(kv[1])):
        if re.search(r"\b" + re.escape(name.lower()) + r"s?\b", low):
            return object_id
    return None


@lru_cache(maxsize=4096)
def _embed_one(text: str) -> np.ndarray:
    from handover.intent.embedded import shared_encoder

    return shared_encoder().encode([text])[0]


def embed_texts(texts) -> np.ndarray:
    """(N, 384) MiniLM sentence embeddings (cached per text)."""
    return np.stack([_embed_one(t) for t in texts]).astype(np.float32)
