"""Speech: espeak-ng voices through Whisper tiny.en -> the request -> the task; bad audio -> SpeechError."""

import wave

import numpy as np
import pytest

from handover.intent.speech import SpeechError, read_wav, resample, whisper_model_dir
from handover.types import Hand


@pytest.mark.parametrize("voice, wpm", [("en-us", 175), ("en-gb", 140), ("en+m3", 120), ("en-us", 220), ("en-gb-x-rp", 170)])
def test_spoken_ribbon_request_gives_the_scissors(recognizer, speak, embedded, voice, wpm):
    heard = recognizer.listen_file(speak("Hey robot, I need to cut this ribbon. Left hand please.", voice, wpm))
    r = embedded.infer(heard.request)
    assert r.task == "Pass the scissors to the left hand of human", heard


def test_spoken_request_with_observed_hand(recognizer, speak, embedded):
    heard = recognizer.listen_file(speak("Hey robot, I want to play games now.", "en-us+f3", 150))
    r = embedded.infer(heard.request, Hand.RIGHT)
    assert (r.object_id, r.hand_source) == ("game_controller", "observed")


def test_other_sample_rates_are_resampled(recognizer, speak, tmp_path, embedded):
    samples = read_wav(speak("Hey robot, pass me the hammer, right hand."))  # espeak-ng writes 22.05 kHz
    path = tmp_path / "44k1.wav"
    pcm = (np.clip(resample(samples, 16000, 44100), -1, 1) * 32767).astype("<i2")  # written as 44.1 kHz stereo
    with wave.open(str(path), "wb") as w:
        w.setnchannels(2), w.setsampwidth(2), w.setframerate(44100)
        w.writeframes(np.repeat(pcm, 2).tobytes())
    assert read_wav(path).size == pytest.approx(samples.size, rel=0.01)
    assert embedded.infer(recognizer.listen_file(path).request).object_id == "hammer"


def _write(path, samples, rate=16000):
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1), w.setsampwidth(2), w.setframerate(rate)
        w.writeframes((np.asarray(samples) * 32767).astype("<i2").tobytes())
    return path


def test_silent_audio_is_a_clear_error(recognizer, tmp_path):
    with pytest.raises(SpeechError, match="silent"):
        recognizer.listen_file(_write(tmp_path / "silent.wav", np.zeros(32000)))


def test_speech_without_the_wake_phrase_is_a_clear_error(recognizer, speak):
    with pytest.raises(SpeechError, match="wake phrase"):
        recognizer.listen_file(speak("Pass me the hammer please."))


@pytest.mark.parametrize("content, match", [(b"", "empty"), (b"RIFF\x00\x00garbage-not-a-wav", "not a readable WAV"),
                                            (None, "no such audio file")])
def test_empty_corrupt_or_missing_files_are_clear_errors(tmp_path, content, match):
    path = tmp_path / "bad.wav"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(SpeechError, match=match):
        read_wav(path)


def test_non_16_bit_audio_is_refused(tmp_path):
    path = tmp_path / "8bit.wav"
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1), w.setsampwidth(1), w.setframerate(16000)
        w.writeframes(bytes(16000))
    with pytest.raises(SpeechError, match="16-bit"):
        read_wav(path)


def test_too_short_audio_is_a_clear_error(recognizer):
    with pytest.raises(SpeechError, match="too short"):
        recognizer.listen(np.zeros(100, dtype=np.float32))


def test_model_setting_is_named_when_the_model_is_missing(monkeypatch, tmp_path):
    monkeypatch.setenv("HANDOVER_WHISPER_MODEL", str(tmp_path / "nowhere"))
    with pytest.raises(FileNotFoundError, match="HANDOVER_WHISPER_MODEL"):
        whisper_model_dir()
