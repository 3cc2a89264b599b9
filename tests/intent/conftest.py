"""Shared, expensive fixtures of the intent tests: each model is loaded once per test session."""

import shutil
import subprocess
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def embedded():
    from handover.intent.embedded import EmbeddedBackend

    return EmbeddedBackend()


@pytest.fixture(scope="session")
def recognizer():
    pytest.importorskip("faster_whisper", reason="speech needs the PyPI package faster-whisper")
    from handover.intent.speech import SpeechRecognizer, whisper_model_dir

    try:
        whisper_model_dir()
    except FileNotFoundError as exc:
        pytest.skip(f"no Whisper model: {exc}")
    return SpeechRecognizer()


@pytest.fixture(scope="session")
def speak(tmp_path_factory):
    """speak(text, voice, words_per_minute) -> path of a WAV that espeak-ng synthesised."""
    if shutil.which("espeak-ng") is None:
        pytest.skip("espeak-ng is not installed (apt-get install -y espeak-ng); speech tests need it to synthesise audio")
    folder = tmp_path_factory.mktemp("speech")
    count = [0]

    def _speak(text: str, voice: str = "en-us", wpm: int = 160) -> Path:
        count[0] += 1
        path = folder / f"utterance{count[0]}.wav"
        subprocess.run(["espeak-ng", "-v", voice, "-s", str(wpm), "-w", str(path), text], check=True,
                       capture_output=True, timeout=30)
        return path

    return _speak
