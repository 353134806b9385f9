"""A ``"human"`` stream's cycle in one compiled call: the loop, then one step towards the prior.

``prior_cycle`` runs the behavioural loop (``wang1999.behaviour_loop``, optimisation strategy)
from the stream's posture, and then moves the converged answer's elbow at most ``step_rad``
along its feasible arc towards the swivel the prior predicts (``step_to_prior``: the reasoning is
in ``kinematics.prior_step``), and measures the answer. Written once on plain numbers: numba
compiles it (``PRIOR_CYCLE``), and without numba the same functions run as Python. A stream's
cycle that goes through it crosses into machine code once, instead of running the prior step,
the circle and the measurement in Python around the compiled loop (four times the loop's cost).

The prior travels as ``PRIOR_NUMBERS`` floats (``SwivelPrior.numbers``): intercept, the four
coefficients, the four feature means, the four feature scales.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from armik.kinematics._fast.chain import Chain, chain_hand, distal_for_hand, wrist_of
from armik.kinematics._fast.frames import Mat, Vec, matmul_nt, norm, rotvec, sub, wrap_angle
from armik.kinematics._fast.jit import CompiledKernel, jitable
from armik.kinematics._fast.limits import LimitTables, Violations, unpack_tables
from armik.kinematics._fast.settings import LoopSettings, unpack_settings
from armik.kinematics._fast.swivel import (
    CircleNumbers,
    circle_through,
    humerus_at,
    step_towards,
    swivel_of,
)
from armik.kinematics._fast.wang1999 import LoopResult, behaviour_loop

#: Floats a swivel prior travels as: intercept, 4 coefficients, 4 means, 4 scales.
PRIOR_NUMBERS = 13
_FEATURES = 4


class PriorStep(NamedTuple):
    """Where ``step_to_prior`` moved the answer."""

    #: False when the step is left to the search of the whole circle (``step_to_prior``).
    moved: bool
    chain: Chain
    violations: Violations


class PriorCycle(NamedTuple):
    """What ``prior_cycle`` answered; with ``answered`` False the caller takes the long way."""

    answered: bool
    R_h: Mat
    elbow: float
    pronation: float
    wrist_flexion: float
    wrist_abduction: float
    iterations: int
    #: Bit mask over ``LIMIT_NAMES`` of the limits step 5 acted on in the loop.
    active: int
    position_error_m: float
    orientation_error_rad: float
    violations: Violations


@jitable
def prior_features_of(
    W: Vec, arm_length_m: float, start_out_rad: float
) -> tuple[float, float, float, float]:
    """The prior's four inputs (``swivel_prior.PRIOR_FEATURES``).

    The wrist's elevation and azimuth from the shoulder (rad), its distance over the arm's
    length, and the start swivel.
    """
    x, y, z = W
    distance = math.sqrt(x * x + y * y + z * z)
    ratio = z / distance if distance > 1e-9 else 0.0
    elevation = math.asin(-1.0 if ratio < -1.0 else (1.0 if ratio > 1.0 else ratio))
    return elevation, math.atan2(x, y), distance / arm_length_m, start_out_rad


#: Tilt of the shoulder–wrist axis from the vertical (up or down) below which the prior has no
#: say (``prior_weight``), and above which it has its full say. Measured people tilt 34° and more
#: at the start, 46° and more at the end of a reach (the shared data), so neither touches them.
PRIOR_FADE_FROM_RAD = math.radians(10.0)
PRIOR_FADE_FULL_RAD = math.radians(25.0)


@jitable
def prior_weight(W: Vec) -> float:
    """How much the prior's swivel counts for a wrist at ``W`` (shoulder at the origin), 0 to 1.

    The prior reads swivels from the lowest elbow of the circle, and a vertical shoulder–wrist axis
    has none: near it that zero (and the azimuth the prior reads) spins with millimetres of the
    wrist, so a hand hanging below the shoulder had its elbow thrown across the circle. The
    weight is 0 below ``PRIOR_FADE_FROM_RAD`` of tilt (the behavioural answer stands), 1 above
    ``PRIOR_FADE_FULL_RAD``, and a smoothstep between, so answers stay continuous.
    """
    x, y, z = W
    tilt = math.atan2(math.sqrt(x * x + y * y), abs(z))
    s = (tilt - PRIOR_FADE_FROM_RAD) / (PRIOR_FADE_FULL_RAD - PRIOR_FADE_FROM_RAD)
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * (3.0 - 2.0 * s)


@jitable
def prior_swivel_out(prior: Any, W: Vec, arm_length_m: float, start_out_rad: float) -> float:
    """The prior's ``swivel_out`` (rad) for the wrist ``W`` from the start swivel given.

    The ridge model of ``kinematics.swivel_prior``: ``prior_features_of``, standardised,
    weighted, plus the intercept.
    """
    features = prior_features_of(W, arm_length_m, start_out_rad)
    total: float = prior[0]
    for i in range(_FEATURES):
        mean, scale = prior[1 + _FEATURES + i], prior[1 + 2 * _FEATURES + i]
        total += (features[i] - mean) / scale * prior[1 + i]
    return total


@jitable
def answer_circle(
    W: Vec, upper_arm_m: float, forearm_m: float, near_m: float, far_m: float
) -> tuple[bool, CircleNumbers]:
    """The swivel circle a converged answer for the wrist ``W`` lies on; not ok: none.

    A wrist within the loop's tolerance outside the elbow's reach (``near_m``..``far_m``) is
    projected onto that shell first; a wrist at the shoulder has no circle.
    """
    l1, l2 = upper_arm_m, forearm_m
    distance = norm(W)
    on_shell = W
    if not near_m <= distance <= far_m:  # within the loop's tolerance of the shell: onto it
        if distance <= 1e-9:
            return circle_through((0.0, 0.0, 0.0), l1, l2)  # not ok: no circle there
        reach = min(max(distance, near_m), far_m)
        on_shell = (W[0] / distance * reach, W[1] / distance * reach, W[2] / distance * reach)
    ok, circle = circle_through(on_shell, l1, l2)
    if not ok:  # only at the exact shell edge with rounding: pull in by a hair
        pulled = 1.0 - 1e-9
        ok, circle = circle_through(
            (on_shell[0] * pulled, on_shell[1] * pulled, on_shell[2] * pulled), l1, l2
        )
    return ok, circle


@jitable
def step_on_circle(
    t: LimitTables,
    circle: CircleNumbers,
    H: Mat,
    R_h: Mat,
    turn_rad: float,
    step_rad: float,
    grid_rad: float,
    tolerance_rad: float,
) -> PriorStep:
    """The answer ``R_h`` swivelled by ``turn_rad``, at most ``step_rad``, along its feasible arc.

    Not ``moved`` when the answer reads a limit as crossed where it starts (``prior_step.py``).
    """
    psi_now = swivel_of(circle, R_h)  # the answer's; a straight arm's off its humerus
    turn = max(-step_rad, min(step_rad, turn_rad))
    psi_to = psi_now + turn
    psi, values = step_towards(t, circle, H, psi_now, psi_to, grid_rad, tolerance_rad)
    worst = values[0]
    for i in range(1, len(values)):
        worst = values[i] if values[i] > worst else worst
    if worst > 0.0:  # the answer itself on a limit, read as crossed by rounding
        return PriorStep(False, Chain(R_h, 0.0, 0.0, 0.0, 0.0), values)
    moved = humerus_at(circle, psi)
    flexion = circle[5]
    p, f, a = distal_for_hand(moved, flexion, H)
    return PriorStep(True, Chain(moved, flexion, p, f, a), values)


@jitable
def step_to_prior(
    t: LimitTables,
    R_h: Mat,
    W: Vec,
    H: Mat,
    upper_arm_m: float,
    forearm_m: float,
    near_m: float,
    far_m: float,
    prior: Any,
    start_out_rad: float,
    step_rad: float,
    grid_rad: float,
    tolerance_rad: float,
) -> PriorStep:
    """The answer ``R_h`` moved at most ``step_rad`` along its feasible arc towards the prior.

    Not ``moved`` when the step must be left to the search of the whole circle (a wrist at the
    shoulder, or an answer that reads a limit as crossed where it starts: ``prior_step.py``).
    """
    ok, circle = answer_circle(W, upper_arm_m, forearm_m, near_m, far_m)
    if not ok:
        return PriorStep(False, Chain(R_h, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0))
    wanted = -prior_swivel_out(prior, W, upper_arm_m + forearm_m, start_out_rad)
    turn = prior_weight(W) * wrap_angle(wanted - swivel_of(circle, R_h))
    return step_on_circle(t, circle, H, R_h, turn, step_rad, grid_rad, tolerance_rad)


@jitable
def loop_finite(r: LoopResult) -> bool:
    """True when the loop ended on a finite posture (every number of its chain finite)."""
    finite = math.isfinite(r.elbow + r.pronation + r.wrist_flexion + r.wrist_abduction)
    for value in r.R_h:
        finite = finite and math.isfinite(value)
    return finite


@jitable
def loop_answer(r: LoopResult) -> PriorStep:
    """The loop's own answer as a step that moved nothing (no goal to step towards)."""
    return PriorStep(
        True, Chain(r.R_h, r.elbow, r.pronation, r.wrist_flexion, r.wrist_abduction), r.violations
    )


@jitable
def declined_cycle(r: LoopResult) -> PriorCycle:
    """A stream cycle that leaves the answer to the long way, with the loop's numbers."""
    return PriorCycle(False, r.R_h, r.elbow, r.pronation, r.wrist_flexion, r.wrist_abduction,
                      r.iterations, r.active, math.nan, math.nan, r.violations)  # fmt: skip


@jitable
def measured_cycle(
    r: LoopResult, step: PriorStep, W: Vec, H: Mat, upper_arm_m: float, forearm_m: float
) -> PriorCycle:
    """The stream cycle's answer: the loop ``r`` moved by ``step``, its errors measured."""
    if not step.moved:
        return declined_cycle(r)
    c = step.chain
    position_error = norm(sub(W, wrist_of(c.R_h, c.elbow, upper_arm_m, forearm_m)))
    _, orientation_error = rotvec(matmul_nt(H, chain_hand(c)))
    return PriorCycle(True, c.R_h, c.elbow, c.pronation, c.wrist_flexion, c.wrist_abduction,
                      r.iterations, r.active, position_error, orientation_error,
                      step.violations)  # fmt: skip


@jitable
def cycle_tuple(c: PriorCycle) -> tuple[Any, ...]:
    """A cycle's answer as the plain tuple an entry point returns (``wang1999.packed_loop``)."""
    return (
        c.answered, c.R_h, c.elbow, c.pronation, c.wrist_flexion, c.wrist_abduction,
        c.iterations, c.active, c.position_error_m, c.orientation_error_rad, c.violations,
    )  # fmt: skip


@jitable
def prior_cycle(
    t: LimitTables,
    s: LoopSettings,
    R_h: Mat,
    elbow: float,
    pronation: float,
    wrist_flexion: float,
    wrist_abduction: float,
    W: Vec,
    H: Mat,
    upper_arm_m: float,
    forearm_m: float,
    path: Any,
    near_m: float,
    far_m: float,
    prior: Any,
    start_out_rad: float,
    step_rad: float,
    grid_rad: float,
    tolerance_rad: float,
) -> PriorCycle:
    """The loop from the posture to (``W``, ``H``), one step towards the prior, measured.

    ``answered`` is False when the loop does not converge (or ends on a non-finite posture) or
    the step must be left to the whole circle's search: the caller then solves the long way.
    """
    r = behaviour_loop(
        t, s, R_h, elbow, pronation, wrist_flexion, wrist_abduction, W, H, upper_arm_m,
        forearm_m, path,
    )  # fmt: skip
    if not (r.converged and loop_finite(r)):
        return declined_cycle(r)
    if prior_weight(W) == 0.0:  # the prior has no say here: the loop's answer, as it is
        step = loop_answer(r)
    else:
        step = step_to_prior(
            t, r.R_h, W, H, upper_arm_m, forearm_m, near_m, far_m, prior, start_out_rad,
            step_rad, grid_rad, tolerance_rad,
        )  # fmt: skip
    return measured_cycle(r, step, W, H, upper_arm_m, forearm_m)


def packed_prior_cycle(
    tables: NDArray[np.float64],
    settings: NDArray[np.float64],
    R_h: Mat,
    elbow: float,
    pronation: float,
    wrist_flexion: float,
    wrist_abduction: float,
    W: Vec,
    H: Mat,
    upper_arm_m: float,
    forearm_m: float,
    path: Any,
    near_m: float,
    far_m: float,
    prior: NDArray[np.float64],
    start_out_rad: float,
    step_rad: float,
    grid_rad: float,
    tolerance_rad: float,
) -> tuple[Any, ...]:
    """``prior_cycle`` on packed tables and settings: numba's entry point.

    A plain tuple out, in ``PriorCycle`` order, for the reason ``wang1999.packed_loop`` gives.
    """
    c = prior_cycle(
        unpack_tables(tables), unpack_settings(settings), R_h, elbow, pronation, wrist_flexion,
        wrist_abduction, W, H, upper_arm_m, forearm_m, path, near_m, far_m, prior,
        start_out_rad, step_rad, grid_rad, tolerance_rad,
    )  # fmt: skip
    return cycle_tuple(c)


#: ``prior_cycle`` and its compiled twin.
PRIOR_CYCLE = CompiledKernel(packed_prior_cycle, python=prior_cycle)
