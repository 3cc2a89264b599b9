"""Intel RealSense D435i RGB-D camera (``pyrealsense2``), as a core and a Drake system.

* :class:`RealSenseStream` is the plain core: a pipeline streaming colour
  (rgb8) and depth (z16) at the same resolution, depth aligned to colour, read
  by a background thread that keeps the latest pair as numpy arrays.
* :class:`RealSenseD435iCamera` is the thin ``LeafSystem`` with the same
  outputs as Drake's ``RgbdSensor`` (+ a world-frame point cloud), filled
  from abstract state by a periodic event; no output calculation ever waits
  on the device.
* :func:`depth_to_points_C` is the pinhole back-projection, pure numpy.

Conventions are Drake's: camera frame C with +z forward, +x right, +y down;
depth in metres with ``kTooClose = 0`` and ``kTooFar = +inf``; RealSense's
"no depth" (0) becomes ``kTooFar``; invalid pixels become ``+inf`` points and
NaN depths NaN points, as ``DepthImageToPointCloud`` does.

``pyrealsense2`` is optional; it is imported only when no ``rs_module`` is given.
"""

from __future__ import annotations

import dataclasses
import threading
import time
import weakref
from typing import Any, Optional

import numpy as np

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.perception import BaseField, Fields, PointCloud
from pydrake.systems.framework import (
    BasicVector,
    Context,
    EventStatus,
    LeafSystem,
    State,
)
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from handover.systems.hardware.errors import DriverLifecycle, HardwareConnectionError, HardwareFaultError

__all__ = [
    "CameraIntrinsics",
    "RgbdFrame",
    "RealSenseStream",
    "RealSenseD435iCamera",
    "depth_to_points_C",
]


@dataclasses.dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the colour stream (pixels); depth is aligned to it."""

    fx: float
    fy: float
    ppx: float
    ppy: float
    width: int
    height: int


@dataclasses.dataclass(frozen=True)
class RgbdFrame:
    """One aligned frame pair.

    Attributes:
        color: HxWx3 uint8, RGB.
        depth_m: HxW float32, metres; no-depth pixels are +inf (Drake's kTooFar).
        seq: Increases by one per frame pair received (0 for the first).
        time_s: ``time.monotonic()`` when the pair was received.
    """

    color: np.ndarray
    depth_m: np.ndarray
    seq: int
    time_s: float


def depth_to_points_C(depth_m: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """Back-projects a depth image into points in the camera frame C.

    Pixel (u column, v row) with depth z maps to
    ``x = (u - cx) z / fx``, ``y = (v - cy) z / fy``, ``z``, matching Drake's
    ``DepthImageToPointCloud``. Depths of 0 (too close / no data), +inf (too
    far) or negative give ``+inf`` points; NaN depths give NaN points.

    Args:
        depth_m: HxW depth in metres (an HxWx1 array is accepted too).
    Returns:
        3xN float array (N = H*W, row-major pixel order), the layout of
        ``PointCloud.xyzs()``.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[:, :, 0]
    if depth.ndim != 2:
        raise ValueError(f"depth must be HxW, got shape {depth.shape}")
    h, w = depth.shape
    u = np.arange(w, dtype=np.float64)[None, :]
    v = np.arange(h, dtype=np.float64)[:, None]
    with np.errstate(invalid="ignore"):
        x = (u - cx) * depth / fx
        y = (v - cy) * depth / fy
    points = np.stack([x, y, depth], axis=0).reshape(3, -1)
    flat = depth.reshape(-1)
    with np.errstate(invalid="ignore"):
        invalid = ~np.isnan(flat) & ~(np.isfinite(flat) & (flat > 0))
    points[:, invalid] = np.inf
    points[:, np.isnan(flat)] = np.nan
    return points


def _import_pyrealsense2():
    try:
        import pyrealsense2  # noqa: PLC0415  (optional dependency)
    except ImportError as e:
        raise ImportError(
            "The RealSense D435i driver needs the optional 'pyrealsense2' package: pip install pyrealsense2"
        ) from e
    return pyrealsense2


class RealSenseStream:
    """Streams aligned colour + depth from one D435i in a background thread (no Drake).

    The constructor starts the pipeline and returns once the first frame pair
    has arrived; it raises :class:`HardwareConnectionError` (naming the
    serial) if the pipeline cannot start or no frames come within
    ``start_timeout_s``. Afterwards, ``latest()`` returns the newest pair
    without waiting. If frames stop for ``start_timeout_s`` the thread ends
    with an error that ``raise_if_failed()`` re-raises.

    Args:
        serial: Device serial number; None takes the first device found.
        rs_module: The ``pyrealsense2`` module or a fake with the same names.
        width, height, fps: Stream mode for both colour and depth.
        start_timeout_s: Limit for the first frame (and for a frame gap).
    """

    _POLL_MS = 200  # short waits so stop() is answered promptly

    def __init__(
        self,
        serial: Optional[str] = None,
        *,
        rs_module: Any = None,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        start_timeout_s: float = 5.0,
    ):
        rs = rs_module if rs_module is not None else _import_pyrealsense2()
        self._rs = rs
        self.serial = serial
        self.width, self.height, self.fps = int(width), int(height), int(fps)
        self.start_timeout_s = float(start_timeout_s)
        self._name = f"RealSense D435i (serial {serial})" if serial else "RealSense D435i (first device found)"

        self._pipeline = rs.pipeline()
        config = rs.config()
        if serial:
            config.enable_device(str(serial))
        config.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self.fps)
        config.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, self.fps)
        try:
            profile = self._pipeline.start(config)
        except Exception as e:  # pyrealsense2 raises RuntimeError("No device connected")
            raise HardwareConnectionError(f"could not start {self._name}: {e}") from e
        try:
            self.depth_scale_m = float(profile.get_device().first_depth_sensor().get_depth_scale())
            intr = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
            self.intrinsics = CameraIntrinsics(
                fx=float(intr.fx), fy=float(intr.fy), ppx=float(intr.ppx), ppy=float(intr.ppy),
                width=int(intr.width), height=int(intr.height),
            )
        except Exception:
            self._pipeline.stop()
            raise
        # Depth is re-projected into the colour camera, so that one set of
        # intrinsics serves both images and the point cloud gets colours.
        self._align = rs.align(rs.stream.color)

        self._lock = threading.Lock()
        self._latest: Optional[RgbdFrame] = None
        self._error: Optional[BaseException] = None
        self._first_frame = threading.Event()
        self._stop_event = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"RealSenseStream({serial})", daemon=True)
        self._thread.start()
        if not self._first_frame.wait(self.start_timeout_s) or self._latest is None:
            self.stop()
            cause = self._error
            raise HardwareConnectionError(
                f"no frames from {self._name} within {self.start_timeout_s:.1f} s"
                + (f": {cause}" if cause else "")
            ) from cause
        self._finalizer = weakref.finalize(self, RealSenseStream._finalize, self._stop_event, self._thread)

    # ---- lifecycle -------------------------------------------------------

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stops the thread (which stops the pipeline) and joins it."""
        self._stop_event.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout_s)

    @staticmethod
    def _finalize(stop_event: threading.Event, thread: threading.Thread) -> None:
        stop_event.set()
        if thread is not threading.current_thread():
            thread.join(2.0)

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def raise_if_failed(self) -> None:
        with self._lock:
            error = self._error
        if error is not None:
            raise HardwareFaultError(f"{self._name} stopped streaming: {type(error).__name__}: {error}") from error

    def __enter__(self) -> "RealSenseStream":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def latest(self) -> Optional[RgbdFrame]:
        """The newest frame pair (arrays are not copied; treat them as read-only)."""
        with self._lock:
            return self._latest

    # ---- the thread ------------------------------------------------------

    def _wait_for_frames(self):
        """Returns a frameset or None after a short timeout."""
        pipeline = self._pipeline
        if hasattr(pipeline, "try_wait_for_frames"):
            ok, frames = pipeline.try_wait_for_frames(self._POLL_MS)
            return frames if ok else None
        try:
            return pipeline.wait_for_frames(self._POLL_MS)
        except RuntimeError:  # pyrealsense2's "Frame didn't arrive within ..."
            return None

    def _run(self) -> None:
        seq = 0
        last_frame_time = time.monotonic()
        try:
            while not self._stop_event.is_set():
                frames = self._wait_for_frames()
                now = time.monotonic()
                if frames is None:
                    if now - last_frame_time > self.start_timeout_s:
                        raise TimeoutError(f"no frames for {now - last_frame_time:.1f} s")
                    continue
                aligned = self._align.process(frames)
                color_frame = aligned.get_color_frame()
                depth_frame = aligned.get_depth_frame()
                if not color_frame or not depth_frame:
                    continue  # an incomplete set; the next one will do
                # Copy out of the librealsense buffers: they are recycled.
                color = np.array(np.asanyarray(color_frame.get_data()), dtype=np.uint8, copy=True)
                raw = np.asanyarray(depth_frame.get_data())
                depth = raw.astype(np.float32) * np.float32(self.depth_scale_m)
                depth[raw == 0] = np.inf  # RealSense "no data" -> Drake's kTooFar
                frame = RgbdFrame(color=color, depth_m=depth, seq=seq, time_s=now)
                seq += 1
                last_frame_time = now
                with self._lock:
                    self._latest = frame
                self._first_frame.set()
        except BaseException as e:  # noqa: BLE001  surfaced on the Drake side
            with self._lock:
                self._error = e
        finally:
            try:
                self._pipeline.stop()
            except Exception:  # noqa: BLE001
                pass


class RealSenseD435iCamera(DriverLifecycle, LeafSystem):
    """Drake adapter over a :class:`RealSenseStream`; outputs like Drake's RgbdSensor.

    Output ports:
        color_image: ``ImageRgba8U`` (alpha 255).
        depth_image: ``ImageDepth32F``, metres; no data = +inf (kTooFar).
        point_cloud: ``PointCloud`` with xyzs and rgbs, in the WORLD frame
            (one point per pixel; invalid pixels are +inf, as Drake does).

    Args:
        stream: A started RealSenseStream (or anything with ``intrinsics``,
            ``latest()``, ``raise_if_failed()`` and ``stop()``).
        X_WC: Pose of the camera frame C (+z forward, +x right, +y down) in W.
        period_s: Period of the update that copies the newest frame into
            abstract state (default 30 Hz, the stream rate). Also runs at
            initialization and for forced events. Frames already copied are
            skipped, so outputs change only when a new frame arrived.

    ``Stop()`` / the context manager / deletion stop the stream.
    """

    def __init__(self, stream: RealSenseStream, X_WC: RigidTransform = RigidTransform(), *, period_s: float = 1.0 / 30.0):
        super().__init__()
        self._stream = stream
        self._X_WC = RigidTransform(X_WC)
        intr = stream.intrinsics
        self._intrinsics = intr
        w, h = intr.width, intr.height
        color0 = ImageRgba8U(w, h)
        depth0 = ImageDepth32F(w, h)
        depth0.mutable_data[:] = np.inf  # nothing seen yet
        cloud0 = PointCloud(w * h, Fields(BaseField.kXYZs | BaseField.kRGBs))
        cloud0.mutable_xyzs()[:] = np.inf
        cloud0.mutable_rgbs()[:] = 0
        self._color_index = self.DeclareAbstractState(Value[ImageRgba8U](color0))
        self._depth_index = self.DeclareAbstractState(Value[ImageDepth32F](depth0))
        self._cloud_index = self.DeclareAbstractState(Value[PointCloud](cloud0))
        # Sequence number of the frame in state (-1: none), so a frame is
        # converted once however often the event fires.
        self._seq_index = self.DeclareDiscreteState(BasicVector([-1.0]))
        self.DeclareStateOutputPort("color_image", self._color_index)
        self.DeclareStateOutputPort("depth_image", self._depth_index)
        self.DeclareStateOutputPort("point_cloud", self._cloud_index)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update)
        self.DeclarePeriodicUnrestrictedUpdateEvent(float(period_s), 0.0, self._update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)
        self._finalizer = weakref.finalize(self, stream.stop)

    @property
    def X_WC(self) -> RigidTransform:
        return RigidTransform(self._X_WC)

    def Stop(self) -> None:
        self._stream.stop()

    def _update(self, context: Context, state: State) -> EventStatus:
        self._stream.raise_if_failed()
        frame = self._stream.latest()
        seq_state = state.get_mutable_discrete_state(self._seq_index)
        if frame is None or frame.seq == int(seq_state.GetAtIndex(0)):
            return EventStatus.DidNothing()
        intr = self._intrinsics
        if frame.color.shape[:2] != (intr.height, intr.width) or frame.depth_m.shape != (intr.height, intr.width):
            raise HardwareFaultError(
                f"frame of shape {frame.color.shape}/{frame.depth_m.shape} does not match the "
                f"{intr.width}x{intr.height} intrinsics"
            )
        color = state.get_mutable_abstract_state(self._color_index).get_mutable_value()
        color.mutable_data[:, :, :3] = frame.color
        color.mutable_data[:, :, 3] = 255
        depth = state.get_mutable_abstract_state(self._depth_index).get_mutable_value()
        depth.mutable_data[:, :, 0] = frame.depth_m

        p_CP = depth_to_points_C(frame.depth_m, intr.fx, intr.fy, intr.ppx, intr.ppy)
        valid = np.all(np.isfinite(p_CP), axis=0)
        p_WP = p_CP.copy()  # invalid (+inf / NaN) points stay as they are
        p_WP[:, valid] = self._X_WC.multiply(p_CP[:, valid])
        cloud = state.get_mutable_abstract_state(self._cloud_index).get_mutable_value()
        cloud.mutable_xyzs()[:] = p_WP
        cloud.mutable_rgbs()[:] = frame.color.reshape(-1, 3).T
        seq_state.SetAtIndex(0, float(frame.seq))
        return EventStatus.Succeeded()
