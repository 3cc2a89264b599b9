"""OnRobot 2FG7 gripper over the Compute Box XML-RPC server, as a core and a Drake system.

* :class:`TwoFG7Client` is the plain core: an ``xmlrpc.client.ServerProxy`` on
  ``http://<ip>:41414/`` with a socket timeout, speaking SI units (metres) to
  its callers and millimetres to the box, and validating commands against the
  box's reported range and OnRobot's force/speed limits.
* :class:`OnRobot2FG7Driver` is the thin ``LeafSystem``. A worker thread polls
  the width at ~50 Hz and sends a grip command only when the commanded width
  or force changed; a periodic event exchanges commands and readings with it.
  No RPC ever runs inside an output calculation or an event handler.

Only the standard library is needed (xmlrpc); no OnRobot package exists.
"""

from __future__ import annotations

import http.client
import math
import socket
import threading
import time
import warnings
import weakref
import xmlrpc.client
from typing import Any, Callable, Optional

from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiscreteValues,
    EventStatus,
    LeafSystem,
)

from handover.systems.hardware.errors import DriverLifecycle, HardwareConnectionError, HardwareFaultError

__all__ = [
    "COMPUTE_BOX_XMLRPC_PORT",
    "TWOFG7_FORCE_RANGE_N",
    "TWOFG7_SPEED_RANGE_PCT",
    "TwoFG7Client",
    "OnRobot2FG7Driver",
]

COMPUTE_BOX_XMLRPC_PORT = 41414
# OnRobot 2FG7 datasheet: grip force 20..140 N; speed is a percentage whose
# lowest accepted value is 10 %.
TWOFG7_FORCE_RANGE_N = (20, 140)
TWOFG7_SPEED_RANGE_PCT = (10, 100)

_MM_PER_M = 1000.0


class _TimeoutTransport(xmlrpc.client.Transport):
    """An XML-RPC transport whose socket has a timeout.

    The stock Transport connects with no timeout, so a Compute Box that
    accepts the connection but never answers would block forever.
    """

    def __init__(self, timeout_s: float):
        super().__init__()
        self._timeout_s = timeout_s

    def make_connection(self, host) -> http.client.HTTPConnection:
        connection = super().make_connection(host)
        connection.timeout = self._timeout_s  # used by connect() and the socket
        return connection


class TwoFG7Client:
    """Talks to one 2FG7 on an OnRobot Compute Box (plain Python, no Drake).

    All widths at this API are in metres (converted to the box's millimetres
    here, at the boundary); forces in newtons; speeds in percent.

    Validation of :meth:`grip_external`:
        * width outside the box's [min, max] external width: refused
          (``ValueError`` naming the range) -- a silently changed width would
          make the gripper crush or drop the object;
        * force outside 20..140 N: clamped, with a ``UserWarning``;
        * speed outside 10..100 %: refused (``ValueError``).

    The RPC calls are serialised by a lock: ``ServerProxy`` is not
    thread-safe.

    Args:
        ip: The Compute Box address.
        proxy_factory: ``url -> proxy`` with the box's method names; defaults
            to a ``ServerProxy`` with a timeout transport. Tests inject fakes.
        connect_timeout_s: Limit for the reachability probe.
        rpc_timeout_s: Socket timeout of each XML-RPC call.
        port: The XML-RPC port (41414 on the Compute Box).
        t_index: Tool index on the box (0 for the first tool).
        probe_connection: Set False to skip the TCP probe (fakes).
    """

    def __init__(
        self,
        ip: str,
        *,
        proxy_factory: Optional[Callable[[str], Any]] = None,
        connect_timeout_s: float = 3.0,
        rpc_timeout_s: float = 3.0,
        port: int = COMPUTE_BOX_XMLRPC_PORT,
        t_index: int = 0,
        probe_connection: bool = True,
    ):
        self.ip = ip
        self.port = int(port)
        self.t_index = int(t_index)
        self.url = f"http://{ip}:{self.port}/"
        self._lock = threading.Lock()
        if probe_connection:
            try:
                with socket.create_connection((ip, self.port), timeout=connect_timeout_s):
                    pass
            except OSError as e:
                raise HardwareConnectionError(
                    f"no OnRobot Compute Box answers at {ip}:{self.port} (XML-RPC) "
                    f"within {connect_timeout_s:.1f} s: {e}"
                ) from e
        if proxy_factory is None:
            def proxy_factory(url: str):
                return xmlrpc.client.ServerProxy(url, transport=_TimeoutTransport(rpc_timeout_s))
        self._proxy = proxy_factory(self.url)
        # The range depends on how the fingers are mounted; read it once here
        # (also our first real RPC, so a box that does not answer fails now).
        self.refresh_width_range()

    def _call(self, name: str, *args):
        """One RPC, with errors turned into messages that name the box."""
        with self._lock:
            try:
                return getattr(self._proxy, name)(*args)
            except (OSError, http.client.HTTPException, xmlrpc.client.ProtocolError) as e:
                # socket.timeout is an OSError.
                raise HardwareConnectionError(
                    f"OnRobot Compute Box at {self.ip}:{self.port} failed on {name}{args}: {e}"
                ) from e

    # ---- readings (metres) ----------------------------------------------

    def refresh_width_range(self) -> None:
        """Re-reads the min/max external width from the box."""
        self.min_external_width_m = float(self._call("twofg_get_min_external_width", self.t_index)) / _MM_PER_M
        self.max_external_width_m = float(self._call("twofg_get_max_external_width", self.t_index)) / _MM_PER_M

    def get_external_width_m(self) -> float:
        return float(self._call("twofg_get_external_width", self.t_index)) / _MM_PER_M

    def get_min_external_width_m(self) -> float:
        return float(self._call("twofg_get_min_external_width", self.t_index)) / _MM_PER_M

    def get_max_external_width_m(self) -> float:
        return float(self._call("twofg_get_max_external_width", self.t_index)) / _MM_PER_M

    def is_busy(self) -> bool:
        return bool(self._call("twofg_get_busy", self.t_index))

    def grip_detected(self) -> bool:
        return bool(self._call("twofg_get_grip_detected", self.t_index))

    # ---- commands --------------------------------------------------------

    def grip_external(self, width_m: float, force_N: float, speed_pct: int = 50) -> Any:
        """Moves the fingers to ``width_m`` (external grip) with at most ``force_N``.

        Returns the box's reply. Raises ``ValueError`` for a width outside the
        reported range or a speed outside 10..100 %; clamps the force (with a
        warning) into 20..140 N.
        """
        width_m = float(width_m)
        lo, hi = self.min_external_width_m, self.max_external_width_m
        tol = 1e-9
        if not math.isfinite(width_m) or width_m < lo - tol or width_m > hi + tol:
            raise ValueError(
                f"2FG7 at {self.ip}: commanded width {width_m:.4f} m ({width_m * _MM_PER_M:.1f} mm) is outside "
                f"the external range [{lo * _MM_PER_M:.1f}, {hi * _MM_PER_M:.1f}] mm reported by the Compute Box"
            )
        width_mm = min(max(width_m * _MM_PER_M, lo * _MM_PER_M), hi * _MM_PER_M)
        force_N = float(force_N)
        f_lo, f_hi = TWOFG7_FORCE_RANGE_N
        if not math.isfinite(force_N):
            raise ValueError(f"2FG7 at {self.ip}: force must be finite, got {force_N}")
        force_int = int(round(force_N))
        if force_int < f_lo or force_int > f_hi:
            clamped = min(max(force_int, f_lo), f_hi)
            warnings.warn(
                f"2FG7 at {self.ip}: grip force {force_N:g} N is outside OnRobot's range "
                f"[{f_lo}, {f_hi}] N; using {clamped} N",
                UserWarning,
                stacklevel=2,
            )
            force_int = clamped
        s_lo, s_hi = TWOFG7_SPEED_RANGE_PCT
        if not s_lo <= int(speed_pct) <= s_hi:
            raise ValueError(f"2FG7 at {self.ip}: speed {speed_pct} % is outside [{s_lo}, {s_hi}] %")
        # The box expects a float width (mm) and integer force and speed.
        return self._call("twofg_grip_external", self.t_index, float(width_mm), force_int, int(speed_pct))

    def stop(self) -> Any:
        """Stops the current finger motion."""
        return self._call("twofg_stop", self.t_index)


class OnRobot2FG7Driver(DriverLifecycle, LeafSystem):
    """Drake adapter over a :class:`TwoFG7Client`; same ports as the simulated gripper.

    Input ports:
        position: 1 value, commanded finger (external) width (m).
        force_limit: 1 value, grip force limit (N).
    Output ports:
        state_measured: 2 values, measured width (m) and its rate (m/s).
        grip_detected: 1 value, 1.0 when the box reports a grip, else 0.0
            (a vector rather than an abstract bool so loggers can record it).

    A worker thread polls the width and grip flag at ``poll_rate_hz`` and sends
    ``grip_external`` when the commanded width moved by more than
    ``width_deadband_m`` or the force by more than ``force_deadband_N`` since
    the last command sent (the first command is always sent). A periodic
    discrete update (``period_s``) hands the inputs to the worker and copies
    its latest reading into discrete state; outputs read that state only.

    With ``clamp_width_to_range`` the commanded width is clamped into the
    box's range (useful when a planner commands "fully closed" as 0 m);
    otherwise an out-of-range width is a fault raised on the Drake side.
    Worker errors are raised as :class:`HardwareFaultError` from the next
    update event. The worker starts with ``Start()`` or the first update and
    stops with ``Stop()``, the context manager, or deletion. Stopping does not
    command the fingers: a held object stays held.
    """

    def __init__(
        self,
        client: TwoFG7Client,
        *,
        period_s: float = 0.02,
        poll_rate_hz: float = 50.0,
        speed_pct: int = 50,
        width_deadband_m: float = 0.5e-3,
        force_deadband_N: float = 1.0,
        clamp_width_to_range: bool = False,
    ):
        super().__init__()
        s_lo, s_hi = TWOFG7_SPEED_RANGE_PCT
        if not s_lo <= int(speed_pct) <= s_hi:
            raise ValueError(f"speed_pct must be in [{s_lo}, {s_hi}], got {speed_pct}")
        self._worker = _TwoFG7Worker(
            client,
            poll_period_s=1.0 / poll_rate_hz,
            speed_pct=int(speed_pct),
            width_deadband_m=width_deadband_m,
            force_deadband_N=force_deadband_N,
            clamp_width_to_range=clamp_width_to_range,
        )
        self._position_port = self.DeclareVectorInputPort("position", 1)
        self._force_port = self.DeclareVectorInputPort("force_limit", 1)
        width0 = self._worker.initial_width_m
        # Discrete state: [width (m), width rate (m/s), grip detected (0/1)].
        self._state_index = self.DeclareDiscreteState(BasicVector([width0, 0.0, 0.0]))
        self.DeclareVectorOutputPort("state_measured", 2, self._calc_state_measured, {self.xd_ticket()})
        self.DeclareVectorOutputPort("grip_detected", 1, self._calc_grip_detected, {self.xd_ticket()})
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclarePeriodicDiscreteUpdateEvent(float(period_s), 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        self._finalizer = weakref.finalize(self, self._worker.stop)

    @property
    def worker(self) -> "_TwoFG7Worker":
        return self._worker

    def Start(self) -> None:
        self._worker.start()

    def Stop(self) -> None:
        self._worker.stop()

    def _update(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        worker = self._worker
        worker.raise_if_failed()
        worker.start()  # idempotent
        width = float(self._position_port.Eval(context)[0])
        force = float(self._force_port.Eval(context)[0])
        worker.set_command(width, force)
        width_m, rate_m_s, detected = worker.get_reading()
        discrete_state.set_value(self._state_index, [width_m, rate_m_s, 1.0 if detected else 0.0])
        return EventStatus.Succeeded()

    def _calc_state_measured(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._state_index).value()[:2])

    def _calc_grip_detected(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._state_index).value()[2:3])


class _TwoFG7Worker:
    """The polling/commanding thread behind OnRobot2FG7Driver (plain Python)."""

    def __init__(
        self,
        client: TwoFG7Client,
        *,
        poll_period_s: float,
        speed_pct: int,
        width_deadband_m: float,
        force_deadband_N: float,
        clamp_width_to_range: bool,
    ):
        self._client = client
        self._poll_period_s = float(poll_period_s)
        self._speed_pct = speed_pct
        self._width_deadband_m = float(width_deadband_m)
        self._force_deadband_N = float(force_deadband_N)
        self._clamp = bool(clamp_width_to_range)
        self._lock = threading.Lock()
        self._command: Optional[tuple] = None
        self._last_sent: Optional[tuple] = None
        self.initial_width_m = client.get_external_width_m()
        self._reading = (self.initial_width_m, 0.0, False)
        self._error: Optional[BaseException] = None
        self._stop_event = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self.commands_sent = 0

    def start(self) -> None:
        with self._lock:
            if self._thread is not None:
                return
            self._thread = threading.Thread(target=self._run, name=f"TwoFG7Worker({self._client.ip})", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop_event.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def error(self) -> Optional[BaseException]:
        with self._lock:
            return self._error

    def raise_if_failed(self) -> None:
        error = self.error
        if error is not None:
            raise HardwareFaultError(
                f"2FG7 worker for {self._client.ip} stopped: {type(error).__name__}: {error}"
            ) from error

    def set_command(self, width_m: float, force_N: float) -> None:
        with self._lock:
            self._command = (float(width_m), float(force_N))

    def get_reading(self) -> tuple:
        """(width m, width rate m/s, grip detected)."""
        with self._lock:
            return self._reading

    def _needs_sending(self, command: tuple) -> bool:
        if self._last_sent is None:
            return True
        return (
            abs(command[0] - self._last_sent[0]) > self._width_deadband_m
            or abs(command[1] - self._last_sent[1]) > self._force_deadband_N
        )

    def _run(self) -> None:
        client = self._client
        prev_width, prev_time = self.initial_width_m, time.monotonic()
        try:
            while not self._stop_event.is_set():
                cycle_start = time.monotonic()
                with self._lock:
                    command = self._command
                if command is not None and self._needs_sending(command):
                    width_m, force_N = command
                    if self._clamp:
                        width_m = min(max(width_m, client.min_external_width_m), client.max_external_width_m)
                    client.grip_external(width_m, force_N, self._speed_pct)
                    self._last_sent = command
                    self.commands_sent += 1
                width = client.get_external_width_m()
                detected = client.grip_detected()
                now = time.monotonic()
                rate = (width - prev_width) / (now - prev_time) if now > prev_time else 0.0
                prev_width, prev_time = width, now
                with self._lock:
                    self._reading = (width, rate, detected)
                self._stop_event.wait(max(0.0, self._poll_period_s - (time.monotonic() - cycle_start)))
        except BaseException as e:  # noqa: BLE001  surfaced on the Drake side
            with self._lock:
                self._error = e
