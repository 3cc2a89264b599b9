"""Antipodal grasp candidates for the 2FG7 on an object's point cloud.

A candidate is judged the way the real gripper closes: both fingertips (pads of
32 x 45 mm) close along the gripper's x axis and stop at the outermost object points
inside the pads' footprint (the "slab"). So the width is the slab's extent, the contacts
are its extreme points, and the grasp holds when the surface normals there lie inside
the friction cone of the closing axis. The approach sweeps the open fingers and the body
along the gripper's z axis; any object point in that swept volume is a collision.

Sampling follows the usual antipodal scheme (Dex-Net, GPD): a surface point p1 and its
normal give the closing axis; the grasp centre is midway to the far side; the approach
turns about the closing axis. The per-grasp checks are compiled loops (grasp_kernel).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from handover.grasping import grasp_kernel
from handover.modelgen import gripper_2fg7
from handover.types import FingerMounting, GraspCandidate, ObjectPointCloud


# The 2FG7 is symmetric about its approach axis (body and fingers mirror through it): the
# same grasp with the fingers swapped is the gripper frame turned by pi about z_G.
FINGERS_SWAPPED = np.diag([-1.0, -1.0, 1.0, 1.0])


def same_hold(X_OG_a: np.ndarray, X_OG_b: np.ndarray, position_m: float = 0.005, angle_deg: float = 15.0) -> bool:
    """Whether two grasps hold the object the same way: their TCP frames this near, with
    the fingers as they are or swapped."""
    for X in (np.asarray(X_OG_b, float), np.asarray(X_OG_b, float) @ FINGERS_SWAPPED):
        R = np.asarray(X_OG_a, float)[:3, :3].T @ X[:3, :3]
        angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))
        if np.linalg.norm(np.asarray(X_OG_a, float)[:3, 3] - X[:3, 3]) <= position_m and angle <= angle_deg:
            return True
    return False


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
    # The contact's centre from the fingertip's free end: a flat part on the table (closed
    # scissors' 5 mm blades) is held by the pads' lowest few millimetres, its sampled
    # contact band centred 1-2 mm up.
    min_contact_inset_m: float = 0.001
    avoid_usage_region: bool = True
    # Only approaches whose z component in the support frame is below this are kept
    # (None: any). A table pick uses 0.3: from above or the side, never from below.
    max_approach_up_component: float | None = None
    # Every gripper corner stays this far above z = 0. Lower, more of a flat part lies
    # between the pads: at 2 mm the scissors had no grasp on some point clouds. (The pick's
    # approach runs about 1 mm past its end in the simulation before it settles: a grasp at
    # this limit brushes the table for a moment.)
    support_clearance_m: float = 0.001
    # A pad's contact must span this much in both directions of the pad's face: a thinner
    # band is an edge (``grasp_kernel.judge_grasps``).
    min_contact_extent_m: float = 0.003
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


def evaluate_grasps(
    X_OG: np.ndarray,
    cloud: ObjectPointCloud,
    gripper: GripperGeometry,
    config: GraspSearchConfig = GraspSearchConfig(),
    X_SO: np.ndarray | None = None,
    group_start: np.ndarray | None = None,
) -> GraspEvaluation:
    """Judges grasps X_OG (K,4,4) on `cloud`. X_SO places the object on a support plane
    z = 0 of frame S (a table); None means no support to keep clear of. ``group_start``
    (G + 1,) may mark runs of grasps that share the closing axis exactly, as one seed's
    approach angles and offsets do (``grasp_kernel.judge_grasps``): they are judged
    faster together.

    In order, each check only on the grasps still alive: the approach not from below the
    table; the width (the fingers stop at the outermost points inside the pads'
    footprint), inside what the fingers close and open to; the TCP recentred between the
    contacts (the 2FG7 closes symmetrically) and the open gripper clear of the table; the
    approach's swept volumes (the open fingers and the body, from the flange side) free
    of the object; then the contact bands at both pads: enough points, their centre some
    way in from the fingertip's free end (a rubber pad carries little load at its edge),
    the mean surface normal inside the friction cone of the closing axis (a flat pad on an
    edge or a curved patch presses along its own normal, which the surface supports if it
    lies in the cone), off the human-usage region, and spanning ``min_contact_extent_m``
    both ways across the pad (a face, not an edge). Only surface facing a pad bears
    its load: a flat pad pressing along -x touches points whose normal has a +x component.
    """
    X_OG = np.array(X_OG, dtype=float, copy=True)
    K = len(X_OG)
    code = np.zeros(K, dtype=np.int8)
    width = np.zeros(K)
    quality = np.zeros(K)
    contacts = np.zeros((K, 2, 3))
    support = np.zeros(K, dtype=int)
    patch_radius = np.zeros(K)
    open_half = gripper.max_width_m / 2
    alive = np.arange(K)
    group = np.arange(K) if group_start is None else np.repeat(np.arange(len(group_start) - 1), np.diff(group_start))
    z_rows = None if X_SO is None else _support_z_rows(X_OG, X_SO)
    if X_SO is not None and config.max_approach_up_component is not None:
        below = z_rows[:, 2] > config.max_approach_up_component  # approach's z on the support
        code[below] = grasp_kernel.BELOW_TABLE
        alive = alive[~below]
    if X_SO is not None:
        # Cheaply first: grasps that meet the table wherever the recentring moves them (at
        # most half the opening along the closing axis).
        slack = np.abs(z_rows[alive, 0]) * open_half
        low = support_height_m(X_OG[alive], X_SO, gripper) + slack < config.support_clearance_m
        code[alive[low]] = grasp_kernel.HITS_TABLE
        alive = alive[~low]
    support_row = np.zeros(0) if X_SO is None else np.ascontiguousarray(np.asarray(X_SO, float)[2])
    runs = np.flatnonzero(np.diff(group[alive], prepend=-1, append=-1))  # the surviving groups' starts, and the end
    r_code, r_width, r_shift, r_quality, r_contacts, r_support, r_patch = grasp_kernel.judge_grasps_threaded(
        np.ascontiguousarray(X_OG[alive]), runs.astype(np.int64), np.ascontiguousarray(cloud.points_O_m, dtype=float),
        np.ascontiguousarray(cloud.normals_O, dtype=float), np.ascontiguousarray(cloud.usage_mask, dtype=bool),
        gripper.box_corners_G(gripper.max_width_m), support_row,
        gripper.pad_half_y_m, gripper.pad_half_z_m, open_half,
        gripper.min_width_m + gripper.squeeze_margin_m, gripper.max_width_m - 2 * gripper.approach_clearance_m,
        gripper.approach_clearance_m, gripper.finger_thickness_m, gripper.body_half_x_m, gripper.body_half_y_m,
        config.contact_band_m, config.min_contact_points, gripper.pad_half_z_m - config.min_contact_inset_m,
        1.0 / math.sqrt(1.0 + config.friction_coefficient**2), config.avoid_usage_region, config.support_clearance_m,
        config.min_contact_extent_m,
    )
    code[alive], width[alive], quality[alive] = r_code, r_width, r_quality
    contacts[alive], support[alive], patch_radius[alive] = r_contacts, r_support, r_patch
    X_OG[alive, :3, 3] += X_OG[alive, :3, 0] * r_shift[:, None]
    reason = np.asarray(grasp_kernel.REASONS, dtype=object)[code]
    return GraspEvaluation(
        ok=code == grasp_kernel.OK, X_OG=X_OG, width_m=width, quality=quality, reason=reason,
        contact_points_O_m=contacts, contact_support=support, contact_patch_radius_m=patch_radius,
    )


def support_height_m(X_OG: np.ndarray, X_SO: np.ndarray, gripper: GripperGeometry) -> np.ndarray:
    """(K,) the open gripper's lowest point above the support plane z = 0 of S, at X_OG
    on the object lying at X_SO."""
    return grasp_kernel.lowest_heights(np.ascontiguousarray(X_OG, dtype=float), gripper.box_corners_G(gripper.max_width_m),
                                       np.ascontiguousarray(np.asarray(X_SO, float)[2]))


def _support_z_rows(X_OG: np.ndarray, X_SO: np.ndarray) -> np.ndarray:
    """(K, 4) the z rows of X_SO @ X_OG: all the table checks read (heights, the axes' z)."""
    return np.einsum("j,kjl->kl", np.asarray(X_SO, float)[2], np.asarray(X_OG, float))


def clears_support(X_OG: np.ndarray, X_SO: np.ndarray, gripper: GripperGeometry, clearance_m: float) -> np.ndarray:
    """(K,) True where the open gripper at X_OG stays `clearance_m` above the support
    plane z = 0 of S when the object lies at X_SO."""
    return support_height_m(X_OG, X_SO, gripper) >= clearance_m


def _lift_clear_of_support(X_OG: np.ndarray, X_SO: np.ndarray, gripper: GripperGeometry, clearance_m: float) -> np.ndarray:
    """Backs each downward grasp off along its approach until the gripper clears the
    support: a flat object on a table is held by the lower end of the pads only."""
    X_OG = X_OG.copy()
    approach_down = -_support_z_rows(X_OG, X_SO)[:, 2]  # > 0 when the approach points down
    deficit = clearance_m + 1e-4 - support_height_m(X_OG, X_SO, gripper)
    lift = (deficit > 0) & (approach_down > 0.2)
    back_off = np.where(lift, deficit / np.maximum(approach_down, 0.2), 0.0)
    X_OG[:, :3, 3] -= X_OG[:, :3, 2] * back_off[:, None]
    return X_OG


LEVELLING_MIN_TILT = math.sin(math.radians(3.0))  # closer to level than this: already level
LEVELLING_MAX_TILT = math.sin(math.radians(35.0))  # steeper: a face the pads would not meet level


def _with_levelled_closings(origins: np.ndarray, closing: np.ndarray, up_O: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The seeds' lines (origin, closing axis), each followed by the same line turned
    level with the support (up ``up_O``, object frame) where it is tilted between
    ``LEVELLING_MIN_TILT`` and ``LEVELLING_MAX_TILT``; whether the pads then hold is
    judged like any grasp's."""
    tilt = closing @ up_O
    turn = (np.abs(tilt) > LEVELLING_MIN_TILT) & (np.abs(tilt) < LEVELLING_MAX_TILT)
    level = closing[turn] - tilt[turn, None] * up_O
    level /= np.linalg.norm(level, axis=1, keepdims=True)
    # Interleaved (a seed, its level line, the next seed ...): the seeds used first keep both.
    order = np.argsort(np.concatenate([2 * np.arange(len(closing)), 2 * np.flatnonzero(turn) + 1]), kind="stable")
    return np.concatenate([origins, origins[turn]])[order], np.concatenate([closing, level])[order]


def _count(reasons: dict[str, int], why: np.ndarray) -> None:
    for r, n in Counter(why.tolist()).items():
        reasons[r] = reasons.get(r, 0) + n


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
    origins, closing = P[pool], -N[pool]
    if X_SO is not None:
        # On a support, each seed also closes level with it (when its normal is near
        # level): both fingertips then reach equally low. Tilted with the sampled normal,
        # the lower fingertip meets the table first, and a thin part lying on it (a
        # screwdriver's shaft) is held at the very tips of the pads, where it squeezed out.
        origins, closing = _with_levelled_closings(origins, closing, np.asarray(X_SO, float)[2, :3])
    # The line's depth is a lower bound of the width the pads meet: seeds deeper than the
    # open fingers cannot fit, so the candidates are spent on the first seeds that do.
    depth = grasp_kernel.line_depths(np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(origins, dtype=float),
                                     np.ascontiguousarray(closing, dtype=float), 0.003)
    fits = depth < gripper.max_width_m
    fitting = np.flatnonzero(fits)
    # The seeds' lines up to the last one used are the ones judged (and counted below).
    evaluated = len(fits) if len(fitting) < config.num_seed_points else int(fitting[config.num_seed_points - 1]) + 1
    seeds_idx = fitting[: config.num_seed_points]
    closing, depth = closing[seeds_idx], depth[seeds_idx]
    centers = origins[seeds_idx] + closing * (depth / 2)[:, None]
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
    # Judged seed by seed (one seed's angles and offsets share the closing axis: one group
    # for the evaluator), and listed back in the order above.
    per_seed = len(angles) * len(offsets)
    seed_major = np.arange(len(X)).reshape(len(offsets), len(seeds_idx), len(angles)).transpose(1, 0, 2).ravel()
    ev = evaluate_grasps(X[seed_major], cloud, gripper, config, X_SO, group_start=np.arange(0, len(X) + 1, per_seed))
    _count(reasons, ev.reason[~ev.ok])
    in_order = np.argsort(seed_major)  # where each grasp of X was judged
    for k in in_order[ev.ok[in_order]]:
        candidates.append(
            GraspCandidate(
                X_OG=ev.X_OG[k], width_m=float(ev.width_m[k]), quality=float(ev.quality[k]),
                contact_points_O_m=ev.contact_points_O_m[k], contact_support=int(ev.contact_support[k]),
                contact_patch_radius_m=float(ev.contact_patch_radius_m[k]),
            )
        )
    candidates.sort(key=lambda g: -g.quality)
    return candidates, reasons
