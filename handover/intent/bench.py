"""The intent benchmark (`handover intent-bench`) and the `handover intent` command.

Scoring follows the paper (Sec. IV.A, Fig. 7): an utterance is correct only when both the
object and the hand are right; a clarification question counts as not correct (the
robot does not act), and the clarification rate is reported beside it. Accuracy is given
per level (clear, foggy, fuzzy) and per split of the dev set ("dev", the part the
knowledge base and the embedded backend's two scalars were checked against, and
"heldout", which was not looked at while doing so).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from handover.intent.backend import BACKEND_NAMES, make_backend
from handover.types import Hand

__all__ = ["DEVSET_PATH", "LEVELS", "load_devset", "run_intent_bench", "main_intent", "main_intent_bench"]

DEVSET_PATH = Path(__file__).with_name("devset.jsonl")
LEVELS = ("clear", "foggy", "fuzzy")


def load_devset(path: str | Path | None = None, split: str | None = None) -> list[dict]:
    rows = [json.loads(line) for line in Path(path or DEVSET_PATH).read_text().splitlines() if line.strip()]
    return [r for r in rows if split in (None, "all") or r.get("split") == split]


def _hand(value) -> Hand | None:
    return Hand(value) if value else None


def expected_calibration_error(confidence: np.ndarray, correct: np.ndarray, bins: int = 10) -> float:
    """Mean |accuracy - confidence| over equal-width confidence bins, weighted by count."""
    if confidence.size == 0:
        return float("nan")
    edges = np.linspace(0.0, 1.0, bins + 1)
    ece = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (confidence > lo) & (confidence <= hi) if lo > 0 else (confidence >= lo) & (confidence <= hi)
        if inside.any():
            ece += inside.mean() * abs(correct[inside].mean() - confidence[inside].mean())
    return float(ece)


def _score(backend, rows: list[dict]) -> dict:
    by_level, by_split = defaultdict(list), defaultdict(list)
    hand_ok, clarified, latency, conf, obj_ok, failures = [], [], [], [], [], []
    for r in rows:
        res = backend.infer(r["utterance"], _hand(r.get("observed_hand")))
        correct = res.ok and res.object_id == r["object"] and res.hand is not None and res.hand.value == r["hand"]
        by_level[r["level"]].append(correct)
        by_split[r.get("split", "all")].append(correct)
        hand_ok.append(res.hand is not None and res.hand.value == r["hand"])
        clarified.append(res.clarify is not None)
        latency.append(res.latency_s)
        if res.object_id is not None:
            conf.append(res.confidence)
            obj_ok.append(res.object_id == r["object"])
        if not correct:
            failures.append({"id": r.get("id"), "utterance": r["utterance"], "expected": r["object"],
                             "got": res.object_id, "confidence": round(res.confidence, 3), "clarify": res.clarify})
    everything = [c for v in by_level.values() for c in v]
    return {
        "n": len(rows),
        "accuracy": {**{lvl: float(np.mean(by_level[lvl])) for lvl in LEVELS if by_level[lvl]},
                     "all": float(np.mean(everything)) if everything else float("nan")},
        "accuracy_by_split": {s: float(np.mean(v)) for s, v in sorted(by_split.items())},
        "hand_accuracy": float(np.mean(hand_ok)) if hand_ok else float("nan"),
        "clarification_rate": float(np.mean(clarified)) if clarified else float("nan"),
        "time_per_utterance_s": float(np.mean(latency)) if latency else float("nan"),
        "max_time_per_utterance_s": float(np.max(latency)) if latency else float("nan"),
        "object_ece": expected_calibration_error(np.asarray(conf), np.asarray(obj_ok, dtype=float)),
        "failures": failures,
    }


def _score_on_table(backend, rows: list[dict]) -> dict:
    """Requests grounded on the objects on the table (``decide``'s ``on_table``): with the
    requested object alone there, how often it is handed over (object and hand right, no
    question); with one other object there instead (each of the others in turn), how
    often that one is wrongly handed over (a question is the right answer then)."""
    from handover.objects import OBJECT_IDS

    alone, by_level, wrong = [], defaultdict(list), []
    for r in rows:
        res = backend.infer(r["utterance"], _hand(r.get("observed_hand")), on_table=frozenset({r["object"]}))
        correct = res.ok and res.object_id == r["object"] and res.hand is not None and res.hand.value == r["hand"]
        alone.append(correct)
        by_level[r["level"]].append(correct)
        for other in OBJECT_IDS:
            if other != r["object"]:
                wrong.append(backend.infer(r["utterance"], _hand(r.get("observed_hand")), on_table=frozenset({other})).ok)
    return {"handed_when_alone": float(np.mean(alone)) if alone else float("nan"),
            "handed_when_alone_by_level": {lvl: float(np.mean(by_level[lvl])) for lvl in LEVELS if by_level[lvl]},
            "wrongly_handed_when_absent": float(np.mean(wrong)) if wrong else float("nan")}


def run_intent_bench(backends: list[str], devset_path: str | Path | None = None, split: str | None = None,
                     backend_options: dict[str, dict] | None = None, verbose: bool = True,
                     on_table: bool = False) -> dict:
    """Run each backend over the dev set; print a summary when ``verbose``; return the figures.

    A backend that cannot be loaded (a missing package or model file, no server) is
    reported as skipped with the reason, not raised. ``on_table`` adds the figures of
    requests grounded on what lies on the table (``_score_on_table``; 16 tables a request,
    one inference: the embedded and SmolLM2 backends keep their recent answers).
    """
    rows = load_devset(devset_path, split)
    report = {"devset": str(devset_path or DEVSET_PATH), "split": split or "all", "n": len(rows), "backends": {}}
    for name in backends:
        started = time.perf_counter()
        try:
            backend = make_backend(name, **(backend_options or {}).get(name, {}))
        except (ImportError, FileNotFoundError, OSError, ValueError) as exc:
            report["backends"][name] = {"skipped": f"{type(exc).__name__}: {exc}"}
            if verbose:
                print(f"{name}: skipped ({exc})", flush=True)
            continue
        load_s = time.perf_counter() - started
        if verbose:
            print(f"{name}: loaded in {load_s:.1f} s, running {len(rows)} utterances ...", flush=True)
        scores = _score(backend, rows)
        if on_table:
            scores["on_table"] = _score_on_table(backend, rows)
        scores["load_s"] = load_s
        report["backends"][name] = scores
        if verbose:
            _print_scores(name, scores)
    return report


def _print_scores(name: str, s: dict) -> None:
    acc = s["accuracy"]
    levels = "  ".join(f"{lvl} {100 * acc[lvl]:5.1f}%" for lvl in LEVELS if lvl in acc)
    splits = ", ".join(f"{k} {100 * v:.1f}%" for k, v in s["accuracy_by_split"].items())
    print(f"  {name}: {levels}  | all {100 * acc['all']:.1f}% ({splits})")
    print(f"  hand {100 * s['hand_accuracy']:.1f}%  clarification rate {100 * s['clarification_rate']:.1f}%  "
          f"{1000 * s['time_per_utterance_s']:.1f} ms/utterance (max {1000 * s['max_time_per_utterance_s']:.0f} ms)  "
          f"object ECE {s['object_ece']:.3f}", flush=True)
    if "on_table" in s:
        t = s["on_table"]
        levels = "  ".join(f"{lvl} {100 * v:5.1f}%" for lvl, v in t["handed_when_alone_by_level"].items())
        print(f"  on the table: handed when alone {100 * t['handed_when_alone']:.1f}% ({levels}); wrongly handed when "
              f"another object lies there instead {100 * t['wrongly_handed_when_absent']:.1f}%", flush=True)


# ----------------------------------------------------------------------------- CLI

def _backend_options(args) -> dict[str, dict]:
    return {
        "embedded": {"model_dir": args.minilm_model} if args.minilm_model else {},
        "openai": {k: v for k, v in (("base_url", args.base_url), ("model", args.model), ("api_key", args.api_key)) if v},
        "smollm2": {"model_path": args.gguf} if args.gguf else {},
    }


def _add_backend_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--base-url", help="openai backend: the server's base URL (…/v1)")
    parser.add_argument("--model", help="openai backend: the model name")
    parser.add_argument("--api-key", help="openai backend: API key (local servers need none)")
    parser.add_argument("--gguf", help="smollm2 backend: path of the GGUF file")
    parser.add_argument("--minilm-model", help="embedded backend: MiniLM model folder")


def _error_result(message: str, backend: str) -> dict:
    return {"object": None, "hand": None, "task": "", "confidence": 0.0, "clarify": message, "error": message,
            "backend": backend}


def _print_result(out: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(out), flush=True)
        return
    heard = f"heard: {out['transcript']!r}\n" if out.get("transcript") else ""
    if out.get("error"):
        print(f"{heard}error: {out['error']}", flush=True)
    elif out["clarify"]:
        guess = f" (best guess: {out['object']}, {out['confidence']:.2f})" if out.get("object") else ""
        print(f"{heard}? {out['clarify']}{guess}", flush=True)
    else:
        print(f"{heard}{out['task']}\n  object {out['object']} (confidence {out['confidence']:.2f}, runner-up "
              f"{out.get('runner_up')} {out.get('runner_up_confidence', 0):.2f}); hand {out['hand']} from "
              f"{out.get('hand_source')}; {1000 * out.get('latency_s', 0):.0f} ms", flush=True)


def main_intent(argv: list[str] | None = None) -> int:
    """`handover intent "UTTERANCE" [--observed-hand left|right] [--backend NAME] [--json]`,
    `--audio FILE.wav`, `--mic SECONDS`, or `--batch FILE.jsonl` (lines {"utterance"|"audio", "observed_hand"})."""
    parser = argparse.ArgumentParser(prog="handover intent", description="Infer the handover task from a request.")
    parser.add_argument("utterance", nargs="?", help="the request text (no wake phrase needed)")
    parser.add_argument("--observed-hand", choices=["left", "right"], help="the perceived receiving hand")
    parser.add_argument("--backend", default="embedded", choices=BACKEND_NAMES)
    parser.add_argument("--audio", help="a 16-bit PCM WAV file starting with \"Hey robot\"")
    parser.add_argument("--mic", type=float, metavar="SECONDS", help="record this long from the microphone")
    parser.add_argument("--batch", help="a JSONL file of requests; one output line each")
    parser.add_argument("--whisper-model", help="faster-whisper model folder (default: $HANDOVER_WHISPER_MODEL or tiny.en)")
    parser.add_argument("--json", action="store_true", help="print one JSON object (one per line with --batch)")
    _add_backend_arguments(parser)
    args = parser.parse_args(argv)
    sources = [x is not None for x in (args.utterance, args.audio, args.mic, args.batch)]
    if sum(sources) != 1:
        parser.error("give exactly one of UTTERANCE, --audio, --mic, --batch")

    from handover.intent.speech import SpeechError, SpeechRecognizer, record_microphone

    try:
        backend = make_backend(args.backend, **_backend_options(args)[args.backend])
    except (ImportError, FileNotFoundError, OSError) as exc:
        _print_result(_error_result(f"cannot load the {args.backend} backend: {exc}", args.backend), args.json)
        return 2
    recognizer = None

    def answer(text: str | None, audio: str | None, observed: str | None) -> tuple[dict, bool]:
        nonlocal recognizer
        transcript = None
        try:
            if text is None:
                if recognizer is None:
                    recognizer = SpeechRecognizer(args.whisper_model)
                heard = recognizer.listen_file(audio) if audio else recognizer.listen(record_microphone(args.mic))
                transcript, text = heard.transcript, heard.request
        except (SpeechError, FileNotFoundError, ImportError) as exc:
            return _error_result(str(exc), backend.name), False
        out = backend.infer(text, _hand(observed)).as_dict()
        if transcript is not None:
            out["transcript"] = transcript
        return out, True

    if args.batch:
        all_ok = True
        for number, line in enumerate(Path(args.batch).read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                item = json.loads(line)
                out, ok = answer(item.get("utterance"), item.get("audio"), item.get("observed_hand", args.observed_hand))
            except (json.JSONDecodeError, AttributeError, ValueError) as exc:
                out, ok = _error_result(f"line {number}: {exc}", backend.name), False
            all_ok &= ok
            _print_result(out, args.json)
        return 0 if all_ok else 1
    out, ok = answer(args.utterance, args.audio, args.observed_hand)
    _print_result(out, args.json)
    return 0 if ok else 1


def main_intent_bench(argv: list[str] | None = None) -> int:
    """`handover intent-bench [--backends embedded,smollm2] [--split dev|heldout|all] [--on-table] [--json]`."""
    parser = argparse.ArgumentParser(prog="handover intent-bench", description="Intent accuracy on the dev set.")
    parser.add_argument("--backends", default="embedded", help="comma-separated: " + ",".join(BACKEND_NAMES))
    parser.add_argument("--devset", help=f"JSONL dev set (default {DEVSET_PATH.name} in handover/intent)")
    parser.add_argument("--split", choices=["dev", "heldout", "all"], default="all")
    parser.add_argument("--failures", action="store_true", help="list the utterances each backend got wrong")
    parser.add_argument("--on-table", action="store_true",
                        help="also ground each request on the objects on the table: the object alone, or another instead")
    parser.add_argument("--json", action="store_true")
    _add_backend_arguments(parser)
    args = parser.parse_args(argv)
    names = [n.strip() for n in args.backends.split(",") if n.strip()]
    unknown = [n for n in names if n not in BACKEND_NAMES]
    if unknown:
        parser.error(f"unknown backend(s) {', '.join(unknown)}; choose from {', '.join(BACKEND_NAMES)}")
    report = run_intent_bench(names, args.devset, args.split, _backend_options(args), verbose=not args.json,
                              on_table=args.on_table)
    if args.json:
        print(json.dumps(report))
    elif args.failures:
        for name, s in report["backends"].items():
            for f in s.get("failures", []):
                print(f"  {name} x {f['id']}: {f['utterance']!r} -> {f['got']} ({f['confidence']}), expected "
                      f"{f['expected']}{'; asked: ' + f['clarify'] if f['clarify'] else ''}")
    return 0 if all("skipped" not in s for s in report["backends"].values()) else 1


if __name__ == "__main__":  # python -m handover.intent.bench [intent-bench args]
    sys.exit(main_intent_bench(sys.argv[1:]))
