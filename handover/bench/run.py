"""`handover run`: one handover in simulation, with its progress and a summary."""

from __future__ import annotations

import argparse
import json
import sys

from handover.objects import OBJECT_IDS
from handover.types import Utterance


def main_run(argv=None) -> int:
    p = argparse.ArgumentParser(prog="handover run", description="one robot-to-human handover in simulation")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--object", help="the object to hand over (a request is drawn from the intent development set)")
    src.add_argument("--say", help='the request, e.g. "I need to cut this ribbon"')
    src.add_argument("--audio", help='a WAV file with "Hey robot, ..."')
    p.add_argument("--hand", choices=["left", "right"], default="right", help="the hand the simulated person holds out")
    p.add_argument("--seed", type=int, default=0, help="the receiver's pose and every other sampler")
    p.add_argument("--imagery", choices=["diffusion", "prior"], default="diffusion")
    p.add_argument("--meshcat", action="store_true", help="serve a live Meshcat viewer")
    p.add_argument("--record", help="write a Meshcat recording of the episode to this HTML file")
    p.add_argument("--json", action="store_true", help="print the episode record as one JSON object")
    a = p.parse_args(argv)
    from handover.bench.handover_bench import run_episode
    from handover.imagery.imagine import make_imaginer
    from handover.intent.backend import make_backend

    backend = make_backend("embedded")
    utterance, object_id = None, a.object
    if object_id is not None and object_id not in OBJECT_IDS:
        print(f"handover run: error: unknown object {object_id!r}; valid: {', '.join(OBJECT_IDS)}", file=sys.stderr)
        return 2
    if a.say or a.audio:
        # The table holds the object the person asks for: understand the request first.
        if a.audio:
            from handover.intent.speech import SpeechError, SpeechRecognizer

            try:
                heard = SpeechRecognizer().listen_file(a.audio)
            except SpeechError as e:
                print(f"handover run: error: {e}", file=sys.stderr)
                return 2
            # Heard once here (the table needs the object); the diagram gets the words.
            text = heard.request
            utterance = Utterance(seq=1, text=text)
        else:
            text, utterance = a.say, Utterance(seq=1, text=a.say)
        guess = backend.infer(text, None)
        if guess.object_id is None:
            print(f"handover run: the request {text!r} names no object the robot has: {guess.clarify or guess.not_in_catalogue}", file=sys.stderr)
            return 2
        object_id = guess.object_id
    meshcat = None
    if a.meshcat:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()

    def progress(status, t):
        if not a.json:
            print(f"  {t:6.2f} s  {status.stage.value}" + (f"  ({status.reason})" if status.reason else ""), flush=True)

    if not a.json:
        print(f"handing over the {object_id} to the {a.hand} hand (seed {a.seed}) ...", flush=True)
    rec = run_episode(object_id, a.hand, a.seed, imaginer=make_imaginer(a.imagery), intent_backend=backend,
                      record_html=a.record, utterance=utterance, progress=progress, meshcat=meshcat)
    if a.json:
        print(json.dumps(rec.as_dict(), default=str))
        return 0 if rec.success else 1
    t = rec.times_s
    print(f"request: {rec.utterance!r} -> {rec.task or '(no task)'}")
    print(("SUCCESS" if rec.success else f"FAILED ({rec.failure}): {rec.reason}"))
    if t:
        print(f"perception {t.get('perception', 0):.2f} s, imagination {t.get('imagination', 0):.2f} s, selection {t.get('selection', 0):.2f} s, planning {t.get('planning', 0):.2f} s "
              f"(and {t.get('planning_at_the_close', 0):.2f} s as the gripper closed), computation {t.get('computation', 0):.2f} s, "
              f"execution {t.get('execution', float('nan')):.2f} s (simulated), total {t.get('total', float('nan')):.2f} s")
    if a.record:
        print(f"recording: {a.record}")
    return 0 if rec.success else 1
