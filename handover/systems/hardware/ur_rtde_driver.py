"""UR5e driver over RTDE (the ``ur_rtde`` package), as a plain core and a Drake system.

Two layers, after the house rule "a system never holds an algorithm":

* :class:`UrServoLoop` owns the RTDE control/receive interfaces and runs the
  500 Hz ``servoJ`` loop in a thread of its own. The Drake side only exchanges
  targets and measurements with it through lock-protected buffers, so a slow
  diagram step never makes the robot miss a servo cycle (the arrangement
  diffusion_policy uses for its real-robot controller).
* :class:`UrRtdeDriver` is a thin ``LeafSystem``: a periodic discrete update
  pushes the ``position`` input to the loop and copies the latest measurement
  into discrete state; ``state_estimated`` reads that state only.

Safety: every way out of the loop (``stop()``, an exception, a stale target,
interpreter exit) ends with ``servoStop()`` then ``stopScript()``, so a fault
never leaves the arm moving towards an old target.

``ur_rtde`` is optional; it is imported only when no ``rtde_factory`` is given.
"""

from __future__ import annotations

import socket
import threading
import time
import weakref
from typing import Any, Callable, Optional, Tuple

import numpy as np

from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiscreteValues,
    EventStatus,
    LeafSystem,
)

from handover.systems.hardware.errors import DriverLifecycle, HardwareConnectionError, HardwareFaultError

__all__ = [
    "UR5E_NUM_JOINTS",
    "UR5E_MAX_JOINT_SPEED_RAD_S",
    "RTDE_PORT",
    "RtdeFactory",
    "default_rtde_factory",
    "UrServoLoop",
    "UrRtdeDriver",
]

UR5E_NUM_JOINTS = 6
# UR5e datasheet: every joint's maximum speed is 180 deg/s.
UR5E_MAX_JOINT_SPEED_RAD_S = np.pi
# The RTDE interface listens on this TCP port on every e-Series controller.
RTDE_PORT = 30004

RtdeFactory = Callable[[str], Tuple[Any, Any]]


def default_rtde_factory(frequency_hz: float = 500.0) -> RtdeFactory:
    """Returns a factory ``ip -> (RTDEControlInterface, RTDEReceiveInterface)``.

    The import happens here, not at module import, so that the rest of the
    project (and the simulation) never needs ``ur_rtde``. The control
    interface is created at ``frequency_hz`` because its ``waitPeriod`` paces
    to that frequency, which must match the servo loop's rate.
    """
    try:
        import rtde_control  # noqa: PLC0415  (optional dependency)
        import rtde_receive  # noqa: PLC0415
    except ImportError as e:
        raise ImportError(
            "The UR5e hardware driver needs the optional 'ur_rtde' package "
            "(modules rtde_control and rtde_receive): pip install ur_rtde"
        ) from e

    def factory(ip: str):
        rtde_c = rtde_control.RTDEControlInterface(ip, frequency_hz)
        rtde_r = rtde_receive.RTDEReceiveInterface(ip, frequency_hz)
        return rtde_c, rtde_r

    return factory


def _probe_tcp(ip: str, port: int, timeout_s: float, what: str) -> None:
    """Raises HardwareConnectionError unless something accepts TCP at ip:port.

    A plain connect with a timeout is the cheapest check that cannot hang; the
    vendor libraries' own connects may block for much longer on a wrong IP.
    """
    try:
        with socket.create_connection((ip, port), timeout=timeout_s):
            pass
    except OSError as e:
        raise HardwareConnectionError(
            f"no {what} answers at {ip}:{port} within {timeout_s:.1f} s: {e}"
        ) from e


def _make_stop_robot(rtde_c) -> Callable[[], None]:
    """Returns a function that calls servoStop() then stopScript(), once.

    Each step is tried even if the one before raised: after a fault the
    connection may be half gone, and stopping the script is what matters.
    """
    lock = threading.Lock()
    done = [False]

    def stop_robot() -> None:
        with lock:
            if done[0]:
                return
            done[0] = True
        for name in ("servoStop", "stopScript"):
            fn = getattr(rtde_c, name, None)
            if fn is None:
                continue
            try:
                fn()
            except Exception:  # noqa: BLE001
                pass

    return stop_robot


class UrServoLoop:
    """Runs ``servoJ`` at ``rate_hz`` in a background thread (plain Python, no Drake).

    Usage::

        loop = UrServoLoop("192.168.1.10")
        loop.start()
        loop.set_target(q)          # from any thread, as often as you like
        q, v = loop.get_state()     # latest measurement
        loop.stop()

    Each cycle takes the latest target, limits the step so that no joint moves
    faster than ``max_joint_speed_rad_s`` (a target jump becomes a ramp rather
    than a protective stop), calls ``servoJ(q, 0, 0, dt, lookahead, gain)`` and
    reads ``getActualQ()`` / ``getActualQd()``.

    The loop stops the robot (``servoStop`` then ``stopScript``) and ends if
    ``stop()`` is called, if any RTDE call raises or reports failure, or if no
    ``set_target`` call came for ``stale_target_timeout_s`` (the process that
    feeds targets is gone or stuck). Errors are kept; ``raise_if_failed()``
    re-raises them as :class:`HardwareFaultError`. A stopped loop cannot be
    restarted: make a new one (the control script has been stopped).

    Args:
        robot_ip: The controller's address.
        rtde_factory: ``ip -> (rtde_c, rtde_r)``; defaults to ur_rtde's
            interfaces (imported lazily). Tests inject fakes here.
        rate_hz: Servo rate; 500 Hz is the e-Series RTDE rate.
        lookahead_time_s: servoJ lookahead in [0.03, 0.2] s (smoothing).
        gain: servoJ proportional gain in [100, 2000].
        max_joint_speed_rad_s: Per-joint speed limit on the commanded path.
        connect_timeout_s: Limit for the reachability probe.
        stale_target_timeout_s: Stop the robot when targets stop coming.
        rtde_port: Port of the reachability probe (tests point it at a free
            local port).
        probe_connection: Set False to skip the probe (fakes with no socket).
    """

    def __init__(
        self,
        robot_ip: str,
        *,
        rtde_factory: Optional[RtdeFactory] = None,
        rate_hz: float = 500.0,
        lookahead_time_s: float = 0.1,
        gain: float = 300.0,
        max_joint_speed_rad_s: float = UR5E_MAX_JOINT_SPEED_RAD_S,
        connect_timeout_s: float = 3.0,
        stale_target_timeout_s: float = 0.5,
        rtde_port: int = RTDE_PORT,
        probe_connection: bool = True,
    ):
        if rate_hz <= 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        if not 0.03 <= lookahead_time_s <= 0.2:
            raise ValueError(f"lookahead_time_s must be in [0.03, 0.2] (ur_rtde), got {lookahead_time_s}")
        if not 100.0 <= gain <= 2000.0:
            raise ValueError(f"gain must be in [100, 2000] (ur_rtde), got {gain}")
        if max_joint_speed_rad_s <= 0:
            raise ValueError(f"max_joint_speed_rad_s must be positive, got {max_joint_speed_rad_s}")
        self.robot_ip = robot_ip
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.lookahead_time_s = float(lookahead_time_s)
        self.gain = float(gain)
        self.max_joint_speed_rad_s = float(max_joint_speed_rad_s)
        self.stale_target_timeout_s = float(stale_target_timeout_s)

        # Resolve the (optional) import before touching the network, so a
        # missing package is reported as such and not as an unreachable robot.
        factory = rtde_factory if rtde_factory is not None else default_rtde_factory(self.rate_hz)
        if probe_connection:
            _probe_tcp(robot_ip, rtde_port, connect_timeout_s, "UR robot (RTDE)")
        try:
            self._rtde_c, self._rtde_r = factory(robot_ip)
        except Exception as e:  # ur_rtde raises RuntimeError on connect failures
            raise HardwareConnectionError(
                f"could not open the RTDE interfaces of the UR robot at {robot_ip}:{rtde_port}: {e}"
            ) from e

        try:
            q0 = self._read_vector(self._rtde_r.getActualQ, "getActualQ")
            v0 = self._read_vector(self._rtde_r.getActualQd, "getActualQd")
        except Exception as e:
            _make_stop_robot(self._rtde_c)()  # do not leave the control script running
            raise HardwareConnectionError(f"could not read the state of the UR robot at {robot_ip}: {e}") from e
        self._lock = threading.Lock()
        # The initial target is the measured position: starting never jumps.
        self._target = q0.copy()
        self._target_time = time.monotonic()
        self._q = q0
        self._v = v0
        self._wrench = self._read_wrench()
        self._state_time = time.monotonic()
        self._cycles = 0
        self._error: Optional[BaseException] = None
        self._stop_event = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._robot_stopped = False
        self._stop_robot_fn = _make_stop_robot(self._rtde_c)
        # Interpreter exit (or garbage collection) still stops the robot. The
        # finalizer must not hold `self`, so it gets the pieces it needs.
        self._thread_holder: list = []
        self._finalizer = weakref.finalize(
            self, UrServoLoop._finalize, self._stop_event, self._thread_holder, self._stop_robot_fn
        )

    # ---- lifecycle -------------------------------------------------------

    def start(self) -> None:
        """Starts the servo thread, from the current measured position."""
        if self._thread is not None:
            raise RuntimeError("UrServoLoop.start() called twice; a stopped loop cannot restart")
        if self._robot_stopped:
            raise RuntimeError("UrServoLoop was stopped before start(); make a new one")
        q = self._read_vector(self._rtde_r.getActualQ, "getActualQ")
        with self._lock:
            self._target = q.copy()
            self._target_time = time.monotonic()
            self._q = q
        self._thread = threading.Thread(target=self._run, name=f"UrServoLoop({self.robot_ip})", daemon=True)
        self._thread_holder.append(self._thread)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stops the loop and the robot (servoStop, stopScript); joins the thread.

        Safe to call more than once and from any thread but the loop's own.
        """
        self._stop_event.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout_s)
        # If the thread never ran (or is stuck in a call) stop the robot here.
        self._stop_robot()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def started(self) -> bool:
        return self._thread is not None

    @property
    def error(self) -> Optional[BaseException]:
        with self._lock:
            return self._error

    @property
    def cycles(self) -> int:
        """Number of completed servo cycles (for rate checks)."""
        with self._lock:
            return self._cycles

    def raise_if_failed(self) -> None:
        """Re-raises the loop's error, if any, as HardwareFaultError."""
        error = self.error
        if error is not None:
            raise HardwareFaultError(
                f"UR servo loop for {self.robot_ip} stopped the robot: {type(error).__name__}: {error}"
            ) from error

    def __enter__(self) -> "UrServoLoop":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # ---- data exchange ---------------------------------------------------

    def set_target(self, q) -> None:
        """Sets the target joint positions (rad); also counts as a heartbeat."""
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (UR5E_NUM_JOINTS,):
            raise ValueError(f"target must have {UR5E_NUM_JOINTS} joint positions, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"target must be finite, got {q}")
        with self._lock:
            self._target = q.copy()
            self._target_time = time.monotonic()

    def get_state(self) -> Tuple[np.ndarray, np.ndarray]:
        """Returns copies of the latest measured (q, v)."""
        with self._lock:
            return self._q.copy(), self._v.copy()

    def get_wrench(self) -> np.ndarray:
        """The latest TCP wrench [Fx, Fy, Fz, Tx, Ty, Tz] in the base frame (NaN when the
        receive interface offers none)."""
        with self._lock:
            return self._wrench.copy()

    def _read_wrench(self) -> np.ndarray:
        # The e-series' built-in force/torque sensor (ur_rtde getActualTCPForce).
        fn = getattr(self._rtde_r, "getActualTCPForce", None)
        if fn is None:
            return np.full(6, np.nan)
        w = np.asarray(fn(), dtype=float).reshape(-1)
        if w.shape != (6,):
            raise RuntimeError(f"getActualTCPForce() returned {w.shape[0]} values, expected 6")
        return w

    # ---- the loop --------------------------------------------------------

    def _run(self) -> None:
        rtde_c, rtde_r = self._rtde_c, self._rtde_r
        has_period = hasattr(rtde_c, "initPeriod") and hasattr(rtde_c, "waitPeriod")
        max_step = self.max_joint_speed_rad_s * self.dt
        with self._lock:
            q_cmd = self._q.copy()
        next_time = time.monotonic()
        try:
            while not self._stop_event.is_set():
                t_start = rtde_c.initPeriod() if has_period else None
                with self._lock:
                    target = self._target.copy()
                    age = time.monotonic() - self._target_time
                if age > self.stale_target_timeout_s:
                    raise TimeoutError(
                        f"no new target for {age:.3f} s (limit {self.stale_target_timeout_s:.3f} s)"
                    )
                # Velocity limit on the commanded path, per joint.
                q_cmd = q_cmd + np.clip(target - q_cmd, -max_step, max_step)
                ok = rtde_c.servoJ(q_cmd.tolist(), 0.0, 0.0, self.dt, self.lookahead_time_s, self.gain)
                if ok is False:  # ur_rtde returns False when the command was not accepted
                    raise RuntimeError("servoJ was refused by the controller")
                q = self._read_vector(rtde_r.getActualQ, "getActualQ")
                v = self._read_vector(rtde_r.getActualQd, "getActualQd")
                w = self._read_wrench()
                with self._lock:
                    self._q, self._v, self._wrench = q, v, w
                    self._state_time = time.monotonic()
                    self._cycles += 1
                if has_period:
                    rtde_c.waitPeriod(t_start)
                else:
                    next_time += self.dt
                    delay = next_time - time.monotonic()
                    if delay > 0:
                        self._stop_event.wait(delay)
                    elif delay < -self.dt:
                        # Fell behind (e.g. GC pause): do not burst to catch up.
                        next_time = time.monotonic()
        except BaseException as e:  # noqa: BLE001  every fault must stop the robot
            with self._lock:
                self._error = e
        finally:
            self._stop_robot()

    def _stop_robot(self) -> None:
        """servoStop() then stopScript(), once; errors here are swallowed."""
        self._robot_stopped = True
        self._stop_robot_fn()

    @staticmethod
    def _finalize(stop_event: threading.Event, threads: list, stop_robot: Callable[[], None]) -> None:
        # Let the loop finish its cycle first, so no servoJ follows stopScript.
        stop_event.set()
        for thread in threads:
            if thread is not threading.current_thread():
                thread.join(1.0)
        stop_robot()

    @staticmethod
    def _read_vector(fn, name: str) -> np.ndarray:
        value = np.asarray(fn(), dtype=float).reshape(-1)
        if value.shape != (UR5E_NUM_JOINTS,):
            raise RuntimeError(f"{name}() returned {value.shape[0]} values, expected {UR5E_NUM_JOINTS}")
        return value


class UrRtdeDriver(DriverLifecycle, LeafSystem):
    """Drake adapter over a :class:`UrServoLoop`; same ports as the simulated arm.

    Input ports:
        position: 6 commanded joint positions (rad).
    Output ports:
        state_estimated: 12 values, measured q (rad) then v (rad/s).
        tcp_wrench_measured: 6 values, the TCP wrench (N, N m) in the base frame.

    A periodic discrete update (``period_s``) sends ``position`` to the loop
    and copies the loop's latest measurement into discrete state; the same
    handler runs for forced and initialization events. The output reads the
    discrete state only: evaluating it never touches the network or waits.

    The loop is started by ``Start()`` or, lazily, by the first update event;
    ``Stop()`` (also the context manager, and deletion) stops it and the
    robot. pydrake keeps Python systems with ports alive until the
    interpreter exits (pybind11 keep-alive links), so in practice "deletion"
    is interpreter exit, where a ``weakref.finalize`` hook stops the loop:
    call ``Stop()`` explicitly. If the diagram merely stops ticking, the
    loop's stale-target timeout stops the robot. A loop fault raises :class:`HardwareFaultError`
    from the next update event.
    """

    def __init__(self, loop: UrServoLoop, *, period_s: float = 0.008):
        super().__init__()
        if period_s <= 0:
            raise ValueError(f"period_s must be positive, got {period_s}")
        if period_s >= loop.stale_target_timeout_s:
            raise ValueError(
                f"period_s={period_s} must be shorter than the loop's stale-target timeout "
                f"({loop.stale_target_timeout_s} s), or the robot would stop between updates"
            )
        self._loop = loop
        self._period_s = float(period_s)
        q0, v0 = loop.get_state()
        self._position_port = self.DeclareVectorInputPort("position", UR5E_NUM_JOINTS)
        self._state_index = self.DeclareDiscreteState(BasicVector(np.concatenate([q0, v0])))
        self.DeclareStateOutputPort("state_estimated", self._state_index)
        self._wrench_index = self.DeclareDiscreteState(BasicVector(loop.get_wrench()))
        self.DeclareStateOutputPort("tcp_wrench_measured", self._wrench_index)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        # Stop the robot when this system goes away; the callback holds the
        # loop, never the system, so it does not keep the system alive.
        self._finalizer = weakref.finalize(self, loop.stop)

    @property
    def loop(self) -> UrServoLoop:
        return self._loop

    def Start(self) -> None:
        """Starts the servo loop (no-op if it already runs)."""
        if not self._loop.started:
            self._loop.start()

    def Stop(self) -> None:
        """Stops the servo loop and the robot; re-raises nothing."""
        self._loop.stop()

    def _update(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        loop = self._loop
        loop.raise_if_failed()
        q_desired = self._position_port.Eval(context)
        if not loop.started:
            loop.start()
        elif not loop.running:
            raise HardwareFaultError(f"UR servo loop for {loop.robot_ip} was stopped; make a new driver")
        loop.set_target(q_desired)
        q, v = loop.get_state()
        discrete_state.set_value(self._state_index, np.concatenate([q, v]))
        discrete_state.set_value(self._wrench_index, loop.get_wrench())
        return EventStatus.Succeeded()
