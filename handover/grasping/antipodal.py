"""Antipodal grasp candidates for the 2FG7 on an object's point cloud.

A candidate is judged the way the real gripper closes: both fingertips (pads of
32 x 45 mm) close along the gripper's x axis and stop at the outermost object points
inside the pads' footprint (the "slab"). So the width is the slab's extent, the contacts
are its extreme points, and the grasp holds when the surface normals there lie inside
the friction cone of the closing axis. The approach sweeps the open fingers and the body
along the gripper's z axis; any object point in that swept volume is a collision.

Sampling follows the usual antipodal scheme (Dex-Net, GPD): a surface point p1 and its
normal give the closing axis; the grasp centre is midway to the far side; the approach
turns about the closing axis. Pure numpy, vectorised over candidates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover.modelgen import gripper_2fg7
from handover.types import FingerMounting, GraspCandidate, ObjectPointCloud


@dataclass(frozen=True)
class GripperGeometry:
    """The 2FG7 as the grasp evaluator sees it, in the TCP frame G (z approach, x closing)."""

    min_width_m: float
    max_width_m: float
    pad_half_y_m: float = gripper_2fg7.FINGERTIP_SIZE_M[1] / 2
    pad_half_z_m: float = gripper_2fg7.FINGERTIP_SIZE_M[2] / 2
    finger_thickness_m: float = gripper_2fg7.FINGERTIP_SIZE_M[0]
    body_half_x_m: float = gripper_2fg7.BODY_SIZE_M[0] / 2
    body_half_y_m: float = gripper_2fg7.BODY_SIZE_M[1] / 2
    tcp_offset_m: float = gripper_2fg7.TCP_OFFSET_M  # flange to TCP along z
    approach_clearance_m: float = 0.002  # open finger to object, each side
    squeeze_margin_m: float = 0.001  # the fingers must still travel this far at contact

    @staticmethod
    def for_mounting(mounting: FingerMounting | str) -> "GripperGeometry":
        g = gripper_2fg7.mounting_geometry(mounting)
        return GripperGeometry(min_width_m=g.min_width_m, max_width_m=g.max_width_m)

    def box_corners_G(self, width_m: float) -> np.ndarray:
        """Corners of the body and of both fingertip boxes closed to `width_m` (G frame)."""
        hz, hy, t = self.pad_half_z_m, self.pad_half_y_m, self.finger_thickness_m
        corners = []
        for sx in (-1, 1):
            for sy in (-1, 1):
                for z in (-hz, hz):
                    for x in (width_m / 2, width_m / 2 + t):
                        corners.append((sx * x, sy * hy, z))
                for z in (-self.tcp_offset_m, -hz):
                    corners.append((sx * self.body_half_x_m, sy * self.body_half_y_m, z))
        return np.asarray(corners)


@dataclass(frozen=True)
class GraspSearchConfig:
    friction_coefficient: float = 0.5
    num_seed_points: int = 400
    num_approach_angles: int = 12
    contact_band_m: float = 0.002  # points this close to a pad face count as in contact
    min_contact_points: int = 3
    avoid_usage_region: bool = True
    # Only approaches whose z component in the support frame is below this are kept
    # (None: any). A table pick uses 0.3: from above or the side, never from below.
    max_approach_up_component: float | None = None
    support_clearance_m: float = 0.004  # every gripper corner stays this far above z = 0
    seed: int = 0


@dataclass(frozen=True)
class GraspEvaluation:
    ok: np.ndarray  # (K,) bool
    X_OG: np.ndarray  # (K, 4, 4), recentred between the contacts
    width_m: np.ndarray
    quality: np.ndarray
    reason: np.ndarray  # (K,) str: "" when ok


def _frames(centers: np.ndarray, closing: np.ndarray, approach: np.ndarray) -> np.ndarray:
    y = np.cross(approach, closing)
    X = np.zeros((len(centers), 4, 4))
    X[:, :3, 0] = closing
    X[:, :3, 1] = y
    X[:, :3, 2] = approach
    X[:, :3, 3] = centers
    X[:, 3, 3] = 1.0
    return X


def evaluate_grasps(
    X_OG: np.ndarray,
    cloud: ObjectPointCloud,
    gripper: GripperGeometry,
    config: GraspSearchConfig = GraspSearchConfig(),
    X_SO: np.ndarray | None = None,
) -> GraspEvaluation:
    """Judges grasps X_OG (K,4,4) on `cloud`. X_SO places the object on a support plane
    z = 0 of frame S (a table); None means no support to keep clear of."""
    X_OG = np.array(X_OG, dtype=float, copy=True)
    K = len(X_OG)
    P = cloud.points_O_m
    N = cloud.normals_O
    R = X_OG[:, :3, :3]
    c = X_OG[:, :3, 3]
    # Points and normals in each candidate's frame: (K, M, 3).
    P_G = np.einsum("kji,kmj->kmi", R, P[None, :, :] - c[:, None, :])
    hy, hz = gripper.pad_half_y_m, gripper.pad_half_z_m
    open_half = gripper.max_width_m / 2
    in_pads = (np.abs(P_G[..., 1]) < hy) & (np.abs(P_G[..., 2]) < hz)
    between = in_pads & (np.abs(P_G[..., 0]) < open_half)
    reason = np.full(K, "", dtype=object)
    x = P_G[..., 0]
    has = between.any(axis=1)
    reason[~has] = "nothing between the fingers"
    x_max = np.where(between, x, -np.inf).max(axis=1)
    x_min = np.where(between, x, np.inf).min(axis=1)
    width = np.where(has, x_max - x_min, 0.0)
    shift = np.where(has, (x_max + x_min) / 2, 0.0)
    # Recentre the TCP between the contacts (the 2FG7 closes symmetrically).
    X_OG[:, :3, 3] += R[:, :, 0] * shift[:, None]
    x = x - shift[:, None]
    half = width / 2
    too_wide = has & (width > gripper.max_width_m - 2 * gripper.approach_clearance_m)
    too_narrow = has & (width < gripper.min_width_m + gripper.squeeze_margin_m)
    reason[too_narrow & (reason == "")] = "narrower than the fingers close"
    reason[too_wide & (reason == "")] = "wider than the fingers open"
    # Swept volumes of the approach: open fingers and body, from the flange side.
    z = P_G[..., 2]
    ay = np.abs(P_G[..., 1])
    ax = np.abs(x)
    finger_sweep = (ay < hy) & (z < hz) & (ax > open_half - gripper.approach_clearance_m) & (
        ax < open_half + gripper.finger_thickness_m
    )
    # Points between the fingers but beyond the pads' reach are fine; points beside
    # the closed width inside the pad footprint are the contacts, not collisions.
    body_sweep = (ax < gripper.body_half_x_m) & (ay < gripper.body_half_y_m) & (z < -hz)
    collides = (finger_sweep | body_sweep).any(axis=1)
    reason[collides & (reason == "")] = "gripper collides with the object on approach"
    # Friction cones at the two contact bands.
    band = config.contact_band_m
    plus = between & (x > half[:, None] - band)
    minus = between & (x < -half[:, None] + band)
    N_x = np.einsum("kj,mj->km", R[:, :, 0], N)  # normals along the closing axis
    cos_cone = 1.0 / math.sqrt(1.0 + config.friction_coefficient**2)
    n_plus = plus.sum(axis=1)
    n_minus = minus.sum(axis=1)
    cos_plus = np.where(plus, N_x, 0.0).sum(axis=1) / np.maximum(n_plus, 1)
    cos_minus = np.where(minus, -N_x, 0.0).sum(axis=1) / np.maximum(n_minus, 1)
    quality = np.minimum(cos_plus, cos_minus)
    few = (n_plus < config.min_contact_points) | (n_minus < config.min_contact_points)
    reason[few & (reason == "")] = "too little contact"
    reason[(quality < cos_cone) & (reason == "")] = "contacts outside the friction cone"
    if config.avoid_usage_region:
        touches_usage = ((plus | minus) & cloud.usage_mask[None, :]).any(axis=1)
        reason[touches_usage & (reason == "")] = "touches the human-usage region"
    if X_SO is not None:
        corners = gripper.box_corners_G(gripper.max_width_m)
        X_SG = X_SO[None] @ X_OG
        z_S = np.einsum("kj,mj->km", X_SG[:, 2, :3], corners) + X_SG[:, 2, 3][:, None]
        reason[(z_S.min(axis=1) < config.support_clearance_m) & (reason == "")] = "gripper hits the table"
        if config.max_approach_up_component is not None:
            up = X_SG[:, 2, 2]  # z of the approach axis in S
            reason[(up > config.max_approach_up_component) & (reason == "")] = "approach from below the table"
    ok = reason == ""
    return GraspEvaluation(ok=ok, X_OG=X_OG, width_m=width, quality=quality, reason=reason)


def sample_antipodal_grasps(
    cloud: ObjectPointCloud,
    gripper: GripperGeometry,
    config: GraspSearchConfig = GraspSearchConfig(),
    X_SO: np.ndarray | None = None,
) -> tuple[list[GraspCandidate], dict[str, int]]:
    """Feasible candidates (best quality first) and a count of why the others failed."""
    rng = np.random.default_rng(config.seed)
    P, N = cloud.points_O_m, cloud.normals_O
    seeds = rng.choice(len(P), size=min(config.num_seed_points, len(P)), replace=False)
    # Closing axis against the seed normal; centre midway to the far side of the object
    # along that line (the outermost point within 3 mm of it).
    closing = -N[seeds]
    rel = P[None, :, :] - P[seeds][:, None, :]
    along = np.einsum("smj,sj->sm", rel, closing)
    off = np.linalg.norm(rel - along[..., None] * closing[:, None, :], axis=2)
    on_line = (off < 0.003) & (along > 0)
    depth = np.where(on_line, along, 0.0).max(axis=1)
    centers = P[seeds] + closing * (depth / 2)[:, None]
    # Approach directions perpendicular to the closing axis.
    helper = np.where(np.abs(closing[:, 2:3]) < 0.9, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    u = np.cross(closing, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(closing, u)
    angles = np.arange(config.num_approach_angles) * (2 * math.pi / config.num_approach_angles)
    approach = (np.cos(angles)[None, :, None] * u[:, None, :] + np.sin(angles)[None, :, None] * v[:, None, :]).reshape(-1, 3)
    closing_k = np.repeat(closing, len(angles), axis=0)
    centers_k = np.repeat(centers, len(angles), axis=0)
    X = _frames(centers_k, closing_k, approach)
    candidates: list[GraspCandidate] = []
    reasons: dict[str, int] = {}
    for start in range(0, len(X), 512):
        ev = evaluate_grasps(X[start : start + 512], cloud, gripper, config, X_SO)
        for r in ev.reason[~ev.ok]:
            reasons[r] = reasons.get(r, 0) + 1
        for k in np.flatnonzero(ev.ok):
            candidates.append(GraspCandidate(X_OG=ev.X_OG[k], width_m=float(ev.width_m[k]), quality=float(ev.quality[k])))
    candidates.sort(key=lambda g: -g.quality)
    return candidates, reasons
