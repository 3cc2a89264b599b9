"""Exceptions raised by the hardware drivers.

Kept in a module of their own so that code handling a lost robot or camera can
import them without importing (or needing) any vendor package.
"""

from __future__ import annotations

__all__ = ["HardwareConnectionError", "HardwareFaultError"]


class HardwareConnectionError(RuntimeError):
    """A device could not be reached, or did not answer in time.

    The message always names the address (or serial number) that was tried, so
    that a user can tell a wrong IP from a powered-off device.
    """


class HardwareFaultError(RuntimeError):
    """A driver's background thread stopped on an error.

    Raised on the Drake side (in the next update event, or by an explicit
    ``raise_if_failed()``), with the original exception as ``__cause__``. By
    the time it is raised the driver has already done what it can to leave the
    device safe (for the arm: ``servoStop`` then ``stopScript``).
    """


class DriverLifecycle:
    """Start()/Stop() and `with` for a driver system; subclasses define Start and Stop."""

    def Start(self) -> None:  # noqa: N802 (Drake's method naming)
        """Starts the driver's background work (idempotent)."""

    def Stop(self) -> None:  # noqa: N802
        raise NotImplementedError

    def __enter__(self):
        self.Start()
        return self

    def __exit__(self, *exc) -> None:
        self.Stop()
