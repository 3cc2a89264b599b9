"""Hand segmentation from RGB-D views: skin colour ∧ valid depth ∧ height above the table,
then the largest connected component(s), back-projected into the world frame.

Camera convention (Drake's): the camera frame C has +z forward (the optical axis), +x to
the image right, +y down; a pixel (u, v) with depth z (metres along +z) is at
p_C = ((u − cx) z / fx, (v − cy) z / fy, z), and p_W = X_WC · p_C. Depth images use
Drake's values: +inf where the camera got no return (too far), 0 where it was too close;
NaN is treated as no return too.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

# The simulated receiver's skin colour (RGBA, 0..1): a typical light skin tone. The
# receiver's Drake model and the benchmark's renders use this constant, and the default
# colour thresholds below are centred on it (with room for shading and real skin).
SKIN_RGBA: tuple[float, float, float, float] = (0.86, 0.66, 0.55, 1.0)


@dataclass(frozen=True)
class RgbdView:
    """One camera's aligned colour and depth images with its intrinsics and pose.

    ``color_rgba`` uint8 (H, W, 4) or (H, W, 3); ``depth_m`` float32 (H, W) metres along
    the optical axis (+inf / 0 / NaN = no return); ``fx, fy, cx, cy`` pixels; ``X_WC`` the
    camera's pose in the world (4x4, Drake camera frame: +z forward, +x right, +y down)."""

    color_rgba: np.ndarray
    depth_m: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    X_WC: np.ndarray
    name: str = ""

    def __post_init__(self):
        validate_view(self)


@dataclass(frozen=True)
class SegmentationConfig:
    """Tunables of the skin segmentation.

    Colour gate in OpenCV's 8-bit HSV (H 0..180): hue in one of ``hue_ranges``,
    saturation in ``sat_range``, value ≥ ``val_min``. Hue and saturation do not change
    when diffuse shading darkens a surface, so the gate holds across the shaded back of a
    hand. SKIN_RGBA is H ≈ 11, S ≈ 92; the station's wooden table (0.62, 0.5, 0.38) is
    H ≈ 15, S ≈ 98 — the same chromaticity, so the height gate does the rest. ``min_height_m``
    drops points at or below the table top (z = 0 in the world); ``max_height_m`` bounds the
    workspace. Components smaller than ``min_component_px`` or than
    ``component_keep_ratio`` × the largest are dropped. ``max_hand_extent_m``: fused points
    farther than this from the cloud's median are dropped (other skin-coloured things)."""

    hue_ranges: tuple[tuple[int, int], ...] = ((0, 25), (172, 180))
    sat_range: tuple[int, int] = (40, 200)
    val_min: int = 25
    min_height_m: float = 0.008
    max_height_m: float = 1.0
    min_depth_m: float = 0.1
    max_depth_m: float = 3.0
    open_kernel_px: int = 3
    min_component_px: int = 60
    component_keep_ratio: float = 0.25
    max_hand_extent_m: float = 0.16
    # World-frame boxes ((x, y, z) low, (x, y, z) high) whose points are never the hand:
    # the objects the robot knows lie on the table (a wooden handle is skin-coloured too).
    exclude_boxes_W: tuple = ()


@dataclass(frozen=True)
class Segmentation:
    """Per view: the hand mask (and the scene's, ``scene_points``); fused: world points
    (N, 3), the index of the view each came from, and the camera positions in the world."""

    masks: tuple[np.ndarray, ...]
    points_W_m: np.ndarray
    view_index: np.ndarray
    camera_positions_W_m: np.ndarray
    # Per view: the rest above the table (not the hand, not skin, not a known object).
    scene_masks: tuple[np.ndarray, ...] = ()


def validate_view(view: RgbdView) -> None:
    """Clear ValueErrors for corrupt input: shapes, dtypes, intrinsics, pose, all-invalid depth."""
    name = f"RgbdView {view.name!r}" if view.name else "RgbdView"
    c = view.color_rgba
    if not isinstance(c, np.ndarray) or c.ndim != 3 or c.shape[2] not in (3, 4):
        raise ValueError(f"{name}: color_rgba must be an (H, W, 4) or (H, W, 3) array, got shape {np.shape(c)}")
    if c.dtype != np.uint8:
        raise ValueError(f"{name}: color_rgba must be uint8, got {c.dtype}")
    d = view.depth_m
    if not isinstance(d, np.ndarray) or d.ndim not in (2, 3) or (d.ndim == 3 and d.shape[2] != 1):
        raise ValueError(f"{name}: depth_m must be an (H, W) array, got shape {np.shape(d)}")
    if d.shape[:2] != c.shape[:2]:
        raise ValueError(f"{name}: depth_m is {d.shape[:2]} but color_rgba is {c.shape[:2]}; depth must be aligned to colour")
    if not np.issubdtype(d.dtype, np.floating):
        raise ValueError(f"{name}: depth_m must be float metres, got {d.dtype}")
    if np.isnan(d).all():
        raise ValueError(f"{name}: depth_m is all NaN")
    for k in ("fx", "fy", "cx", "cy"):
        v = getattr(view, k)
        if not np.isfinite(v) or (k in ("fx", "fy") and v <= 0):
            raise ValueError(f"{name}: intrinsic {k} must be finite{' and positive' if k in ('fx', 'fy') else ''}, got {v}")
    X = np.asarray(view.X_WC)
    if X.shape != (4, 4) or not np.isfinite(X).all():
        raise ValueError(f"{name}: X_WC must be a finite 4x4 pose, got shape {X.shape}")
    R = X[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-4 or np.linalg.det(R) < 0.99:
        raise ValueError(f"{name}: X_WC's rotation is not a proper rotation matrix")


def skin_mask(color: np.ndarray, config: SegmentationConfig = SegmentationConfig()) -> np.ndarray:
    """Boolean (H, W): pixels whose colour lies in the HSV skin gate."""
    rgb = np.ascontiguousarray(color[..., :3])
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    out = np.zeros(hsv.shape[:2], bool)
    for h_lo, h_hi in config.hue_ranges:
        lo = np.array([h_lo, config.sat_range[0], config.val_min], np.uint8)
        hi = np.array([h_hi, config.sat_range[1], 255], np.uint8)
        out |= cv2.inRange(hsv, lo, hi) > 0
    return out


def backproject(view: RgbdView, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """World points (N, 3) of the given pixels (their depths must be valid)."""
    depth = view.depth_m.reshape(view.depth_m.shape[:2])
    z = depth[rows, cols].astype(np.float64)
    p_C = np.stack(((cols - view.cx) * z / view.fx, (rows - view.cy) * z / view.fy, z), axis=1)
    X = np.asarray(view.X_WC, dtype=np.float64)
    return p_C @ X[:3, :3].T + X[:3, 3]


_RAY_CACHE: dict = {}


def _ray_height_map(view: RgbdView) -> tuple[np.ndarray, float]:
    """(H, W) world-z component of each pixel's ray per metre of depth, and the camera
    height: a pixel's world height is depth · map + z_camera."""
    h, w = view.depth_m.shape[:2]
    X = np.asarray(view.X_WC, dtype=np.float64)
    key = (h, w, view.fx, view.fy, view.cx, view.cy, X.tobytes())
    m = _RAY_CACHE.get(key)
    if m is None:
        u = (np.arange(w) - view.cx) / view.fx
        v = (np.arange(h) - view.cy) / view.fy
        m = (X[2, 0] * u[None, :] + X[2, 1] * v[:, None] + X[2, 2]).astype(np.float32)
        if len(_RAY_CACHE) > 16:
            _RAY_CACHE.clear()
        _RAY_CACHE[key] = m
    return m, float(X[2, 3])


def _in_boxes(view: RgbdView, depth: np.ndarray, valid: np.ndarray, boxes) -> np.ndarray:
    """(H, W) bool: valid pixels whose world point lies inside any of ``boxes``."""
    out = np.zeros(valid.shape, bool)
    vv, uu = np.nonzero(valid)
    if len(vv) == 0:
        return out
    X = np.asarray(view.X_WC, dtype=np.float64)
    z = depth[vv, uu].astype(np.float64)
    p_C = np.stack(((uu - view.cx) / view.fx * z, (vv - view.cy) / view.fy * z, z), axis=1)
    p_W = p_C @ X[:3, :3].T + X[:3, 3]
    inside = np.zeros(len(p_W), bool)
    for lo, hi in boxes:
        inside |= np.all((p_W >= np.asarray(lo)) & (p_W <= np.asarray(hi)), axis=1)
    out[vv[inside], uu[inside]] = True
    return out


def _above_table(view: RgbdView, config: SegmentationConfig) -> np.ndarray:
    """(H, W) bool: pixels with a valid depth whose point lies in the workspace above the
    table, outside the known objects' boxes."""
    depth = view.depth_m.reshape(view.depth_m.shape[:2])
    ray_z, cam_z = _ray_height_map(view)
    with np.errstate(invalid="ignore"):
        height = depth * ray_z + cam_z
        valid = (depth > config.min_depth_m) & (depth < config.max_depth_m)  # False for NaN / inf
        valid &= (height > config.min_height_m) & (height < config.max_height_m)
    if config.exclude_boxes_W:
        valid &= ~_in_boxes(view, depth, valid, config.exclude_boxes_W)
    return valid


def scene_points(view: RgbdView, scene_mask: np.ndarray) -> np.ndarray:
    """World points (N, 3) of a view's ``Segmentation.scene_masks`` entry: above the table,
    neither the hand nor skin-coloured nor a known object; where the forearm is looked for."""
    rows, cols = np.nonzero(scene_mask)
    return backproject(view, rows, cols)


def segment_view(view: RgbdView, config: SegmentationConfig = SegmentationConfig()) -> tuple[np.ndarray, np.ndarray]:
    """(mask (H, W) bool, world points (N, 3)) of the hand in one view."""
    mask, points, _ = _segment_view(view, config)
    return mask, points


def _segment_view(view: RgbdView, config: SegmentationConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``segment_view``'s mask and points, and the view's scene mask (above the table,
    neither the hand nor skin)."""
    above, skin = _above_table(view, config), skin_mask(view.color_rgba, config)
    cand = skin & above
    if config.open_kernel_px > 1:
        k = np.ones((config.open_kernel_px, config.open_kernel_px), np.uint8)
        cand = cv2.morphologyEx(cand.astype(np.uint8), cv2.MORPH_OPEN, k).astype(bool)
    num, labels, stats, _ = cv2.connectedComponentsWithStats(cand.astype(np.uint8), connectivity=8)
    scene = above & ~skin
    if num <= 1:
        return np.zeros_like(cand), np.zeros((0, 3)), scene
    areas = stats[1:, cv2.CC_STAT_AREA]
    largest = areas.max()
    if largest < config.min_component_px:
        return np.zeros_like(cand), np.zeros((0, 3)), scene
    good = np.nonzero((areas >= config.component_keep_ratio * largest) & (areas >= config.min_component_px))[0] + 1
    lut = np.zeros(num, bool)
    lut[good] = True
    mask = lut[labels]
    rows, cols = np.nonzero(mask)
    return mask, backproject(view, rows, cols), scene & ~mask


def segment_hand(views: list[RgbdView], config: SegmentationConfig = SegmentationConfig()) -> Segmentation:
    """Segment every view and fuse the world points into one cloud."""
    masks, clouds, idx, scenes = [], [], [], []
    for i, view in enumerate(views):
        m, p, scene = _segment_view(view, config)
        masks.append(m)
        scenes.append(scene)
        clouds.append(p)
        idx.append(np.full(len(p), i))
    pts = np.concatenate(clouds) if clouds else np.zeros((0, 3))
    vi = np.concatenate(idx) if idx else np.zeros(0, int)
    if len(pts):
        med = np.median(pts, axis=0)
        near = np.linalg.norm(pts - med, axis=1) < config.max_hand_extent_m
        pts, vi = pts[near], vi[near]
    cams = np.array([np.asarray(v.X_WC, float)[:3, 3] for v in views]).reshape(-1, 3)
    return Segmentation(masks=tuple(masks), points_W_m=pts, view_index=vi.astype(int), camera_positions_W_m=cams,
                        scene_masks=tuple(scenes))
