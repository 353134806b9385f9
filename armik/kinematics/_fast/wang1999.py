"""The behaviour-based inverse kinematics of Wang (1999), steps 2–6 of §2.3.

Given a start posture and a final hand pose (wrist centre + hand frame), the arm is moved by small
steps the way a person's arm moves, not by solving for any posture that fits:

1. take the start posture and the target;
2. impose the initial comfort posture of forearm and wrist (semi-pronated forearm, neutral wrist);
3. position step, Eq. (1): move the wrist ``min(Δp, E_p)`` straight towards the target with the
   minimal shoulder motion ``a_sn Δθ_sn`` and the elbow ``Δθ_ef`` — the exact finite variant of
   derivations.md §2 (law of cosines for the elbow, then the minimal shoulder rotation); the hand is
   carried;
4. orientation step ``n_o Δo`` by the strategy named in the loop's settings:
   * rules: far from the target (E_p > 50 mm) forearm pronation and shoulder pivoting only,
     ``Δθ_ep = (n_o Δo)·a_ep``, ``Δθ_sw = (n_o Δo)·a_sw``; near it pronation and the wrist realise
     the step exactly and the shoulder does not pivot;
   * optimisation, Eqs. (3)–(4): the pivot minimising ``k_sw θ_sw² + k_ep θ_ep² + k_wf θ_wf² +
     k_wa θ_wa²`` in the general form of derivations.md §3 (wrist axes not orthogonal), then
     pronation and the wrist realise the rest of the step exactly;
5. joint-limit avoidance: while a shoulder, forearm or wrist limit is violated, pivot the arm about
   the shoulder–wrist axis by ±1° with the hand held (self-motion), in the better direction;
6. repeat 3–5 until E_p and E_o are within tolerance.

Symbols (paper → code): ``a_sw`` shoulder–wrist axis → ``axis_sw``; ``a_ep`` pronation axis (the
forearm frame's third column, −forearm direction); ``a_wf`` wrist flexion axis (forearm radial
axis; positive ``wrist_flexion`` = −t_f of derivations.md §1); ``a_wa`` wrist abduction axis (hand
dorsal axis); ``E_p``/``E_o`` position/orientation errors; ``Δp``/``Δo`` step sizes;
``k_sw, k_ep, k_wf, k_wa`` the weights of Eq. (3).

The loop is written once, on plain numbers (a posture is a ``chain.Chain``: ``R_h, elbow,
pronation, wrist_flexion, wrist_abduction``; each step returns a named tuple), so that numba can
compile it (``jit``): ``_fast.loop.run_loop`` runs the
compiled loop when numba is installed and the same Python otherwise (``ARMIK_JIT=0`` forces the
Python). Tests hold the two to the same answers. The parameters are in ``wang_parameters``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from armik.kinematics._fast.chain import (
    Chain,
    chain_hand,
    chain_violations,
    distal_for_hand,
    forearm_frame_of,
    wrist_of,
)
from armik.kinematics._fast.frames import (
    Mat,
    Vec,
    add,
    column,
    dot,
    matmul,
    matmul_nt,
    minimal_rotation,
    norm,
    rotation_about,
    rotvec,
    scale,
    solve3,
    sub,
)
from armik.kinematics._fast.jit import jitable
from armik.kinematics._fast.limits import LimitTables, Violations, unpack_tables
from armik.kinematics._fast.settings import LoopSettings, unpack_settings
from armik.kinematics.limits import LIMIT_NAMES
from armik.kinematics.wang_parameters import RULES
from armik.kinematics.wang_parameters import STRATEGIES as STRATEGIES
from armik.kinematics.wang_parameters import WangParameters as WangParameters

#: The one limit step 5 leaves alone: the position step's clamp holds the elbow.
_ELBOW = LIMIT_NAMES.index("elbow_flexion")

#: Values per recorded path row: R_h (9, row-major), elbow, pronation, wrist flexion, abduction.
PATH_ROW = 13


class LoopResult(NamedTuple):
    """What ``behaviour_loop`` reached: the final chain and how it got there.

    A named tuple, so that numba can build and return it (``loop.run_loop`` wraps it in a
    ``LoopOutcome`` with sets and states for Python callers).
    """

    R_h: Mat
    elbow: float
    pronation: float
    wrist_flexion: float
    wrist_abduction: float
    converged: bool
    iterations: int
    position_error_m: float
    orientation_error_rad: float
    limits_ok: bool
    #: Bit mask over ``LIMIT_NAMES`` of the limits step 5 acted on.
    active: int
    stalled: bool
    #: Rows of ``path`` filled (the start and one per iteration, while rows last).
    path_rows: int
    violations: Violations


class PoseErrors(NamedTuple):
    """How far a posture's hand is from the target (``errors``)."""

    wrist: Vec
    #: E_p, metres.
    position_error_m: float
    #: The global axis of the turn that takes the hand onto the target's frame.
    axis: Vec
    #: E_o, radians.
    orientation_error_rad: float
    #: The posture's hand frame.
    H: Mat


class Pivoted(NamedTuple):
    """A posture pivoted about the shoulder–wrist axis with the hand held (``_self_motion``)."""

    chain: Chain
    #: Its summed violation of the limits step 5 avoids (``pivot_violation``).
    violation: float


class LimitAvoidance(NamedTuple):
    """What step 5 left (``avoid_limits``)."""

    chain: Chain
    #: No limit step 5 avoids is violated any more.
    ok: bool
    #: Bit mask (``1 << LIMIT_NAMES`` index) of the limits that made it act.
    active: int


# --- steps 3–5 on plain numbers (jitable) --------------------------------------------------------


@jitable
def _shoulder_wrist_axis(wrist: Vec) -> tuple[bool, Vec]:
    length = norm(wrist)
    if length > 1e-9:
        return True, scale(wrist, 1.0 / length)
    return False, wrist


@jitable
def share_of_pivot(F: Mat, H: Mat, axis: Vec, axis_sw: Vec, s: LoopSettings) -> float:
    """Δθ_sw per unit of orientation step (derivations.md §3, general form of Eq. (4)).

    ``g = A⁻¹ n_o``, ``h = A⁻¹ a_sw`` with ``A = [a_ep a_wf a_wa]``;
    ``Δθ_sw / Δo = Σ k_i g_i h_i / (k_sw + Σ k_i h_i²)``; ``F`` and ``H`` are the forearm and
    hand frames.
    """
    a_ep = column(F, 2)
    a_wf = column(F, 1)  # positive wrist_flexion turns the hand about +y_f
    a_wa = column(H, 0)  # positive wrist_abduction turns the hand about the hand's dorsal axis
    A: Mat = (a_ep[0], a_wf[0], a_wa[0], a_ep[1], a_wf[1], a_wa[1], a_ep[2], a_wf[2], a_wa[2])
    g_ok, g = solve3(A, axis)
    h_ok, h = solve3(A, axis_sw)
    if not (g_ok and h_ok):
        return 0.0
    numerator = s.k_ep * g[0] * h[0] + s.k_wf * g[1] * h[1] + s.k_wa * g[2] * h[2]
    denominator = s.k_sw + s.k_ep * h[0] * h[0] + s.k_wf * h[1] * h[1] + s.k_wa * h[2] * h[2]
    return numerator / denominator


@jitable
def orientation_step(
    s: LoopSettings,
    c: Chain,
    axis: Vec,
    angle: float,
    position_error_m: float,
    wrist: Vec,
    H: Mat,
) -> Chain:
    """Step 4: turn the hand by ``angle`` about ``axis`` (global) the strategy's way.

    ``H`` is the current hand frame. Returns the new posture; the elbow and the wrist centre do
    not move.

    * rules (§2.3.1): far from the target, pronation and shoulder pivoting only; near it,
      pronation and the wrist turn the hand exactly, no pivot;
    * optimisation (§2.3.2): pivot by the Eq. (4) share, then pronation and the wrist realise the
      rest of the step exactly.
    """
    ok, axis_sw = _shoulder_wrist_axis(wrist)
    R_h, elbow = c.R_h, c.elbow
    if s.strategy == RULES:
        if position_error_m > s.far_threshold_m:
            omega = scale(axis, angle)
            a_ep = column(forearm_frame_of(R_h, elbow, c.pronation), 2)
            if ok:
                R_h = matmul(rotation_about(axis_sw, dot(omega, axis_sw)), R_h)
            return Chain(
                R_h, elbow, c.pronation + dot(omega, a_ep), c.wrist_flexion, c.wrist_abduction
            )
        p, f, a = distal_for_hand(R_h, elbow, matmul(rotation_about(axis, angle), H))
        return Chain(R_h, elbow, p, f, a)
    H_goal = matmul(rotation_about(axis, angle), H)
    if ok:
        share = share_of_pivot(forearm_frame_of(R_h, elbow, c.pronation), H, axis, axis_sw, s)
        R_h = matmul(rotation_about(axis_sw, angle * share), R_h)
    p, f, a = distal_for_hand(R_h, elbow, H_goal)
    return Chain(R_h, elbow, p, f, a)


@jitable
def position_step(
    c: Chain,
    target: Vec,
    step_m: float,
    upper_arm_m: float,
    forearm_m: float,
    elbow_low: float,
    elbow_high: float,
) -> Chain:
    """Step 3, exact finite variant (derivations.md §2): the wrist ``step_m`` towards ``target``.

    Returns the new posture: only the humerus and the elbow move; the hand is carried (the
    distal angles stay).
    """
    R_h = c.R_h
    wrist = wrist_of(R_h, c.elbow, upper_arm_m, forearm_m)
    error = sub(target, wrist)
    distance = norm(error)
    if distance <= 0.0:
        return c
    goal = add(wrist, scale(error, min(step_m, distance) / distance))
    l1, l2 = upper_arm_m, forearm_m
    cos_flexion = (dot(goal, goal) - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    cos_flexion = -1.0 if cos_flexion < -1.0 else (1.0 if cos_flexion > 1.0 else cos_flexion)
    elbow = min(elbow_high, max(elbow_low, math.acos(cos_flexion)))
    moved = wrist_of(R_h, elbow, l1, l2)
    if norm(goal) > 1e-12 and norm(moved) > 1e-12:
        R_h = matmul(minimal_rotation(moved, goal), R_h)
    return Chain(R_h, elbow, c.pronation, c.wrist_flexion, c.wrist_abduction)


@jitable
def pivot_violation(values: Violations) -> float:
    """The summed violation of the limits step 5 avoids (0 when all hold)."""
    total = 0.0
    for i in range(len(values)):
        if i != _ELBOW and values[i] > 0.0:
            total += values[i]
    return total


@jitable
def _violated_mask(values: Violations) -> int:
    mask = 0
    for i in range(len(values)):
        if i != _ELBOW and values[i] > 0.0:
            mask |= 1 << i
    return mask


@jitable
def _self_motion(
    t: LimitTables, R_h: Mat, elbow: float, H: Mat, axis: Vec, angle: float
) -> Pivoted:
    """The posture pivoted by ``angle`` about ``axis`` with the hand ``H`` held."""
    R = matmul(rotation_about(axis, angle), R_h)
    p, f, a = distal_for_hand(R, elbow, H)
    moved = Chain(R, elbow, p, f, a)
    return Pivoted(moved, pivot_violation(chain_violations(t, moved)))


@jitable
def avoid_limits(t: LimitTables, s: LoopSettings, c: Chain, wrist: Vec) -> LimitAvoidance:
    """Step 5: pivot by ±1° steps (hand held) while a shoulder, forearm or wrist limit is violated.

    The direction is the one of the two 1° trials that lowers the summed violation more; the arm
    then keeps pivoting that way, one step at a time, while the violation falls and is not yet
    zero. The number of steps is found by doubling and bisection rather than one by one — the same
    count whenever the violation falls steadily, at a fraction of the evaluations.

    The elbow is never moved (the position step's clamp holds it).
    """
    values = chain_violations(t, c)
    current = pivot_violation(values)
    if current <= 0.0:
        return LimitAvoidance(c, True, 0)
    active = _violated_mask(values)
    ok, axis_sw = _shoulder_wrist_axis(wrist)
    if not ok:
        return LimitAvoidance(c, False, active)
    R_h, elbow, H = c.R_h, c.elbow, chain_hand(c)
    unit_step = s.pivot_step_rad
    plus = _self_motion(t, R_h, elbow, H, axis_sw, unit_step)
    minus = _self_motion(t, R_h, elbow, H, axis_sw, -unit_step)
    sign, good = (1.0, plus) if plus.violation <= minus.violation else (-1.0, minus)
    if good.violation >= current:  # a local minimum: the loop's stall handling takes over
        return LimitAvoidance(c, False, active)
    # Gallop: k = 1, 2, 4, … steps while the violation keeps falling and stays positive.
    good_k = 1
    k = 1
    bad_k = 0
    while good.violation > 0.0 and k < s.max_pivot_steps:
        k = min(2 * k, s.max_pivot_steps)
        trial = _self_motion(t, R_h, elbow, H, axis_sw, sign * k * unit_step)
        if trial.violation <= 0.0:
            bad_k = k  # first count known to clear every limit
            good_k, good = k, trial
            break
        if trial.violation >= good.violation:
            bad_k = -k  # the fall stopped somewhere before k
            break
        good_k, good = k, trial
    if bad_k > 0:  # bisect for the smallest clearing count in (k/2, k]
        low = good_k // 2 if good_k > 1 else 0
        high = good_k
        while high - low > 1:
            middle = (low + high) // 2
            trial = _self_motion(t, R_h, elbow, H, axis_sw, sign * middle * unit_step)
            if trial.violation <= 0.0:
                high, good = middle, trial
            else:
                low = middle
    elif bad_k < 0:  # walk on one step at a time from the last count that still helped
        for count in range(good_k + 1, -bad_k):
            trial = _self_motion(t, R_h, elbow, H, axis_sw, sign * count * unit_step)
            if trial.violation >= good.violation:
                break
            good = trial
            if good.violation <= 0.0:
                break
    return LimitAvoidance(good.chain, good.violation <= 0.0, active)


@jitable
def errors(
    c: Chain, target: Vec, H_target: Mat, upper_arm_m: float, forearm_m: float
) -> PoseErrors:
    """How far the posture ``c``'s hand is from (``target``, ``H_target``)."""
    wrist = wrist_of(c.R_h, c.elbow, upper_arm_m, forearm_m)
    H = chain_hand(c)
    axis, angle = rotvec(matmul_nt(H_target, H))
    return PoseErrors(wrist, norm(sub(target, wrist)), axis, angle, H)


@jitable
def grown_steps(e_p: float, e_o: float, step_p: float, step_o: float) -> tuple[float, float]:
    """Steps that shrink towards the paper's values near the target: large first, small last.

    Both errors are covered in the same number of iterations (a straight hand path in position
    and orientation), never with steps below the paper's.
    """
    count = max(1.0, math.ceil(max(e_p / (4.0 * step_p), e_o / (4.0 * step_o))))
    return max(step_p, e_p / count), max(step_o, e_o / count)


@jitable
def _record(path: Any, row: int, c: Chain) -> int:
    if row >= len(path):
        return row
    for j in range(9):
        path[row, j] = c.R_h[j]
    path[row, 9] = c.elbow
    path[row, 10] = c.pronation
    path[row, 11] = c.wrist_flexion
    path[row, 12] = c.wrist_abduction
    return row + 1


@jitable
def behaviour_loop(
    t: LimitTables,
    s: LoopSettings,
    R_h: Mat,
    elbow: float,
    pronation: float,
    wrist_flexion: float,
    wrist_abduction: float,
    target: Vec,
    H_target: Mat,
    upper_arm_m: float,
    forearm_m: float,
    path: Any,
) -> LoopResult:
    """Steps 2–6 of Wang (1999) from a posture towards (``target``, ``H_target``).

    ``path`` is an array of ``PATH_ROW`` columns that receives one posture per iteration (the
    start first) while it has rows; give it none to record nothing. ``packed_loop`` is its
    compiled entry point.
    """
    if s.impose_comfort:  # step 2
        c = Chain(R_h, elbow, s.comfort_pronation_rad, 0.0, 0.0)
    else:
        c = Chain(R_h, elbow, pronation, wrist_flexion, wrist_abduction)
    rows = _record(path, 0, c)
    active = 0
    best_progress = math.inf
    since_progress = 0
    iterations = 0
    converged = False
    stalled = False
    limits_ok = pivot_violation(chain_violations(t, c)) <= 0.0
    while True:
        e = errors(c, target, H_target, upper_arm_m, forearm_m)
        e_p, e_o = e.position_error_m, e.orientation_error_rad
        reached = e_p <= s.position_tolerance_m and e_o <= s.orientation_tolerance_rad
        if reached and limits_ok:
            converged = True
            break
        if reached and iterations > 0:
            # Hand pose held but step 5 is stuck at a local minimum: steps 3–4 will not act
            # again, so nothing can change — stalled now rather than after stall_iterations.
            stalled = True
            break
        progress = e_p / s.position_step_m + e_o / s.orientation_step_rad
        if progress < best_progress - 1e-6:
            best_progress, since_progress = progress, 0
        else:
            since_progress += 1
        if iterations >= s.max_iterations or since_progress >= s.stall_iterations:
            stalled = True
            break
        iterations += 1
        step_p, step_o = s.position_step_m, s.orientation_step_rad
        if s.adaptive_steps:
            step_p, step_o = grown_steps(e_p, e_o, step_p, step_o)
        if e_p > s.position_tolerance_m:  # step 3
            c = position_step(c, target, step_p, upper_arm_m, forearm_m, t.elbow_low, t.elbow_high)
            e = errors(c, target, H_target, upper_arm_m, forearm_m)
            e_p, e_o = e.position_error_m, e.orientation_error_rad
        if e_o > s.orientation_tolerance_rad:  # step 4
            c = orientation_step(s, c, e.axis, min(step_o, e_o), e_p, e.wrist, e.H)
        step_five = avoid_limits(t, s, c, e.wrist)
        c, limits_ok = step_five.chain, step_five.ok
        active |= step_five.active
        rows = _record(path, rows, c)
    return LoopResult(
        c.R_h, c.elbow, c.pronation, c.wrist_flexion, c.wrist_abduction, converged, iterations,
        e_p, e_o, limits_ok, active, stalled, rows, chain_violations(t, c),
    )  # fmt: skip


def packed_loop(
    tables: NDArray[np.float64],
    settings: NDArray[np.float64],
    R_h: Mat,
    elbow: float,
    pronation: float,
    wrist_flexion: float,
    wrist_abduction: float,
    target: Vec,
    H_target: Mat,
    upper_arm_m: float,
    forearm_m: float,
    path: Any,
) -> tuple[Any, ...]:
    """``behaviour_loop`` on ``packed_tables`` and ``packed_settings``: numba's entry point.

    Flat arrays cross into compiled code far faster than named tuples, which numba types field
    by field on every call; for the same reason the result leaves as a plain tuple, in
    ``LoopResult`` order (boxing the named tuple cost a tenth of a warm solve), and
    ``loop.run_loop`` names it.
    """
    r = behaviour_loop(
        unpack_tables(tables), unpack_settings(settings), R_h, elbow, pronation, wrist_flexion,
        wrist_abduction, target, H_target, upper_arm_m, forearm_m, path,
    )  # fmt: skip
    return (
        r.R_h, r.elbow, r.pronation, r.wrist_flexion, r.wrist_abduction, r.converged,
        r.iterations, r.position_error_m, r.orientation_error_rad, r.limits_ok, r.active,
        r.stalled, r.path_rows, r.violations,
    )  # fmt: skip
