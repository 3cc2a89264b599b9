"""LeafSystem adapter over handover.perception: the receiving hand from the cameras' images."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from handover.diagrams.scenario import CameraConfig
from handover.perception.hand_perception import HandPerceptionConfig, perceive_hand
from handover.perception.hand_segmentation import RgbdView
from handover.systems.requests import RequestGate
from handover.types import HandObservation


class HandPerceptionSystem(LeafSystem):
    """Perceives the receiving hand when a new request arrives.

    Inputs, per camera: `<camera>.color_image` (ImageRgba8U) and `<camera>.depth_image`
    (ImageDepth32F, metres, aligned to colour) — the station's port names — and `request`
    (1: a sequence number from 1; perception reruns only when it changes, in a periodic or forced
    unrestricted update). Output: `hand_observation` (HandObservation, world frame), from
    abstract state, so evaluating it never refits."""

    def __init__(self, cameras: list[CameraConfig], config: HandPerceptionConfig = HandPerceptionConfig(),
                 *, period_s: float = 0.05):
        super().__init__()
        from handover.diagrams.station import camera_info

        if not cameras:
            raise ValueError("HandPerceptionSystem needs at least one CameraConfig")
        self._config = config
        self._cameras = []
        self._color_ports = []
        self._depth_ports = []
        for cam in cameras:
            info = camera_info(cam)
            X_WC = cam.X_WC.GetDeterministicValue().GetAsMatrix4()
            self._cameras.append((cam.name, info.width(), info.height(), info.focal_x(), info.focal_y(),
                                  info.center_x(), info.center_y(), X_WC))
            self._color_ports.append(self.DeclareAbstractInputPort(
                f"{cam.name}.color_image", AbstractValue.Make(ImageRgba8U(info.width(), info.height()))))
            self._depth_ports.append(self.DeclareAbstractInputPort(
                f"{cam.name}.depth_image", AbstractValue.Make(ImageDepth32F(info.width(), info.height()))))
        self._gate = RequestGate(self, self._update, period_s)
        self._result = self.DeclareAbstractState(
            AbstractValue.Make(HandObservation(found=False, reason="no request yet")))
        self.DeclareStateOutputPort("hand_observation", self._result)

    def views(self, context) -> list[RgbdView]:
        """The cameras' current images as RgbdViews (core types)."""
        out = []
        for (name, w, h, fx, fy, cx, cy, X_WC), cp, dp in zip(self._cameras, self._color_ports, self._depth_ports):
            color = cp.Eval(context)
            depth = dp.Eval(context)
            if (color.width(), color.height()) != (w, h) or (depth.width(), depth.height()) != (w, h):
                raise ValueError(
                    f"HandPerceptionSystem: {name} images are {color.width()}x{color.height()} (colour) and "
                    f"{depth.width()}x{depth.height()} (depth); the camera config says {w}x{h}")
            out.append(RgbdView(
                color_rgba=np.array(color.data, dtype=np.uint8, copy=True).reshape(h, w, 4),
                depth_m=np.array(depth.data, dtype=np.float32, copy=True).reshape(h, w),
                fx=fx, fy=fy, cx=cx, cy=cy, X_WC=X_WC, name=name))
        return out

    def _update(self, context, state, seq):
        try:
            result = perceive_hand(self.views(context), self._config)
        except ValueError as e:  # corrupt images: report, do not kill the simulation
            result = HandObservation(found=False, reason=f"hand perception failed on the input images: {e}")
        state.get_mutable_abstract_state(self._result).set_value(result)
