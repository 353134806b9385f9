"""Optional numba compilation of the solver's hot path, with the same Python as the fallback.

The behavioural loop is written once, in plain scalar Python (``_fast.frames`` tuples, ``chain``,
``_fast.limits``, ``wang1999``). Its helpers are marked ``@jitable``: they stay ordinary Python
functions, and are also registered so that numba can compile them into a caller. ``compiled``
turns a kernel into a numba function (cached on disk), or returns None when numba is missing,
broken, cannot cache, or ``ARMIK_JIT=0`` is set; ``CompiledKernel.run`` then runs the very same
Python. Either way the answers are the same (tests compare the two on the same inputs).

numba's disk cache checks only the kernel's own source file, so an edited helper in another
module would keep serving old machine code. The cache is therefore keyed by a fingerprint of
every source file of this package (where every helper lives): the compiled function is a copy of
the kernel named with that fingerprint, and a change anywhere compiles afresh. Source files are
never written.

numba is imported only when a compiled kernel is first asked for (about 0.3 s), which a command
that never solves (``armik scan``, ``armik sim``) should not pay.
"""

from __future__ import annotations

import glob
import hashlib
import inspect
import logging
import os
import re
import threading
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_log = logging.getLogger(__name__)

#: Environment variable: ``0`` runs the pure-Python loop even when numba is installed.
JIT_ENVIRONMENT_VARIABLE = "ARMIK_JIT"

_JITABLE: list[Callable[..., Any]] = []
_registered = 0  # how many of _JITABLE numba knows
_numba_problem: str | None = None
_numba_checked = False
_setup_failed = False
_loading_deferred = False


def jitable(function: F) -> F:
    """Mark a hot-path helper as compilable into a numba caller; returns it unchanged."""
    _JITABLE.append(function)
    return function


def jit_requested() -> bool:
    """False when the user switched compilation off (``ARMIK_JIT=0``)."""
    return os.environ.get(JIT_ENVIRONMENT_VARIABLE, "1").strip() not in ("0", "false", "no", "off")


def defer_loading(deferred: bool) -> bool:
    """While deferred, a kernel not loaded yet runs as Python instead of loading numba.

    Importing numba and loading the cached machine code takes about 0.6 s, the time of some
    400 Python solves: a short job finishes sooner without it. Kernels already loaded keep
    running compiled. ``armik solve`` defers until its Python solves have taken that long.
    The setting is process-wide.

    Returns:
        The previous setting, to restore.
    """
    global _loading_deferred
    previous, _loading_deferred = _loading_deferred, deferred
    return previous


def numba_available() -> bool:
    """True when numba imports on this machine (checked once; a broken install counts as none)."""
    global _numba_problem, _numba_checked
    if not _numba_checked:
        _numba_checked = True
        try:
            import numba  # noqa: F401
        except ImportError:
            _numba_problem = "numba is not installed"
        except Exception as error:  # e.g. llvmlite's shared library fails to load
            _numba_problem = f"numba does not import ({error})"
            _log.warning("%s; using the pure-Python IK loop", _numba_problem)
    return _numba_problem is None


def numba_errors() -> tuple[type[BaseException], ...]:
    """The error class numba raises for typing, lowering and compilation; () without numba."""
    if not numba_available():
        return ()
    from numba.core.errors import NumbaError

    return (NumbaError,)


def source_fingerprint(functions: list[Callable[..., Any]]) -> str:
    """A short hash of the source files a kernel is built from, as they are now.

    Those are every file of this package, where all of armik's ``@jitable`` helpers live, and
    the files of ``functions`` (the kernel and helpers registered from elsewhere). Hashing the
    whole package, not only the helpers registered so far, gives every process the same key
    whatever it happened to import first: a key that depended on import order made two programs
    evict each other's machine code and compile afresh at every start.
    """
    files = set(Path(__file__).resolve().parent.glob("*.py"))
    for function in functions:
        source = inspect.getsourcefile(function)
        files.add(Path(source).resolve() if source else Path("?"))
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(str(path).encode())
        try:
            digest.update(path.read_bytes())
        except OSError:
            digest.update(b"?")
    return digest.hexdigest()[:12]


def compiled(function: F) -> F | None:
    """``function`` compiled by numba (nopython, cached on disk), or None.

    None without numba, with ``ARMIK_JIT=0``, or when numba cannot set the function up (for
    instance no writable cache directory: a warning says to set ``NUMBA_CACHE_DIR``).
    """
    global _registered, _setup_failed
    if _setup_failed or not (jit_requested() and numba_available()):
        return None
    try:
        from numba import njit
        from numba.extending import register_jitable

        for helper in _JITABLE[_registered:]:
            register_jitable(helper)
        _registered = len(_JITABLE)
        kernel = types.FunctionType(
            function.__code__,
            function.__globals__,
            function.__name__,
            function.__defaults__,
            function.__closure__,
        )
        # The cache file is named after the qualified name: the fingerprint keys it.
        fingerprint = source_fingerprint([*_JITABLE, function])
        kernel.__qualname__ = f"{function.__qualname__}_{fingerprint}"
        kernel.__module__ = function.__module__
        _log.debug("compiling %s with numba", kernel.__qualname__)
        dispatcher = njit(cache=True, nogil=True)(kernel)
        _forget_older_builds(dispatcher, function, fingerprint)
        return cast(F, dispatcher)
    except Exception as error:
        # Said once: the usual causes (no cache directory, a broken numba) hold for every kernel.
        _setup_failed = True
        _log.warning(
            "cannot compile %s with numba (%s); using the pure-Python IK loop. On a read-only "
            "install set NUMBA_CACHE_DIR to a writable directory.",
            function.__name__,
            error,
        )
        return None


def _forget_older_builds(dispatcher: Any, function: Callable[..., Any], fingerprint: str) -> None:
    """Delete the cached machine code of ``function`` built from older sources (best effort).

    Every edit or upgrade keys a new cache entry; without this the old ones pile up beside it.
    numba keeps one cache folder per source file location, so what is removed here can only be
    an earlier version of this very file.
    """
    try:
        folder = Path(dispatcher._cache._cache_path)
        prefix = f"{function.__module__.rpartition('.')[2]}.{function.__qualname__}_"
        for path in folder.glob(f"{glob.escape(prefix)}*"):
            tail = path.name[len(prefix) :]
            if _BUILD_TAIL.fullmatch(tail) and not tail.startswith(f"{fingerprint}-"):
                path.unlink(missing_ok=True)
    except Exception as error:  # noqa: BLE001 - tidying up must never stop a solve
        _log.debug("could not tidy numba's cache for %s: %s", function.__name__, error)


#: What follows ``<module>.<kernel>_`` in a cache file's name: fingerprint, line, Python, suffix.
_BUILD_TAIL = re.compile(r"[0-9a-f]{12}-\d+\.py\d+\.(nbi|\d+\.nbc)")


class CompiledKernel:
    """A plain-number function and, on first use, its numba-compiled twin.

    ``python`` (default: ``function`` itself) is what runs without numba: the same computation
    with inputs in Python's fastest containers (``function`` may be a thin entry point that
    unpacks arrays for numba). ``run`` calls the compiled function when there is one, else the
    Python function. A numba
    error (typing, lowering) switches compilation off for the process, with one warning; any other
    error on a call sends just that call to Python, which answers or raises its own error (the
    same inputs give the same answers either way). ``fallbacks`` counts the calls that went to
    Python although a compiled function existed.
    """

    def __init__(
        self, function: Callable[..., Any], python: Callable[..., Any] | None = None
    ) -> None:
        self.function = function
        self.python = python or function
        self.fallbacks = 0
        self._compiled: Callable[..., Any] | None = None
        self._tried = False
        self._lock = threading.Lock()

    def get(self) -> Callable[..., Any] | None:
        """The compiled function (built on first use), or None.

        A thread asking while another compiles waits for it rather than running Python.
        While loading is deferred (`defer_loading`), a kernel not loaded yet gives None.
        """
        if not self._tried and not _loading_deferred:
            with self._lock:
                if not self._tried:
                    self._compiled = compiled(self.function)
                    self._tried = True
        return self._compiled

    def run(
        self,
        compiled_arguments: tuple[Any, ...],
        python_arguments: tuple[Any, ...],
        *,
        use_compiled: bool = True,
    ) -> Any:
        """The function's answer, compiled or in Python.

        ``compiled_arguments`` and ``python_arguments`` hold the same values, each in the
        containers its side reads fastest (arrays for numba, tuples for Python).
        """
        kernel = self.get() if use_compiled else None
        if kernel is not None:
            try:
                return kernel(*compiled_arguments)
            except numba_errors() as error:
                self.disable(error)
            except Exception:  # a bad input: let the Python code answer or say what is wrong
                pass
            self.fallbacks += 1
        return self.python(*python_arguments)

    def machine_code(self, compiled_arguments: tuple[Any, ...]) -> Callable[..., Any] | None:
        """The compiled function's machine code for arguments of these types, or None.

        numba's own entry point of the variant ``compiled_arguments`` select (compiled or loaded
        on this first call): calling it skips the dispatcher, which types every argument on
        every call (a tenth of a warm stream cycle, and far more after the core has been away).
        Only a variant whose numbers are all float64 is given out: the entry point converts what
        it is passed to its own types, which turns an int into a float without loss but would
        truncate a float passed to a variant built for ints. The caller passes arguments of the
        same shapes, falls back to ``run`` on any error, and asks ``active`` before each call.
        None without a compiled function, or for a variant with other numbers.
        """
        kernel: Any = self.get()
        if kernel is None:
            return None
        try:
            kernel(*compiled_arguments)
            signature = tuple(kernel.typeof_pyval(a) for a in compiled_arguments)
            if not all(_all_float(t) for t in signature):
                return None
            return cast(Callable[..., Any], kernel.overloads[signature].entry_point)
        except Exception:  # noqa: BLE001 - no machine code: the caller runs through ``run``
            return None

    def active(self) -> bool:
        """True while the compiled function is in use (not switched off since, not deferred)."""
        return self.get() is not None

    def disable(self, error: BaseException) -> None:
        """Stop using the compiled function after it failed with ``error``."""
        if self._compiled is not None:
            _log.warning(
                "compiled %s unavailable (%s); using the pure-Python IK loop",
                self.function.__name__,
                error,
            )
        self._tried, self._compiled = True, None


#: How many calls a ``DirectCall`` looks for its machine code on (each look runs the kernel once
#: more).
MAX_LOOKUPS = 8


class DirectCall:
    """A kernel called straight through its machine code (``CompiledKernel.machine_code``).

    A stream calls the same kernel with arguments of the same shapes every cycle: the variant's
    entry point is looked up once and called directly, not through numba's dispatcher. Any
    trouble (no numba, a call the machine code refuses) sends the call to ``CompiledKernel.run``,
    which has the fallbacks; the answers are the same either way.
    """

    __slots__ = ("kernel", "_code", "_lookups")

    def __init__(self, kernel: CompiledKernel) -> None:
        self.kernel = kernel
        self._code: Callable[..., Any] | None = None
        self._lookups = 0

    def machine_code(self, compiled_arguments: tuple[Any, ...]) -> Callable[..., Any] | None:
        """The entry point for arguments of these shapes, while the compiled kernel is in use."""
        if self._code is None and self._lookups < MAX_LOOKUPS and self.kernel.active():
            self._lookups += 1  # again until found (a first call with ints), not for ever
            self._code = self.kernel.machine_code(compiled_arguments)
        return self._code if self._code is not None and self.kernel.active() else None

    def __call__(
        self, compiled_arguments: tuple[Any, ...], python_arguments: tuple[Any, ...]
    ) -> Any:
        """The kernel's answer (``CompiledKernel.run``'s), through the machine code if it can."""
        code = self.machine_code(compiled_arguments)
        if code is not None:
            try:
                return code(*compiled_arguments)
            except Exception:  # noqa: BLE001 - ``run`` answers or says what is wrong
                pass
        return self.kernel.run(compiled_arguments, python_arguments)


def _all_float(numba_type: Any) -> bool:
    """True if a numba argument type holds only float64 numbers (arrays of them included)."""
    from numba import types as nt

    if isinstance(numba_type, nt.Array):
        return bool(numba_type.dtype == nt.float64)
    if isinstance(numba_type, nt.BaseTuple):
        items: Any = numba_type  # UniTuple and Tuple both list their item types
        return all(_all_float(t) for t in items.types)
    return bool(numba_type == nt.float64)
