"""`handover imagine` (one object's imagined hands with their quality) and
`handover imagine-bench` (the issue's figures over objects: the shipped model on all 16,
the 12-object model on the 4 it never saw, and the receiving-pose prior beside both)."""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from handover.imagery.quality import diversity_m, hand_quality, summarise
from handover.objects import OBJECT_IDS, load_object
from handover.types import Hand, ReceivingGraspType

CLOUD_POINTS = 1024


def _check_object(object_id: str) -> None:
    if object_id not in OBJECT_IDS:
        raise ValueError(f"unknown object {object_id!r}; valid: {', '.join(OBJECT_IDS)}")


def imagine_report(imaginer, object_id: str, hand: str, samples: int, seed: int, grasp_type=None, text: str | None = None,
                   cloud_seed: int | None = None) -> dict:
    """One imagination with its quality figures, as a JSON-ready dict."""
    from handover.intent.text import render_task

    _check_object(object_id)
    obj = load_object(object_id)
    task = text if text is not None else render_task(object_id, Hand(hand))
    cloud = obj.sample_point_cloud(CLOUD_POINTS, seed if cloud_seed is None else cloud_seed)
    result = imaginer.imagine(task, cloud, samples=samples, seed=seed, perceived_side=None, grasp_type=grasp_type)
    qualities = [hand_quality(obj, h.pose_O, h.vertices_O_m) for h in result.hands]
    return {
        "object": object_id,
        "task": task,
        "side": result.side.value,
        "side_source": result.side_source,
        "side_as_asked": all(h.side == Hand(hand) for h in result.hands) if text is None else None,
        "grasp_type": result.grasp_type.value if result.grasp_type else None,
        "source": result.hands[0].source if result.hands else None,
        "timings_s": {k: round(v, 4) for k, v in result.timings_s.items()},
        "quality": summarise(qualities),
        "diversity_keypoints_m": diversity_m([h.keypoints_O_m for h in result.hands]),
        "samples": [
            {
                "theta_rad": np.round(h.pose_O.theta_rad, 5).tolist(),
                "translation_m": np.round(h.pose_O.translation_m, 5).tolist(),
                "keypoints_O_m": np.round(h.keypoints_O_m, 5).tolist(),
                "frame": {"c_m": np.round(h.frame_O.center_m, 5).tolist(), "d": np.round(h.frame_O.direction, 5).tolist(),
                          "p": np.round(h.frame_O.palm_normal, 5).tolist()},
                "quality": q.as_dict(),
            }
            for h, q in zip(result.hands, qualities)
        ],
        "_qualities": qualities,
    }


def main_imagine(argv=None) -> int:
    p = argparse.ArgumentParser(prog="handover imagine", description="imagine the receiving hand around an object")
    p.add_argument("--object", required=True, help="object id (see models/objects)")
    p.add_argument("--hand", choices=["left", "right"], required=True)
    p.add_argument("--samples", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--grasp-type", choices=[g.value for g in ReceivingGraspType], help="receiving type (default: cycle through all three)")
    p.add_argument("--source", choices=["diffusion", "prior"], default="diffusion")
    p.add_argument("--checkpoint", help="imagery checkpoint (default models/imagery/imagery.pt)")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    try:
        _check_object(a.object)
        if a.samples < 1:
            raise ValueError(f"--samples must be at least 1, got {a.samples}")
        t0 = time.perf_counter()
        from handover.imagery.imagine import make_imaginer

        imaginer = make_imaginer(a.source, a.checkpoint)
        load_s = time.perf_counter() - t0
        # The first call pays for MiniLM and the first pass through the networks; the
        # figure that matters is the steady state, so warm up once on another seed.
        t0 = time.perf_counter()
        imagine_report(imaginer, a.object, a.hand, 1, a.seed + 1, a.grasp_type)
        warmup_s = time.perf_counter() - t0
        rep = imagine_report(imaginer, a.object, a.hand, a.samples, a.seed, a.grasp_type)
    except (ValueError, FileNotFoundError) as e:
        print(json.dumps({"error": str(e)}) if a.json else f"handover imagine: error: {e}", file=sys.stdout if a.json else sys.stderr)
        return 2
    rep.pop("_qualities")
    rep["timings_s"]["load"] = round(load_s, 3)
    rep["timings_s"]["first_call"] = round(warmup_s, 3)
    if a.json:
        print(json.dumps(rep))
        return 0
    q = rep["quality"]
    print(f"{rep['task']}  ({rep['source']}, {a.samples} samples, {rep['side']} hand from the {rep['side_source']})")
    print(f"  penetration <= 5 mm: {q['penetration_le_5mm_share'] * 100:.0f}% of samples (median {q['max_penetration_mm_median']:.1f} mm)")
    print(f"  contact on the usage region: {q['usage_contact_share'] * 100:.0f}%;  joint-limit violations: {q['joint_limit_violations']}")
    print(f"  diversity: {rep['diversity_keypoints_m'] * 100:.1f} cm mean keypoint distance between samples")
    print(f"  time: {rep['timings_s']['per_sample']:.3f} s per sample (load {load_s:.1f} s, first call {warmup_s:.1f} s)")
    return 0


def bench_rows(imaginer, object_ids, samples: int, seeds, hands=("left", "right")) -> dict:
    qualities, per_sample, side_ok, diversity = [], [], [], []
    for object_id in object_ids:
        for hand in hands:
            for seed in seeds:
                rep = imagine_report(imaginer, object_id, hand, samples, seed)
                qualities += rep["_qualities"]
                per_sample.append(rep["timings_s"]["per_sample"])
                side_ok.append(rep["side_as_asked"])
                diversity.append(rep["diversity_keypoints_m"])
    out = summarise(qualities)
    out["side_as_asked_share"] = float(np.mean(side_ok))
    out["seconds_per_sample_median"] = float(np.median(per_sample))
    out["diversity_keypoints_cm"] = float(np.mean(diversity) * 100)
    return out


def main_imagine_bench(argv=None) -> int:
    from handover.imagery.train import HOLDOUT_OBJECTS, default_checkpoint

    p = argparse.ArgumentParser(prog="handover imagine-bench", description="imagery quality: diffusion vs prior, seen vs held-out objects")
    p.add_argument("--samples", type=int, default=8)
    p.add_argument("--seeds", type=int, default=2, help="seeds per object and hand")
    p.add_argument("--json", help="also write the figures to this JSON file")
    a = p.parse_args(argv)
    from handover.imagery.imagine import HandImaginer
    from handover.imagery.prior import PriorImaginer

    seeds = list(range(a.seeds))
    full = HandImaginer.load()
    imagine_report(full, "cup", "left", 1, 99)  # warm up: MiniLM and the first network pass
    seen = [o for o in OBJECT_IDS]
    results = {"config": {"samples": a.samples, "seeds": seeds}}
    results["diffusion_all16"] = bench_rows(full, seen, a.samples, seeds)
    results["prior_all16"] = bench_rows(PriorImaginer(), seen, 1, seeds)
    held_path = default_checkpoint(holdout=True)
    if held_path.is_file():
        held = HandImaginer.load(held_path)
        results["heldout_objects"] = list(HOLDOUT_OBJECTS)
        results["diffusion_train12_on_heldout4"] = bench_rows(held, HOLDOUT_OBJECTS, a.samples, seeds)
        results["diffusion_train12_on_train12"] = bench_rows(held, [o for o in OBJECT_IDS if o not in HOLDOUT_OBJECTS], a.samples, seeds)
        results["prior_on_heldout4"] = bench_rows(PriorImaginer(), HOLDOUT_OBJECTS, 1, seeds)
    keys = ("penetration_le_5mm_share", "usage_contact_share", "joint_limit_violations", "side_as_asked_share",
            "seconds_per_sample_median", "diversity_keypoints_cm", "samples_with_contact_share")
    print(f"{'':34s}" + "".join(f"{k[:16]:>18s}" for k in keys))
    for name, row in results.items():
        if isinstance(row, dict) and "penetration_le_5mm_share" in row:
            print(f"{name:34s}" + "".join(f"{row.get(k, float('nan')):18.3f}" for k in keys))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1)
    return 0
