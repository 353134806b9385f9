"""The behaviour-based inverse kinematics of Wang (1999), steps 2–6 of §2.3.

Given a start posture and a final hand pose (wrist centre + hand frame), the arm is moved by small
steps the way a person's arm moves, not by solving for any posture that fits:

1. take the start posture and the target;
2. impose the initial comfort posture of forearm and wrist (semi-pronated forearm, neutral wrist);
3. position step, Eq. (1): move the wrist ``min(Δp, E_p)`` straight towards the target with the
   minimal shoulder motion ``a_sn Δθ_sn`` and the elbow ``Δθ_ef`` — the exact finite variant of
   gaps.md §1.3 (law of cosines for the elbow, then the minimal shoulder rotation); the hand is
   carried;
4. orientation step ``n_o Δo`` by a swappable strategy (``OrientationStep``):
   * rules: far from the target (E_p > 50 mm) forearm pronation and shoulder pivoting only,
     ``Δθ_ep = (n_o Δo)·a_ep``, ``Δθ_sw = (n_o Δo)·a_sw``; near it pronation and the wrist realise
     the step exactly and the shoulder does not pivot;
   * optimisation, Eqs. (3)–(4): the pivot minimising ``k_sw θ_sw² + k_ep θ_ep² + k_wf θ_wf² +
     k_wa θ_wa²`` in the general form of gaps.md §1.4 (wrist axes not orthogonal), then pronation
     and the wrist realise the rest of the step exactly;
5. joint-limit avoidance: while a shoulder, forearm or wrist limit is violated, pivot the arm about
   the shoulder–wrist axis by ±1° with the hand held (self-motion), in the better direction;
6. repeat 3–5 until E_p and E_o are within tolerance.

Symbols (paper → code): ``a_sw`` shoulder–wrist axis → ``axis_sw``; ``a_ep`` pronation axis (the
forearm frame's third column, −forearm direction); ``a_wf`` wrist flexion axis (forearm radial
axis; positive ``wrist_flexion`` = −t_f of gaps.md); ``a_wa`` wrist abduction axis (hand dorsal
axis); ``E_p``/``E_o`` position/orientation errors; ``Δp``/``Δo`` step sizes;
``k_sw, k_ep, k_wf, k_wa`` the weights of Eq. (3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

from armik.errors import ConfigError
from armik.kinematics.chain import (
    ChainState,
    forearm_frame,
    hand_frame,
    pivot,
    set_distal_for_hand,
    violations,
    wrist_point,
)
from armik.kinematics.limit_check import ViolationFunction, compile_violations
from armik.kinematics.limits import LIMIT_NAMES, JointLimits
from armik.kinematics.smallmath import (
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

#: Limits that step 5 avoids by pivoting (the elbow is held by the position step's clamp).
PIVOT_LIMITS: tuple[int, ...] = tuple(
    i for i, name in enumerate(LIMIT_NAMES) if name != "elbow_flexion"
)


@dataclass(frozen=True, slots=True)
class WangParameters:
    """Every tunable of the solver, with the values of Wang (1999) as defaults.

    Attributes:
        k_sw: Weight of shoulder pivoting in Eq. (3).
        k_ep: Weight of forearm pronation.
        k_wf: Weight of wrist flexion–extension.
        k_wa: Weight of wrist abduction–adduction.
        position_step_m: Δp, the wrist step per iteration.
        orientation_step_rad: Δo, the hand rotation step per iteration.
        pivot_step_rad: Δθ_sw of step 5.
        far_threshold_m: E_p above which the hand is "far from the object" (rules).
        position_tolerance_m: Converged when E_p is below this …
        orientation_tolerance_rad: … and E_o below this, with no limit violated.
        comfort_pronation_rad: The "semi-pronated" forearm of step 2 (mid-prone by default).
        impose_comfort: Do step 2 (off when continuing a path: the posture is already natural).
        adaptive_steps: Grow Δp and Δo with the error (paper §2.3.2's suggestion to save time).
        max_iterations: Bound on steps 3–5 repetitions.
        max_pivot_steps: Bound on the ±1° pivots of one step 5.
        stall_iterations: Iterations without progress after which the loop counts as stalled.
        swivel_fallback: When the loop stalls, finish with the swivel-range search.
    """

    k_sw: float = 1.5
    k_ep: float = 1.0
    k_wf: float = 2.0
    k_wa: float = 3.0
    position_step_m: float = 0.040
    orientation_step_rad: float = math.radians(5.0)
    pivot_step_rad: float = math.radians(1.0)
    far_threshold_m: float = 0.050
    position_tolerance_m: float = 0.001
    orientation_tolerance_rad: float = math.radians(0.5)
    comfort_pronation_rad: float = 0.0
    impose_comfort: bool = True
    adaptive_steps: bool = False
    max_iterations: int = 400
    max_pivot_steps: int = 180
    stall_iterations: int = 12
    swivel_fallback: bool = True

    def __post_init__(self) -> None:
        positive = (
            "k_sw",
            "k_ep",
            "k_wf",
            "k_wa",
            "position_step_m",
            "orientation_step_rad",
            "pivot_step_rad",
            "position_tolerance_m",
            "orientation_tolerance_rad",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"solver parameter {name} = {value!r}: must be positive")
        if not math.isfinite(self.far_threshold_m) or self.far_threshold_m < 0.0:
            raise ConfigError("solver parameter far_threshold_m must be ≥ 0")
        for name in ("max_iterations", "max_pivot_steps", "stall_iterations"):
            if getattr(self, name) < 1:
                raise ConfigError(f"solver parameter {name} must be ≥ 1")


class OrientationStep(Protocol):
    """Step 4: turn the hand by ``angle`` about ``axis`` (global), the way the strategy prefers."""

    @property
    def name(self) -> str:
        """The strategy's name (``--method``)."""
        ...

    def __call__(
        self,
        state: ChainState,
        axis: Vec,
        angle: float,
        position_error_m: float,
        wrist: Vec,
        H: Mat,
        params: WangParameters,
    ) -> None:
        """Apply the orientation step to ``state`` in place (``H`` = its current hand frame)."""
        ...


def _shoulder_wrist_axis(wrist: Vec) -> Vec | None:
    length = norm(wrist)
    return scale(wrist, 1.0 / length) if length > 1e-9 else None


@dataclass(frozen=True, slots=True)
class RulesStep:
    """Wang's rule-based step 4 (§2.3.1): pivot + pronation far, pronation + wrist near."""

    name: str = "rules"

    def __call__(
        self,
        state: ChainState,
        axis: Vec,
        angle: float,
        position_error_m: float,
        wrist: Vec,
        H: Mat,
        params: WangParameters,
    ) -> None:
        """Apply the rules' orientation step in place."""
        if position_error_m > params.far_threshold_m:
            omega = scale(axis, angle)
            a_ep = column(forearm_frame(state), 2)
            state.pronation += dot(omega, a_ep)
            axis_sw = _shoulder_wrist_axis(wrist)
            if axis_sw is not None:
                pivot(state, axis_sw, dot(omega, axis_sw), hold_hand=False)
        else:
            set_distal_for_hand(state, matmul(rotation_about(axis, angle), H))


@dataclass(frozen=True, slots=True)
class OptimizationStep:
    """Wang's optimisation step 4 (§2.3.2): Eq. (4) generalised to non-orthogonal wrist axes."""

    name: str = "optimization"

    def __call__(
        self,
        state: ChainState,
        axis: Vec,
        angle: float,
        position_error_m: float,
        wrist: Vec,
        H: Mat,
        params: WangParameters,
    ) -> None:
        """Apply the optimisation's orientation step in place."""
        H_goal = matmul(rotation_about(axis, angle), H)
        axis_sw = _shoulder_wrist_axis(wrist)
        if axis_sw is not None:
            share = pivot_share(forearm_frame(state), H, axis, axis_sw, params)
            pivot(state, axis_sw, angle * share, hold_hand=False)
        set_distal_for_hand(state, H_goal)


def pivot_share(F: Mat, H: Mat, axis: Vec, axis_sw: Vec, params: WangParameters) -> float:
    """Δθ_sw per unit of orientation step (gaps.md §1.4, general form of Eq. (4)).

    ``g = A⁻¹ n_o``, ``h = A⁻¹ a_sw`` with ``A = [a_ep a_wf a_wa]``;
    ``Δθ_sw / Δo = Σ k_i g_i h_i / (k_sw + Σ k_i h_i²)``; ``F`` and ``H`` are the forearm and
    hand frames.
    """
    a_ep = column(F, 2)
    a_wf = column(F, 1)  # positive wrist_flexion turns the hand about +y_f
    a_wa = column(H, 0)  # positive wrist_abduction turns the hand about the hand's dorsal axis
    A: Mat = (a_ep[0], a_wf[0], a_wa[0], a_ep[1], a_wf[1], a_wa[1], a_ep[2], a_wf[2], a_wa[2])
    g = solve3(A, axis)
    h = solve3(A, axis_sw)
    if g is None or h is None:
        return 0.0
    k = (params.k_ep, params.k_wf, params.k_wa)
    numerator = k[0] * g[0] * h[0] + k[1] * g[1] * h[1] + k[2] * g[2] * h[2]
    denominator = params.k_sw + k[0] * h[0] * h[0] + k[1] * h[1] * h[1] + k[2] * h[2] * h[2]
    return numerator / denominator


STRATEGIES: dict[str, OrientationStep] = {"rules": RulesStep(), "optimization": OptimizationStep()}


def position_step(
    state: ChainState,
    target: Vec,
    step_m: float,
    upper_arm_m: float,
    forearm_m: float,
    limits: JointLimits,
) -> None:
    """Step 3, exact finite variant (gaps.md §1.3): wrist ``step_m`` straight towards ``target``."""
    wrist = wrist_point(state, upper_arm_m, forearm_m)
    error = sub(target, wrist)
    distance = norm(error)
    if distance <= 0.0:
        return
    goal = add(wrist, scale(error, min(step_m, distance) / distance))
    l1, l2 = upper_arm_m, forearm_m
    cos_flexion = (dot(goal, goal) - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    cos_flexion = -1.0 if cos_flexion < -1.0 else (1.0 if cos_flexion > 1.0 else cos_flexion)
    state.elbow = limits.elbow_flexion.clamp(math.acos(cos_flexion))
    moved = wrist_point(state, l1, l2)
    if norm(goal) > 1e-12 and norm(moved) > 1e-12:
        state.R_h = matmul(minimal_rotation(moved, goal), state.R_h)


def _pivot_violation(values: tuple[float, float, float, float, float]) -> float:
    return sum(values[i] for i in PIVOT_LIMITS if values[i] > 0.0)


def _self_motion(
    R_h: Mat, elbow: float, H: Mat, axis: Vec, angle: float, limits: ViolationFunction
) -> tuple[ChainState, float]:
    """The state pivoted by ``angle`` about ``axis`` with the hand ``H`` held; its violation."""
    trial = ChainState(matmul(rotation_about(axis, angle), R_h), elbow, 0.0, 0.0, 0.0)
    set_distal_for_hand(trial, H)
    return trial, _pivot_violation(violations(trial, limits))


def avoid_limits(
    state: ChainState,
    wrist: Vec,
    limits: ViolationFunction,
    params: WangParameters,
    active: set[str],
) -> bool:
    """Step 5: pivot by ±1° steps (hand held) while a shoulder, forearm or wrist limit is violated.

    The direction is the one of the two 1° trials that lowers the summed violation more; the arm
    then keeps pivoting that way, one step at a time, while the violation falls and is not yet
    zero. The number of steps is found by doubling and bisection rather than one by one — the same
    count whenever the violation falls steadily, at a fraction of the evaluations. Returns True
    when no such limit is violated any more; the names of the limits that made it act are added to
    ``active``.
    """
    values = violations(state, limits)
    current = _pivot_violation(values)
    if current <= 0.0:
        return True
    active.update(LIMIT_NAMES[i] for i in PIVOT_LIMITS if values[i] > 0.0)
    axis_sw = _shoulder_wrist_axis(wrist)
    if axis_sw is None:
        return False
    H = hand_frame(state)
    R_h, elbow, unit_step = state.R_h, state.elbow, params.pivot_step_rad
    plus = _self_motion(R_h, elbow, H, axis_sw, unit_step, limits)
    minus = _self_motion(R_h, elbow, H, axis_sw, -unit_step, limits)
    sign, (best, value) = (1.0, plus) if plus[1] <= minus[1] else (-1.0, minus)
    if value >= current:
        return False  # a local minimum: the loop's stall handling takes over
    # Gallop: k = 1, 2, 4, … steps while the violation keeps falling and stays positive.
    good_k, good, good_value = 1, best, value
    k = 1
    bad_k = 0
    while good_value > 0.0 and k < params.max_pivot_steps:
        k = min(2 * k, params.max_pivot_steps)
        trial, trial_value = _self_motion(R_h, elbow, H, axis_sw, sign * k * unit_step, limits)
        if trial_value <= 0.0:
            bad_k = k  # first count known to clear every limit
            good_k, good, good_value = k, trial, trial_value
            break
        if trial_value >= good_value:
            bad_k = -k  # the fall stopped somewhere before k
            break
        good_k, good, good_value = k, trial, trial_value
    if bad_k > 0:  # bisect for the smallest clearing count in (k/2, k]
        low = good_k // 2 if good_k > 1 else 0
        high = good_k
        while high - low > 1:
            middle = (low + high) // 2
            trial, trial_value = _self_motion(
                R_h, elbow, H, axis_sw, sign * middle * unit_step, limits
            )
            if trial_value <= 0.0:
                high, good, good_value = middle, trial, trial_value
            else:
                low = middle
    elif bad_k < 0:  # walk on one step at a time from the last count that still helped
        for count in range(good_k + 1, -bad_k):
            trial, trial_value = _self_motion(
                R_h, elbow, H, axis_sw, sign * count * unit_step, limits
            )
            if trial_value >= good_value:
                break
            good, good_value = trial, trial_value
            if good_value <= 0.0:
                break
    state.R_h, state.pronation = good.R_h, good.pronation
    state.wrist_flexion, state.wrist_abduction = good.wrist_flexion, good.wrist_abduction
    return good_value <= 0.0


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


def errors(
    state: ChainState, target: Vec, H_target: Mat, upper_arm_m: float, forearm_m: float
) -> tuple[Vec, float, Vec, float, Mat]:
    """(wrist, E_p, orientation error axis, E_o, hand frame) of a state."""
    wrist = wrist_point(state, upper_arm_m, forearm_m)
    H = hand_frame(state)
    axis, angle = rotvec(matmul_nt(H_target, H))
    return wrist, norm(sub(target, wrist)), axis, angle, H


def run_loop(
    start: ChainState,
    target: Vec,
    H_target: Mat,
    upper_arm_m: float,
    forearm_m: float,
    limits: JointLimits,
    params: WangParameters,
    strategy: OrientationStep,
    *,
    record_path: bool = False,
) -> LoopOutcome:
    """Steps 2–6 of Wang (1999) from ``start`` towards (``target``, ``H_target``)."""
    state = start.copy()
    violation_of = compile_violations(limits)
    if params.impose_comfort:  # step 2
        state.pronation = params.comfort_pronation_rad
        state.wrist_flexion = state.wrist_abduction = 0.0
    path = [state.copy()] if record_path else None
    active: set[str] = set()
    best_progress = math.inf
    since_progress = 0
    iterations = 0
    limits_ok = _pivot_violation(violations(state, violation_of)) <= 0.0
    while True:
        wrist, e_p, axis, e_o, H = errors(state, target, H_target, upper_arm_m, forearm_m)
        reached = e_p <= params.position_tolerance_m and e_o <= params.orientation_tolerance_rad
        if reached and limits_ok:
            return LoopOutcome(state, True, iterations, e_p, e_o, True, active, path)
        if reached and iterations > 0:
            # Hand pose held but step 5 is stuck at a local minimum: steps 3–4 will not act
            # again, so nothing can change — stalled now rather than after stall_iterations.
            return LoopOutcome(state, False, iterations, e_p, e_o, False, active, path, True)
        progress = e_p / params.position_step_m + e_o / params.orientation_step_rad
        if progress < best_progress - 1e-6:
            best_progress, since_progress = progress, 0
        else:
            since_progress += 1
        if iterations >= params.max_iterations or since_progress >= params.stall_iterations:
            return LoopOutcome(
                state, False, iterations, e_p, e_o, limits_ok, active, path, stalled=True
            )
        iterations += 1
        step_p, step_o = params.position_step_m, params.orientation_step_rad
        if params.adaptive_steps:
            step_p, step_o = _adaptive(e_p, e_o, step_p, step_o)
        if e_p > params.position_tolerance_m:  # step 3
            position_step(state, target, step_p, upper_arm_m, forearm_m, limits)
            wrist, e_p, axis, e_o, H = errors(state, target, H_target, upper_arm_m, forearm_m)
        if e_o > params.orientation_tolerance_rad:  # step 4
            strategy(state, axis, min(step_o, e_o), e_p, wrist, H, params)
        limits_ok = avoid_limits(state, wrist, violation_of, params, active)  # step 5
        if path is not None:
            path.append(state.copy())


def _adaptive(e_p: float, e_o: float, step_p: float, step_o: float) -> tuple[float, float]:
    """Steps that shrink towards the paper's values near the target: large first, small last.

    Both errors are covered in the same number of iterations (a straight hand path in position
    and orientation), never with steps below the paper's.
    """
    count = max(1.0, math.ceil(max(e_p / (4.0 * step_p), e_o / (4.0 * step_o))))
    return max(step_p, e_p / count), max(step_o, e_o / count)
