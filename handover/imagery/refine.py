"""The refiner (after Text2HOI's): a short optimisation of sampled hands that removes
penetration and settles contact, seeing only the object's oriented point cloud.

Fingers are re-expressed as anatomical angles squashed into the joint limits, so the
result never violates them; the root rotation and the translation move freely. Terms:
penetration (hand vertices behind the cloud's surface), contact (the points the contact
map predicts are pulled onto the hand's grasping surfaces, and grasping vertices already
close are settled onto the surface), and staying near the sampled pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from handover.hand import get_hand_model
from handover.hand import rotations as rot
from handover.imagery.geometry import (
    anatomical_angles_np,
    bounded_angles,
    cloud_signed_distance,
    contact_surfaces,
    nearest_point_distance,
    pose_from_parts,
    unbounded_from_angles,
)
from handover.types import Hand


@dataclass(frozen=True)
class RefineConfig:
    iterations: int = 20
    lr_rotation: float = 0.01
    lr_translation_m: float = 0.001
    lr_fingers: float = 0.05
    w_penetration: float = 20.0
    w_contact: float = 1.0
    w_settle: float = 0.5
    w_stay: float = 0.5
    settle_band_m: float = 0.015
    contact_probability: float = 0.5
    cloud_points: int = 384
    w_off_usage: float = 1.0
    off_usage_margin_mm: float = 6.0


def refine_hands(
    side: Hand,
    theta: np.ndarray,
    translation: np.ndarray,
    cloud_points_m: np.ndarray,
    cloud_normals: np.ndarray,
    contact_probability: np.ndarray,
    cfg: RefineConfig = RefineConfig(),
    usage_mask: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(K, 16, 3) θ and (K, 3) t in the object frame → refined θ, t (same shapes).

    ``contact_probability`` (K, N) is the contact map on the cloud's points. When the
    cloud carries a human-usage mask (catalogue objects do), contact is settled only on
    the usage region and the hand is kept a few millimetres off the rest."""
    model = get_hand_model(side)
    k = len(theta)
    angles0 = torch.as_tensor(np.stack([anatomical_angles_np(th, side) for th in theta]), dtype=torch.float32)
    free = unbounded_from_angles(angles0).detach().requires_grad_(True)
    root = rot.axis_angle_to_rotation_6d(torch.as_tensor(theta[:, 0], dtype=torch.float32)).detach().requires_grad_(True)
    trans0 = torch.as_tensor(translation, dtype=torch.float32)
    trans = trans0.clone().requires_grad_(True)
    angles_start = bounded_angles(free).detach()
    pts = torch.as_tensor(cloud_points_m, dtype=torch.float32)
    nrm = torch.as_tensor(cloud_normals, dtype=torch.float32)
    prob = torch.as_tensor(contact_probability, dtype=torch.float32)  # (K, N)
    contact_w = (prob > cfg.contact_probability).float()
    usage = None
    if usage_mask is not None and np.any(usage_mask) and not np.all(usage_mask):
        usage = torch.as_tensor(np.asarray(usage_mask, bool))
        contact_w = contact_w * usage.float()[None]
        # No predicted contact on the usage region: pull onto the whole region instead.
        empty = contact_w.sum(-1) == 0
        contact_w[empty] = usage.float()
        other_pts = pts[~usage]
    # The grasping surfaces and every other vertex: enough to see any penetration deeper
    # than the ~4 mm vertex spacing, for half the cost.
    check_np = np.union1d(contact_surfaces().grasping, np.arange(0, 778, 2))
    check_ids = torch.as_tensor(check_np)
    grasping = torch.as_tensor(np.searchsorted(check_np, contact_surfaces().grasping))
    if cfg.iterations > 0:
        opt = torch.optim.Adam(
            [
                {"params": [root], "lr": cfg.lr_rotation},
                {"params": [trans], "lr": cfg.lr_translation_m},
                {"params": [free], "lr": cfg.lr_fingers},
            ]
        )
        for _ in range(cfg.iterations):
            angles = bounded_angles(free)
            out, _ = pose_from_parts(model, root, angles, trans, side)
            v = out.vertices[:, check_ids]
            sd, nearest = cloud_signed_distance(v, pts, nrm)
            sd_mm = sd * 1000.0
            pen = torch.relu(-sd_mm).pow(2).mean(-1)
            g = v[:, grasping]
            # contact points → nearest grasping vertex (mm)
            d_cg = nearest_point_distance(pts[None].expand(k, -1, -1), g)[0] * 1000.0
            contact = (contact_w * torch.relu(d_cg - 2.0).pow(2)).sum(-1) / contact_w.sum(-1).clamp(min=1.0) / 100.0
            sd_g = sd_mm[:, grasping]
            near = (sd_g > 0) & (sd_g < cfg.settle_band_m * 1000.0)
            if usage is not None:
                near = near & usage[nearest[:, grasping]]  # settle only onto the usage region
                d_other = nearest_point_distance(v, other_pts[None])[0] * 1000.0
                off = torch.relu(cfg.off_usage_margin_mm - d_other).pow(2).mean(-1)
            else:
                off = torch.zeros_like(pen)
            settle = (near.float() * sd_g.pow(2)).sum(-1) / near.float().sum(-1).clamp(min=1.0) / 100.0
            stay = (angles - angles_start).pow(2).sum((-1, -2)) + ((trans - trans0) * 100.0).pow(2).sum(-1)
            loss = (cfg.w_penetration * pen + cfg.w_contact * contact + cfg.w_settle * settle + cfg.w_stay * stay
                    + cfg.w_off_usage * off).sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        _, theta_6d = pose_from_parts(model, root, bounded_angles(free), trans, side)
        out_theta = rot.rotation_6d_to_axis_angle(theta_6d.double()).numpy()
    return out_theta, trans.detach().double().numpy()
