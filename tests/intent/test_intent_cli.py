"""The command-line contract: `handover intent` / `handover intent-bench` through main_intent*(argv)."""

import json

import pytest

from handover.intent import bench


@pytest.fixture(autouse=True)
def shared_embedded(monkeypatch, embedded):
    """The CLI builds its backend by name; hand it the session's loaded one to save the load."""
    real = bench.make_backend
    monkeypatch.setattr(bench, "make_backend", lambda name, **kw: embedded if name == "embedded" else real(name, **kw))


def test_intent_json_is_one_object(capsys):
    assert bench.main_intent(["I need to cut this ribbon", "--observed-hand", "left", "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    out = json.loads(lines[0])
    assert {"object", "hand", "task", "confidence", "clarify"} <= out.keys()
    assert (out["object"], out["hand"], out["clarify"]) == ("scissors", "left", None)
    assert out["task"] == "Pass the scissors to the left hand of human"


def test_intent_human_output(capsys):
    assert bench.main_intent(["pass me the spoon", "--observed-hand", "right"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("? ") and "spoon" in out


def test_batch_keeps_order(tmp_path, capsys):
    batch = tmp_path / "requests.jsonl"
    batch.write_text("\n".join(json.dumps(x) for x in [
        {"utterance": "my throat is dry", "observed_hand": "right"},
        {"utterance": "pass the hammer to my left hand"},
        {"utterance": "pass me the screwdriver"},
    ]) + "\n")
    assert bench.main_intent(["--batch", str(batch), "--json"]) == 0
    outs = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert [(o["object"], o["hand"]) for o in outs] == [("bottle", "right"), ("hammer", "left"), ("screwdriver", None)]
    assert outs[2]["task"] == "" and "left or right" in outs[2]["clarify"]


def test_audio_file(recognizer, speak, capsys, monkeypatch):
    monkeypatch.setattr("handover.intent.speech.SpeechRecognizer", lambda *a, **k: recognizer)
    assert bench.main_intent(["--audio", str(speak("Hey robot, I want to listen to music, right hand.")), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["object"] == "headphones" and out["hand"] == "right" and "transcript" in out


def test_bad_audio_is_an_error_object_not_a_crash(tmp_path, capsys):
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"not audio at all")
    assert bench.main_intent(["--audio", str(bad), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["task"] == "" and out["object"] is None and "WAV" in out["error"]


def test_exactly_one_source_is_required():
    with pytest.raises(SystemExit):
        bench.main_intent(["--json"])


def test_intent_bench_json(tmp_path, capsys):
    devset = tmp_path / "mini.jsonl"
    devset.write_text("\n".join(json.dumps(r) for r in [
        {"object": "knife", "level": "clear", "utterance": "pass me the knife", "hand": "left", "observed_hand": "left"},
        {"object": "cup", "level": "fuzzy", "utterance": "the kettle has boiled, time for tea", "hand": "right",
         "observed_hand": "right"},
    ]) + "\n")
    assert bench.main_intent_bench(["--backends", "embedded", "--devset", str(devset), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    scores = report["backends"]["embedded"]
    assert report["n"] == 2 and scores["accuracy"] == {"clear": 1.0, "fuzzy": 1.0, "all": 1.0}
    assert scores["hand_accuracy"] == 1.0 and scores["time_per_utterance_s"] > 0


def test_intent_bench_reports_an_unloadable_backend_as_skipped(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("HANDOVER_SMOLLM2_GGUF", str(tmp_path / "missing.gguf"))
    assert bench.main_intent_bench(["--backends", "smollm2", "--devset", str(bench.DEVSET_PATH), "--json"]) == 1
    assert "HANDOVER_SMOLLM2_GGUF" in json.loads(capsys.readouterr().out)["backends"]["smollm2"]["skipped"]
