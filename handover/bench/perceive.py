"""``handover perceive``: hand perception benchmark on rendered receiving hands.

For each trial: sample a receiving hand (both sides, all grasp types), render it with
Drake's VTK renderer from the station's two cameras (table, skin-coloured hand mesh,
sleeved forearm), perceive it from the images only, and compare with the truth.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from handover.hand import ReceivingHand, get_hand_model, sample_receiving_hand
from handover.perception.hand_segmentation import SKIN_RGBA, RgbdView

TABLE_SIZE_M = (1.4, 1.2, 0.05)
TABLE_CENTER_XY_M = (0.35, 0.0)
TABLE_RGBA = (0.62, 0.5, 0.38, 1.0)  # as in the station
SLEEVE_RGBA = (0.2, 0.3, 0.55, 1.0)
FOREARM_RADIUS_M = 0.032


def write_hand_obj(vertices: np.ndarray, faces: np.ndarray, path: str) -> None:
    """An OBJ of a posed hand with per-face normals (Drake's renderer needs normals)."""
    v = np.asarray(vertices, float)
    f = np.asarray(faces, int)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    lines = ["# posed hand"]
    lines += [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in v]
    lines += [f"vn {a:.6f} {b:.6f} {c:.6f}" for a, b, c in n]
    lines += [f"f {a + 1}//{k + 1} {b + 1}//{k + 1} {c + 1}//{k + 1}" for k, (a, b, c) in enumerate(f)]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


@dataclass(frozen=True)
class _Cam:
    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    X_WC: np.ndarray
    near: float
    far: float


def _camera_params(camera) -> _Cam:
    from handover.diagrams.station import camera_info

    info = camera_info(camera)
    X = camera.X_WC.GetDeterministicValue().GetAsMatrix4()
    near, far = camera.depth_range_m
    return _Cam(camera.name, info.width(), info.height(), info.focal_x(), info.focal_y(), info.center_x(), info.center_y(),
                X, near, far)


def render_views(receiving_hand: ReceivingHand, cameras=None, *, forearm: bool = True, depth_noise_m_at_1m: float = 0.0,
                 rng: np.random.Generator | None = None) -> list[RgbdView]:
    """Colour + depth images of a receiving hand over the station's table from each camera
    (default: the station's two D435i), as RgbdViews. ``depth_noise_m_at_1m`` adds a
    D435i-like Gaussian depth noise whose σ grows with the square of the range."""
    from pydrake.geometry import (
        Box, Capsule, ClippingRange, ColorRenderCamera, DepthRange, DepthRenderCamera, GeometryId,
        MakeRenderEngineVtk, Mesh, PerceptionProperties, RenderCameraCore, RenderEngineVtkParams, RenderLabel, Rgba,
    )
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.systems.sensors import CameraInfo, ImageDepth32F, ImageRgba8U

    from handover.diagrams.scenario import default_cameras

    cams = [_camera_params(c) for c in (cameras if cameras is not None else default_cameras())]
    engine = MakeRenderEngineVtk(RenderEngineVtkParams())

    def props(rgba, label):
        p = PerceptionProperties()
        p.AddProperty("phong", "diffuse", Rgba(*rgba))
        p.AddProperty("label", "id", RenderLabel(label))
        return p

    sx, sy, sz = TABLE_SIZE_M
    engine.RegisterVisual(GeometryId.get_new_id(), Box(sx, sy, sz), props(TABLE_RGBA, 1),
                          RigidTransform([TABLE_CENTER_XY_M[0], TABLE_CENTER_XY_M[1], -sz / 2]), False)
    model = get_hand_model(receiving_hand.side)
    with tempfile.TemporaryDirectory() as tmp:
        obj = os.path.join(tmp, "hand.obj")
        write_hand_obj(receiving_hand.vertices_W_m, model.faces, obj)
        engine.RegisterVisual(GeometryId.get_new_id(), Mesh(obj), props(SKIN_RGBA, 2), RigidTransform(), False)
        if forearm:
            wrist = np.asarray(receiving_hand.pose.translation_m, float)
            elbow = np.asarray(receiving_hand.elbow_W_m, float)
            axis = elbow - wrist
            length = float(np.linalg.norm(axis))
            z = axis / length
            # start the sleeve a little behind the wrist crease so it does not swallow the palm
            start = wrist + z * 0.02
            seg = length - 0.02
            R = RotationMatrix.MakeFromOneVector(z, 2)
            engine.RegisterVisual(GeometryId.get_new_id(), Capsule(FOREARM_RADIUS_M, seg), props(SLEEVE_RGBA, 3),
                                  RigidTransform(R, start + z * seg / 2), False)
        views = []
        rng = np.random.default_rng(rng)
        for c in cams:
            info = CameraInfo(c.width, c.height, c.fx, c.fy, c.cx, c.cy)
            core = RenderCameraCore("vtk", info, ClippingRange(0.01, 10.0), RigidTransform())
            engine.UpdateViewpoint(RigidTransform(c.X_WC))
            color = ImageRgba8U(c.width, c.height)
            depth = ImageDepth32F(c.width, c.height)
            engine.RenderColorImage(ColorRenderCamera(core, False), color)
            engine.RenderDepthImage(DepthRenderCamera(core, DepthRange(c.near, c.far)), depth)
            d = np.array(depth.data, dtype=np.float32).reshape(c.height, c.width)
            if depth_noise_m_at_1m > 0:
                fin = np.isfinite(d) & (d > 0)
                d[fin] += (rng.standard_normal(fin.sum()) * depth_noise_m_at_1m * d[fin] ** 2).astype(np.float32)
            views.append(RgbdView(color_rgba=np.array(color.data, dtype=np.uint8).reshape(c.height, c.width, 4),
                                  depth_m=d, fx=c.fx, fy=c.fy, cx=c.cx, cy=c.cy, X_WC=c.X_WC, name=c.name))
    return views
