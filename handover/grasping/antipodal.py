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
    num_seed_points: int = 200  # kept from a pool, after a cheap depth check
    num_seed_pool: int = 1500
    num_approach_angles: int = 12
    # The TCP backed off along the approach, so a pad may cover only the end of a part
    # (a bottle's cap, a rim) without reaching the wider part behind it.
    approach_offsets_m: tuple[float, ...] = (0.0, 0.012, 0.02)
    contact_band_m: float = 0.002  # points this close to a pad face count as in contact
    min_contact_points: int = 3
    min_contact_inset_m: float = 0.002  # contact centre from the fingertip's free end
    avoid_usage_region: bool = True
    # Only approaches whose z component in the support frame is below this are kept
    # (None: any). A table pick uses 0.3: from above or the side, never from below.
    max_approach_up_component: float | None = None
    support_clearance_m: float = 0.002  # every gripper corner stays this far above z = 0
    seed: int = 0


@dataclass(frozen=True)
class GraspEvaluation:
    ok: np.ndarray  # (K,) bool
    X_OG: np.ndarray  # (K, 4, 4), recentred between the contacts
    width_m: np.ndarray
    quality: np.ndarray
    reason: np.ndarray  # (K,) str: "" when ok
    contact_points_O_m: np.ndarray  # (K, 2, 3): centres of the +x and -x pad contacts
    contact_support: np.ndarray  # (K,) int: points under the less-loaded pad
    contact_patch_radius_m: np.ndarray  # (K,) RMS radius of the smaller contact patch


def _frames(centers: np.ndarray, closing: np.ndarray, approach: np.ndarray) -> np.ndarray:
    y = np.cross(approach, closing)
    X = np.zeros((len(centers), 4, 4))
    X[:, :3, 0] = closing
    X[:, :3, 1] = y
    X[:, :3, 2] = approach
    X[:, :3, 3] = centers
    X[:, 3, 3] = 1.0
    return X


def _in_frames(P: np.ndarray, R: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Points P (M,3) in K frames (R (K,3,3), origins c (K,3)): (K, 3, M) float32, one
    row of coordinates per frame, so the survivors of a check are a cheap row selection.

    One GEMM for all frames, which is ~30x faster than a batched einsum here.
    """
    R32 = R.astype(np.float32)
    axes = R32.transpose(0, 2, 1).reshape(-1, 3)  # row 3k + a: frame k's axis a in O
    out = (axes @ P.astype(np.float32).T).reshape(len(R), 3, len(P))
    offset = np.einsum("kba,kb->ka", R32, c.astype(np.float32))  # c expressed in each frame
    return out - offset[:, :, None]


def _patch_rms(mask: np.ndarray, P_O: np.ndarray, x: np.ndarray, count: np.ndarray) -> np.ndarray:
    """RMS radius of each masked patch (K, M) in the pad's plane (perpendicular to the
    closing axis), from GEMM sums: the total spread minus the spread along the axis, whose
    coordinate is x (K, M)."""
    n = np.maximum(count, 1).astype(np.float32)
    m = mask.astype(np.float32)
    mean = (m @ P_O) / n[:, None]
    mean_sq = (m @ np.einsum("mj,mj->m", P_O, P_O)) / n
    mx = np.where(mask, x, 0.0)
    mean_a = mx.sum(axis=1) / n
    mean_a2 = (mx * x).sum(axis=1) / n
    var = (mean_sq - np.einsum("kj,kj->k", mean, mean)) - (mean_a2 - mean_a**2)
    return np.sqrt(np.maximum(var, 0.0)).astype(float)


def evaluate_grasps(
    X_OG: np.ndarray,
    cloud: ObjectPointCloud,
    gripper: GripperGeometry,
    config: GraspSearchConfig = GraspSearchConfig(),
    X_SO: np.ndarray | None = None,
) -> GraspEvaluation:
    """Judges grasps X_OG (K,4,4) on `cloud`. X_SO places the object on a support plane
    z = 0 of frame S (a table); None means no support to keep clear of.

    Checks run cheapest first and each later one only on the candidates still alive.
    """
    X_OG = np.array(X_OG, dtype=float, copy=True)
    K = len(X_OG)
    reason = np.full(K, "", dtype=object)
    width = np.zeros(K)
    quality = np.zeros(K)
    contacts = np.zeros((K, 2, 3))
    support = np.zeros(K, dtype=int)
    patch_radius = np.zeros(K)
    hy, hz = gripper.pad_half_y_m, gripper.pad_half_z_m
    open_half = gripper.max_width_m / 2

    def fail(indices: np.ndarray, mask: np.ndarray, why: str) -> np.ndarray:
        reason[indices[mask]] = why
        return ~mask

    alive = np.arange(K)
    if X_SO is not None and config.max_approach_up_component is not None:
        up = (X_SO[None] @ X_OG)[:, 2, 2]  # z of the approach axis on the support
        alive = alive[fail(alive, up > config.max_approach_up_component, "approach from below the table")]
    if X_SO is not None:
        # Before the costly point transforms: grasps that meet the table wherever the
        # recentring below moves them (at most half the opening along the closing axis).
        slack = np.abs((X_SO[None] @ X_OG[alive])[:, 2, 0]) * open_half
        alive = alive[fail(alive, support_height_m(X_OG[alive], X_SO, gripper) + slack < config.support_clearance_m,
                           "gripper hits the table")]
    # Width: the fingers stop at the outermost points inside the pads' footprint.
    R = X_OG[alive, :3, :3]
    F = _in_frames(cloud.points_O_m, R, X_OG[alive, :3, 3])  # (K', 3, M): x, y, z of each point
    x, y, z = F[:, 0], F[:, 1], F[:, 2]
    between = (np.abs(y) < hy) & (np.abs(z) < hz) & (np.abs(x) < open_half)
    has = between.any(axis=1)
    x_max = np.where(between, x, -np.inf).max(axis=1)
    x_min = np.where(between, x, np.inf).min(axis=1)
    x_max[~has] = 0.0
    x_min[~has] = 0.0
    w = (x_max - x_min).astype(float)
    shift = ((x_max + x_min) / 2).astype(float)
    width[alive] = w
    # Recentre the TCP between the contacts (the 2FG7 closes symmetrically).
    X_OG[alive, :3, 3] += R[:, :, 0] * shift[:, None]
    bad = ~has
    reason[alive[bad]] = "nothing between the fingers"
    narrow = has & (w < gripper.min_width_m + gripper.squeeze_margin_m)
    reason[alive[narrow]] = "narrower than the fingers close"
    wide = has & ~narrow & (w > gripper.max_width_m - 2 * gripper.approach_clearance_m)
    reason[alive[wide]] = "wider than the fingers open"
    keep = ~(bad | narrow | wide)
    if X_SO is not None:  # recentred, the gripper may now meet the table
        keep &= fail(alive, keep & ~clears_support(X_OG[alive], X_SO, gripper, config.support_clearance_m), "gripper hits the table")
    alive, F, between, shift = alive[keep], F[keep], between[keep], shift[keep]
    F[:, 0] -= shift[:, None].astype(np.float32)
    half = (width[alive] / 2).astype(np.float32)
    # Swept volumes of the approach: the open fingers and the body, from the flange side.
    x, y, z = F[:, 0], F[:, 1], F[:, 2]
    ax, ay = np.abs(x), np.abs(y)
    finger_sweep = (ay < hy) & (z < hz) & (ax > open_half - gripper.approach_clearance_m) & (
        ax < open_half + gripper.finger_thickness_m
    )
    body_sweep = (ax < gripper.body_half_x_m) & (ay < gripper.body_half_y_m) & (z < -hz)
    keep = fail(alive, (finger_sweep | body_sweep).any(axis=1), "gripper collides with the object on approach")
    alive, F, between, half = alive[keep], F[keep], between[keep], half[keep]
    x, z = F[:, 0], F[:, 2]
    # Friction cones at the two contact bands.
    # Only surface that faces a pad can bear its load: a flat pad pressing along -x
    # touches points whose normal has a +x component; edges and tangent faces in the
    # band (a box's top rim) carry nothing.
    band = config.contact_band_m
    N32 = cloud.normals_O.astype(np.float32)
    closing_axes = X_OG[alive, :3, 0].astype(np.float32)
    N_x = closing_axes @ N32.T  # (K', M)
    plus = between & (x > half[:, None] - band) & (N_x > 0.2)
    minus = between & (x < -half[:, None] + band) & (N_x < -0.2)
    n_plus = plus.sum(axis=1)
    n_minus = minus.sum(axis=1)
    # A flat pad on an edge or a curved patch presses along its own normal, which the
    # surface supports if it lies inside the cone around the patch's mean normal.

    def mean_normal_cos(mask: np.ndarray, sign: float) -> np.ndarray:
        n_sum = mask.astype(np.float32) @ N32  # (K', 3), summed normals in O: one GEMM
        return sign * np.einsum("kj,kj->k", n_sum, closing_axes) / np.maximum(np.linalg.norm(n_sum, axis=1), 1e-9)

    cos_plus = mean_normal_cos(plus, 1.0)
    cos_minus = mean_normal_cos(minus, -1.0)
    q = np.minimum(cos_plus, cos_minus).astype(float)
    quality[alive] = q
    support[alive] = np.minimum(n_plus, n_minus)
    P32 = cloud.points_O_m.astype(np.float32)
    contacts[alive, 0] = (plus.astype(np.float32) @ P32) / np.maximum(n_plus, 1)[:, None]
    contacts[alive, 1] = (minus.astype(np.float32) @ P32) / np.maximum(n_minus, 1)[:, None]
    # How far each patch spreads over its pad: it decides the torque a grip can resist.
    patch_radius[alive] = np.minimum(_patch_rms(plus, P32, x, n_plus), _patch_rms(minus, P32, x, n_minus))
    few = (n_plus < config.min_contact_points) | (n_minus < config.min_contact_points)
    # A rubber pad carries little load near its free edge: the contact's centre must sit
    # some way in from the fingertip's end (a flat object barely above a table fails).
    z_plus = np.where(plus, z, 0.0).sum(axis=1) / np.maximum(n_plus, 1)
    z_minus = np.where(minus, z, 0.0).sum(axis=1) / np.maximum(n_minus, 1)
    few |= np.maximum(z_plus, z_minus) > hz - config.min_contact_inset_m
    keep = fail(alive, few, "too little contact")
    cos_cone = 1.0 / math.sqrt(1.0 + config.friction_coefficient**2)
    keep &= fail(alive, keep & (q < cos_cone), "contacts outside the friction cone")
    if config.avoid_usage_region:
        touches = ((plus | minus) & cloud.usage_mask[None, :]).any(axis=1)
        keep &= fail(alive, keep & touches, "touches the human-usage region")
    ok = reason == ""
    return GraspEvaluation(
        ok=ok, X_OG=X_OG, width_m=width, quality=quality, reason=reason,
        contact_points_O_m=contacts, contact_support=support, contact_patch_radius_m=patch_radius,
    )


def support_height_m(X_OG: np.ndarray, X_SO: np.ndarray, gripper: GripperGeometry) -> np.ndarray:
    """(K,) the open gripper's lowest point above the support plane z = 0 of S, at X_OG
    on the object lying at X_SO."""
    corners = gripper.box_corners_G(gripper.max_width_m)
    X_SG = X_SO[None] @ np.asarray(X_OG)
    z_S = np.einsum("kj,mj->km", X_SG[:, 2, :3], corners) + X_SG[:, 2, 3][:, None]
    return z_S.min(axis=1)


def clears_support(X_OG: np.ndarray, X_SO: np.ndarray, gripper: GripperGeometry, clearance_m: float) -> np.ndarray:
    """(K,) True where the open gripper at X_OG stays `clearance_m` above the support
    plane z = 0 of S when the object lies at X_SO."""
    return support_height_m(X_OG, X_SO, gripper) >= clearance_m


def _lift_clear_of_support(X_OG: np.ndarray, X_SO: np.ndarray, gripper: GripperGeometry, clearance_m: float) -> np.ndarray:
    """Backs each downward grasp off along its approach until the gripper clears the
    support: a flat object on a table is held by the lower end of the pads only."""
    X_OG = X_OG.copy()
    approach_down = -(X_SO[None] @ X_OG)[:, 2, 2]  # > 0 when the approach points down
    deficit = clearance_m + 1e-4 - support_height_m(X_OG, X_SO, gripper)
    lift = (deficit > 0) & (approach_down > 0.2)
    back_off = np.where(lift, deficit / np.maximum(approach_down, 0.2), 0.0)
    X_OG[:, :3, 3] -= X_OG[:, :3, 2] * back_off[:, None]
    return X_OG


_DEFINITIVE_REASONS = np.array(
    ["wider than the fingers open", "gripper collides with the object on approach", "gripper hits the table",
     "approach from below the table"],
    dtype=object,
)


def _count(reasons: dict[str, int], why: np.ndarray) -> None:
    for r, n in zip(*np.unique(why.astype(str), return_counts=True)):
        reasons[str(r)] = reasons.get(str(r), 0) + int(n)


def _subsample(cloud: ObjectPointCloud, every: int) -> ObjectPointCloud | None:
    if len(cloud.points_O_m) < 4 * 256:
        return None
    sl = slice(None, None, every)
    return ObjectPointCloud(
        cloud.object_id, cloud.points_O_m[sl], cloud.normals_O[sl], cloud.labels[sl], cloud.part_names, cloud.usage_mask[sl]
    )


def sample_antipodal_grasps(
    cloud: ObjectPointCloud,
    gripper: GripperGeometry,
    config: GraspSearchConfig = GraspSearchConfig(),
    X_SO: np.ndarray | None = None,
) -> tuple[list[GraspCandidate], dict[str, int]]:
    """Feasible candidates (best quality first) and a count of why the others failed."""
    rng = np.random.default_rng(config.seed)
    P, N = cloud.points_O_m, cloud.normals_O
    pool = rng.choice(len(P), size=min(config.num_seed_pool, len(P)), replace=False)
    # Closing axis against the seed normal; centre midway to the far side of the object
    # along that line (the outermost point within 3 mm of it).
    # The line's depth is a lower bound of the width the pads meet: seeds deeper than the
    # open fingers cannot fit, so spend the candidates elsewhere. Judged a block of the
    # pool at a time, until enough seeds fit.
    sq_P = np.einsum("mj,mj->m", P, P)
    fits = np.zeros(len(pool), dtype=bool)
    depth = np.zeros(len(pool))
    for start in range(0, len(pool), 500):
        block = pool[start : start + 500]
        P_s, c_s = P[block], -N[block]
        # (p - p_s) . c_s and |p - p_s|^2 for every point and seed, as matrix products.
        along = c_s @ P.T - np.einsum("sj,sj->s", P_s, c_s)[:, None]
        off_sq = sq_P[None, :] - 2.0 * (P_s @ P.T) + np.einsum("sj,sj->s", P_s, P_s)[:, None] - along**2
        on_line = (off_sq < 0.003**2) & (along > 0)
        depth[start : start + len(block)] = np.where(on_line, along, 0.0).max(axis=1)
        fits[start : start + len(block)] = depth[start : start + len(block)] < gripper.max_width_m
        if fits.sum() >= config.num_seed_points:
            break
    evaluated = start + len(block)  # the rest of the pool is neither judged nor counted
    seeds_idx = np.flatnonzero(fits)[: config.num_seed_points]
    closing, depth = -N[pool[seeds_idx]], depth[seeds_idx]
    centers = P[pool[seeds_idx]] + closing * (depth / 2)[:, None]
    # Approach directions perpendicular to the closing axis.
    helper = np.where(np.abs(closing[:, 2:3]) < 0.9, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    u = np.cross(closing, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(closing, u)
    angles = np.arange(config.num_approach_angles) * (2 * math.pi / config.num_approach_angles)
    approach = (np.cos(angles)[None, :, None] * u[:, None, :] + np.sin(angles)[None, :, None] * v[:, None, :]).reshape(-1, 3)
    closing_k = np.repeat(closing, len(angles), axis=0)
    centers_k = np.repeat(centers, len(angles), axis=0)
    offsets = np.asarray(config.approach_offsets_m)
    centers_k = (centers_k[None] - offsets[:, None, None] * approach[None]).reshape(-1, 3)
    closing_k = np.tile(closing_k, (len(offsets), 1))
    approach = np.tile(approach, (len(offsets), 1))
    X = _frames(centers_k, closing_k, approach)
    if X_SO is not None:
        X = _lift_clear_of_support(X, X_SO, gripper, config.support_clearance_m)
    candidates: list[GraspCandidate] = []
    reasons: dict[str, int] = {}
    pruned = int((~fits[:evaluated]).sum())
    if pruned:  # counted as the candidates they would have made
        reasons["wider than the fingers open"] = pruned * config.num_approach_angles * len(config.approach_offsets_m)
    # A coarse pass on a quarter of the points first: what is too wide or collides there
    # is too wide or collides on the whole cloud, so only the rest is judged in full.
    coarse = _subsample(cloud, 4)
    for start in range(0, len(X), 4096):
        chunk = X[start : start + 4096]
        if coarse is not None:
            ev_c = evaluate_grasps(chunk, coarse, gripper, config, X_SO)
            definitive = np.isin(ev_c.reason, _DEFINITIVE_REASONS)
            _count(reasons, ev_c.reason[definitive])
            chunk = chunk[~definitive]
            if not len(chunk):
                continue
        ev = evaluate_grasps(chunk, cloud, gripper, config, X_SO)
        _count(reasons, ev.reason[~ev.ok])
        for k in np.flatnonzero(ev.ok):
            candidates.append(
                GraspCandidate(
                    X_OG=ev.X_OG[k], width_m=float(ev.width_m[k]), quality=float(ev.quality[k]),
                    contact_points_O_m=ev.contact_points_O_m[k], contact_support=int(ev.contact_support[k]),
                    contact_patch_radius_m=float(ev.contact_patch_radius_m[k]),
                )
            )
    candidates.sort(key=lambda g: -g.quality)
    return candidates, reasons
