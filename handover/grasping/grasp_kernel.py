"""The antipodal evaluator's inner loops, compiled with numba.

Judging a grasp is a handful of comparisons per object point, and most grasps fail early
(too wide, or the fingers sweep through the object). As numpy array passes over every
(grasp, point) pair that cost ~30 passes of K x M temporaries; a compiled loop per grasp
stops at the first failing point and keeps its sums in registers, which makes the
candidate search several times faster. The semantics are ``antipodal.evaluate_grasps``'s
docstring; the constants below are its reason codes.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

OK = 0
BELOW_TABLE = 1
HITS_TABLE = 2
NOTHING_BETWEEN = 3
NARROW = 4
WIDE = 5
COLLIDES = 6
FEW_CONTACTS = 7
OUTSIDE_CONE = 8
TOUCHES_USAGE = 9
TOO_THIN = 10

REASONS = (
    "",
    "approach from below the table",
    "gripper hits the table",
    "nothing between the fingers",
    "narrower than the fingers close",
    "wider than the fingers open",
    "gripper collides with the object on approach",
    "too little contact",
    "contacts outside the friction cone",
    "touches the human-usage region",
    "contacts on an edge too thin to press on squarely",
)


@njit(cache=True, nogil=True)
def _lowest_corner(X, k, dx, dy, dz, corners_G, support_row):
    """The lowest of corners_G (grasp frame) over the plane whose z row in the object frame
    is support_row, for grasp k of X moved by (dx, dy, dz) (object frame)."""
    a, b, c, d = support_row[0], support_row[1], support_row[2], support_row[3]
    gx = a * X[k, 0, 0] + b * X[k, 1, 0] + c * X[k, 2, 0]
    gy = a * X[k, 0, 1] + b * X[k, 1, 1] + c * X[k, 2, 1]
    gz = a * X[k, 0, 2] + b * X[k, 1, 2] + c * X[k, 2, 2]
    h0 = a * (X[k, 0, 3] + dx) + b * (X[k, 1, 3] + dy) + c * (X[k, 2, 3] + dz) + d
    lowest = np.inf
    for i in range(corners_G.shape[0]):
        lowest = min(lowest, h0 + gx * corners_G[i, 0] + gy * corners_G[i, 1] + gz * corners_G[i, 2])
    return lowest


@njit(cache=True, nogil=True)
def judge_grasps(
    X_OG, group_start, P, N, usage, corners_G, support_row,
    pad_half_y, pad_half_z, open_half, min_width, max_width, approach_clearance, finger_thickness,
    body_half_x, body_half_y, contact_band, min_contact_points, max_contact_z, cos_cone, avoid_usage,
    support_clearance, min_contact_extent,
):
    """Judges grasps X_OG (K, 4, 4) on points P / normals N (M, 3); ``support_row`` is the
    table's z row in O (4,), or empty for no table.

    The grasps come in groups, ``X_OG[group_start[g]:group_start[g + 1]]``, that share
    the closing axis exactly (one seed's approach angles and offsets; the caller makes
    sure: the culling below relies on it). Each group first expresses
    the points that can matter in a frame on that axis: the coordinate along it, the
    normal's component along it (the same for every member) and two in the plane across
    it. It keeps the points that can lie between any member's pads (a slab across the
    axis and a cylinder around it) and those that can meet the swept fingers and body (a
    wider slab); each member is then judged on those alone, at four products a point. A
    group of one is any single grasp.

    Returns reason codes (K,), width, the recentring shift along the closing axis, the
    quality (the worse contact's mean-normal cosine to the closing axis), the contact
    centres (K, 2, 3), the points under the less-loaded pad and the smaller patch's RMS
    radius. Outputs past a grasp's failing check are left 0.

    A contact band narrower than ``min_contact_extent`` in either direction of the pad's
    face is an edge, not a face: the compliant pad wraps round it and presses along the
    edge's own rounded normals, not along the closing axis. Squeezed on its 2 mm edges
    across 24 mm, a knife's blade lying flat was pushed 47 degrees off the closing axis
    by the pads (42 N in, 46 N along the approach) and flipped out of them in the
    handover simulation; a can's lid, a 5-10 mm band, holds.
    """
    K, M = X_OG.shape[0], P.shape[0]
    reason = np.zeros(K, np.int8)
    width = np.zeros(K)
    shift = np.zeros(K)
    quality = np.zeros(K)
    contacts = np.zeros((K, 2, 3))
    support = np.zeros(K, np.int64)
    patch = np.zeros(K)
    has_support = support_row.shape[0] == 4
    pad_radius = math.sqrt(pad_half_y**2 + pad_half_z**2)
    sweep_reach = open_half + max(open_half + finger_thickness, body_half_x)  # |x| before recentring
    # Per group: the kept points' index, coordinates (x along the axis, u and v across it)
    # and, for those between the pads, the normal's x.
    b_idx = np.empty(M, np.int64)
    b_x, b_u, b_v, b_nx = np.empty(M), np.empty(M), np.empty(M), np.empty(M)
    s_x, s_u, s_v = np.empty(M), np.empty(M), np.empty(M)
    for g in range(group_start.shape[0] - 1):
        first, end = group_start[g], group_start[g + 1]
        c0x, c0y, c0z = X_OG[first, 0, 3], X_OG[first, 1, 3], X_OG[first, 2, 3]
        ax, ay, az = X_OG[first, 0, 0], X_OG[first, 1, 0], X_OG[first, 2, 0]  # the shared closing axis
        ux, uy, uz = X_OG[first, 0, 1], X_OG[first, 1, 1], X_OG[first, 2, 1]  # the first member's y, z span the plane
        vx, vy, vz = X_OG[first, 0, 2], X_OG[first, 1, 2], X_OG[first, 2, 2]
        spread = 0.0
        for k in range(first, end):
            spread = max(spread, math.sqrt((X_OG[k, 0, 3] - c0x) ** 2 + (X_OG[k, 1, 3] - c0y) ** 2 + (X_OG[k, 2, 3] - c0z) ** 2))
        near_r2 = (pad_radius + spread) ** 2
        n_b = 0
        n_s = 0
        for m in range(M):
            dx, dy, dz = P[m, 0] - c0x, P[m, 1] - c0y, P[m, 2] - c0z
            x = ax * dx + ay * dy + az * dz
            if abs(x) >= sweep_reach + spread:
                continue
            u = ux * dx + uy * dy + uz * dz
            v = vx * dx + vy * dy + vz * dz
            s_x[n_s], s_u[n_s], s_v[n_s] = x, u, v
            n_s += 1
            if abs(x) < open_half + spread and u * u + v * v < near_r2:
                b_idx[n_b] = m
                b_x[n_b], b_u[n_b], b_v[n_b] = x, u, v
                b_nx[n_b] = ax * N[m, 0] + ay * N[m, 1] + az * N[m, 2]
                n_b += 1
        for k in range(first, end):
            r00, r10, r20 = X_OG[k, 0, 0], X_OG[k, 1, 0], X_OG[k, 2, 0]  # closing axis x in O
            r01, r11, r21 = X_OG[k, 0, 1], X_OG[k, 1, 1], X_OG[k, 2, 1]
            r02, r12, r22 = X_OG[k, 0, 2], X_OG[k, 1, 2], X_OG[k, 2, 2]  # approach z in O
            # This member's frame on the group's: y = yu u + yv v - y0, z likewise, x = x - x0.
            yu, yv = r01 * ux + r11 * uy + r21 * uz, r01 * vx + r11 * vy + r21 * vz
            zu, zv = r02 * ux + r12 * uy + r22 * uz, r02 * vx + r12 * vy + r22 * vz
            ox, oy, oz = X_OG[k, 0, 3] - c0x, X_OG[k, 1, 3] - c0y, X_OG[k, 2, 3] - c0z
            x0 = r00 * ox + r10 * oy + r20 * oz
            y0 = r01 * ox + r11 * oy + r21 * oz
            z0 = r02 * ox + r12 * oy + r22 * oz
            # Width: the fingers stop at the outermost points inside the pads' footprint.
            x_max = -np.inf
            x_min = np.inf
            for i in range(n_b):
                y = yu * b_u[i] + yv * b_v[i] - y0
                z = zu * b_u[i] + zv * b_v[i] - z0
                x = b_x[i] - x0
                if abs(y) < pad_half_y and abs(z) < pad_half_z and abs(x) < open_half:
                    x_max = max(x_max, x)
                    x_min = min(x_min, x)
            if x_max == -np.inf:
                reason[k] = NOTHING_BETWEEN
                continue
            w = x_max - x_min
            s = 0.5 * (x_max + x_min)
            width[k] = w
            shift[k] = s
            if w < min_width:
                reason[k] = NARROW
                continue
            if w > max_width:
                reason[k] = WIDE
                continue
            # Recentred between the contacts (the 2FG7 closes symmetrically), the open
            # gripper must clear the table.
            if has_support and _lowest_corner(X_OG, k, r00 * s, r10 * s, r20 * s, corners_G, support_row) < support_clearance:
                reason[k] = HITS_TABLE
                continue
            # Swept volumes of the approach: the open fingers and the body, from the flange
            # side (x about the recentred TCP).
            collides = False
            xs = x0 + s
            for i in range(n_s):
                ay_ = abs(yu * s_u[i] + yv * s_v[i] - y0)
                z = zu * s_u[i] + zv * s_v[i] - z0
                ax_ = abs(s_x[i] - xs)
                if ay_ < pad_half_y and z < pad_half_z and open_half - approach_clearance < ax_ < open_half + finger_thickness:
                    collides = True
                    break
                if ax_ < body_half_x and ay_ < body_half_y and z < -pad_half_z:
                    collides = True
                    break
            if collides:
                reason[k] = COLLIDES
                continue
            # The contact bands. Only surface that faces a pad bears its load: a flat pad
            # pressing along -x touches points whose normal has a +x component.
            half = 0.5 * w
            touches = False
            # Per pad (+x, -x): point count, and sums of the point and the normal (in O) and
            # of y, y^2, z, z^2 in the pad's plane.
            cnt = np.zeros(2, np.int64)
            sp = np.zeros((2, 3))
            sn = np.zeros((2, 3))
            sy = np.zeros(2)
            syy = np.zeros(2)
            sz = np.zeros(2)
            szz = np.zeros(2)
            for i in range(n_b):
                y = yu * b_u[i] + yv * b_v[i] - y0
                z = zu * b_u[i] + zv * b_v[i] - z0
                x = b_x[i] - x0  # "between" is judged before the recentring
                if not (abs(y) < pad_half_y and abs(z) < pad_half_z and abs(x) < open_half):
                    continue
                x -= s
                if x > half - contact_band and b_nx[i] > 0.2:
                    j = 0
                elif x < -half + contact_band and b_nx[i] < -0.2:
                    j = 1
                else:
                    continue
                m = b_idx[i]
                cnt[j] += 1
                touches = touches or usage[m]
                for c in range(3):
                    sp[j, c] += P[m, c]
                    sn[j, c] += N[m, c]
                sy[j] += y
                syy[j] += y * y
                sz[j] += z
                szz[j] += z * z
            q = np.inf
            radius = np.inf
            extent = np.inf
            deepest = -np.inf
            for j in range(2):
                n = max(cnt[j], 1)
                sign = 1.0 if j == 0 else -1.0
                norm = math.sqrt(sn[j, 0] ** 2 + sn[j, 1] ** 2 + sn[j, 2] ** 2)
                q = min(q, sign * (sn[j, 0] * r00 + sn[j, 1] * r10 + sn[j, 2] * r20) / max(norm, 1e-9))
                var_y, var_z = syy[j] / n - (sy[j] / n) ** 2, szz[j] / n - (sz[j] / n) ** 2
                radius = min(radius, math.sqrt(max(var_y + var_z, 0.0)))
                # A uniform band of extent h has variance h^2 / 12.
                extent = min(extent, math.sqrt(12.0 * max(min(var_y, var_z), 0.0)))
                deepest = max(deepest, sz[j] / n)
                for c in range(3):
                    contacts[k, j, c] = sp[j, c] / n
            quality[k] = q
            support[k] = min(cnt[0], cnt[1])
            patch[k] = radius
            # A rubber pad carries little load near its free edge: the contact's centre must
            # sit some way in from the fingertip's end.
            if min(cnt[0], cnt[1]) < min_contact_points or deepest > max_contact_z:
                reason[k] = FEW_CONTACTS
            elif q < cos_cone:
                reason[k] = OUTSIDE_CONE
            elif avoid_usage and touches:
                reason[k] = TOUCHES_USAGE
            elif extent < min_contact_extent:
                reason[k] = TOO_THIN
    return reason, width, shift, quality, contacts, support, patch


@njit(cache=True)
def line_depths(P, origins, directions, line_radius):
    """For each line (an origin on the surface and a unit direction into the object): the
    farthest point ahead of the origin within ``line_radius`` of the line, its distance
    along the line (0 when none)."""
    S, M = origins.shape[0], P.shape[0]
    out = np.zeros(S)
    r2 = line_radius * line_radius
    for i in range(S):
        ox, oy, oz = origins[i, 0], origins[i, 1], origins[i, 2]
        ux, uy, uz = directions[i, 0], directions[i, 1], directions[i, 2]
        deepest = 0.0
        for m in range(M):
            dx, dy, dz = P[m, 0] - ox, P[m, 1] - oy, P[m, 2] - oz
            along = dx * ux + dy * uy + dz * uz
            if along <= deepest:
                continue
            if dx * dx + dy * dy + dz * dz - along * along < r2:
                deepest = along
        out[i] = deepest
    return out


@njit(cache=True)
def lowest_heights(X_OG, corners_G, support_row):
    """(K,) the lowest of the points corners_G (C, 3, grasp frame) over a plane, for each
    grasp X_OG (K, 4, 4): the plane's z row in the object frame is ``support_row`` (4,)."""
    out = np.empty(X_OG.shape[0])
    for k in range(X_OG.shape[0]):
        out[k] = _lowest_corner(X_OG, k, 0.0, 0.0, 0.0, corners_G, support_row)
    return out


@njit(cache=True)
def min_box_distance(X_OG, centres_G, halves, V):
    """For each grasp k: the smallest signed distance (negative inside) from points V
    (N, 3, object frame) to the boxes centred at centres_G[k] (B, 3, in the grasp's frame
    G at X_OG[k]) with half-extents halves (B, 3)."""
    K, B, N = X_OG.shape[0], halves.shape[0], V.shape[0]
    out = np.empty(K)
    for k in range(K):
        best = np.inf
        for n in range(N):
            dx, dy, dz = V[n, 0] - X_OG[k, 0, 3], V[n, 1] - X_OG[k, 1, 3], V[n, 2] - X_OG[k, 2, 3]
            gx = X_OG[k, 0, 0] * dx + X_OG[k, 1, 0] * dy + X_OG[k, 2, 0] * dz
            gy = X_OG[k, 0, 1] * dx + X_OG[k, 1, 1] * dy + X_OG[k, 2, 1] * dz
            gz = X_OG[k, 0, 2] * dx + X_OG[k, 1, 2] * dy + X_OG[k, 2, 2] * dz
            for b in range(B):
                qx = abs(gx - centres_G[k, b, 0]) - halves[b, 0]
                qy = abs(gy - centres_G[k, b, 1]) - halves[b, 1]
                qz = abs(gz - centres_G[k, b, 2]) - halves[b, 2]
                m = max(qx, qy, qz)
                if m < 0.0:
                    d = m
                else:
                    d = math.sqrt(max(qx, 0.0) ** 2 + max(qy, 0.0) ** 2 + max(qz, 0.0) ** 2)
                if d < best:
                    best = d
        out[k] = best
    return out


_threads = min(2, os.cpu_count() or 1)
_pool: tuple[int, ThreadPoolExecutor] | None = None  # (its size, the pool)
_pool_lock = threading.Lock()  # two grasp searches at once (two stages, or a user's threads) make one pool


def set_num_threads(n: int) -> None:
    """How many threads judge a grasp search's groups (default: up to 2, the cores of the
    machine the project targets). A process that shares its cores with others, as each
    of the benchmark's workers does, uses 1."""
    global _threads
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"the number of grasp-judging threads must be a positive integer, got {n!r}")
    _threads = n


def judge_grasps_threaded(X_OG, group_start, *args):
    """``judge_grasps`` with its groups split over ``set_num_threads`` threads, balanced by
    grasp count (the loops release the GIL); the same answers in the same order."""
    global _pool
    G, K = len(group_start) - 1, len(X_OG)
    if _threads == 1 or G < 2 or K < 512:
        return judge_grasps(X_OG, group_start, *args)
    with _pool_lock:
        if _pool is None or _pool[0] != _threads:
            _pool = (_threads, ThreadPoolExecutor(_threads, thread_name_prefix="grasp-judge"))
        pool = _pool[1]
    cuts = np.unique(np.concatenate([[0], np.searchsorted(group_start, np.arange(1, _threads) * K / _threads), [G]]))
    futures = [pool.submit(judge_grasps, X_OG[group_start[a]:group_start[b]], group_start[a:b + 1] - group_start[a], *args)
               for a, b in zip(cuts[:-1], cuts[1:])]
    parts = [f.result() for f in futures]
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(len(parts[0])))


def warm_up() -> None:
    """Loads the compiled loops (from numba's on-disk cache, or compiles them once, a few
    seconds) so that the first grasp search of a process is not charged for it: called
    when a grasp stage is built."""
    P = np.array([[0.0, 0.0, 0.01], [0.0, 0.0, -0.01]])
    X = np.eye(4)[None]
    judge_grasps(X, np.array([0, 1], np.int64), P, -P * 100, np.zeros(2, np.bool_), np.zeros((1, 3)), np.zeros(0),
                 0.016, 0.0225, 0.02, 0.001, 0.036, 0.002, 0.019, 0.045, 0.0355, 0.002, 3, 0.02, 0.9, True, 0.002, 0.003)
    line_depths(P, P[:1].copy(), -P[:1] * 100, 0.003)
    min_box_distance(X, np.zeros((1, 1, 3)), np.ones((1, 3)), P)
    lowest_heights(X, P, np.zeros(4))
