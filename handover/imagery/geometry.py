"""Differentiable hand–object geometry shared by the data engine, the refiner and the
quality figures (torch; no Drake).

* Finger poses as anatomical angles squashed into the joint limits, so an optimiser can
  never leave them (``bounded_angles``, ``anatomical_to_local_rotations``).
* The hand's contact surfaces: palm centre and the pulp side of every phalanx.
* Object distance fields: an analytic-SDF voxel grid of a catalogue object (data engine),
  and a signed distance from an oriented point cloud (refiner: it sees only the cloud).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch
import trimesh
from scipy.spatial import cKDTree

from handover.hand import get_hand_model
from handover.hand import limits as hand_limits
from handover.hand import rotations as rot
from handover.hand import skeleton as sk
from handover.types import Hand

# Finger joint bounds without the root: (15, 3, 2) radians. A hair inside the table's
# edges so that clamping round-trips exactly at the bound.
_FINGER_LIMITS = torch.as_tensor(hand_limits.LIMITS_RAD[1:], dtype=torch.float32)
_LIMIT_MARGIN_RAD = 1e-4
_AXES = torch.as_tensor(sk.anatomical_axes(), dtype=torch.float32)  # (16, 3, 3)
_MIRROR = torch.diag(torch.tensor([1.0, -1.0, 1.0]))

# A hand vertex counts as touching the object within this distance of its surface (as
# contact maps in ContactDB/GRAB use a few millimetres).
CONTACT_DISTANCE_M = 0.005


def _euler_xyz(angles: torch.Tensor) -> torch.Tensor:
    a, b, c = angles.unbind(-1)
    ca, sa, cb, sb, cc, sc = a.cos(), a.sin(), b.cos(), b.sin(), c.cos(), c.sin()
    one, zero = torch.ones_like(a), torch.zeros_like(a)
    rx = torch.stack((one, zero, zero, zero, ca, -sa, zero, sa, ca), -1).reshape(a.shape + (3, 3))
    ry = torch.stack((cb, zero, sb, zero, one, zero, -sb, zero, cb), -1).reshape(a.shape + (3, 3))
    rz = torch.stack((cc, -sc, zero, sc, cc, zero, zero, zero, one), -1).reshape(a.shape + (3, 3))
    return rx @ ry @ rz


def bounded_angles(free: torch.Tensor) -> torch.Tensor:
    """(..., 15, 3) unconstrained → anatomical (flex, abd, twist) strictly inside the limits."""
    lo = _FINGER_LIMITS[..., 0].to(free) + _LIMIT_MARGIN_RAD
    hi = _FINGER_LIMITS[..., 1].to(free) - _LIMIT_MARGIN_RAD
    return lo + (hi - lo) * torch.sigmoid(free)


def unbounded_from_angles(angles: torch.Tensor) -> torch.Tensor:
    """Inverse of ``bounded_angles`` (angles are clipped just inside the limits first)."""
    lo = _FINGER_LIMITS[..., 0].to(angles) + _LIMIT_MARGIN_RAD
    hi = _FINGER_LIMITS[..., 1].to(angles) - _LIMIT_MARGIN_RAD
    s = ((angles - lo) / (hi - lo)).clamp(1e-4, 1 - 1e-4)
    return torch.log(s) - torch.log1p(-s)


def anatomical_to_local_rotations(angles: torch.Tensor, side: Hand | str) -> torch.Tensor:
    """(B, 15, 3) finger anatomical angles → (B, 15, 3, 3) local joint rotations of ``side``
    (the torch twin of ``limits.anatomical_angles_to_theta``)."""
    axes = _AXES[1:].to(angles)
    r = axes @ _euler_xyz(angles) @ axes.transpose(-1, -2)
    if Hand(side) == Hand.LEFT:
        m = _MIRROR.to(angles)
        r = m @ r @ m  # ω ↦ (−ωx, ωy, −ωz) is conjugation by the y-mirror
    return r


def anatomical_angles_np(theta: np.ndarray, side: Hand | str) -> np.ndarray:
    """(16, 3) θ → (15, 3) finger anatomical angles."""
    return hand_limits.theta_to_anatomical_angles(theta, side)[1:]


def pose_from_parts(model, root_6d: torch.Tensor, finger_angles: torch.Tensor, translation: torch.Tensor, side):
    """Run the hand layer from (B, 6) root 6D, (B, 15, 3) anatomical angles, (B, 3) t."""
    local = anatomical_to_local_rotations(finger_angles, side)
    fingers_6d = rot.matrix_to_rotation_6d(local)
    theta_6d = torch.cat((root_6d[:, None], fingers_6d), dim=1)
    return model.forward(theta_6d, translation, rotation="6d"), theta_6d


# ----------------------------------------------------------------------------- contacts

@dataclass(frozen=True)
class ContactSurfaces:
    """Vertex ids of the hand's grasping surfaces (same ids for both sides)."""

    palm: np.ndarray  # palmar centre of the palm
    pads: np.ndarray  # pulp side of every phalanx (fingers and thumb)
    tips: dict[str, np.ndarray]  # distal pads per digit
    grasping: np.ndarray  # palm ∪ pads



@lru_cache(maxsize=1)
def contact_surfaces() -> ContactSurfaces:
    model = get_hand_model(Hand.RIGHT)
    v = model.v_template.numpy().astype(float)
    normals = trimesh.Trimesh(v, model.faces, process=False).vertex_normals
    skel = sk.build_skeleton()
    part_ids = np.asarray(model.part_ids)
    pads, tips = [], {}
    for digit_name in ("index", "middle", "pinky", "ring", "thumb"):
        pad_normal = skel.digits[digit_name].pad_normal
        first = {"index": 1, "middle": 4, "pinky": 7, "ring": 10, "thumb": 13}[digit_name]
        for k in range(3):
            ids = np.flatnonzero((part_ids == first + k) & (normals @ pad_normal > 0.5))
            pads.append(ids)
            if k == 2:
                tips[digit_name] = ids
    palm = np.asarray(model.palm_center_ids, dtype=np.int64)
    pads_all = np.unique(np.concatenate(pads))
    return ContactSurfaces(palm=palm, pads=pads_all, tips=tips, grasping=np.unique(np.concatenate([palm, pads_all])))


# ----------------------------------------------------------------------------- distance fields

class SdfGrid:
    """A catalogue object's analytic signed distance on a voxel grid, sampled trilinearly
    (differentiable in the query points). Outside the grid the distance grows with the
    distance to the grid's box, so far-away hands are pulled back."""

    def __init__(self, object_model, resolution_m: float = 0.003, margin_m: float = 0.05, parts: str = "all"):
        lo, hi = object_model.bounds_O_m
        lo, hi = lo - margin_m, hi + margin_m
        n = np.maximum(np.ceil((hi - lo) / resolution_m).astype(int) + 1, 2)
        axes = [np.linspace(lo[k], hi[k], n[k]) for k in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        if parts == "all":
            d = object_model.signed_distance(grid)
        else:  # "usage" / "non_usage": distance to those parts only
            per_part = object_model.part_signed_distances(grid)
            keep = object_model.part_usage if parts == "usage" else ~object_model.part_usage
            d = per_part[:, keep].min(axis=1) if keep.any() else np.full(len(grid), 1.0)
        # grid_sample wants (N, C, D, H, W) with x indexing W: store as [z, y, x].
        vol = d.reshape(n[0], n[1], n[2]).transpose(2, 1, 0)
        self.volume = torch.as_tensor(np.ascontiguousarray(vol), dtype=torch.float32)[None, None]
        self.lo = torch.as_tensor(lo, dtype=torch.float32)
        self.hi = torch.as_tensor(hi, dtype=torch.float32)

    def __call__(self, points: torch.Tensor) -> torch.Tensor:
        """(..., 3) object-frame points → (...) signed distance (m)."""
        shape = points.shape[:-1]
        p = points.reshape(1, -1, 1, 1, 3).float()
        lo, hi = self.lo.to(p), self.hi.to(p)
        inside = torch.minimum(torch.maximum(p, lo), hi)
        g = 2.0 * (inside - lo) / (hi - lo) - 1.0
        d = torch.nn.functional.grid_sample(self.volume.to(p), g, mode="bilinear", align_corners=True)
        outside = torch.linalg.norm(p - inside, dim=-1)
        return (d.reshape(-1) + outside.reshape(-1)).reshape(shape).to(points.dtype)


def nearest_point_distance(query: torch.Tensor, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """For (B, N, 3) query points, the distance to the nearest of (B or 1, M, 3) points, and
    its index (B, N). Differentiable in both, as ``cdist(...).min`` is (through the nearest
    pair only), without that one's backward pass over every pair: the pair search runs
    without the graph, and only the N chosen distances are recorded."""
    nearest, idx = _nearest_points(query, points)
    return torch.linalg.vector_norm(query - nearest, dim=-1), idx


def _nearest_points(query: torch.Tensor, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The nearest of (B or 1, M, 3) points to each (B, N, 3) query point (B, N, 3; in the
    graph) and its index (B, N; searched without it)."""
    with torch.no_grad():
        if points.shape[0] == 1:  # one set for every query: a k-d tree, quicker than the dense search
            q = query.detach().cpu().numpy().reshape(-1, 3).astype(np.float64)
            idx = cKDTree(points[0].detach().cpu().numpy().astype(np.float64)).query(q)[1]
            idx = torch.as_tensor(idx, dtype=torch.long, device=query.device).reshape(query.shape[:2])
        else:
            idx = torch.cdist(query, points).argmin(dim=-1)
    return torch.gather(points.expand(query.shape[0], -1, -1), 1, idx[..., None].expand(-1, -1, 3)), idx


def cloud_signed_distance(query: torch.Tensor, cloud_points: torch.Tensor, cloud_normals: torch.Tensor):
    """Signed distance of (B, N, 3) query points to an oriented cloud (M, 3): the distance to
    the nearest cloud point, negative when the query lies behind that point's normal.
    Returns (distance (B, N), index of the nearest point (B, N))."""
    nearest, idx = _nearest_points(query, cloud_points[None].to(query))
    offset = query - nearest
    dist = torch.linalg.vector_norm(offset, dim=-1)
    normal = cloud_normals.to(query)[idx]
    side = (offset * normal).sum(-1)
    # Inside: the plane distance is the better estimate (the nearest sample may be off to
    # the side); outside: the Euclidean one.
    return torch.where(side < 0, side, dist), idx
