"""The `handover` command. Each subcommand prints a human summary, or one JSON object with --json."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _scenario_from_args(args):
    from handover.diagrams.scenario import load_scenario, scenario_path

    path = Path(args.scenario) if args.scenario and Path(args.scenario).suffix else scenario_path(args.scenario or "default")
    scenario = load_scenario(path)
    if getattr(args, "object", None) and args.object != "all":
        scenario.object.id = args.object
    if getattr(args, "mounting", None) and args.mounting != "both":
        scenario.gripper_mounting = args.mounting
    if getattr(args, "seed", None) is not None:
        scenario.seed = args.seed
    return scenario.validate()


def _cmd_pick(args) -> int:
    from handover.diagrams.pick_demo import run_pick
    from handover.objects import OBJECT_IDS

    scenario = _scenario_from_args(args)
    object_ids = list(OBJECT_IDS) if args.object == "all" else [scenario.object.id]
    mountings = ["inward", "outward"] if args.mounting == "both" else [scenario.gripper_mounting]
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    if args.record:
        if len(object_ids) * len(mountings) > 1:
            raise ValueError("--record writes one pick; name one --object and one --mounting")
        Path(args.record).parent.mkdir(parents=True, exist_ok=True)
    reports = []
    for mounting in mountings:
        for object_id in object_ids:
            scenario.object.id = object_id
            scenario.gripper_mounting = mounting
            if len(object_ids) * len(mountings) > 1:
                scenario.cameras = []  # the cameras play no part in a scripted pick
            if not args.json:
                print(f"picking the {object_id} with the {mounting} 2FG7 mounting ...", flush=True)
            report = run_pick(scenario, meshcat=meshcat, record_html=args.record, avoid_usage_region=args.avoid_usage_region)
            reports.append(report)
            if not args.json:
                _print_pick(report)
    if args.json:
        print(json.dumps(reports[0].as_dict() if len(reports) == 1 else {"picks": [r.as_dict() for r in reports], **_pick_summary(reports)}))
    elif len(reports) > 1:
        summary = _pick_summary(reports)
        print(f"\n{summary['held']} of {summary['with_fitting_grasp']} picks with a fitting grasp held the object "
              f"(slip < 1 cm over a 20 cm lift); max slip {summary['max_slip_m'] * 1000:.1f} mm")
        for mounting, ids in summary["no_fitting_grasp"].items():
            print(f"no fitting grasp with the {mounting} mounting: {', '.join(ids) or 'none'}")
    fitting = [r for r in reports if not r.no_fitting_grasp]
    return 0 if all(r.success for r in fitting) else 1


def _print_pick(report) -> None:
    import numpy as np

    if report.success:
        print(
            f"  picked the {report.object_id}: grasp width {report.grasp_width_m * 1000:.1f} mm, "
            f"lifted {report.lifted_m * 100:.1f} cm, slip {report.slip_m * 1000:.1f} mm, "
            f"twist {np.degrees(report.twist_rad):.1f} deg, "
            f"joint tracking within {report.max_tracking_error_rad * 1000:.2f} mrad"
        )
    else:
        print(f"  pick failed: {report.reason}")
    if report.sim_time_s == report.sim_time_s:  # not NaN: it was simulated
        print(f"  planning {report.planning_s:.2f} s, {report.sim_time_s:.1f} s simulated in {report.wall_time_s:.1f} s wall")
    if report.record_html:
        print(f"  Meshcat recording: {report.record_html}")


def _pick_summary(reports) -> dict:
    fitting = [r for r in reports if not r.no_fitting_grasp]
    no_fit: dict[str, list[str]] = {}
    for r in reports:
        no_fit.setdefault(r.mounting, [])
        if r.no_fitting_grasp:
            no_fit[r.mounting].append(r.object_id)
    return {
        "with_fitting_grasp": len(fitting),
        "held": sum(r.success for r in fitting),
        "max_slip_m": max((r.slip_m for r in fitting if r.slip_m == r.slip_m), default=float("nan")),
        "no_fitting_grasp": no_fit,
    }


def _grasp_report(object_id: str, hand: str, args, imaginer=None) -> dict:
    """One object and hand: candidates, selection, matching and IK checks, with timings."""
    import time

    import numpy as np

    from handover.diagrams.scenario import load_scenario, scenario_path
    from handover.diagrams.station import object_pose_on_table
    from handover.hand import sample_receiving_hand
    from handover.imagery.prior import prior_imagined_hand
    from handover.objects import load_object
    from handover.planning.handover_grasp import select_over_imagined_hands

    obj = load_object(object_id)  # an unknown id fails here, listing the valid ones
    # The handover's work cell (the benchmark's): the object beside the robot, the
    # finger mounting "auto" unless given.
    scenario = load_scenario(scenario_path("handover"))
    scenario.object.id = object_id
    scenario.gripper_mounting = args.mounting or scenario.gripper_mounting
    scenario.validate()
    t0 = time.perf_counter()
    mounting = scenario.mounting.value  # "auto" resolved for this object (its candidates, both mountings)
    t_mounting = time.perf_counter() - t0
    # The real receiving hand: one the simulated receiver would hold out, from the seed.
    real = sample_receiving_hand(np.random.default_rng(args.seed), side=hand, beta=np.zeros(10))
    forearm = (real.pose.translation_m + real.forearm_axis_W * 0.04, real.elbow_W_m)
    t0 = time.perf_counter()
    if imaginer is None:
        hands = [prior_imagined_hand(obj, hand, real.grasp_type)]
    else:
        from handover.intent.text import render_task
        from handover.types import Hand

        imagination = imaginer.imagine(render_task(obj.id, Hand(hand)), obj.sample_point_cloud(1024, args.seed),
                                       samples=8, oversample=1.0, seed=args.seed, grasp_type=real.grasp_type)
        hands = list(imagination.hands)
    t_imagine = time.perf_counter() - t0
    # The imagined hands best first (all 8 generated, as the diagram's imagery stage keeps
    # them): the first for which a grasp is feasible is kept, the next ones' grasps as its
    # fallbacks.
    X_WO_table = object_pose_on_table(scenario).GetAsMatrix4()
    # The reach checks keep off the hand as seen and as it opens to make way, as the
    # diagram's selection does (observed_hand_obstacles(making_way=True)).
    from handover.planning.handover_grasp import hand_surface_W

    result, imagined = select_over_imagined_hands(
        obj, hands, real.frame, mounting, X_WO_table, real_hand_vertices_W=hand_surface_W(real.pose, making_way=True),
        forearm_W=forearm, seed=args.seed,
        real_hand_pose=real.pose)
    sel = result.selection
    out = {
        "object": obj.id,
        "hand": hand,
        "mounting": mounting,
        "imagined_hand": imagined.source,
        "num_candidates": result.num_candidates,
        "num_pickable_from_table": result.num_pickable,
        "feasible": sel.feasible,
        "reason": sel.reason,
        "rejected": sel.rejected,
        # grasp_stage_s: candidates (with the mounting's choice), selection and matching.
        "timings_s": {"imagine_s": t_imagine, "mounting_s": t_mounting, **result.timings_s,
                      "grasp_stage_s": t_mounting + result.timings_s["total_s"]},
    }
    if sel.feasible:
        out.update(
            grasp={"X_OG": sel.grasp.X_OG.tolist(), "width_m": sel.grasp.width_m, "quality": sel.grasp.quality},
            objective={
                "cos_approach_hand": sel.terms.cos_approach_hand,
                "centre_distance_m": sel.terms.centre_distance_m,
                "objective": sel.terms.objective,
            },
            clearance_to_hand_m=sel.terms.clearance_to_hand_m,
            X_WG_handover=result.placement.X_WG.tolist(),
            q_handover_rad=sel.q_handover_rad.tolist(),
            q_pick_rad=sel.q_pick_rad.tolist(),
        )
    return out


def _print_grasp_report(out: dict) -> None:
    import numpy as np

    print(f"{out['object']}, {out['hand']} hand, {out['mounting']} mounting: {out['num_candidates']} candidates, "
          f"{out['num_pickable_from_table']} also pickable from the table")
    if out["feasible"]:
        terms = out["objective"]
        angle = float(np.degrees(np.arccos(np.clip(terms["cos_approach_hand"], -1, 1))))
        print(f"  selected: width {out['grasp']['width_m'] * 1000:.1f} mm, approach {angle:.0f} deg from the hand's direction, "
              f"{terms['centre_distance_m'] * 100:.1f} cm from the hand centre, clearance {out['clearance_to_hand_m'] * 100:.1f} cm")
    else:
        print(f"  {out['reason']}")
    print("  timings: " + ", ".join(f"{k[:-2]} {v * 1000:.0f} ms" for k, v in out["timings_s"].items() if k.endswith("_s"))
          + f" ({out['timings_s'].get('hands_tried', 1):.0f} imagined hands tried)")


def _cmd_grasps(args) -> int:
    import time

    import numpy as np

    from handover.objects import OBJECT_IDS
    from handover.planning.handover_grasp import clear_grasp_caches, prepare_grasp_stage

    if args.repeat < 1:  # before any model is loaded
        raise SystemExit(f"--repeat must be at least 1, got {args.repeat}")
    object_ids = list(OBJECT_IDS) if args.object == "all" else args.object.split(",")
    hands = ["left", "right"] if args.hand == "both" else [args.hand]
    imaginer = None
    if args.imagery == "diffusion":
        from handover.imagery.imagine import make_imaginer

        imaginer = make_imaginer("diffusion")
    t0 = time.perf_counter()
    prepare_grasp_stage(None if args.mounting in (None, "auto") else args.mounting)  # once per process, as a stage's construction does
    setup_s = time.perf_counter() - t0
    reports = []
    for object_id in object_ids:
        # Each repeat starts the object afresh (no candidates kept from the last); the
        # fastest is kept, as timeit does: the answers are the same, the spread is the
        # machine's.
        best: dict[str, dict] = {}
        for _ in range(args.repeat):
            clear_grasp_caches()
            for hand in hands:
                report = _grasp_report(object_id, hand, args, imaginer)
                if hand not in best or report["timings_s"]["grasp_stage_s"] < best[hand]["timings_s"]["grasp_stage_s"]:
                    best[hand] = report
        for hand in hands:
            reports.append(best[hand])
            if not args.json:
                _print_grasp_report(reports[-1])
    if len(reports) == 1:
        if args.json:
            print(json.dumps(reports[0]))
        return 0 if reports[0]["feasible"] else 1
    # Candidates, selection and matching per object and hand (imagination apart).
    stage_s = np.array([r["timings_s"]["grasp_stage_s"] for r in reports])
    summary = {
        "feasible": sum(r["feasible"] for r in reports),
        "cases": len(reports),
        "grasp_stage_s": {"median": float(np.median(stage_s)), "p90": float(np.percentile(stage_s, 90)), "max": float(stage_s.max())},
        "setup_s": setup_s,  # once per process: the compiled checks loaded, the reach models built
        "repeat": args.repeat,  # each case's time is the fastest of this many
        "mounting_s_median": float(np.median([r["timings_s"]["mounting_s"] for r in reports])),
        "candidates_s_median": float(np.median([r["timings_s"]["candidates_s"] for r in reports])),
        "selection_s_median": float(np.median([r["timings_s"]["selection_s"] for r in reports])),
        "mounting": {r["object"]: r["mounting"] for r in reports},
        "infeasible": [f"{r['object']}/{r['hand']}: {r['reason']}" for r in reports if not r["feasible"]],
    }
    if args.json:
        print(json.dumps({"results": reports, "summary": summary}))
    else:
        g = summary["grasp_stage_s"]
        print(f"{summary['feasible']} of {summary['cases']} feasible; candidates + selection + matching: median "
              f"{g['median'] * 1000:.0f} ms, 90th percentile {g['p90'] * 1000:.0f} ms, max {g['max'] * 1000:.0f} ms")
    return 0


def _cmd_gallery(args) -> int:
    from handover.bench.gallery import write_gallery
    from handover.objects import OBJECT_IDS

    ids = list(OBJECT_IDS) if args.objects == "all" else args.objects.split(",")
    paths = write_gallery(Path(args.out), ids, progress=None if args.json else print)
    if args.json:
        print(json.dumps({"images": [str(p) for p in paths]}))
    else:
        print(f"gallery: {paths[-1]}")
    return 0


def _cmd_perceive(args) -> int:
    from handover.bench.perceive import main as perceive_main

    argv = ["--trials", str(args.trials), "--seed", str(args.seed), "--scene", args.scene] + (["--json"] if args.json else [])
    return perceive_main(argv)


# Subcommands whose parsers live with their stage; the rest of the command line is theirs.
_DELEGATED = {
    "intent": ("handover.intent.bench", "main_intent", "infer the task from an utterance, audio or a batch"),
    "intent-bench": ("handover.intent.bench", "main_intent_bench", "intent accuracy per level and backend"),
    "run": ("handover.bench.run", "main_run", "one handover in simulation, with progress and a summary"),
    "bench": ("handover.bench.handover_bench", "main_bench", "seeded handover episodes in simulation (Table I)"),
    "imagine": ("handover.bench.imagine", "main_imagine", "imagine the receiving hand around an object (diffusion or prior)"),
    "imagine-bench": ("handover.bench.imagine", "main_imagine_bench", "imagery quality: diffusion vs prior, seen vs held-out objects"),
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in _DELEGATED:
        import importlib

        module, function, _ = _DELEGATED[argv[0]]
        return getattr(importlib.import_module(module), function)(argv[1:])
    parser = argparse.ArgumentParser(prog="handover", description="Robot-to-human handovers on Drake.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (_, _, help_text) in _DELEGATED.items():
        sub.add_parser(name, help=help_text + f" (handover {name} --help)")

    pick = sub.add_parser("pick", help="simulate the UR5e picking an object from the table and lifting it")
    pick.add_argument("--object", help="object id (see models/objects), or all")
    pick.add_argument("--mounting", choices=["inward", "outward", "both"], help="2FG7 finger mounting")
    pick.add_argument("--scenario", help="scenario name in models/scenarios or a YAML path (default: default)")
    pick.add_argument("--seed", type=int)
    pick.add_argument("--meshcat", action="store_true", help="serve a live Meshcat viewer")
    pick.add_argument("--record", help="write a Meshcat recording to this HTML file")
    pick.add_argument("--avoid-usage-region", action="store_true", help="never grasp the human-usage region")
    pick.add_argument("--json", action="store_true", help="print one JSON object")
    pick.set_defaults(func=_cmd_pick)

    grasps = sub.add_parser("grasps", help="candidate 2FG7 grasps, selection against the imagined hand, matching")
    grasps.add_argument("--object", required=True, help="object id (see models/objects), ID,ID or all")
    grasps.add_argument("--hand", choices=["left", "right", "both"], required=True)
    grasps.add_argument("--mounting", choices=["inward", "outward", "auto"],
                        help="2FG7 finger mounting (auto: the one with the most grasps that pick the object)")
    grasps.add_argument("--seed", type=int, default=0, help="seed of the receiving hand's pose")
    grasps.add_argument("--imagery", choices=["diffusion", "prior"], default="diffusion", help="the imagined hand's source")
    grasps.add_argument("--repeat", type=int, default=1,
                        help="time each object this many times afresh and keep the fastest (the machine's noise aside)")
    grasps.add_argument("--json", action="store_true")
    grasps.set_defaults(func=_cmd_grasps)

    gallery = sub.add_parser("gallery", help="render each object with its imagined hands and selected grasp (Fig. 9)")
    gallery.add_argument("--objects", default="all", help="all, or ids separated by commas")
    gallery.add_argument("--out", default="out/gallery", help="folder for the PNG images")
    gallery.add_argument("--json", action="store_true")
    gallery.set_defaults(func=_cmd_gallery)

    perceive = sub.add_parser("perceive", help="hand perception on simulated receivers, measured against the true hand")
    perceive.add_argument("--trials", type=int, default=100)
    perceive.add_argument("--seed", type=int, default=0)
    perceive.add_argument("--scene", choices=["station", "mesh"], default="station")
    perceive.add_argument("--json", action="store_true")
    perceive.set_defaults(func=_cmd_perceive)

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as e:
        # Bad input: say what was wrong and what is valid, without a traceback.
        if getattr(args, "json", False):
            print(json.dumps({"error": str(e)}))
        else:
            print(f"handover: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
