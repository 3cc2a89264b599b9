"""Intent over an OpenAI-compatible chat API (Ollama, llama.cpp's server, vLLM, ...).

Standard library only (``urllib``). The reply must be exactly the template sentence with
a catalogue object and a hand (:func:`handover.intent.text.parse_task`); one that is not
is asked again, up to ``max_attempts`` requests in all, and then refused with a
clarification: a reply that does not validate is never passed on. Network errors and
timeouts count as failed attempts.

Configuration (argument, else environment variable, else default):
``base_url`` / ``HANDOVER_OPENAI_BASE_URL`` (default Ollama's ``http://127.0.0.1:11434/v1``),
``model`` / ``HANDOVER_OPENAI_MODEL`` (default ``gemma2``),
``api_key`` / ``HANDOVER_OPENAI_API_KEY`` (none by default; local servers need none).
"""

from __future__ import annotations

import base64
import json
import os
import socket
import time
import urllib.error
import urllib.request

from handover.intent.backend import decide
from handover.intent.prompt import TEMPLATE, system_message, user_text
from handover.intent.text import parse_task
from handover.intent.types import IntentResult
from handover.objects import OBJECT_IDS
from handover.types import Hand

__all__ = ["OpenAIChatBackend", "BASE_URL_ENV", "MODEL_ENV", "API_KEY_ENV"]

BASE_URL_ENV = "HANDOVER_OPENAI_BASE_URL"
MODEL_ENV = "HANDOVER_OPENAI_MODEL"
API_KEY_ENV = "HANDOVER_OPENAI_API_KEY"
DEFAULT_BASE_URL = "http://127.0.0.1:11434/v1"
DEFAULT_MODEL = "gemma2"
REFUSAL = "I couldn't work out which object you mean \u2014 could you name it?"


class OpenAIChatBackend:
    """``infer`` sends the Fig. 4 dialogue and validates the reply against the template."""

    name = "openai"

    def __init__(self, base_url: str | None = None, model: str | None = None, api_key: str | None = None,
                 timeout_s: float = 30.0, max_attempts: int = 3, temperature: float = 0.0):
        self.base_url = (base_url or os.environ.get(BASE_URL_ENV) or DEFAULT_BASE_URL).rstrip("/")
        self.model = model or os.environ.get(MODEL_ENV) or DEFAULT_MODEL
        self.api_key = api_key if api_key is not None else os.environ.get(API_KEY_ENV)
        self.timeout_s = float(timeout_s)
        self.max_attempts = max(1, int(max_attempts))
        self.temperature = temperature
        self.last_errors: list[str] = []  # why the attempts of the last call failed (for logs/tests)

    def messages(self, utterance: str, observed_hand: Hand | None, hand_image_png: bytes | None = None) -> list[dict]:
        text = user_text(utterance, observed_hand, has_image=hand_image_png is not None)
        if hand_image_png is None:
            user = {"role": "user", "content": text}
        else:
            url = "data:image/png;base64," + base64.b64encode(hand_image_png).decode("ascii")
            user = {"role": "user", "content": [{"type": "text", "text": text},
                                                {"type": "image_url", "image_url": {"url": url}}]}
        return [{"role": "system", "content": system_message()}, user]

    def _post(self, messages: list[dict]) -> str:
        body = json.dumps({"model": self.model, "messages": messages, "temperature": self.temperature,
                           "max_tokens": 40, "stream": False}).encode()
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        request = urllib.request.Request(f"{self.base_url}/chat/completions", data=body, headers=headers)
        with urllib.request.urlopen(request, timeout=self.timeout_s) as response:
            payload = json.loads(response.read().decode("utf-8", errors="replace"))
        content = payload["choices"][0]["message"]["content"]
        if not isinstance(content, str):
            raise ValueError(f"reply content is not text: {type(content).__name__}")
        return content

    def infer(self, utterance: str, observed_hand: Hand | None = None,
              hand_image_png: bytes | None = None, on_table: frozenset[str] | None = None) -> IntentResult:
        started = time.perf_counter()
        messages = self.messages(utterance, observed_hand, hand_image_png)
        self.last_errors = []
        parsed = None
        for _ in range(self.max_attempts):
            try:
                reply = self._post(messages)
            except urllib.error.HTTPError as exc:
                self.last_errors.append(f"HTTP {exc.code}")
                if 400 <= exc.code < 500 and exc.code not in (408, 429):
                    break  # a request the server will never accept: no point asking again
                continue
            except (urllib.error.URLError, socket.timeout, TimeoutError, ConnectionError, OSError) as exc:
                self.last_errors.append(f"network: {exc}")
                continue
            except (ValueError, KeyError, IndexError, TypeError) as exc:
                self.last_errors.append(f"malformed response: {exc}")
                continue
            parsed = parse_task(reply)
            if parsed is not None:
                break
            self.last_errors.append(f"reply off the template: {reply[:120]!r}")
            # Ask again, saying what was wrong; the bad reply itself is not passed on.
            messages = messages[:2] + [
                {"role": "assistant", "content": reply[:500]},
                {"role": "user", "content": f"Answer with only the sentence \"{TEMPLATE}\", using one object from the list."},
            ]
        if parsed is None:
            probs = {oid: 1.0 / len(OBJECT_IDS) for oid in OBJECT_IDS}
            result = decide(probs, utterance, observed_hand, self.name, started, fits=False)
            return _with_clarify(result, REFUSAL)
        object_id, llm_hand = parsed
        probs = {oid: (1.0 if oid == object_id else 0.0) for oid in OBJECT_IDS}
        # The hand: the words, else the perceived hand, else what the model saw in the image.
        fallback = observed_hand if observed_hand is not None else (llm_hand if hand_image_png is not None else None)
        return decide(probs, utterance, fallback, self.name, started, on_table=on_table)


def _with_clarify(result: IntentResult, question: str) -> IntentResult:
    from dataclasses import replace

    return replace(result, clarify=result.clarify if result.not_in_catalogue else question, object_id=None)
