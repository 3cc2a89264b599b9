"""Fake clients with the vendor method names, for dry runs and tests without hardware.

They stand in for ur_rtde's RTDEControlInterface / RTDEReceiveInterface, the OnRobot
Compute Box's XML-RPC proxy and pyrealsense2, recording what was sent to them. Pass them
to the drivers through their factory arguments (or `HardwareClients` of the station).
"""

from __future__ import annotations

import threading
import time

import numpy as np

Q0 = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])

class FakeRtdeControl:
    """ur_rtde's RTDEControlInterface, recording calls."""

    def __init__(self, frequency_hz=500.0, fail_after=None):
        self.dt = 1.0 / frequency_hz
        self.servo_calls = []  # (time, q, args)
        self.calls = []  # names, in order
        self.fail_after = fail_after
        self._lock = threading.Lock()

    def initPeriod(self):
        return time.monotonic()

    def waitPeriod(self, t_start):
        delay = t_start + self.dt - time.monotonic()
        if delay > 0:
            time.sleep(delay)

    def servoJ(self, q, speed, acceleration, time_s, lookahead_time, gain):
        with self._lock:
            if self.fail_after is not None and len(self.servo_calls) >= self.fail_after:
                raise RuntimeError("RTDE control script is not running")
            self.servo_calls.append((time.monotonic(), np.array(q), (speed, acceleration, time_s, lookahead_time, gain)))
            self.calls.append("servoJ")
        return True

    def servoStop(self, a=10.0):
        with self._lock:
            self.calls.append("servoStop")

    def stopScript(self):
        with self._lock:
            self.calls.append("stopScript")


class FakeRtdeControlPlain:
    """An older ur_rtde without initPeriod/waitPeriod: the loop paces with sleeps."""

    def __init__(self):
        self.inner = FakeRtdeControl()

    def servoJ(self, *args):
        return self.inner.servoJ(*args)

    def servoStop(self):
        self.inner.servoStop()

    def stopScript(self):
        self.inner.stopScript()


class FakeRtdeReceive:
    def __init__(self, q0=Q0):
        self.q = np.array(q0, dtype=float)

    def getActualQ(self):
        return list(self.q)

    def getActualQd(self):
        return [0.01] * 6

    def getActualTCPForce(self):
        return [0.0, 0.0, -11.8, 0.0, 0.0, 0.0]  # the 2FG7's weight, uncompensated


class FakeComputeBox:
    """The Compute Box XML-RPC proxy for one 2FG7 (mm, N, %)."""

    def __init__(self, width_mm=20.0, min_mm=1.0, max_mm=38.0):
        self.width_mm = width_mm
        self.min_mm, self.max_mm = min_mm, max_mm
        self.grips = []
        self.detected = False
        self._lock = threading.Lock()

    def twofg_get_external_width(self, t_index):
        assert t_index == 0
        return self.width_mm

    def twofg_get_min_external_width(self, t_index):
        return self.min_mm

    def twofg_get_max_external_width(self, t_index):
        return self.max_mm

    def twofg_grip_external(self, t_index, width_mm, force_N, speed_pct):
        assert isinstance(width_mm, float) and isinstance(force_N, int) and isinstance(speed_pct, int)
        with self._lock:
            self.grips.append((t_index, width_mm, force_N, speed_pct))
        self.width_mm = width_mm  # an instant gripper
        return 0

    def twofg_get_busy(self, t_index):
        return False

    def twofg_get_grip_detected(self, t_index):
        return self.detected

    def twofg_stop(self, t_index):
        return 0


class FakeRs:
    """Just enough of pyrealsense2 for RealSenseStream."""

    class stream:
        color = "color"
        depth = "depth"

    class format:
        rgb8 = "rgb8"
        z16 = "z16"

    def __init__(self, depth_raw, color, *, depth_scale=0.001, device_serials=("123",), deliver=True):
        self.depth_raw, self.color = depth_raw, color
        self.depth_scale = depth_scale
        self.device_serials = device_serials
        self.deliver = deliver
        self.enabled = []
        self.aligned_to = None
        self.pipelines = []
        rs = self

        class _Frame:
            def __init__(self, data):
                self._data = data

            def __bool__(self):
                return True

            def get_data(self):
                return self._data

        class _Frameset:
            def get_color_frame(self):
                return _Frame(rs.color)

            def get_depth_frame(self):
                return _Frame(rs.depth_raw)

        class _Intrinsics:
            fx, fy, ppx, ppy = 500.0, 500.0, 319.5, 239.5
            width, height = color.shape[1], color.shape[0]

        class _Profile:
            def get_device(self):
                class D:
                    def first_depth_sensor(self):
                        class S:
                            def get_depth_scale(self):
                                return rs.depth_scale

                        return S()

                return D()

            def get_stream(self, s):
                assert s == rs.stream.color

                class P:
                    def as_video_stream_profile(self):
                        return self

                    def get_intrinsics(self):
                        return _Intrinsics()

                return P()

        class pipeline:
            def __init__(self):
                self.started = False
                self.stopped = False
                rs.pipelines.append(self)

            def start(self, config):
                if config.serial is not None and config.serial not in rs.device_serials:
                    raise RuntimeError("No device connected")
                self.started = True
                return _Profile()

            def wait_for_frames(self, timeout_ms=5000):
                if not rs.deliver:
                    time.sleep(timeout_ms / 1000.0)
                    raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
                time.sleep(1.0 / 30.0)
                return _Frameset()

            def stop(self):
                self.stopped = True

        class config:
            def __init__(self):
                self.serial = None

            def enable_device(self, serial):
                self.serial = serial

            def enable_stream(self, *args):
                rs.enabled.append(args)

        class align:
            def __init__(self, to):
                rs.aligned_to = to

            def process(self, frames):
                return frames

        self.pipeline, self.config, self.align = pipeline, config, align
