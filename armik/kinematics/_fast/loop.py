"""The Python face of the Wang loop: run it compiled or in Python, and read its outcome.

``run_loop`` takes a ``ChainState`` and the target, runs ``wang1999.behaviour_loop`` through its
compiled twin (``LOOP``, when numba is there) or as Python, and returns a ``LoopOutcome``. The
conveniences at the end apply single steps to a ``ChainState`` (tests, exploration).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from armik.kinematics._fast.chain import ChainState
from armik.kinematics._fast.frames import Mat, Vec
from armik.kinematics._fast.jit import CompiledKernel, DirectCall
from armik.kinematics._fast.limits import LimitTables, Violations, limit_tables, packed_tables
from armik.kinematics._fast.settings import LoopSettings, loop_settings, packed_settings
from armik.kinematics._fast.wang1999 import (
    PATH_ROW,
    LoopResult,
    avoid_limits,
    behaviour_loop,
    orientation_step,
    packed_loop,
    share_of_pivot,
)
from armik.kinematics.limits import LIMIT_NAMES, JointLimits
from armik.kinematics.wang_parameters import WangParameters


@dataclass(slots=True)
class LoopOutcome:
    """What the behavioural loop reached (the solver wraps it in the public result)."""

    state: ChainState
    converged: bool
    iterations: int
    position_error_m: float
    orientation_error_rad: float
    limits_ok: bool
    active_limits: set[str] = field(default_factory=set)
    path: list[ChainState] | None = None
    stalled: bool = False
    violations: Violations = (0.0, 0.0, 0.0, 0.0, 0.0)


NO_PATH = np.zeros((0, PATH_ROW))
#: ``behaviour_loop`` and its compiled twin.
LOOP = CompiledKernel(packed_loop, python=behaviour_loop)


_SETTINGS: dict[tuple[int, str], tuple[WangParameters, LoopSettings, NDArray[np.float64]]] = {}


def settings_for(params: WangParameters, strategy: str) -> tuple[LoopSettings, NDArray[np.float64]]:
    """``loop_settings`` and its packed array, cached by identity.

    Hashing 17 fields on every solve would cost more than a streaming loop's iteration.
    """
    key = (id(params), strategy)
    cached = _SETTINGS.get(key)
    if cached is None or cached[0] is not params:
        if len(_SETTINGS) > 64:
            _SETTINGS.clear()
        settings = loop_settings(params, strategy)
        cached = _SETTINGS[key] = (params, settings, packed_settings(settings))
    return cached[1], cached[2]


def active_names(mask: int) -> set[str]:
    """The limit names of an ``active`` bit mask."""
    if not mask:
        return set()
    return {name for i, name in enumerate(LIMIT_NAMES) if mask & (1 << i)}


def sorted_active(mask: int) -> tuple[str, ...]:
    """``active_names`` in name order, as a result's ``active_limits`` holds them."""
    return tuple(sorted(active_names(mask))) if mask else ()


def loop_result(
    start: ChainState,
    target: Vec,
    H_target: Mat,
    upper_arm_m: float,
    forearm_m: float,
    limits: JointLimits,
    params: WangParameters,
    strategy: str,
    path_buffer: NDArray[np.float64] = NO_PATH,
    *,
    use_compiled: bool = True,
) -> LoopResult:
    """Steps 2–6 of Wang (1999) from ``start`` towards (``target``, ``H_target``), as numbers.

    The loop's own result, with nothing built around it: a stream's cycle reads these fields
    directly (``run_loop`` wraps them for everyone else). ``path_buffer`` receives the
    iterations' postures while it has rows (``PATH_ROW`` columns). Runs the numba-compiled loop
    when it is available and ``use_compiled``, the same loop in Python otherwise.
    """
    settings, packed = settings_for(params, strategy)
    # The solver's own state is floats already; numba would compile a new variant for ints.
    arguments = (
        start.R_h, float(start.elbow), float(start.pronation), float(start.wrist_flexion),
        float(start.wrist_abduction), target, H_target, float(upper_arm_m), float(forearm_m),
        path_buffer,
    )  # fmt: skip
    raw = LOOP.run(
        (packed_tables(limits), packed, *arguments),
        (limit_tables(limits), settings, *arguments),
        use_compiled=use_compiled,
    )
    return raw if isinstance(raw, LoopResult) else LoopResult._make(raw)


@dataclass(eq=False, slots=True)
class BoundLoop:
    """``loop_result`` with one arm's limits, parameters, strategy and segments fixed.

    A stream's cycle: the packed tables and settings are looked up once, and each call goes
    straight to the compiled loop's machine code (``CompiledKernel.machine_code``), not through
    numba's dispatcher (``DirectCall``). The answers are ``loop_result``'s, bit for bit; any
    trouble (no numba, a call the machine code refuses) sends the call to ``LOOP.run``, which
    has the fallbacks.
    """

    limits: JointLimits
    params: WangParameters
    strategy: str
    upper_arm_m: float
    forearm_m: float
    _arguments: tuple[NDArray[np.float64], NDArray[np.float64]] = field(init=False)
    _python: tuple[LimitTables, LoopSettings] = field(init=False)
    _direct: DirectCall = field(init=False)

    def __post_init__(self) -> None:
        settings, packed = settings_for(self.params, self.strategy)
        self._arguments = (packed_tables(self.limits), packed)
        self._python = (limit_tables(self.limits), settings)
        self._direct = DirectCall(LOOP)

    def binds(
        self,
        limits: JointLimits,
        params: WangParameters,
        strategy: str,
        upper_arm_m: float,
        forearm_m: float,
    ) -> bool:
        """True when this is the loop of these limits, parameters, strategy and segments."""
        return (
            self.limits is limits
            and self.params is params
            and self.strategy == strategy
            and self.upper_arm_m == upper_arm_m
            and self.forearm_m == forearm_m
        )

    def __call__(self, start: ChainState, target: Vec, H_target: Mat) -> LoopResult:
        """Steps 2–6 from ``start`` towards (``target``, ``H_target``): ``loop_result``."""
        state = (
            start.R_h, float(start.elbow), float(start.pronation), float(start.wrist_flexion),
            float(start.wrist_abduction), target, H_target, float(self.upper_arm_m),
            float(self.forearm_m), NO_PATH,
        )  # fmt: skip
        raw = self._direct((*self._arguments, *state), (*self._python, *state))
        return raw if isinstance(raw, LoopResult) else LoopResult._make(raw)


def run_loop(
    start: ChainState,
    target: Vec,
    H_target: Mat,
    upper_arm_m: float,
    forearm_m: float,
    limits: JointLimits,
    params: WangParameters,
    strategy: str,
    *,
    record_path: bool = False,
    use_compiled: bool = True,
) -> LoopOutcome:
    """``loop_result`` as a ``LoopOutcome``: states, limit names and the path as postures."""
    rows = settings_for(params, strategy)[0].max_iterations + 1 if record_path else 0
    path_buffer = np.zeros((rows, PATH_ROW)) if record_path else NO_PATH
    out = loop_result(
        start, target, H_target, upper_arm_m, forearm_m, limits, params, strategy, path_buffer,
        use_compiled=use_compiled,
    )  # fmt: skip
    state = ChainState(out.R_h, out.elbow, out.pronation, out.wrist_flexion, out.wrist_abduction)
    path = None
    if record_path:
        path = [
            ChainState(tuple(row[:9].tolist()), *row[9:].tolist())
            for row in path_buffer[: out.path_rows]
        ]
    return LoopOutcome(
        state=state,
        converged=out.converged,
        iterations=out.iterations,
        position_error_m=out.position_error_m,
        orientation_error_rad=out.orientation_error_rad,
        limits_ok=out.limits_ok,
        active_limits=active_names(out.active),
        path=path,
        stalled=out.stalled,
        violations=out.violations,
    )


# --- conveniences on a ChainState (tests, exploration) -------------------------------------------


def pivot_share(F: Mat, H: Mat, axis: Vec, axis_sw: Vec, params: WangParameters) -> float:
    """``share_of_pivot`` with the weights of ``params``."""
    return share_of_pivot(F, H, axis, axis_sw, loop_settings(params, "optimization"))


def apply_orientation_step(
    state: ChainState,
    strategy: str,
    axis: Vec,
    angle: float,
    position_error_m: float,
    wrist: Vec,
    H: Mat,
    params: WangParameters,
) -> None:
    """``orientation_step`` of a strategy, applied to ``state`` in place."""
    turned = orientation_step(
        loop_settings(params, strategy), state.numbers(), axis, angle, position_error_m, wrist, H
    )
    state.R_h, state.pronation = turned.R_h, turned.pronation
    state.wrist_flexion, state.wrist_abduction = turned.wrist_flexion, turned.wrist_abduction


def avoid_limits_in_place(
    state: ChainState, wrist: Vec, limits: JointLimits, params: WangParameters, active: set[str]
) -> bool:
    """``avoid_limits`` applied to ``state`` in place; True when step 5's limits all hold.

    The limits that made it act are added to ``active``.
    """
    step_five = avoid_limits(
        limit_tables(limits), loop_settings(params, "optimization"), state.numbers(), wrist
    )
    c = step_five.chain
    state.R_h, state.pronation = c.R_h, c.pronation
    state.wrist_flexion, state.wrist_abduction = c.wrist_flexion, c.wrist_abduction
    active.update(active_names(step_five.active))
    return step_five.ok
