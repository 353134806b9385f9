"""Turn SIGTERM into an exception while a bus is open, so that its exit path (torque policy) runs.

Python's default SIGTERM action kills the process without unwinding, so a ``with`` block's
``__exit__`` never runs and the arm keeps whatever torque it had. Signal handlers can only be
installed from the main thread; elsewhere the guard does nothing.
"""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Callable
from types import FrameType

__all__ = ["SigtermGuard"]

logger = logging.getLogger(__name__)

_Handler = Callable[[int, FrameType | None], object] | int | None


class SigtermGuard:
    """Install a SIGTERM handler that raises `SystemExit` (exit code 143); restore the old one.

    Args:
        enabled: False makes `install` a no-op.
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self._installed = False
        self._old: _Handler = None

    def install(self) -> None:
        """Install the handler (main thread only)."""
        if not self.enabled or threading.current_thread() is not threading.main_thread():
            return

        def _raise(signum: int, frame: FrameType | None) -> None:
            # A second SIGTERM must not interrupt the exit path that this one starts.
            signal.signal(signal.SIGTERM, _log_only)
            raise SystemExit(128 + signum)

        self._old = signal.signal(signal.SIGTERM, _raise)
        self._installed = True

    def restore(self) -> None:
        """Put the previous handler back (idempotent)."""
        if self._installed:
            # None means "installed outside Python": the closest restore is the default.
            signal.signal(signal.SIGTERM, signal.SIG_DFL if self._old is None else self._old)
            self._installed = False


def _log_only(signum: int, frame: FrameType | None) -> None:
    logger.warning("SIGTERM again while stopping: finishing the torque policy first")
