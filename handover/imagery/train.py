"""Training of the contact-map CVAE and the hand denoiser on the data engine's hands.

    python -m handover.imagery.train [--steps 4000] [--seed 0] [--holdout can,headphones,screwdriver,pincer]
                                     [--out models/imagery/imagery.pt]

One ``TrainConfig`` names every hyper-parameter and is stored in the checkpoint with the
loss history. Runs on the CPU (two cores: about 10 minutes for the default steps).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from handover.hand import get_hand_model
from handover.hand import rotations as rot
from handover.imagery.data_engine import SIDES, HandDataset, load_dataset
from handover.imagery.diffusion import NoiseSchedule
from handover.imagery.networks import (
    POSITION_SCALE,
    ContactCVAE,
    HandDenoiser,
    NetworkConfig,
    hand_to_tokens,
    object_cloud_tensor,
    tokens_to_hand,
)
from handover.imagery.texts import PARAPHRASES, embed_texts, task_texts
from handover.objects import OBJECT_IDS, load_object
from handover.paths import models_dir

# The generalisation split of the issue: train on 12 objects, test on these 4 (two of
# each set, each with a relative among the 12: a cylinder, a headband, a handle, a hinge).
HOLDOUT_OBJECTS: tuple[str, ...] = ("can", "headphones", "screwdriver", "pincer")
CHECKPOINT_VERSION = 1


def default_checkpoint(holdout: bool = False) -> Path:
    return models_dir() / "imagery" / ("imagery_train12.pt" if holdout else "imagery.pt")


@dataclass(frozen=True)
class TrainConfig:
    seed: int = 0
    steps: int = 4000
    batch: int = 64
    lr: float = 1e-3
    weight_decay: float = 1e-4
    cloud_points: int = 256
    clouds_per_object: int = 4
    diffusion_steps: int = 100
    contact_threshold_m: float = 0.01
    kl_weight: float = 1e-2
    vertex_loss_weight: float = 1.0
    object_ids: tuple[str, ...] = OBJECT_IDS
    network: NetworkConfig = field(default_factory=NetworkConfig)


def hand_vertices(theta6d: torch.Tensor, translation: torch.Tensor, side: torch.Tensor, vertex_ids=None) -> torch.Tensor:
    """Vertices (B, V, 3) of a mixed-side batch (all 778, or ``vertex_ids``)."""
    n = 778 if vertex_ids is None else len(vertex_ids)
    out = torch.empty(theta6d.shape[0], n, 3, dtype=theta6d.dtype)
    for k, s in enumerate(SIDES):
        m = side == k
        if m.any():
            out[m] = get_hand_model(s).forward(theta6d[m], translation[m], rotation="6d", vertex_ids=vertex_ids).vertices
    return out


def loss_vertex_ids() -> torch.Tensor:
    """The vertices the reconstruction loss compares: the grasping surfaces and a sparse
    sample of the rest (every eighth vertex), about a third of the hand."""
    from handover.imagery.geometry import contact_surfaces

    ids = np.union1d(contact_surfaces().grasping, np.arange(0, 778, 8))
    return torch.as_tensor(ids, dtype=torch.long)


@dataclass
class _Prepared:
    clouds: torch.Tensor  # (O, C, N, 6)
    cloud_points_m: torch.Tensor  # (O, C, N, 3) object frame
    centroids: torch.Tensor  # (O, C, 3)
    texts: torch.Tensor  # (O, 2, P, 384)
    tokens: torch.Tensor  # (S, C, 17, 6) per sample and cloud
    vertices: torch.Tensor  # (S, 778, 3)
    obj: torch.Tensor
    side: torch.Tensor
    grasp: torch.Tensor


def prepare(ds: HandDataset, cfg: TrainConfig) -> _Prepared:
    ids = list(ds.object_ids)
    clouds, pts, cents = [], [], []
    for oi, object_id in enumerate(ids):
        obj = load_object(object_id)
        row_c, row_p, row_m = [], [], []
        for c in range(cfg.clouds_per_object):
            pc = obj.sample_point_cloud(cfg.cloud_points, 1000 * oi + c + cfg.seed * 7919)
            x, centroid = object_cloud_tensor(pc.points_O_m, pc.normals_O)
            row_c.append(x)
            row_p.append(torch.as_tensor(pc.points_O_m, dtype=torch.float32))
            row_m.append(torch.as_tensor(centroid, dtype=torch.float32))
        clouds.append(torch.stack(row_c))
        pts.append(torch.stack(row_p))
        cents.append(torch.stack(row_m))
    texts = np.stack([np.stack([embed_texts(task_texts(o, s)) for s in SIDES]) for o in ids])
    centroids = torch.stack(cents)
    tokens = torch.stack(
        [hand_to_tokens(ds.theta, ds.translation, centroids[ds.object_index, c].numpy().astype(np.float64))
         for c in range(cfg.clouds_per_object)], 1)
    theta6d = rot.axis_angle_to_rotation_6d(torch.as_tensor(ds.theta, dtype=torch.float32))
    side = torch.as_tensor(ds.side)
    with torch.no_grad():
        verts = hand_vertices(theta6d, torch.as_tensor(ds.translation, dtype=torch.float32), side)
    return _Prepared(torch.stack(clouds), torch.stack(pts), centroids, torch.as_tensor(texts), tokens, verts,
                     torch.as_tensor(ds.object_index), side, torch.as_tensor(ds.grasp_type))


def contact_targets(cloud_points_m: torch.Tensor, vertices: torch.Tensor, threshold_m: float) -> torch.Tensor:
    """(B, N) 1 where a cloud point lies within ``threshold_m`` of the hand."""
    return (torch.cdist(cloud_points_m, vertices).min(dim=-1).values < threshold_m).float()


class Trainer:
    """Both models, their optimiser and one training step; kept apart from the CLI so a
    test can take a step and see the loss fall."""

    def __init__(self, ds: HandDataset, cfg: TrainConfig = TrainConfig()):
        torch.manual_seed(cfg.seed)
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)
        self.data = prepare(ds, cfg)
        self.schedule = NoiseSchedule(cfg.diffusion_steps)
        self.vertex_ids = loss_vertex_ids()
        self.cvae = ContactCVAE(cfg.network)
        self.denoiser = HandDenoiser(cfg.network)
        params = list(self.cvae.parameters()) + list(self.denoiser.parameters())
        self.opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
        self.sched = torch.optim.lr_scheduler.OneCycleLR(self.opt, max_lr=cfg.lr, total_steps=max(cfg.steps, 2), pct_start=0.05)
        self.history: list[dict] = []

    def batch(self, size: int | None = None):
        d, cfg = self.data, self.cfg
        n = size or cfg.batch
        i = torch.as_tensor(self.rng.integers(len(d.tokens), size=n))
        c = torch.as_tensor(self.rng.integers(cfg.clouds_per_object, size=n))
        v = torch.as_tensor(self.rng.integers(len(PARAPHRASES), size=n))
        o = d.obj[i]
        cloud, cloud_m = d.clouds[o, c], d.cloud_points_m[o, c]
        contact = contact_targets(cloud_m, d.vertices[i], cfg.contact_threshold_m)
        point_index = torch.as_tensor(np.stack([self.rng.choice(cfg.cloud_points, cfg.network.object_tokens, replace=False) for _ in range(n)]))
        return dict(x0=d.tokens[i, c], cloud=cloud, contact=contact, text=d.texts[o, d.side[i], v], side=d.side[i],
                    grasp=d.grasp[i], vertices=d.vertices[i], centroid=d.centroids[o, c], point_index=point_index)

    def losses(self, b) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        logits, mu, logvar = self.cvae(b["cloud"], b["text"], b["side"], b["grasp"], b["contact"])
        bce = torch.nn.functional.binary_cross_entropy_with_logits(logits, b["contact"])
        kl = -0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(-1).mean()
        n = b["x0"].shape[0]
        t = torch.as_tensor(self.rng.integers(self.schedule.steps, size=n))
        x_t = self.schedule.add_noise(b["x0"], t, torch.randn_like(b["x0"]))
        obj_tokens = self.denoiser.encode_object(b["cloud"], b["contact"], b["point_index"])
        x0_hat = self.denoiser(x_t, t, b["text"], b["side"], b["grasp"], obj_tokens)
        param = (x0_hat - b["x0"]).pow(2).mean()
        th, tr = tokens_to_hand(x0_hat, b["centroid"])
        verts = hand_vertices(th, tr, b["side"], self.vertex_ids)
        vert = ((verts - b["vertices"][:, self.vertex_ids]) * POSITION_SCALE).pow(2).sum(-1).mean()
        total = bce + cfg.kl_weight * kl + param + cfg.vertex_loss_weight * vert
        return {"total": total, "contact_bce": bce, "kl": kl, "param": param, "vertex": vert}

    def step(self) -> dict[str, float]:
        self.cvae.train()
        self.denoiser.train()
        loss = self.losses(self.batch())
        self.opt.zero_grad()
        loss["total"].backward()
        torch.nn.utils.clip_grad_norm_(list(self.cvae.parameters()) + list(self.denoiser.parameters()), 1.0)
        self.opt.step()
        if self.sched.last_epoch + 1 < self.sched.total_steps:
            self.sched.step()
        return {k: float(v.detach()) for k, v in loss.items()}

    @torch.no_grad()
    def evaluate(self, batches: int = 4, size: int = 128) -> dict[str, float]:
        """Mean losses on fixed-seed batches (the same batches every call)."""
        self.cvae.eval()
        self.denoiser.eval()
        state = self.rng.bit_generator.state
        torch_state = torch.get_rng_state()
        self.rng = np.random.default_rng(12345)
        torch.manual_seed(12345)
        acc: dict[str, float] = {}
        for _ in range(batches):
            for k, v in self.losses(self.batch(size)).items():
                acc[k] = acc.get(k, 0.0) + float(v) / batches
        self.rng.bit_generator.state = state
        torch.set_rng_state(torch_state)
        return acc

    def checkpoint(self, dataset_meta: dict, seconds: float) -> dict:
        cfg = self.cfg
        return {
            "version": CHECKPOINT_VERSION,
            "train_config": {**dataclasses.asdict(cfg), "network": cfg.network.as_dict()},
            "trained_objects": list(cfg.object_ids),
            "dataset": {k: dataset_meta[k] for k in ("version", "samples", "config") if k in dataset_meta},
            "cvae": {k: v.half() for k, v in self.cvae.state_dict().items()},
            "denoiser": {k: v.half() for k, v in self.denoiser.state_dict().items()},
            "history": self.history,
            "train_seconds": round(seconds, 1),
        }


def train(cfg: TrainConfig, dataset_path=None, out: Path | None = None, log_every: int = 200, verbose: bool = True) -> dict:
    ds = load_dataset(dataset_path).subset(cfg.object_ids)
    trainer = Trainer(ds, cfg)
    t0 = time.perf_counter()
    for s in range(cfg.steps):
        loss = trainer.step()
        if (s + 1) % log_every == 0 or s == 0:
            trainer.history.append({"step": s + 1, **{k: round(v, 5) for k, v in loss.items()}})
            if verbose:
                print(f"step {s + 1:5d}  " + "  ".join(f"{k} {v:.4f}" for k, v in loss.items())
                      + f"  ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    ckpt = trainer.checkpoint(ds.meta, time.perf_counter() - t0)
    ckpt["eval"] = trainer.evaluate()
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        torch.save(ckpt, out)
    return ckpt


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m handover.imagery.train", description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=TrainConfig.steps)
    p.add_argument("--batch", type=int, default=TrainConfig.batch)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--objects", default="all", help="objects to train on: all, or comma-separated ids")
    p.add_argument("--holdout", default="", help=f"objects left out of training (the issue's split: {','.join(HOLDOUT_OBJECTS)})")
    p.add_argument("--dataset", default=None, help="hand dataset (default models/imagery/hands.npz)")
    p.add_argument("--out", default=None)
    a = p.parse_args(argv)
    held = tuple(o for o in a.holdout.split(",") if o)
    chosen = OBJECT_IDS if a.objects == "all" else tuple(a.objects.split(","))
    for o in held + chosen:
        if o not in OBJECT_IDS:
            p.error(f"unknown object {o!r}; valid: {', '.join(OBJECT_IDS)}")
    cfg = TrainConfig(seed=a.seed, steps=a.steps, batch=a.batch, object_ids=tuple(o for o in chosen if o not in held))
    out = Path(a.out) if a.out else default_checkpoint(holdout=bool(held))
    ckpt = train(cfg, a.dataset, out)
    print(json.dumps({"out": str(out), "trained_objects": ckpt["trained_objects"], "eval": ckpt["eval"],
                      "train_seconds": ckpt["train_seconds"]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
