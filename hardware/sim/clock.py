"""A manual clock: simulated time that moves only when told to, so tests never sleep."""

from __future__ import annotations

import threading

__all__ = ["ManualClock"]


class ManualClock:
    """Callable time source (seconds) advanced explicitly.

    Transports that wait (the mocked serial port polled by dynamixel-sdk) advance it themselves
    while nothing is ready, so SDK timeouts cost no wall time.

    Args:
        start_s: Initial reading, seconds.
    """

    def __init__(self, start_s: float = 0.0) -> None:
        self._now = float(start_s)
        self._lock = threading.Lock()

    def __call__(self) -> float:
        """Current reading, seconds."""
        return self._now

    def advance(self, dt_s: float) -> float:
        """Move time forward by `dt_s` seconds (>= 0) and return the new reading."""
        if dt_s < 0:
            raise ValueError(f"time cannot go back: dt_s={dt_s}")
        with self._lock:
            self._now += dt_s
            return self._now

    def advance_to(self, t_s: float) -> float:
        """Move time forward to `t_s` (no-op if already later) and return the reading."""
        with self._lock:
            self._now = max(self._now, t_s)
            return self._now

    def __repr__(self) -> str:
        return f"ManualClock({self._now:.6f})"
