"""``handover perceive``: hand perception benchmark on rendered receiving hands.

For each trial: sample a receiving hand (both sides, all grasp types), render it with
Drake's VTK renderer from the station's two cameras (table, skin-coloured hand mesh,
sleeved forearm), perceive it from the images only, and compare with the truth.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
import dataclasses
from dataclasses import dataclass

import numpy as np

from handover.hand import ReceivingHand, get_hand_model, sample_receiving_hand
from handover.meshio import obj_text
from handover.perception.hand_segmentation import SKIN_RGBA, RgbdView

TABLE_SIZE_M = (1.4, 1.2, 0.05)
TABLE_CENTER_XY_M = (0.35, 0.0)
TABLE_RGBA = (0.62, 0.5, 0.38, 1.0)  # as in the station
SLEEVE_RGBA = (0.2, 0.3, 0.55, 1.0)
FOREARM_RADIUS_M = 0.032


def write_hand_obj(vertices: np.ndarray, faces: np.ndarray, path: str) -> None:
    """An OBJ of a posed hand with per-face normals (Drake's renderer needs normals)."""
    with open(path, "w") as fh:
        fh.write(obj_text(vertices, faces, ["posed hand"]))


def render_station_views(receiver_seed: int, scenario=None) -> tuple[list[RgbdView], ReceivingHand]:
    """The station's own camera images of its simulated receiver (robot, table and object
    in view), and the receiver's true hand."""
    from handover.diagrams.scenario import load_scenario, scenario_path
    from handover.diagrams.station import MakeStation, hold_station_still

    scenario = scenario or load_scenario(scenario_path("default"))
    scenario.receiver.enabled = True
    scenario.receiver.seed = receiver_seed
    station = MakeStation(scenario)
    context = station.CreateDefaultContext()
    hold_station_still(station, context, scenario)
    truth = station.GetOutputPort("sim.receiver.true_hand").Eval(context)
    views = []
    for camera in scenario.cameras:
        c = _camera_params(camera)
        color = station.GetOutputPort(f"{camera.name}.color_image").Eval(context)
        depth = station.GetOutputPort(f"{camera.name}.depth_image").Eval(context)
        views.append(RgbdView(
            color_rgba=np.array(color.data, dtype=np.uint8).reshape(c.height, c.width, 4),
            depth_m=np.array(depth.data, dtype=np.float32).reshape(c.height, c.width),
            fx=c.fx, fy=c.fy, cx=c.cx, cy=c.cy, X_WC=c.X_WC, name=c.name,
        ))
    return views, truth


@dataclass(frozen=True)
class _Cam:
    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    X_WC: np.ndarray
    near: float
    far: float


def _camera_params(camera) -> _Cam:
    from handover.diagrams.station import camera_info

    info = camera_info(camera)
    X = camera.X_WC.GetDeterministicValue().GetAsMatrix4()
    near, far = camera.depth_range_m
    return _Cam(camera.name, info.width(), info.height(), info.focal_x(), info.focal_y(), info.center_x(), info.center_y(),
                X, near, far)


def render_views(receiving_hand: ReceivingHand | None, cameras=None, *, forearm: bool = True,
                 depth_noise_m_at_1m: float = 0.0, rng: np.random.Generator | None = None) -> list[RgbdView]:
    """Colour + depth images of a receiving hand over the station's table from each camera
    (default: the station's two D435i), as RgbdViews; ``None``: the empty table.
    ``depth_noise_m_at_1m`` adds a D435i-like Gaussian depth noise whose σ grows with the
    square of the range (σ = value · z²)."""
    from pydrake.geometry import (
        Box, Capsule, ClippingRange, ColorRenderCamera, DepthRange, DepthRenderCamera, GeometryId,
        MakeRenderEngineVtk, Mesh, PerceptionProperties, RenderCameraCore, RenderEngineVtkParams, RenderLabel, Rgba,
    )
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.systems.sensors import CameraInfo, ImageDepth32F, ImageRgba8U

    from handover.diagrams.scenario import default_cameras

    cams = [_camera_params(c) for c in (cameras if cameras is not None else default_cameras())]
    engine = MakeRenderEngineVtk(RenderEngineVtkParams())

    def props(rgba, label):
        p = PerceptionProperties()
        p.AddProperty("phong", "diffuse", Rgba(*rgba))
        p.AddProperty("label", "id", RenderLabel(label))
        return p

    sx, sy, sz = TABLE_SIZE_M
    engine.RegisterVisual(GeometryId.get_new_id(), Box(sx, sy, sz), props(TABLE_RGBA, 1),
                          RigidTransform([TABLE_CENTER_XY_M[0], TABLE_CENTER_XY_M[1], -sz / 2]), False)
    with tempfile.TemporaryDirectory() as tmp:
        if receiving_hand is not None:
            obj = os.path.join(tmp, "hand.obj")
            write_hand_obj(receiving_hand.vertices_W_m, get_hand_model(receiving_hand.side).faces, obj)
            engine.RegisterVisual(GeometryId.get_new_id(), Mesh(obj), props(SKIN_RGBA, 2), RigidTransform(), False)
        if forearm and receiving_hand is not None:
            wrist = np.asarray(receiving_hand.pose.translation_m, float)
            elbow = np.asarray(receiving_hand.elbow_W_m, float)
            axis = elbow - wrist
            length = float(np.linalg.norm(axis))
            z = axis / length
            # start the sleeve a little behind the wrist crease so it does not swallow the palm
            start = wrist + z * 0.02
            seg = length - 0.02
            R = RotationMatrix.MakeFromOneVector(z, 2)
            engine.RegisterVisual(GeometryId.get_new_id(), Capsule(FOREARM_RADIUS_M, seg), props(SLEEVE_RGBA, 3),
                                  RigidTransform(R, start + z * seg / 2), False)
        views = []
        rng = np.random.default_rng(rng)
        for c in cams:
            info = CameraInfo(c.width, c.height, c.fx, c.fy, c.cx, c.cy)
            core = RenderCameraCore("vtk", info, ClippingRange(0.01, 10.0), RigidTransform())
            engine.UpdateViewpoint(RigidTransform(c.X_WC))
            color = ImageRgba8U(c.width, c.height)
            depth = ImageDepth32F(c.width, c.height)
            engine.RenderColorImage(ColorRenderCamera(core, False), color)
            engine.RenderDepthImage(DepthRenderCamera(core, DepthRange(c.near, c.far)), depth)
            d = np.array(depth.data, dtype=np.float32).reshape(c.height, c.width)
            if depth_noise_m_at_1m > 0:
                fin = np.isfinite(d) & (d > 0)
                d[fin] += (rng.standard_normal(fin.sum()) * depth_noise_m_at_1m * d[fin] ** 2).astype(np.float32)
            views.append(RgbdView(color_rgba=np.array(color.data, dtype=np.uint8).reshape(c.height, c.width, 4),
                                  depth_m=d, fx=c.fx, fy=c.fy, cx=c.cx, cy=c.cy, X_WC=c.X_WC, name=c.name))
    return views


def _angle_deg(a, b) -> float:
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _summary(values) -> dict:
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if len(v) == 0:
        return {"median": float("nan"), "p90": float("nan"), "max": float("nan"), "mean": float("nan")}
    return {"median": float(np.median(v)), "p90": float(np.percentile(v, 90)), "max": float(v.max()), "mean": float(v.mean())}


def _with_depth_noise(view: RgbdView, sigma_at_1m: float, rng: np.random.Generator) -> RgbdView:
    d = np.array(view.depth_m, dtype=np.float32)
    fin = np.isfinite(d) & (d > 0)
    d[fin] += (rng.standard_normal(fin.sum()) * sigma_at_1m * d[fin] ** 2).astype(np.float32)
    return dataclasses.replace(view, depth_m=d)


def run_perception_benchmark(trials: int, seed: int, *, depth_noise_m_at_1m: float = 0.0015, forearm: bool = True,
                             config=None, progress=None, scene: str = "station") -> dict:
    """Sample ``trials`` receiving hands (seeded), render, perceive, compare with the truth.

    Returns ``{"trials", "seed", "handedness_accuracy", "found_rate", "center_error_m",
    "direction_error_deg", "palm_normal_error_deg", "time_per_frame_s", "cpu_time_per_frame_s",
    "targets", "meets_targets", "records"}``; the error entries are {median, p90, max, mean}
    over the trials where a hand was found. Times are ``perceive_hand`` only (rendering
    excluded); cpu time is this process's, which a busy machine inflates less than wall time.

    ``scene="station"`` (default) renders the simulated station with its receiver (the
    robot, table and object in view; the receiver's true hand is the reference);
    ``scene="mesh"`` renders only the skinned hand model over the table."""
    from handover.perception.hand_perception import HandPerceptionConfig, perceive_hand

    config = config or HandPerceptionConfig()
    rng = np.random.default_rng(seed)
    records = []
    for k in range(trials):
        if scene == "station":
            views, rh = render_station_views(seed * 100_000 + k)
            if depth_noise_m_at_1m > 0:
                views = [_with_depth_noise(v, depth_noise_m_at_1m, rng) for v in views]
        else:
            rh = sample_receiving_hand(rng)
            views = render_views(rh, forearm=forearm, depth_noise_m_at_1m=depth_noise_m_at_1m, rng=rng)
        t0, c0 = time.perf_counter(), time.process_time()
        obs = perceive_hand(views, config)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        rec = {
            "trial": k,
            "side": rh.side.value,
            "grasp_type": rh.grasp_type.value,
            "found": bool(obs.found),
            "side_perceived": obs.side.value if obs.side is not None else None,
            "side_correct": bool(obs.found and obs.side == rh.side),
            "center_error_m": float("nan"),
            "direction_error_deg": float("nan"),
            "palm_normal_error_deg": float("nan"),
            # The forearm's axis as seen, and as assumed without looking (the hand's
            # direction reversed), against the truth; nan where it was not seen.
            "forearm_error_deg": float("nan"),
            "forearm_assumed_error_deg": float("nan"),
            "fit_rmse_m": float(obs.fit_rmse_m),
            "fit_quality": float(obs.fit_quality),
            "num_points": int(obs.num_points),
            "time_s": dt,
            "cpu_time_s": dc,
            "reason": obs.reason,
        }
        if obs.found:
            rec["center_error_m"] = float(np.linalg.norm(obs.frame.center_m - rh.frame.center_m))
            rec["direction_error_deg"] = _angle_deg(obs.frame.direction, rh.frame.direction)
            rec["palm_normal_error_deg"] = _angle_deg(obs.frame.palm_normal, rh.frame.palm_normal)
            rec["forearm_assumed_error_deg"] = _angle_deg(-obs.frame.direction, rh.forearm_axis_W)
            if obs.forearm_axis_W is not None:
                rec["forearm_error_deg"] = _angle_deg(obs.forearm_axis_W, rh.forearm_axis_W)
        records.append(rec)
        if progress is not None:
            progress(k + 1, trials, rec)
    targets = {"handedness_accuracy": 0.99, "center_error_m_median": 0.01, "direction_error_deg_median": 8.0,
               "palm_normal_error_deg_median": 12.0, "time_per_frame_s_median": 0.2}
    out = {
        "trials": trials,
        "seed": seed,
        "depth_noise_m_at_1m": depth_noise_m_at_1m,
        "scene": scene,
        "handedness_accuracy": float(np.mean([r["side_correct"] for r in records])) if records else float("nan"),
        "found_rate": float(np.mean([r["found"] for r in records])) if records else float("nan"),
        "center_error_m": _summary(r["center_error_m"] for r in records),
        "direction_error_deg": _summary(r["direction_error_deg"] for r in records),
        "palm_normal_error_deg": _summary(r["palm_normal_error_deg"] for r in records),
        "forearm_error_deg": _summary(r["forearm_error_deg"] for r in records),
        "forearm_assumed_error_deg": _summary(r["forearm_assumed_error_deg"] for r in records),
        "forearm_seen_rate": float(np.mean([np.isfinite(r["forearm_error_deg"]) for r in records if r["found"]]))
        if any(r["found"] for r in records) else float("nan"),
        "time_per_frame_s": _summary(r["time_s"] for r in records),
        "cpu_time_per_frame_s": _summary(r["cpu_time_s"] for r in records),
        "targets": targets,
    }
    out["meets_targets"] = {
        "handedness_accuracy": out["handedness_accuracy"] >= targets["handedness_accuracy"],
        "center_error_m_median": out["center_error_m"]["median"] <= targets["center_error_m_median"],
        "direction_error_deg_median": out["direction_error_deg"]["median"] <= targets["direction_error_deg_median"],
        "palm_normal_error_deg_median": out["palm_normal_error_deg"]["median"] <= targets["palm_normal_error_deg_median"],
        "time_per_frame_s_median": out["time_per_frame_s"]["median"] <= targets["time_per_frame_s_median"],
    }
    out["records"] = records
    return out


def _human(result: dict) -> str:
    c, d, p, t, ct = (result[k] for k in ("center_error_m", "direction_error_deg", "palm_normal_error_deg",
                                          "time_per_frame_s", "cpu_time_per_frame_s"))
    fa, fn = result["forearm_error_deg"], result["forearm_assumed_error_deg"]
    ok = result["meets_targets"]
    mark = lambda k: "ok" if ok[k] else "MISSED"  # noqa: E731
    lines = [
        f"hand perception: {result['trials']} rendered receiving hands, seed {result['seed']}, "
        f"depth noise {result['depth_noise_m_at_1m'] * 1000:.1f} mm at 1 m",
        f"  found            {result['found_rate']:.1%}",
        f"  handedness       {result['handedness_accuracy']:.1%}   (target >= 99%)  {mark('handedness_accuracy')}",
        f"  centre error     median {c['median'] * 100:.2f} cm, p90 {c['p90'] * 100:.2f} cm, max {c['max'] * 100:.2f} cm"
        f"   (target median <= 1 cm)  {mark('center_error_m_median')}",
        f"  direction error  median {d['median']:.1f} deg, p90 {d['p90']:.1f}, max {d['max']:.1f}"
        f"   (target median <= 8 deg)  {mark('direction_error_deg_median')}",
        f"  palm-normal err  median {p['median']:.1f} deg, p90 {p['p90']:.1f}, max {p['max']:.1f}"
        f"   (target median <= 12 deg)  {mark('palm_normal_error_deg_median')}",
        f"  forearm axis     median {fa['median']:.1f} deg, p90 {fa['p90']:.1f}, max {fa['max']:.1f}, seen in "
        f"{result['forearm_seen_rate']:.0%}   (assumed along the hand: median {fn['median']:.1f} deg, p90 {fn['p90']:.1f})",
        f"  time per frame   median {t['median'] * 1000:.0f} ms wall, {ct['median'] * 1000:.0f} ms cpu, p90 "
        f"{t['p90'] * 1000:.0f} ms wall   (target median <= 200 ms)  {mark('time_per_frame_s_median')}",
    ]
    wrong = [r for r in result["records"] if not r["side_correct"]]
    for r in wrong[:10]:
        lines.append(f"  trial {r['trial']}: {r['side']} {r['grasp_type']} perceived as {r['side_perceived']} ({r['reason']})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``handover perceive --trials N --seed S [--json] [--noise-mm σ] [--no-forearm]``."""
    ap = argparse.ArgumentParser(prog="handover perceive", description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    ap.add_argument("--noise-mm", type=float, default=1.5, help="depth noise sigma at 1 m (mm), grows with range squared")
    ap.add_argument("--no-forearm", action="store_true", help="render the hand without the sleeved forearm (mesh scene)")
    ap.add_argument("--scene", choices=["station", "mesh"], default="station",
                    help="station: the simulated station's receiver (default); mesh: the skinned hand alone")
    args = ap.parse_args(argv)
    if args.trials < 1:
        ap.error("--trials must be at least 1")

    def progress(k, n, rec):
        if not args.json:
            print(f"\r  {k}/{n}", end="", file=sys.stderr, flush=True)

    result = run_perception_benchmark(args.trials, args.seed, depth_noise_m_at_1m=args.noise_mm / 1000.0,
                                      forearm=not args.no_forearm, progress=progress, scene=args.scene)
    if args.json:
        print(json.dumps(result, default=float))
    else:
        print(file=sys.stderr)
        print(_human(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
