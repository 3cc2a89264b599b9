"""The intent stage: speech after "Hey robot" plus the receiving hand -> the paper's task sentence.

    from handover.intent import make_backend
    backend = make_backend("embedded")          # offline default; also "openai", "smollm2"
    result = backend.infer("this ribbon is too long", observed_hand=Hand.LEFT)
    result.task  # "Pass the scissors to the left hand of human", or "" with result.clarify set

Heavy pieces (MiniLM, Whisper, llama.cpp) are imported only by the backend that needs them.
"""

from handover.intent.backend import BACKEND_NAMES, IntentBackend, decide, make_backend
from handover.intent.text import parse_hand, parse_task, render_task
from handover.intent.types import IntentResult, Utterance

__all__ = [
    "BACKEND_NAMES",
    "IntentBackend",
    "IntentResult",
    "Utterance",
    "decide",
    "make_backend",
    "parse_hand",
    "parse_task",
    "render_task",
]
