"""The steps of one solve, and its result: what ``solver.Solver`` puts together.

``behavioural_solve`` runs the behavioural loop of Wang (1999) (``_fast.loop``) with the chosen
orientation strategy, ``solve_middle`` the middle-elbow method (``swivel``); ``toward_prior`` and
``toward_hint`` move an answer along its swivel circle. Every answer is an ``IKResult``:

* converged by the behavioural loop — the paper's prediction;
* stalled (a limit blocks the straight hand path, oscillation, out of iterations): the feasible
  swivel arcs of the target pose are searched and the feasible posture closest to where the loop
  got is returned (``fallback="swivel"``);
* no in-limit posture holds the hand pose at all (or the wrist is out of reach): the closest
  in-limit posture found (``fallback="closest_in_limits"``), ``converged=False`` unless it meets
  the hand within tolerance anyway (a wrist a rounding error past the arm's length).

A left arm is solved as the mirror image of a right arm (``side="left"``): inputs are mirrored
across the sagittal plane (X negated), outputs mirrored back; joint angles are those of the
mirrored right arm, which is what a mirror-built left rig needs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal, NamedTuple

import numpy as np

from armik.errors import InputError
from armik.kinematics._fast.chain import (
    ChainState,
    hand_frame,
    violations,
    wrist_point,
)
from armik.kinematics._fast.frames import Mat, Vec, matmul_nt, norm, rotvec, sub
from armik.kinematics._fast.limits import Violations, compile_violations
from armik.kinematics._fast.loop import run_loop
from armik.kinematics._fast.prior import prior_weight
from armik.kinematics.body import ArmBody
from armik.kinematics.fallback import (
    DISCONTINUITY_RAD,
    arm_swivel,
    chain_hand,
    closest_in_limits,
    closest_near_swivel,
    onto_reach_shell,
    reachable_circle,
    swivel_fallback,
    turned_in_limits,
)
from armik.kinematics.fallback import (
    clamp_into_limits as clamp_into_limits,
)
from armik.kinematics.fallback import posture_on_circle as posture_on_circle
from armik.kinematics.frames import (
    FloatArray,
    mirror_hand_frame,
    mirror_point,
    wrap_angle,
)
from armik.kinematics.limits import (
    LIMIT_NAMES,
    JointLimits,
    LimitCheck,
    LimitReport,
)
from armik.kinematics.posture import (
    ArmPoints,
    ArmPosture,
    forward_kinematics,
)
from armik.kinematics.swivel import (
    SwivelCircle,
    choose_arc,
    feasible_arcs,
)
from armik.kinematics.swivel_choice import posture_at_swivel, step_along_arc
from armik.kinematics.swivel_prior import SwivelPrior
from armik.kinematics.target import MAX_TARGET_DISTANCE_M as MAX_TARGET_DISTANCE_M
from armik.kinematics.target import HandTarget as HandTarget
from armik.kinematics.target import checked_position as checked_position
from armik.kinematics.wang_parameters import WangParameters

Method = Literal["optimization", "rules", "middle", "human"]
Side = Literal["right", "left"]
METHODS: tuple[str, ...] = ("optimization", "rules", "middle", "human")
_PAPER_PARAMETERS = WangParameters()
#: A measured elbow nearer the shoulder–wrist line than this names no swivel (``toward_hint``).
MIN_HINT_OFF_AXIS_M = 0.01


class IKResult(NamedTuple):
    """What ``solve`` found.

    A named tuple: one is built per solve, up to 500 times a second in a control loop, and a
    frozen dataclass costs five times as much to build.

    Attributes:
        posture: The final posture (right-arm sense; see the module docstring for a left arm).
        converged: True when the hand pose is reached within tolerance inside every limit.
        method: ``"optimization"``, ``"rules"``, ``"middle"`` or ``"human"``.
        iterations: Iterations of the behavioural loop (0 for the middle elbow).
        position_error_m: |W_target − W| at the end.
        orientation_error_rad: Angle between target and final hand frames.
        violations_rad: Every limit's signed violation on the final posture (``LIMIT_NAMES``
            order, radians, negative inside); ``limits`` is the same as a report.
        active_limits: Limits that made step 5 pivot during the solve.
        fallback: None, ``"swivel"`` or ``"closest_in_limits"`` (module docstring).
        side: ``"right"`` or ``"left"``.
        body: The arm's segment lengths.
        path: The postures of every iteration, when asked for.
        discontinuity: The elbow could not move continuously from the start: the feasible arc
            it was on has closed (or never held it), so the answer jumps along the swivel circle;
            or, in a stream, a closest-in-limits answer leapt from the last one
            (``solver.FALLBACK_JUMP_M``). A stream should hold rather than follow such an answer.
    """

    posture: ArmPosture
    converged: bool
    method: str
    iterations: int
    position_error_m: float
    orientation_error_rad: float
    violations_rad: tuple[float, ...]
    active_limits: tuple[str, ...]
    fallback: str | None
    side: str
    body: ArmBody
    path: tuple[ArmPosture, ...] | None = None
    discontinuity: bool = False

    @property
    def limits(self) -> LimitReport:
        """Every limit's verdict on the final posture."""
        return LimitReport(tuple(map(LimitCheck, LIMIT_NAMES, self.violations_rad)))

    @property
    def points(self) -> ArmPoints:
        """Shoulder, elbow, wrist and hand frame of the final posture, in the side's frame."""
        return points_for_side(self.posture, self.body, self.side)


def points_for_side(posture: ArmPosture, body: ArmBody, side: str) -> ArmPoints:
    """FK of a (right-arm sense) posture, mirrored for a left arm."""
    points = forward_kinematics(posture, body)
    if side == "right":
        return points
    return ArmPoints(
        points.shoulder,
        mirror_point(points.elbow),
        mirror_point(points.wrist),
        mirror_hand_frame(points.R_shoulder_hand),
        mirror_point(points.grip),
    )


def _moved_to(
    result: IKResult,
    target: HandTarget,
    posture: ArmPosture | None,
    body: ArmBody,
    limits: JointLimits,
    params: WangParameters,
    method: str,
) -> IKResult:
    """``result`` with its posture replaced by a self-moved one (same hand pose), re-measured."""
    if posture is None:
        return result._replace(method=method)
    return _result(
        posture, target, body, limits, method, result.iterations, result.fallback, result.side,
        result.active_limits, result.path, params, result.discontinuity,
    )  # fmt: skip


def toward_prior(
    result: IKResult,
    target: HandTarget,
    start_out: float | None,
    body: ArmBody,
    limits: JointLimits,
    params: WangParameters,
    prior: SwivelPrior,
    step_rad: float | None = None,
    previous: ArmPosture | None = None,
) -> IKResult:
    """Self-motion from the behavioural answer towards the prior's swivel, on the same arc.

    Args:
        result: The behavioural answer (right arm).
        target: Its target (right arm).
        start_out: The start posture's ``swivel_out`` (the prior's input), or None if undefined.
        body: Segment lengths.
        limits: Joint limits.
        params: Solver parameters (tolerances of the re-measured answer).
        prior: The swivel prior.
        step_rad: Move at most this far along the swivel circle (a stream, pose by pose:
            the elbow is drawn towards the prior's swivel without a jump, and a closed hand path
            gives the same answers lap after lap); None: all the way the arc allows.
        previous: A stream's last answer (right arm), which a step goes on from where no
            in-limit posture holds the hand; None: the behavioural answer is the reference.

    The pull is scaled by ``prior_weight`` of the wrist: none where the shoulder–wrist axis is
    near the vertical (the prior's swivel is undefined there), in full beyond 25° of tilt.
    When no in-limit posture holds the hand pose (``closest_in_limits``), the prior's swivel is
    clamped into the limits instead, and taken if it holds the wrist position at least as well:
    position first, then the elbow where people put it, then the hand as near the target as the
    limits allow from there (docs/interpretations.md, "human where the hand cannot be held"). A
    stream's step there goes on from its last answer, not from the fallback's (which may lie
    across the circle), so the elbow moves on continuously. A fallback answer that met the
    tolerances is only replaced by one that meets them too.
    """
    x, y, z = (float(c) for c in target.position_m)
    weight = prior_weight((x, y, z))
    if weight == 0.0:  # a shoulder–wrist axis near the vertical: the prior has no say there
        return result._replace(method="human")
    arm_m = body.upper_arm_m + body.forearm_m
    wanted_out = prior.predict_out_rad(target.position_m, arm_m, start_out)
    circle, reachable = reachable_circle(target, body, limits)
    psi_now = arm_swivel(circle, result.posture, body)
    closest = result.fallback == "closest_in_limits"
    goes_on = closest and step_rad is not None and previous is not None
    # where no in-limit posture holds the hand, a stream goes on from its own last elbow, not
    # from the closest posture's (which may lie across the circle)
    psi_from = arm_swivel(circle, previous, body) if goes_on and previous is not None else psi_now
    psi_wanted = psi_from + weight * wrap_angle(-wanted_out - psi_from)
    if step_rad is not None:  # a stream: a step, never across the circle in one pose
        psi_wanted = _stepped(psi_from, psi_wanted, step_rad)
    if closest:
        if not reachable:
            return result._replace(method="human")
        jumped = (
            abs(wrap_angle(psi_wanted - psi_from)) > DISCONTINUITY_RAD
            if goes_on
            else result.discontinuity
        )
        clamped = turned_in_limits(circle, target, limits, psi_wanted)
        candidate = _moved_to(result, target, clamped, body, limits, params, "human")
        if _holds_as_near(candidate, result, params):
            return candidate._replace(discontinuity=jumped)
        return result._replace(method="human")
    # the loop converged within its tolerance: a wrist a hair beyond the elbow's reach goes
    # onto the shell, as the compiled cycle's (``_fast.prior.answer_circle``)
    on_shell, _ = onto_reach_shell(target, body, limits)
    posture = posture_at_swivel(on_shell, body, limits, psi_wanted, psi_from=psi_now)
    return _moved_to(result, target, posture, body, limits, params, "human")


def toward_anchor(
    result: IKResult,
    target: HandTarget,
    W: Vec,
    H: Mat,
    anchor: ChainState,
    body: ArmBody,
    limits: JointLimits,
    params: WangParameters,
    step_rad: float,
) -> IKResult:
    """A paper strategy's stream answer moved a step along its arc towards the anchor's swivel.

    The anchor is the loop's answer to the same target (``W``, ``H``) from the stream's start
    (``anchor``, its chain state), a function of the target alone (``kinematics.anchor_step``).
    The step is the compiled cycle's (``_fast.anchor``): at most ``step_rad`` from the answer's
    swivel towards the anchor's, on the arc that holds the answer, and a wrist the loop left a
    hair outside the elbow's reach is moved onto its shell first. An answer that no in-limit
    posture gave (``closest_in_limits``), or a target the loop does not reach from the start, is
    left as it is.
    """
    if result.fallback == "closest_in_limits":
        return result
    from_start = run_loop(
        anchor, W, H, body.upper_arm_m, body.forearm_m, limits, params, result.method
    )
    if not (from_start.converged and from_start.state.is_finite()):
        return result
    on_shell, _ = onto_reach_shell(target, body, limits)
    circle, _ = reachable_circle(on_shell, body, limits)
    psi_now = arm_swivel(circle, result.posture, body)
    psi_wanted = _stepped(
        psi_now, arm_swivel(circle, from_start.state.to_posture(), body), step_rad
    )
    posture = posture_at_swivel(on_shell, body, limits, psi_wanted, psi_from=psi_now)
    return _moved_to(result, target, posture, body, limits, params, result.method)


def toward_hint(
    result: IKResult,
    target: HandTarget,
    hint: FloatArray,
    body: ArmBody,
    limits: JointLimits,
    params: WangParameters,
    step_rad: float | None,
    step_from: ArmPosture | None = None,
) -> IKResult:
    """The in-limit swivel nearest a measured elbow: on any arc, or a step along the current one.

    ``step_from``: the posture a step goes on from (default: ``result``'s). A ``middle`` stream
    gives its last answer: its method's answer is the arc's middle afresh every pose, so steps
    from it would never get further than one step from the middle.

    A hint within ``MIN_HINT_OFF_AXIS_M`` of the shoulder–wrist line names no swivel (every elbow
    of the circle is as near it, and a millimetre's noise would swing the answer across the
    circle): the answer is left as the method gave it.
    """
    circle, _ = reachable_circle(target, body, limits)
    off = np.asarray(hint, dtype=float) - circle.centre
    if math.hypot(float(off @ circle.u), float(off @ circle.v)) < MIN_HINT_OFF_AXIS_M:
        return result
    psi_hint = circle.psi_of(hint)
    psi_now = arm_swivel(circle, result.posture if step_from is None else step_from, body)
    if result.fallback == "closest_in_limits":  # no in-limit posture holds the hand
        return _hinted_closest(result, target, circle, psi_hint, psi_now, body, limits, params,
                               step_rad)  # fmt: skip
    if step_rad is None:
        posture = posture_at_swivel(target, body, limits, psi_hint)
    else:  # a step the way the elbow's own arc goes towards its swivel nearest the hint
        posture = step_along_arc(target, body, limits, psi_hint, psi_now, step_rad)
    return _moved_to(result, target, posture, body, limits, params, result.method)


def _hinted_closest(
    result: IKResult,
    target: HandTarget,
    circle: SwivelCircle,
    psi_hint: float,
    psi_now: float,
    body: ArmBody,
    limits: JointLimits,
    params: WangParameters,
    step_rad: float | None,
) -> IKResult:
    """A closest-in-limits answer with its elbow moved towards the hint, the wrist held as near.

    The elbow goes to the swivel nearest the hint (a step towards it in a stream) among those
    that keep the wrist on the target (``fallback.closest_near_swivel``); taken only if it holds
    the wrist as near as the answer does, position first as the fallback has it.
    """
    psi_wanted = psi_hint if step_rad is None else _stepped(psi_now, psi_hint, step_rad)
    posture = closest_near_swivel(circle, target, limits, psi_wanted)
    if posture is None:
        return result
    candidate = _moved_to(result, target, posture, body, limits, params, result.method)
    return candidate if _holds_as_near(candidate, result, params) else result


def _holds_as_near(candidate: IKResult, result: IKResult, params: WangParameters) -> bool:
    """Whether a fallback's moved answer may replace it: position first, convergence kept.

    It must hold the wrist as near as ``result`` (or within the tolerance), and a ``result``
    that met the tolerances is replaced only by one that meets them too.
    """
    near = candidate.position_error_m <= max(params.position_tolerance_m, result.position_error_m)
    return near and (candidate.converged or not result.converged)


def _stepped(psi_from: float, psi_goal: float, step_rad: float) -> float:
    """The swivel at most ``step_rad`` from ``psi_from`` towards ``psi_goal``, the short way."""
    return psi_from + max(-step_rad, min(step_rad, wrap_angle(psi_goal - psi_from)))


def check_types(*checks: tuple[str, object, type | tuple[type, ...], str]) -> None:
    """Raise ``InputError`` for the first ``(name, value, wanted type, how to make one)`` off type.

    A newcomer's mix-up (joint angles for a posture, swapped arguments) is named at the door,
    not met deep in the loop as an ``AttributeError``.
    """
    for name, value, wanted, how in checks:
        if not isinstance(value, wanted):
            raise InputError(f"{name} must be {_type_names(wanted)}, not {type(value).__name__} "
                             f"(make one with {how})")  # fmt: skip


def _type_names(wanted: type | tuple[type, ...]) -> str:
    kinds = wanted if isinstance(wanted, tuple) else (wanted,)
    return " or ".join("None" if k is type(None) else k.__name__ for k in kinds)


def check_method_and_side(method: str, side: str) -> None:
    """Raise ``InputError`` for an unknown method or side."""
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if side not in ("right", "left"):
        raise InputError(f"unknown side {side!r}; choose right or left")


def behavioural_solve(
    W: Vec,
    H: Mat,
    state: ChainState,
    right_target: Callable[[], HandTarget],
    start: ArmPosture,
    *,
    body: ArmBody,
    limits: JointLimits,
    method: str,
    side: str,
    params: WangParameters,
    record_path: bool = False,
) -> tuple[IKResult, ChainState | None]:
    """The behavioural loop from ``state`` (= ``start``) to a right-arm target, and its result.

    ``W``/``H`` are the target in the loop's terms (wrist, chain-order hand frame);
    ``right_target`` builds the ``HandTarget`` only if the swivel fallback needs it. Also returns
    the final chain state when the loop converged (a stream's next start, already converted).
    """
    outcome = run_loop(
        state,
        W,
        H,
        body.upper_arm_m,
        body.forearm_m,
        limits,
        params,
        method,
        record_path=record_path,
    )
    finite = outcome.state.is_finite()
    path = None
    if outcome.path is not None:
        path = tuple(s.to_posture() for s in outcome.path if s.is_finite())
    active = tuple(sorted(outcome.active_limits)) if outcome.active_limits else ()
    if outcome.converged and finite:
        # The loop has just measured this state against the target: reuse, don't recompute.
        values = outcome.violations
        result = IKResult(
            outcome.state.to_posture(), max(values) <= 0.0, method, outcome.iterations,
            outcome.position_error_m, outcome.orientation_error_rad, values, active,
            None, side, body, path,
        )  # fmt: skip
        return result, outcome.state
    posture = outcome.state.to_posture() if finite else start
    fallback, jump = None, False
    target = right_target()
    if params.swivel_fallback or not finite:
        posture, fallback, jump = swivel_fallback(target, posture, body, limits, start)
        if path is not None:
            path = (*path, posture)
    result = _result(
        posture, target, body, limits, method, outcome.iterations, fallback, side, active, path,
        params, jump,
    )  # fmt: skip
    return result, None


def _result(
    posture: ArmPosture,
    target: HandTarget,
    body: ArmBody,
    limits: JointLimits,
    method: str,
    iterations: int,
    fallback: str | None,
    side: str,
    active: tuple[str, ...],
    path: tuple[ArmPosture, ...] | None,
    params: WangParameters,
    discontinuity: bool = False,
) -> IKResult:
    W, H = target.loop_terms()
    return measured_result(
        ChainState.from_posture(posture), W, H, body, limits, method, iterations, fallback, side,
        active, path, params, discontinuity, posture,
    )  # fmt: skip


def within_tolerance(
    params: WangParameters,
    position_error_m: float,
    orientation_error_rad: float,
    violations: Violations,
) -> bool:
    """A measured answer's verdict: the hand pose within the loop's tolerances, every limit held."""
    return (
        position_error_m <= params.position_tolerance_m
        and orientation_error_rad <= params.orientation_tolerance_rad
        and max(violations) <= 0.0
    )


def measured_result(
    state: ChainState,
    W: Vec,
    H: Mat,
    body: ArmBody,
    limits: JointLimits,
    method: str,
    iterations: int,
    fallback: str | None,
    side: str,
    active: tuple[str, ...],
    path: tuple[ArmPosture, ...] | None,
    params: WangParameters,
    discontinuity: bool = False,
    posture: ArmPosture | None = None,
    violation_values: Violations | None = None,
) -> IKResult:
    """The result of the posture ``state`` for the target (``W``, ``H``), measured afresh.

    Its errors and violations are recomputed from the posture, so the verdict is the posture's,
    whatever produced it. ``posture`` is ``state`` as an ``ArmPosture``, ``violation_values``
    its limit violations, if the caller has them (``_fast.swivel.violations_at`` of the same
    numbers: tests/kinematics/test_prior_step.py keeps the two equal).
    """
    # Scalar twins of forward_kinematics / limits.check (tests/kinematics/test_fast_parity.py keeps
    # them equal): this runs on every solve, and the numpy versions cost ~100 µs.
    wrist = wrist_point(state, body.upper_arm_m, body.forearm_m)
    position_error = norm(sub(W, wrist))
    _, orientation_error = rotvec(matmul_nt(H, hand_frame(state)))
    values = (
        violations(state, compile_violations(limits))
        if violation_values is None
        else violation_values
    )
    # The verdict is the posture's, also for ``closest_in_limits``: a wrist 1e-16 m past the
    # arm's length (0.3 + 0.27 in floats) is "unreachable" yet met to the nanometre.
    converged = within_tolerance(params, position_error, orientation_error, values)
    return IKResult(
        posture if posture is not None else state.to_posture(),
        converged,
        method,
        iterations,
        position_error,
        orientation_error,
        values,
        active,
        fallback,
        side,
        body,
        path,
        discontinuity,
    )


def solve_middle(
    target: HandTarget,
    start: ArmPosture,
    body: ArmBody,
    limits: JointLimits,
    params: WangParameters,
    side: str,
) -> IKResult:
    """The middle of the feasible swivel arc (derivations.md §6), continuous with ``start``."""
    circle, reachable = reachable_circle(target, body, limits)
    psi_start = arm_swivel(circle, start, body)
    arcs = feasible_arcs(circle, chain_hand(target.R_shoulder_hand), limits)
    arc = choose_arc(arcs, psi_start)
    if arc is not None and reachable:
        posture = posture_on_circle(circle, target.R_shoulder_hand, arc.middle_rad)
        fallback = None
    else:
        posture = closest_in_limits(circle, target, limits, psi_start, body)
        fallback = "closest_in_limits"
    return _result(posture, target, body, limits, "middle", 0, fallback, side, (), None, params)
