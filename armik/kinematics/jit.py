"""Optional numba compilation of the solver's hot path, with the same Python as the fallback.

The behavioural loop is written once, in plain scalar Python (``smallmath`` tuples, ``chain``,
``limit_check``, ``wang1999``). Its helpers are marked ``@jitable``: they stay ordinary Python
functions, and are also registered so that numba can compile them into a caller. ``compiled``
turns the loop's entry point into a numba function (cached on disk), or returns None when numba
is not installed or ``ARMIK_JIT=0`` is set; the caller then runs the very same Python. Either way
the answers are the same (tests compare the two on the same inputs).

numba is imported only when a compiled kernel is first asked for: it costs about 0.4 s, which a
command that never solves (``armik scan``, ``armik sim``) should not pay.
"""

from __future__ import annotations

import inspect
import logging
import os
from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_log = logging.getLogger(__name__)

#: Environment variable: ``0`` runs the pure-Python loop even when numba is installed.
JIT_ENVIRONMENT_VARIABLE = "ARMIK_JIT"

_JITABLE: list[Callable[..., Any]] = []
_registered = False
_numba_missing: bool | None = None


def jitable(function: F) -> F:
    """Mark a hot-path helper as compilable into a numba caller; returns it unchanged."""
    _JITABLE.append(function)
    return function


def jit_requested() -> bool:
    """False when the user switched compilation off (``ARMIK_JIT=0``)."""
    return os.environ.get(JIT_ENVIRONMENT_VARIABLE, "1").strip() not in ("0", "false", "no", "off")


def numba_available() -> bool:
    """True when numba imports on this machine (checked once)."""
    global _numba_missing
    if _numba_missing is None:
        try:
            import numba  # noqa: F401
        except ImportError:
            _numba_missing = True
        else:
            _numba_missing = False
    return not _numba_missing


def compiled(function: F) -> F | None:
    """``function`` compiled by numba (nopython, cached on disk), or None without numba.

    None also when ``ARMIK_JIT=0`` asks for the pure-Python loop.
    """
    if not (jit_requested() and numba_available()):
        return None
    global _registered
    from numba import njit
    from numba.extending import register_jitable

    if not _registered:
        for helper in _JITABLE:
            register_jitable(helper)
        _registered = True
    _invalidate_stale_cache(function)
    _log.debug("compiling %s with numba", function.__qualname__)
    return cast(F, njit(cache=True, nogil=True)(function))


class CompiledKernel:
    """A plain-number function and, on first use, its numba-compiled twin.

    ``get()`` returns the compiled function, or None (no numba, ``ARMIK_JIT=0``, or disabled);
    a caller whose compiled call raises hands the error to ``disable``, which logs it once and
    sends every later call to the Python function.
    """

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function = function
        self._compiled: Callable[..., Any] | None = None
        self._tried = False

    def get(self) -> Callable[..., Any] | None:
        """The compiled function (built on first use), or None."""
        if not self._tried:
            self._tried = True
            self._compiled = compiled(self.function)
        return self._compiled

    def disable(self, error: Exception) -> None:
        """Stop using the compiled function after it failed with ``error``."""
        if self._compiled is not None:
            _log.warning(
                "compiled %s unavailable (%s); using the pure-Python loop",
                self.function.__name__,
                error,
            )
        self._tried, self._compiled = True, None


def _invalidate_stale_cache(function: Callable[..., Any]) -> None:
    """Touch the kernel's file when a helper's file is newer.

    numba's disk cache is keyed on the kernel's own source file only: an edited helper in
    another module would otherwise keep serving the old machine code.
    """
    try:
        kernel_file = inspect.getsourcefile(function)
        helper_files = {inspect.getsourcefile(helper) for helper in _JITABLE}
        if kernel_file is None:
            return
        newest = max(os.stat(f).st_mtime for f in helper_files if f is not None)
        if newest > os.stat(kernel_file).st_mtime:
            os.utime(kernel_file)
    except (OSError, TypeError, ValueError):
        pass  # read-only install: its files do not change
