"""Handover configuration imagery: the task text and the object's point cloud in, imagined
receiving hands in the object's frame out.

    imaginer = HandImaginer.load()                      # the shipped weights, offline
    result = imaginer.imagine("Pass the mug to the left hand of human", cloud, samples=4, seed=0)

Pipeline (Text2HOI's, on the project's own model and data): the text is read for the hand
(or the perceived hand is used when it names none) and embedded with MiniLM; the
contact-map CVAE imagines where on the cloud the hand touches; the transformer denoiser
turns noise into {t, θ} over a few DDIM steps; the refiner removes penetration and settles
contact. Hands are returned best first.
"""

from __future__ import annotations

import functools
import inspect
import time
from pathlib import Path

import numpy as np
import torch

from handover.hand import get_hand_model, compute_hand_frame
from handover.hand import rotations as rot
from handover.imagery.data_engine import GRASP_TYPES, SIDES
from handover.imagery.diffusion import NoiseSchedule
from handover.imagery.geometry import CONTACT_DISTANCE_M, cloud_signed_distance
from handover.imagery.networks import ContactCVAE, HandDenoiser, NetworkConfig, object_cloud_tensor, tokens_to_hand
from handover.imagery.refine import RefineConfig, refine_hands
from handover.imagery.texts import embed_texts, hand_in_text
from handover.imagery.train import default_checkpoint
from handover.torch_threads import torch_threads
from handover.types import Hand, HandPose, Imagination, ImaginedHand, ObjectPointCloud, ReceivingGraspType

DEFAULT_SAMPLING_STEPS = 8
MIN_CLOUD_POINTS = 32


class ImageryInputError(ValueError):
    """The task or the point cloud cannot be imagined from; the message says why."""


def validate_cloud(cloud: ObjectPointCloud) -> None:
    pts = np.asarray(cloud.points_O_m)
    nrm = np.asarray(cloud.normals_O)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ImageryInputError(f"the object's point cloud is empty or not (N, 3): shape {pts.shape}; give at least {MIN_CLOUD_POINTS} points")
    if len(pts) < MIN_CLOUD_POINTS:
        raise ImageryInputError(f"the object's point cloud has {len(pts)} points; at least {MIN_CLOUD_POINTS} are needed")
    if not np.isfinite(pts).all():
        raise ImageryInputError(f"the object's point cloud has {int((~np.isfinite(pts)).any(axis=1).sum())} points with NaN or inf coordinates")
    if nrm.shape != pts.shape or not np.isfinite(nrm).all():
        raise ImageryInputError("the object's point cloud needs one finite outward normal per point (normals_O, (N, 3))")


def _usage_mask(cloud: ObjectPointCloud) -> np.ndarray | None:
    """The cloud's human-usage mask when it has one per point, else None."""
    mask = cloud.usage_mask
    if mask is None or len(mask) != len(cloud.points_O_m):
        return None
    return np.asarray(mask, bool)


def resolve_side(task: str, perceived_side: Hand | str | None) -> tuple[Hand, str]:
    """The hand the task names, else the perceived one; (side, "text" | "perceived")."""
    side = hand_in_text(task)
    if side is not None:
        return side, "text"
    if perceived_side is not None:
        return Hand(perceived_side), "perceived"
    raise ImageryInputError(
        f"the task {task!r} names no hand (left or right) and no perceived hand was given; "
        "say which hand, e.g. 'Pass the scissors to the left hand of human'"
    )


def takes_oversample(imaginer) -> bool:
    """Whether ``imaginer.imagine`` takes an ``oversample`` (the shipped model does; a
    user's plug-in need not)."""
    return "oversample" in inspect.signature(imaginer.imagine).parameters


def make_imaginer(source: str = "diffusion", checkpoint: Path | str | None = None):
    """The imagery stage's core by name: "diffusion" (the shipped model, or ``checkpoint``)
    or "prior" (the receiving-pose prior). Loaded once per process and arguments."""
    return _make_imaginer(source, None if checkpoint is None else str(checkpoint))


@functools.lru_cache(maxsize=4)
def _make_imaginer(source: str, checkpoint: str | None):
    if source == "prior":
        from handover.imagery.prior import PriorImaginer

        return PriorImaginer()
    if source != "diffusion":
        raise ValueError(f"imagery source must be 'diffusion' or 'prior', got {source!r}")
    return HandImaginer.load(checkpoint)


class HandImaginer:
    """The trained CVAE and denoiser with their sampler and refiner (CPU, float32)."""

    def __init__(self, checkpoint: dict, path: Path | None = None, sampling_steps: int = DEFAULT_SAMPLING_STEPS,
                 refine: RefineConfig = RefineConfig(), oversample: float = 2.0, num_threads: int = 1):
        net_cfg = NetworkConfig(**checkpoint["train_config"]["network"])
        self.train_config = checkpoint["train_config"]
        self.trained_objects = tuple(checkpoint["trained_objects"])
        self.cvae = ContactCVAE(net_cfg)
        self.cvae.load_state_dict({k: v.float() for k, v in checkpoint["cvae"].items()})
        self.denoiser = HandDenoiser(net_cfg)
        self.denoiser.load_state_dict({k: v.float() for k, v in checkpoint["denoiser"].items()})
        self.cvae.eval()
        self.denoiser.eval()
        self.schedule = NoiseSchedule(self.train_config["diffusion_steps"])
        self.cloud_points = int(self.train_config["cloud_points"])
        self.object_tokens = net_cfg.object_tokens
        self.sampling_steps = sampling_steps
        self.refine_config = refine
        self.oversample = float(oversample)
        self.num_threads = num_threads  # small batches gain little from more, and the answer would depend on it
        self.path = path

    @classmethod
    def load(cls, path: Path | str | None = None, **kwargs) -> "HandImaginer":
        """The shipped weights (``models/imagery/imagery.pt``) or another checkpoint; no network."""
        p = Path(path) if path else default_checkpoint()
        if not p.is_file():
            raise FileNotFoundError(f"no imagery checkpoint at {p}; train one with: python -m handover.imagery.train --out {p}")
        ckpt = torch.load(p, map_location="cpu", weights_only=False)
        return cls(ckpt, p, **kwargs)

    # ------------------------------------------------------------------------------

    def imagine(
        self,
        task: str,
        cloud: ObjectPointCloud,
        samples: int = 1,
        seed: int = 0,
        perceived_side: Hand | str | None = None,
        grasp_type: ReceivingGraspType | str | None = None,
        refine: bool = True,
        oversample: float | None = None,
    ) -> Imagination:
        """K imagined hands for ``task`` around ``cloud`` (object frame). ``grasp_type``
        is the receiving type to imagine (the perceived hand's, when known); without one
        the samples cycle through the three types. ``samples * oversample`` hands are
        generated and the best ``samples`` kept (``oversample``: this imaginer's when None).
        Torch runs on ``num_threads`` threads whatever the machine has, so a seed gives the
        same hands everywhere."""
        oversample = self.oversample if oversample is None else float(oversample)
        if not oversample >= 1.0:
            raise ImageryInputError(f"oversample must be at least 1 (generate at least the samples kept), got {oversample!r}")
        with torch_threads(self.num_threads):
            return self._imagine(task, cloud, samples, seed, perceived_side, grasp_type, refine, oversample)

    @torch.no_grad()
    def _imagine(self, task, cloud, samples, seed, perceived_side, grasp_type, refine, oversample) -> Imagination:
        t_start = time.perf_counter()
        if not isinstance(samples, int) or samples < 1:
            raise ImageryInputError(f"samples must be a positive integer, got {samples!r}")
        validate_cloud(cloud)
        side, side_source = resolve_side(task, perceived_side)
        gen = torch.Generator().manual_seed(int(seed))
        rng = np.random.default_rng(seed)

        n = len(cloud.points_O_m)
        pick = rng.choice(n, self.cloud_points, replace=n < self.cloud_points)
        pts, nrm = np.asarray(cloud.points_O_m)[pick], np.asarray(cloud.normals_O)[pick]
        x, centroid = object_cloud_tensor(pts, nrm)
        # Imagine more than asked and keep the best (least penetration, most contact on
        # the usage region): a cheap way to trade a little time for reliability.
        k = max(samples, int(np.ceil(samples * oversample)))
        if grasp_type is None:
            types = [GRASP_TYPES[(i + seed) % 3] for i in range(k)]
        else:
            types = [ReceivingGraspType(grasp_type)] * k
        t0 = time.perf_counter()
        text = torch.as_tensor(embed_texts([task]))[0].expand(k, -1)
        t_text = time.perf_counter() - t0

        t0 = time.perf_counter()
        cloud_b = x[None].expand(k, -1, -1)
        side_b = torch.full((k,), SIDES.index(side), dtype=torch.long)
        grasp_b = torch.as_tensor([GRASP_TYPES.index(g) for g in types], dtype=torch.long)
        contact = self.cvae.sample(cloud_b, text, side_b, grasp_b, generator=gen)
        point_index = torch.stack([torch.randperm(self.cloud_points, generator=gen)[: self.object_tokens] for _ in range(k)])
        obj_tokens = self.denoiser.encode_object(cloud_b, contact, point_index)
        t_contact = time.perf_counter() - t0

        t0 = time.perf_counter()
        x0 = self.schedule.ddim_sample(
            lambda xt, tb: self.denoiser(xt, tb, text, side_b, grasp_b, obj_tokens),
            (k, 17, 6), self.sampling_steps, generator=gen,
        )
        theta6d, trans = tokens_to_hand(x0, torch.as_tensor(centroid, dtype=torch.float32))
        theta = rot.rotation_6d_to_axis_angle(theta6d.double()).numpy()
        trans = trans.double().numpy()
        t_denoise = time.perf_counter() - t0

        t0 = time.perf_counter()
        contact_np = contact.numpy()
        usage = _usage_mask(cloud)
        if refine:
            # The refiner sees the whole cloud (finer than the networks' subsample); the
            # contact map is carried over to it by nearest point.
            n_ref = min(len(cloud.points_O_m), self.refine_config.cloud_points)
            keep = np.sort(rng.choice(len(cloud.points_O_m), n_ref, replace=False))
            full_pts, full_nrm = np.asarray(cloud.points_O_m, float)[keep], np.asarray(cloud.normals_O, float)[keep]
            nn = torch.cdist(torch.as_tensor(full_pts, dtype=torch.float32), torch.as_tensor(pts, dtype=torch.float32)).argmin(-1).numpy()
            with torch.enable_grad():
                theta, trans = refine_hands(side, theta, trans, full_pts, full_nrm, contact_np[:, nn], self.refine_config,
                                            None if usage is None else usage[keep])
        else:
            from handover.hand import clamp_pose

            theta = np.stack([clamp_pose(th, side) for th in theta])
        t_refine = time.perf_counter() - t0

        # Score every sample at once against the whole cloud: penetration, then the share of
        # its contact on the usage region (when the cloud says where that is).
        with torch.no_grad():
            out = get_hand_model(side).forward(torch.as_tensor(theta), torch.as_tensor(trans))
        verts_all, kps_all = out.vertices.numpy(), out.keypoints.numpy()
        sd, nearest = cloud_signed_distance(torch.as_tensor(verts_all, dtype=torch.float32),
                                            torch.as_tensor(cloud.points_O_m, dtype=torch.float32),
                                            torch.as_tensor(cloud.normals_O, dtype=torch.float32))
        sd, nearest = sd.numpy(), nearest.numpy()
        touching = np.abs(sd) < CONTACT_DISTANCE_M
        scores, hands = [], []
        for i in range(k):
            on_usage = usage is not None and usage.any() and touching[i].any()
            share = float(usage[nearest[i][touching[i]]].mean()) if on_usage else 0.0
            pen = max(0.0, -float(sd[i].min()))
            scores.append((pen > 0.004, -round(share, 1), round(pen, 3), -int(touching[i].sum())))
            pose = HandPose(side=side, theta_rad=theta[i], translation_m=trans[i])
            hands.append(ImaginedHand(side=side, pose_O=pose, vertices_O_m=verts_all[i], keypoints_O_m=kps_all[i],
                                      frame_O=compute_hand_frame(verts_all[i], kps_all[i], side), source="diffusion"))
        order = sorted(range(k), key=lambda i: scores[i])[:samples]
        total = time.perf_counter() - t_start
        return Imagination(
            ok=True,
            task=task,
            side=side,
            side_source=side_source,
            grasp_type=types[0] if grasp_type is not None else None,
            hands=tuple(hands[i] for i in order),
            contact_probability=contact_np[order],
            timings_s={"text": t_text, "contact": t_contact, "denoise": t_denoise, "refine": t_refine, "total": total,
                       "per_sample": total / samples, "imagined": k},
        )
