"""The data engine: receiving-hand configurations synthesised by optimisation, the training
set of the diffusion model (it stands in for H2O/GRAB/ARCTIC, which cannot be had here).

For every object, side and receiving type a batch of hands starts from varied placements
on the human-usage region and is optimised (Adam, torch) against
* contact: each of the type's contact patches (palm centre, the pulp of each phalanx; for a
  pinch the thumb, index and middle pads) is pulled onto the usage region's surface;
* penetration: no hand vertex inside the object (the object's analytic signed distance
  on a voxel grid);
* the rest of the object: hand vertices kept a few millimetres off the non-usage parts;
* a natural-pose prior: finger angles near the receiving type's preset;
* joint limits by construction: finger angles are squashed into the anatomical ranges.
Samples that miss the targets afterwards (penetration > 5 mm, no contact, < 80 % of it on
the usage region) are dropped, and the yield is reported.

    python -m handover.imagery.data_engine [--seed 0] [--per-case 48] [--out models/imagery/hands.npz]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from handover.hand import finger_preset, get_hand_model, palm_centre_from_keypoints
from handover.hand import rotations as rot
from handover.imagery.geometry import (
    SdfGrid,
    anatomical_angles_np,
    bounded_angles,
    contact_surfaces,
    pose_from_parts,
    unbounded_from_angles,
)
from handover.imagery.prior import usage_region_geometry
from handover.imagery.quality import PENETRATION_TARGET_M, hand_quality
from handover.objects import OBJECT_IDS, load_object
from handover.paths import models_dir
from handover.types import Hand, HandPose, ReceivingGraspType

DATASET_VERSION = 1
GRASP_TYPES: tuple[ReceivingGraspType, ...] = tuple(ReceivingGraspType)
SIDES: tuple[Hand, ...] = (Hand.RIGHT, Hand.LEFT)
_INDEX_TIP, _THUMB_TIP = 17, 16


def default_dataset_path() -> Path:
    return models_dir() / "imagery" / "hands.npz"


@dataclass(frozen=True)
class EngineConfig:
    seed: int = 0
    per_case: int = 48  # hands optimised per (object, side, type)
    iterations: int = 160
    lr_rotation: float = 0.03
    lr_translation_m: float = 0.003
    lr_fingers: float = 0.08
    w_penetration: float = 4.0
    w_contact: float = 1.0
    w_off_usage: float = 1.0
    w_pose_prior: float = 0.3
    off_usage_margin_mm: float = 6.0
    min_usage_share: float = 0.8


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _random_rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    a = _unit(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _rest_geometry(side: Hand, grasp_type: ReceivingGraspType):
    """Preset hand in its rest frame: keypoints, palm normal, across-knuckles axis, and the
    point that should sit where the object is held."""
    model = get_hand_model(side)
    theta = finger_preset(grasp_type, side)
    with torch.no_grad():
        kp = model.forward(torch.tensor(theta, dtype=torch.float64)[None]).keypoints[0].numpy()
    palm_centre = palm_centre_from_keypoints(kp)
    palm_normal = np.array([0.0, 0.0, 1.0])  # rest convention: the palm faces +z
    across = _unit(kp[7] - kp[1])  # index MCP → pinky MCP
    fingers = _unit(kp[4] - kp[0])
    if grasp_type == ReceivingGraspType.PRECISION:
        anchor = 0.5 * (kp[_THUMB_TIP] + kp[_INDEX_TIP])
    elif grasp_type == ReceivingGraspType.POWER:
        anchor = palm_centre + fingers * 0.015 + palm_normal * 0.03
    else:
        anchor = palm_centre + palm_normal * 0.012
    return theta, palm_normal, across, anchor


def initial_placements(object_model, side: Hand, grasp_type: ReceivingGraspType, n: int, rng: np.random.Generator):
    """(n, 3, 3) root rotations and (n, 3) translations of varied starting hands."""
    theta, palm_normal, across, anchor = _rest_geometry(side, grasp_type)
    centroid, axis, half_thickness, _ = usage_region_geometry(object_model)
    cloud = object_model.sample_point_cloud(2048, int(rng.integers(1 << 30)))
    usage_pts, usage_nrm = cloud.points_O_m[cloud.usage_mask], cloud.normals_O[cloud.usage_mask]
    along = (usage_pts - centroid) @ axis
    rotations, translations = np.zeros((n, 3, 3)), np.zeros((n, 3))
    for i in range(n):
        if grasp_type == ReceivingGraspType.POWER:
            # Knuckles along the usage region's long axis (either way round), palm facing
            # the axis from a random direction around it.
            roll = rng.uniform(0, 2 * math.pi)
            ref = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
            facing = _unit(np.cross(axis, ref))
            facing = _random_rotation_about(axis, roll) @ facing  # palm normal direction
            across_obj = axis if rng.random() < 0.5 else -axis
            A_local = np.column_stack([across, palm_normal, np.cross(across, palm_normal)])
            A_obj = np.column_stack([across_obj, facing, np.cross(across_obj, facing)])
            shift = rng.uniform(np.percentile(along, 25), np.percentile(along, 75))
            target = centroid + axis * shift - facing * (half_thickness + 0.012)
            target = target + facing * 0.03  # the anchor sits 3 cm in front of the palm
        else:
            k = int(rng.integers(len(usage_pts)))
            normal = usage_nrm[k]
            facing = -normal  # the palm (or pinch) faces the surface
            spin = rng.uniform(0, 2 * math.pi)
            t_dir = _unit(np.cross(normal, rng.standard_normal(3)))
            t_dir = _random_rotation_about(normal, spin) @ t_dir
            A_local = np.column_stack([across, palm_normal, np.cross(across, palm_normal)])
            A_obj = np.column_stack([t_dir, facing, np.cross(t_dir, facing)])
            target = usage_pts[k] + normal * (0.004 if grasp_type == ReceivingGraspType.OPEN_PALM else 0.0)
        R = A_obj @ np.linalg.inv(A_local)
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
        rotations[i] = R
        translations[i] = target - R @ anchor
    return theta, rotations, translations


def _contact_groups(grasp_type: ReceivingGraspType) -> list[np.ndarray]:
    s = contact_surfaces()
    if grasp_type == ReceivingGraspType.OPEN_PALM:
        return [s.palm]
    if grasp_type == ReceivingGraspType.PRECISION:
        return [s.tips["thumb"], s.tips["index"], s.tips["middle"]]
    return [s.palm] + [s.tips[d] for d in ("thumb", "index", "middle", "ring", "pinky")]


@dataclass
class _ObjectFields:
    full: SdfGrid
    usage: SdfGrid
    non_usage: SdfGrid | None


def object_fields(object_model) -> _ObjectFields:
    has_other = bool((~object_model.part_usage).any())
    return _ObjectFields(
        full=SdfGrid(object_model),
        usage=SdfGrid(object_model, parts="usage"),
        non_usage=SdfGrid(object_model, parts="non_usage") if has_other else None,
    )


def optimise_case(object_model, fields: _ObjectFields, side: Hand, grasp_type: ReceivingGraspType, cfg: EngineConfig, rng):
    """Optimise one batch; returns (theta (n,16,3), t (n,3)) in the object frame."""
    model = get_hand_model(side)
    theta0, R0, t0 = initial_placements(object_model, side, grasp_type, cfg.per_case, rng)
    preset = torch.as_tensor(anatomical_angles_np(theta0, side), dtype=torch.float32)
    n = cfg.per_case
    jitter = torch.as_tensor(rng.normal(0.0, math.radians(4.0), (n, 15, 3)), dtype=torch.float32)
    root = torch.as_tensor(rot.matrix_to_rotation_6d_np(R0), dtype=torch.float32).requires_grad_(True)
    trans = torch.as_tensor(t0, dtype=torch.float32).requires_grad_(True)
    free = unbounded_from_angles(preset[None] + jitter).detach().requires_grad_(True)
    opt = torch.optim.Adam(
        [
            {"params": [root], "lr": cfg.lr_rotation},
            {"params": [trans], "lr": cfg.lr_translation_m},
            {"params": [free], "lr": cfg.lr_fingers},
        ]
    )
    groups = [torch.as_tensor(g) for g in _contact_groups(grasp_type)]
    for it in range(cfg.iterations):
        angles = bounded_angles(free)
        out, _ = pose_from_parts(model, root, angles, trans, side)
        v = out.vertices
        d_mm = fields.full(v) * 1000.0
        pen = torch.relu(-d_mm).pow(2).mean(-1)
        usage_mm = fields.usage(v).abs() * 1000.0
        contact = torch.stack([usage_mm[:, g].min(dim=1).values for g in groups], dim=1)
        contact = (torch.relu(contact - 1.0).pow(2) / 100.0).mean(-1)
        if fields.non_usage is not None:
            off = torch.relu(cfg.off_usage_margin_mm - fields.non_usage(v) * 1000.0).pow(2).mean(-1)
        else:
            off = torch.zeros_like(pen)
        prior = (angles - preset).pow(2).sum((-1, -2))
        loss = (cfg.w_penetration * pen + cfg.w_contact * contact + cfg.w_off_usage * off + cfg.w_pose_prior * prior).sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        angles = bounded_angles(free)
        _, theta_6d = pose_from_parts(model, root, angles, trans, side)
        theta = rot.rotation_6d_to_axis_angle(theta_6d.double()).numpy()
    return theta, trans.detach().double().numpy()


def generate(cfg: EngineConfig = EngineConfig(), object_ids=OBJECT_IDS, out: Path | None = None, verbose: bool = True) -> dict:
    """Run the engine over every case; writes the dataset (npz) and returns its summary."""
    rng = np.random.default_rng(cfg.seed)
    rows = {k: [] for k in ("object_index", "side", "grasp_type", "theta", "translation", "max_penetration_m", "usage_share")}
    yield_per_case = {}
    t_start = time.perf_counter()
    for oi, object_id in enumerate(object_ids):
        obj = load_object(object_id)
        fields = object_fields(obj)
        for side in SIDES:
            model = get_hand_model(side)
            for gt in GRASP_TYPES:
                theta, trans = optimise_case(obj, fields, side, gt, cfg, rng)
                kept = 0
                for i in range(len(theta)):
                    pose = HandPose(side=side, theta_rad=theta[i], translation_m=trans[i])
                    verts, _ = model.pose_hand(pose)
                    q = hand_quality(obj, pose, verts)
                    ok = (
                        q.max_penetration_m <= PENETRATION_TARGET_M
                        and q.contact_vertices > 0
                        and q.usage_contact_share >= cfg.min_usage_share
                        and q.joint_limit_violations == 0
                    )
                    if not ok:
                        continue
                    kept += 1
                    rows["object_index"].append(oi)
                    rows["side"].append(SIDES.index(side))
                    rows["grasp_type"].append(GRASP_TYPES.index(gt))
                    rows["theta"].append(theta[i])
                    rows["translation"].append(trans[i])
                    rows["max_penetration_m"].append(q.max_penetration_m)
                    rows["usage_share"].append(q.usage_contact_share)
                yield_per_case[f"{object_id}/{side.value}/{gt.value}"] = kept / len(theta)
                if verbose:
                    print(f"  {object_id:16s} {side.value:5s} {gt.value:9s} kept {kept}/{len(theta)}"
                          f"  ({time.perf_counter() - t_start:.0f} s)", file=sys.stderr, flush=True)
    arrays = {k: np.asarray(v, dtype=np.float32 if k in ("theta", "translation", "max_penetration_m", "usage_share") else np.int16)
              for k, v in rows.items()}
    meta = {
        "version": DATASET_VERSION,
        "object_ids": list(object_ids),
        "sides": [s.value for s in SIDES],
        "grasp_types": [g.value for g in GRASP_TYPES],
        "config": cfg.__dict__,
        "samples": int(len(arrays["theta"])),
        "yield": float(np.mean(list(yield_per_case.values()))),
        "seconds": round(time.perf_counter() - t_start, 1),
    }
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    return {"meta": meta, "yield_per_case": yield_per_case, **arrays}


@dataclass(frozen=True)
class HandDataset:
    object_ids: tuple[str, ...]
    object_index: np.ndarray
    side: np.ndarray  # 0 right, 1 left
    grasp_type: np.ndarray  # index into GRASP_TYPES
    theta: np.ndarray  # (N, 16, 3)
    translation: np.ndarray  # (N, 3)
    meta: dict

    def __len__(self) -> int:
        return len(self.theta)

    def subset(self, object_ids) -> "HandDataset":
        missing = [o for o in object_ids if o not in self.object_ids]
        if missing:
            raise ValueError(f"the hand dataset has no samples of {', '.join(missing)}; it holds {', '.join(self.object_ids)}")
        keep = np.isin(self.object_index, [self.object_ids.index(o) for o in object_ids])
        return HandDataset(self.object_ids, self.object_index[keep], self.side[keep], self.grasp_type[keep],
                           self.theta[keep], self.translation[keep], self.meta)


def load_dataset(path: Path | str | None = None) -> HandDataset:
    path = Path(path) if path else default_dataset_path()
    if not path.exists():
        raise FileNotFoundError(f"no hand dataset at {path}; make it with: python -m handover.imagery.data_engine --out {path}")
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        return HandDataset(tuple(meta["object_ids"]), z["object_index"].astype(np.int64), z["side"].astype(np.int64),
                           z["grasp_type"].astype(np.int64), z["theta"].astype(np.float64), z["translation"].astype(np.float64), meta)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m handover.imagery.data_engine", description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--per-case", type=int, default=EngineConfig.per_case)
    p.add_argument("--iterations", type=int, default=EngineConfig.iterations)
    p.add_argument("--objects", default="all", help="all, or comma-separated object ids")
    p.add_argument("--out", default=str(default_dataset_path()))
    a = p.parse_args(argv)
    ids = OBJECT_IDS if a.objects == "all" else tuple(a.objects.split(","))
    for o in ids:
        if o not in OBJECT_IDS:
            p.error(f"unknown object {o!r}; valid: {', '.join(OBJECT_IDS)}")
    res = generate(EngineConfig(seed=a.seed, per_case=a.per_case, iterations=a.iterations), ids, Path(a.out))
    print(json.dumps(res["meta"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
