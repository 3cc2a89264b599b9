"""Fit the project's hand model to a segmented hand point cloud, both sides, keep the better.

Method
------
Both sides are fitted in one batch with the RIGHT model: a left hand is the exact mirror
image of a right one (``handover.hand.skeleton``: y → −y, ω ↦ (−ωx, ωy, −ωz)), so a left
hand fitted to points P is a right hand fitted to the mirrored points M·P (cameras
mirrored too). The right-frame result maps back with ``mirror_axis_angle`` and t ↦ M t.

1. **Hypotheses** from PCA of the points: for every side (mirror) and every receiving
   preset (OPEN_PALM / PRECISION / POWER, ``finger_preset``) the preset's template vertex
   PCA axes are aligned to the cloud's, trying the axis sign combinations (4 proper
   rotations; optionally also with the two largest axes swapped, for a compact fist) →
   2 × 3 × 4 (× 2) rigid starts.
2. **Coarse rigid ICP** on all starts at once: robust (Cauchy-weighted) two-sided
   correspondences — observed points → nearest template vertex, camera-facing template
   vertices → nearest observed point — and a weighted Kabsch step per iteration.
   Hypotheses are ranked by the robust two-sided cost; the best ``top_k_per_side`` of each
   side go on.
3. **Articulated refinement** (torch, Adam, batched): root rotation (6D), translation,
   finger articulation as a softmax blend of the three presets' anatomical joint angles
   plus per-joint residual angles (flexion, abduction, twist) with a Gaussian prior and the
   anatomical limits as a penalty, and β (β0 = overall scale and, optionally, the other
   shape coefficients) with an N(0, 1) prior. The data term is robust (Cauchy, scale
   ``robust_scale_m``) and two-sided: observed points → nearest sample of the model
   surface (vertices and face centroids, point-to-plane plus a fraction of the tangential
   offset), and camera-facing model vertices → nearest observed point (self-occlusion is
   ignored; the robust kernel absorbs it). Nearest neighbours, normals and visibility are
   refreshed every ``correspondence_every`` iterations. The LBS runs in ``hand_forward``
   (the model's own buffers, elementwise products; a test checks it equals
   ``HandModel.forward``).
4. The side whose best hypothesis has the lower data cost wins.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch
from scipy.spatial import cKDTree

from handover.hand import limits as hand_limits
from handover.hand import rotations as rot
from handover.hand import skeleton as sk
from handover.hand.model import get_hand_model
from handover.hand.receiving import finger_preset
from handover.pointsets import farthest_point_indices
from handover.torch_threads import torch_threads
from handover.types import Hand, HandPose, ReceivingGraspType

PRESETS: tuple[ReceivingGraspType, ...] = (
    ReceivingGraspType.OPEN_PALM,
    ReceivingGraspType.PRECISION,
    ReceivingGraspType.POWER,
)
_M = np.diag([1.0, -1.0, 1.0])


@dataclass(frozen=True)
class FitConfig:
    """Tunables of the fit (defaults sized for ≤ 0.2 s on 2 CPU cores)."""

    num_points_coarse: int = 100  # observed points used by the rigid ICP stage
    num_points_fine: int = 144  # observed points used by the articulated stage
    voxel_m: float = 0.004  # voxel grid for even sampling across views before subsampling
    num_model_points_coarse: int = 200  # template vertices used by the rigid stage
    try_axis_swap: bool = False  # also try the two largest PCA axes swapped (a compact fist); doubles stage 1
    icp_iterations: int = 8
    top_k_per_side: int = 2
    # Refine the best rigid start of every (side, preset), not only the top k per side: a
    # little slower, and it decides handedness better.
    best_per_preset: bool = True
    iterations: int = 22
    correspondence_every: int = 3  # nearest neighbours are refreshed every this many iterations
    robust_scale_m: float = 0.01
    robust_scale_coarse_m: float = 0.02
    dense_surface: bool = True  # model surface = vertices + face centroids (else vertices only)
    tangential_weight: float = 0.3  # share of the tangential offset kept in point→surface
    weight_model_to_obs: float = 0.5
    residual_sigma_deg: tuple[float, float, float] = (10.0, 5.0, 4.0)  # flex, abd, twist
    beta_sigma: float = 1.0
    fit_all_betas: bool = True  # False: β0 (overall scale) only
    limit_weight: float = 100.0
    lr_rotation: float = 0.02
    lr_translation_m: float = 0.002
    lr_angles_rad: float = 0.03
    lr_blend: float = 0.15
    lr_beta: float = 0.08
    num_threads: int = 1  # intra-op threads; small tensors gain little and spin badly on a busy machine
    # Between two sides whose costs are within `ambiguous_cost_ratio`, prefer the one whose
    # wrist-to-knuckles direction points more at the giver (the robot's base; None: off).
    ambiguous_cost_ratio: float = 0.3
    giver_position_W_m: tuple[float, float, float] | None = (0.0, 0.0, 0.0)
    giver_prior_margin: float = 0.3
    seed: int = 0


@dataclass(frozen=True)
class FitResult:
    side: Hand
    pose: HandPose  # in the world, for ``side``
    vertices_W_m: np.ndarray  # (778, 3)
    keypoints_W_m: np.ndarray  # (21, 3)
    cost: float  # robust two-sided data cost of the winner
    cost_by_side: dict  # Hand -> best data cost of that side
    preset_weights: np.ndarray  # (3,) softmax blend of PRESETS


@dataclass(frozen=True)
class _Static:
    faces: torch.Tensor  # (F, 3) long
    axes: torch.Tensor  # (16, 3, 3) anatomical frames
    presets: torch.Tensor  # (3, 16, 3) anatomical angles
    limits: torch.Tensor  # (15, 3, 2)
    preset_vertices: np.ndarray  # (3, V, 3) rest-root, β = 0
    preset_normals: np.ndarray  # (3, V, 3)
    preset_pca: np.ndarray  # (3, 3, 3) columns = axes by decreasing variance
    preset_centroid: np.ndarray  # (3, 3)
    coarse_ids: np.ndarray  # template vertices used by the rigid stage


def vertex_normals_np(v: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals of one mesh (V, 3)."""
    fn = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    vn = np.zeros_like(v)
    for k in range(3):
        np.add.at(vn, faces[:, k], fn)
    return vn / np.maximum(np.linalg.norm(vn, axis=-1, keepdims=True), 1e-12)


def _farthest_point_ids(points: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    return farthest_point_indices(points, k, first=int(np.random.default_rng(seed).integers(len(points))))


@lru_cache(maxsize=4)
def _static(num_model_points_coarse: int) -> _Static:
    model = get_hand_model(Hand.RIGHT)
    faces = np.asarray(model.faces, np.int64)
    presets = np.stack([hand_limits.theta_to_anatomical_angles(finger_preset(g, Hand.RIGHT), Hand.RIGHT) for g in PRESETS])
    verts, normals, pcas, cents = [], [], [], []
    for g in PRESETS:
        v, _ = model.pose_hand(HandPose(Hand.RIGHT, finger_preset(g, Hand.RIGHT), np.zeros(3)))
        verts.append(v)
        normals.append(vertex_normals_np(v, faces))
        c = v.mean(0)
        _, _, vt = np.linalg.svd(v - c, full_matrices=False)
        pcas.append(vt.T)
        cents.append(c)
    lim = hand_limits.LIMITS_RAD[1:]
    return _Static(
        faces=torch.as_tensor(faces),
        axes=torch.as_tensor(sk.anatomical_axes(), dtype=torch.float32),
        presets=torch.as_tensor(presets, dtype=torch.float32),
        limits=torch.as_tensor(lim, dtype=torch.float32),
        preset_vertices=np.stack(verts),
        preset_normals=np.stack(normals),
        preset_pca=np.stack(pcas),
        preset_centroid=np.stack(cents),
        coarse_ids=_farthest_point_ids(verts[0], num_model_points_coarse),
    )


def subsample_points(points: np.ndarray, n: int, voxel_m: float, rng: np.random.Generator) -> np.ndarray:
    """Even subsampling: one point per voxel (the first), then at most n at random."""
    if voxel_m > 0 and len(points) > n:
        keys = np.floor(points / voxel_m).astype(np.int64)
        keys -= keys.min(0)
        span = keys.max(0) + 1
        flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
        _, first = np.unique(flat, return_index=True)
        points = points[np.sort(first)]
    if len(points) > n:
        points = points[rng.choice(len(points), n, replace=False)]
    return points


# --- stage 1: rigid ICP on all hypotheses -------------------------------------------------


def _pca_axes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = points.mean(0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    return c, vt.T


def _initial_rotations(obs_axes: np.ndarray, model_axes: np.ndarray, try_swap: bool) -> list[np.ndarray]:
    out = []
    perms = [(0, 1, 2)] + ([(1, 0, 2)] if try_swap else [])
    for perm in perms:
        a_o = obs_axes[:, list(perm)]
        for s1 in (1.0, -1.0):
            for s2 in (1.0, -1.0):
                s3 = s1 * s2 * np.linalg.det(a_o) * np.linalg.det(model_axes)
                out.append(a_o @ np.diag([s1, s2, s3]) @ model_axes.T)
    return out


def _kabsch_weighted(src: torch.Tensor, dst: torch.Tensor, w: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Batched weighted Kabsch: R, t minimising Σ w |R src + t − dst|²; src, dst (B, N, 3), w (B, N)."""
    ws = w.sum(1, keepdim=True).clamp_min(1e-9)
    cs = (w[..., None] * src).sum(1) / ws
    cd = (w[..., None] * dst).sum(1) / ws
    h = ((src - cs[:, None]) * w[..., None]).transpose(1, 2) @ (dst - cd[:, None])
    u, _, vt = torch.linalg.svd(h)
    d = torch.sign(torch.linalg.det(vt.transpose(1, 2) @ u.transpose(1, 2)))
    diag = torch.ones_like(cs)
    diag[:, 2] = d
    r = vt.transpose(1, 2) @ torch.diag_embed(diag) @ u.transpose(1, 2)
    t = cd - (r @ cs[..., None]).squeeze(-1)
    return r, t


def _cauchy(d2: torch.Tensor, scale: float) -> torch.Tensor:
    return scale**2 * torch.log1p(d2 / scale**2)


def _rigid_stage(obs_sets: list[np.ndarray], cams_sets: list[np.ndarray], st: _Static, cfg: FitConfig):
    """ICP from PCA starts for every (side, preset, sign) hypothesis. Returns per hypothesis
    (side index, preset index, R, t, cost)."""
    hyps = []  # (side_idx, preset_idx, R0, t0)
    for s_idx, obs in enumerate(obs_sets):
        c_o, a_o = _pca_axes(obs)
        view_dir = c_o - cams_sets[s_idx].mean(0)
        view_dir /= np.linalg.norm(view_dir) + 1e-12
        for g in range(len(PRESETS)):
            for r0 in _initial_rotations(a_o, st.preset_pca[g], cfg.try_axis_swap):
                # the observed centroid lies on the visible surface: start ~1 cm behind it
                t0 = c_o + 0.01 * view_dir - r0 @ st.preset_centroid[g]
                hyps.append((s_idx, g, r0, t0))
    B = len(hyps)
    side_idx = np.array([h[0] for h in hyps])
    preset_idx = np.array([h[1] for h in hyps])
    f32 = torch.float32
    obs_b = torch.as_tensor(np.stack([obs_sets[s] for s in side_idx]), dtype=f32)  # (B, N, 3)
    cams_b = torch.as_tensor(np.stack([cams_sets[s] for s in side_idx]), dtype=f32)  # (B, C, 3)
    ids = st.coarse_ids
    src_v = torch.as_tensor(st.preset_vertices[preset_idx][:, ids], dtype=f32)  # (B, M, 3)
    src_n = torch.as_tensor(st.preset_normals[preset_idx][:, ids], dtype=f32)
    R = torch.as_tensor(np.stack([h[2] for h in hyps]), dtype=f32)
    t = torch.as_tensor(np.stack([h[3] for h in hyps]), dtype=f32)
    scale = cfg.robust_scale_coarse_m
    n_obs = obs_b.shape[1]

    def correspond(R, t):
        mv = src_v @ R.transpose(1, 2) + t[:, None]
        mn = src_n @ R.transpose(1, 2)
        dist = torch.cdist(obs_b, mv)
        d_om, j_om = dist.min(2)  # obs → model
        d_mo, i_mo = dist.min(1)  # model → obs
        d_om, d_mo = d_om.square(), d_mo.square()
        to_cam = cams_b[:, None, :, :] - mv[:, :, None, :]  # (B, M, C, 3)
        vis = ((to_cam * mn[:, :, None, :]).sum(-1) > 0).any(-1).to(f32)  # (B, M)
        return mv, d_om, j_om, d_mo, i_mo, vis

    for _ in range(cfg.icp_iterations):
        mv, d_om, j_om, d_mo, i_mo, vis = correspond(R, t)
        w_om = 1.0 / (1.0 + d_om / scale**2)
        w_mo = cfg.weight_model_to_obs * vis / (1.0 + d_mo / scale**2) * (n_obs / vis.sum(1, keepdim=True).clamp_min(1))
        src = torch.cat((torch.gather(src_v, 1, j_om[..., None].expand(-1, -1, 3)), src_v), 1)
        dst = torch.cat((obs_b, torch.gather(obs_b, 1, i_mo[..., None].expand(-1, -1, 3))), 1)
        R, t = _kabsch_weighted(src, dst, torch.cat((w_om, w_mo), 1))
    _, d_om, _, d_mo, _, vis = correspond(R, t)
    cost = _cauchy(d_om, scale).mean(1) + cfg.weight_model_to_obs * (_cauchy(d_mo, scale) * vis).sum(1) / vis.sum(1).clamp_min(1)
    return side_idx, preset_idx, R.numpy().astype(np.float64), t.numpy().astype(np.float64), cost.numpy()


# --- stage 2: articulated refinement --------------------------------------------------------


def _euler_xyz(a: torch.Tensor) -> torch.Tensor:
    """(..., 3) → (..., 3, 3) Rx(a0) Ry(a1) Rz(a2)."""
    ca, sa = torch.cos(a[..., 0]), torch.sin(a[..., 0])
    cb, sb = torch.cos(a[..., 1]), torch.sin(a[..., 1])
    cc, sc = torch.cos(a[..., 2]), torch.sin(a[..., 2])
    # Rx @ Ry @ Rz written out
    r00 = cb * cc
    r01 = -cb * sc
    r02 = sb
    r10 = ca * sc + sa * sb * cc
    r11 = ca * cc - sa * sb * sc
    r12 = -sa * cb
    r20 = sa * sc - ca * sb * cc
    r21 = sa * cc + ca * sb * sc
    r22 = ca * cb
    return torch.stack((r00, r01, r02, r10, r11, r12, r20, r21, r22), -1).reshape(a.shape[:-1] + (3, 3))


def _mm3(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) @ (..., 3, 3) elementwise (much faster than bmm on tiny matrices)."""
    return (a.unsqueeze(-1) * b.unsqueeze(-3)).sum(-2)


def _mv3(a: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return (a * v.unsqueeze(-2)).sum(-1)


def _chain_levels(parents: tuple[int, ...]):
    """Joint ids by tree depth, if every level's parents are the previous level in order
    (true for MANO's tree: five parallel chains); else None."""
    depth = [0] * len(parents)
    for j, p in enumerate(parents):
        if p >= 0:
            depth[j] = depth[p] + 1
    levels = [[j for j in range(len(parents)) if depth[j] == d] for d in range(max(depth) + 1)]
    if levels[0] != [0]:
        return None
    for k in range(2, len(levels)):
        if [parents[j] for j in levels[k]] != levels[k - 1]:
            return None
    return levels


def hand_forward(model, rmats: torch.Tensor, translation: torch.Tensor, beta: torch.Tensor):
    """The hand layer's LBS (vertices (B, V, 3), keypoints (B, 21, 3)) from local rotation
    matrices (B, 16, 3, 3), written with elementwise products: on a CPU it is several times
    faster than ``HandModel.forward`` for the small batches of the fit. Falls back to
    ``HandModel.forward`` for models with pose correctives or an unusual tree; a test
    checks both agree."""
    levels = _chain_levels(model.parents)
    if getattr(model, "posedirs_flat", None) is not None or levels is None:
        theta6 = torch.cat((rmats[..., :, 0], rmats[..., :, 1]), -1)
        out = model(theta6, translation, beta, rotation="6d")
        return out.vertices, out.keypoints
    b = rmats.shape[0]
    nv, nj = model.v_template.shape[0], model.j_template.shape[0]
    v_shaped = model.v_template + (beta @ model.shapedirs_flat).view(b, nv, 3)
    j_rest = model.j_template + (beta @ model.j_shapedirs_flat).view(b, nj, 3)
    par = list(model.parents[1:])
    rel = j_rest - torch.cat((torch.zeros_like(j_rest[:, :1]), j_rest[:, par]), 1)
    root = levels[0][0]
    gr = [rmats[:, root : root + 1]]
    gt = [j_rest[:, root : root + 1]]
    for ids in levels[1:]:
        pr, pt = gr[-1], gt[-1]
        gr.append(_mm3(pr, rmats[:, ids]))
        gt.append(_mv3(pr, rel[:, ids]) + pt)
    order = [j for lev in levels for j in lev]
    inv = torch.as_tensor(np.argsort(order))
    glob_r = torch.cat(gr, 1)[:, inv]
    glob_t = torch.cat(gt, 1)[:, inv]
    a_t = glob_t - _mv3(glob_r, j_rest)
    a = torch.cat((glob_r, a_t[..., None]), -1).reshape(b, nj, 12)
    per_v = (model.lbs_weights @ a).view(b, nv, 3, 4)
    verts = (per_v[..., :3] * v_shaped[:, :, None, :]).sum(-1) + per_v[..., 3] + translation[:, None]
    joints = glob_t + translation[:, None]
    return verts, torch.cat((joints, verts[:, model.fingertip_ids]), 1)


def _surface_samples(v: torch.Tensor, faces: torch.Tensor, dense: bool, normals: torch.Tensor | None = None):
    """Vertices (and with ``dense`` the face centroids), (B, S, 3), with detached unit normals
    (``normals`` given: reuse them, as between correspondence updates)."""
    if normals is not None:
        if not dense:
            return v, normals
        cen = (v[:, faces[:, 0]] + v[:, faces[:, 1]] + v[:, faces[:, 2]]) / 3.0
        return torch.cat((v, cen), 1), normals
    with torch.no_grad():
        vd = v.detach()
        tri = vd[:, faces]  # (B, F, 3, 3)
        fn = torch.linalg.cross(tri[:, :, 1] - tri[:, :, 0], tri[:, :, 2] - tri[:, :, 0], dim=-1)
        vn = torch.zeros_like(vd)
        for k in range(3):
            vn.index_add_(1, faces[:, k], fn)
        n = torch.cat((vn, fn), 1) if dense else vn
        n = n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    if not dense:
        return v, n
    cen = (v[:, faces[:, 0]] + v[:, faces[:, 1]] + v[:, faces[:, 2]]) / 3.0
    return torch.cat((v, cen), 1), n


def _refine(obs_sets, cams_sets, side_idx, preset_idx, R0, t0, st: _Static, cfg: FitConfig):
    model = get_hand_model(Hand.RIGHT)
    f32 = torch.float32
    B = len(side_idx)
    obs = torch.as_tensor(np.stack([obs_sets[s] for s in side_idx]), dtype=f32)
    cams = torch.as_tensor(np.stack([cams_sets[s] for s in side_idx]), dtype=f32)
    r6 = torch.as_tensor(np.concatenate((R0[:, :, 0], R0[:, :, 1]), 1), dtype=f32).clone().requires_grad_(True)
    t = torch.as_tensor(t0, dtype=f32).clone().requires_grad_(True)
    logits = torch.full((B, 3), -2.0)
    logits[torch.arange(B), torch.as_tensor(preset_idx)] = 2.0
    logits.requires_grad_(True)
    res = torch.zeros(B, 15, 3, requires_grad=True)
    n_beta = sk.NUM_BETAS if cfg.fit_all_betas else 1
    beta_free = torch.zeros(B, n_beta, requires_grad=True)
    opt = torch.optim.Adam(
        [
            {"params": [r6], "lr": cfg.lr_rotation},
            {"params": [t], "lr": cfg.lr_translation_m},
            {"params": [res], "lr": cfg.lr_angles_rad},
            {"params": [logits], "lr": cfg.lr_blend},
            {"params": [beta_free], "lr": cfg.lr_beta},
        ]
    )
    base_lrs = [g["lr"] for g in opt.param_groups]
    sigma = torch.as_tensor(np.radians(cfg.residual_sigma_deg), dtype=f32)
    axes, axes_t = st.axes[1:], st.axes[1:].transpose(-1, -2)
    n_obs = obs.shape[1]
    scale = cfg.robust_scale_m
    tw = cfg.tangential_weight

    corr = [None]
    it_box = [0]
    nv_model = model.v_template.shape[0]
    vid = torch.arange(nv_model)
    sample_corners = torch.cat((torch.stack((vid, vid, vid), 1), st.faces), 0) if cfg.dense_surface else torch.stack((vid, vid, vid), 1)
    side_idx = np.asarray(side_idx)
    trees = [(cKDTree(obs_sets[s]), side_idx == s) for s in np.unique(side_idx)]

    def evaluate(with_priors: bool):
        w = torch.softmax(logits, -1)
        ang = torch.einsum("bk,kjd->bjd", w, st.presets)[:, 1:] + res  # (B, 15, 3)
        r_loc = _mm3(_mm3(axes, _euler_xyz(ang)), axes_t)
        r_root = rot.rotation_6d_to_matrix(r6)[:, None]
        rm = torch.cat((r_root, r_loc), 1)
        beta = torch.zeros(B, sk.NUM_BETAS)
        beta = torch.cat((beta_free, beta[:, n_beta:]), 1)
        verts, _ = hand_forward(model, rm, t, beta)
        refresh = corr[0] is None or it_box[0] % cfg.correspondence_every == 0
        with torch.no_grad():
            if refresh:
                samples, normals = _surface_samples(verts.detach(), st.faces, cfg.dense_surface)
                j_om = torch.cdist(obs, samples).min(2).indices  # (B, N) observed → model surface
                vd = verts.detach().numpy()
                i_mo = np.empty(vd.shape[:2], np.int64)
                for tree, sel in trees:  # (B, V) model vertices → observed, one query per side
                    i_mo[sel] = tree.query(vd[sel].reshape(-1, 3))[1].reshape(-1, vd.shape[1])
                i_mo = torch.as_tensor(i_mo)
                nv = verts.shape[1]
                to_cam = cams[:, None] - verts.detach()[:, :, None]
                vis = ((to_cam * normals[:, :nv, None]).sum(-1) > 0).any(-1).to(f32)
                corr[0] = (j_om, i_mo, normals, vis)
            j_om, i_mo, normals, vis = corr[0]
        corners = sample_corners[j_om]  # (B, N, 3) vertex ids of the matched samples
        s_om = torch.gather(verts, 1, corners.reshape(B, -1, 1).expand(-1, -1, 3)).view(B, -1, 3, 3).mean(2)
        n_om = torch.gather(normals, 1, j_om[..., None].expand(-1, -1, 3))
        r = obs - s_om
        rn = (r * n_om).sum(-1)
        d2_om = rn.square() + tw * (r.square().sum(-1) - rn.square())
        o_mo = torch.gather(obs, 1, i_mo[..., None].expand(-1, -1, 3))
        d2_mo = (verts - o_mo).square().sum(-1)
        data = _cauchy(d2_om, scale).mean(1) + cfg.weight_model_to_obs * (_cauchy(d2_mo, scale) * vis).sum(1) / vis.sum(1).clamp_min(1)
        if not with_priors:
            return data, w, ang, beta
        lo, hi = st.limits[..., 0], st.limits[..., 1]
        lim = (torch.relu(lo - ang) + torch.relu(ang - hi)).square().sum((1, 2))
        prior = ((res / sigma).square().sum((1, 2)) + (beta_free / cfg.beta_sigma).square().sum(1)) / n_obs
        return data + scale**2 * prior + cfg.limit_weight * lim * scale**2, data

    for it in range(cfg.iterations):
        it_box[0] = it
        frac = it / max(cfg.iterations - 1, 1)
        for g, lr in zip(opt.param_groups, base_lrs):
            g["lr"] = lr * (1.0 - 0.7 * frac)
        opt.zero_grad(set_to_none=True)
        total, _ = evaluate(True)
        total.sum().backward()
        opt.step()
    with torch.no_grad():
        corr[0] = None
        data, w, ang, beta = evaluate(False)
    return data.numpy(), w.numpy(), ang, r6.detach(), t.detach(), beta.detach()


def _towards_giver(keypoints: np.ndarray, giver: tuple[float, float, float]) -> float:
    """Cosine between the wrist-to-middle-knuckle direction and the direction to the giver."""
    wrist, knuckle = keypoints[0], keypoints[4]
    a = knuckle - wrist
    g = np.asarray(giver, float) - wrist
    return float(a @ g / max(np.linalg.norm(a) * np.linalg.norm(g), 1e-12))


def fit_hand(points_W_m: np.ndarray, camera_positions_W_m: np.ndarray, config: FitConfig = FitConfig()) -> FitResult:
    """Fit both sides to a hand point cloud (N, 3) seen from cameras at (C, 3); keep the better."""
    pts = np.asarray(points_W_m, dtype=np.float64)
    cams = np.asarray(camera_positions_W_m, dtype=np.float64).reshape(-1, 3)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 10:
        raise ValueError(f"fit_hand needs at least 10 points as an (N, 3) array, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise ValueError("fit_hand: points contain NaN or inf")
    with torch_threads(config.num_threads), torch.enable_grad():
        return _fit(pts, cams, config)


def _fit(pts: np.ndarray, cams: np.ndarray, cfg: FitConfig) -> FitResult:
    rng = np.random.default_rng(cfg.seed)
    st = _static(cfg.num_model_points_coarse)
    fine = subsample_points(pts, cfg.num_points_fine, cfg.voxel_m, rng)
    coarse = fine[rng.choice(len(fine), min(cfg.num_points_coarse, len(fine)), replace=False)]
    sides = (Hand.RIGHT, Hand.LEFT)
    mirror = (np.eye(3), _M)
    coarse_sets = [coarse @ m for m in mirror]
    fine_sets = [fine @ m for m in mirror]
    cam_sets = [cams @ m for m in mirror]

    s_idx, g_idx, R, t, cost = _rigid_stage(coarse_sets, cam_sets, st, cfg)
    keep = []
    for s in range(2):
        if cfg.best_per_preset:
            for g in range(len(PRESETS)):
                ids = np.nonzero((s_idx == s) & (g_idx == g))[0]
                keep.append(int(ids[np.argmin(cost[ids])]))
        else:
            ids = np.nonzero(s_idx == s)[0]
            keep.extend(ids[np.argsort(cost[ids])[: cfg.top_k_per_side]].tolist())
    keep = np.array(keep)
    data, w, ang, r6, t_fit, beta = _refine(fine_sets, cam_sets, s_idx[keep], g_idx[keep], R[keep], t[keep], st, cfg)
    def world_pose(b: int) -> tuple[Hand, HandPose, np.ndarray, np.ndarray]:
        """Candidate b's right-frame result as its side's world pose."""
        side = sides[int(s_idx[keep][b])]
        with torch.no_grad():
            r_root = rot.rotation_6d_to_matrix(r6[b : b + 1]).double()
            r_loc = (st.axes[1:].double() @ _euler_xyz(ang[b : b + 1].double()) @ st.axes[1:].double().transpose(-1, -2))
            theta = rot.matrix_to_axis_angle(torch.cat((r_root[:, None], r_loc), 1))[0].numpy()
        trans = t_fit[b].double().numpy()
        if side == Hand.LEFT:
            theta = theta * sk.AXIS_ANGLE_MIRROR
            trans = trans @ _M
        theta = hand_limits.clamp_pose(theta, side)  # the penalty keeps it inside; make it exact
        pose = HandPose(side=side, theta_rad=theta, translation_m=trans, beta=beta[b].double().numpy())
        v, kp = get_hand_model(side).pose_hand(pose)
        return side, pose, v, kp

    best_by_side, best_index = {}, {}
    for s in range(2):
        ids = np.nonzero(s_idx[keep] == s)[0]
        best_index[sides[s]] = int(ids[np.argmin(data[ids])])
        best_by_side[sides[s]] = float(data[best_index[sides[s]]])
    b = int(np.argmin(data))
    other = best_index[Hand.LEFT] if b == best_index[Hand.RIGHT] else best_index[Hand.RIGHT]
    side, pose, v, kp = world_pose(b)
    if cfg.giver_position_W_m is not None and data[other] < data[b] * (1.0 + cfg.ambiguous_cost_ratio):
        # A mirror-image fit explains the points almost as well: a flat hand fits as the
        # other hand turned end for end. A receiver holds the hand out towards the giver
        # (wrist to knuckles pointing at the robot), so between near-equal fits that wins.
        side_o, pose_o, v_o, kp_o = world_pose(other)
        if _towards_giver(kp_o, cfg.giver_position_W_m) - _towards_giver(kp, cfg.giver_position_W_m) > cfg.giver_prior_margin:
            b, side, pose, v, kp = other, side_o, pose_o, v_o, kp_o
    return FitResult(
        side=side,
        pose=pose,
        vertices_W_m=v,
        keypoints_W_m=kp,
        cost=float(data[b]),
        cost_by_side=best_by_side,
        preset_weights=w[b],
    )
