"""The public IK entry point: a hand target in, a human-like posture and a verdict out.

``solve`` runs the behavioural loop of Wang (1999) (``wang1999``) with the chosen orientation
strategy, or the middle-elbow method (``swivel``), and always returns an answer:

* converged by the behavioural loop — the paper's prediction;
* stalled (a limit blocks the straight hand path, oscillation, out of iterations): the feasible
  swivel arcs of the target pose are searched and the feasible posture closest to where the loop
  got is returned (``fallback="swivel"``);
* no in-limit posture holds the hand pose at all (or the wrist is out of reach): the closest
  in-limit posture found, ``converged=False`` (``fallback="closest_in_limits"``).

A left arm is solved as the mirror image of a right arm (``side="left"``): inputs are mirrored
across the sagittal plane (X negated), outputs mirrored back; joint angles are those of the
mirrored right arm, which is what a mirror-built left rig needs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from armik.errors import InputError
from armik.kinematics.body import ArmBody
from armik.kinematics.chain import (
    ChainState,
    hand_frame,
    hand_gaps_from_design,
    violations,
    wrist_point,
)
from armik.kinematics.frames import (
    FloatArray,
    check_rotation_matrix,
    mirror_hand_frame,
    mirror_point,
)
from armik.kinematics.limits import (
    LIMIT_NAMES,
    JointLimits,
    LimitCheck,
    LimitReport,
    compile_violations,
)
from armik.kinematics.posture import (
    AnatomicalAngles,
    ArmPoints,
    ArmPosture,
    anatomical_from_posture,
    distal_angles,
    forward_kinematics,
    posture_from_anatomical,
    rest_posture,
)
from armik.kinematics.smallmath import Vec, array_from_mat, matmul_nt, norm, rotvec, sub
from armik.kinematics.swivel import (
    SwivelCircle,
    choose_arc,
    closest_feasible,
    feasible_arcs,
    frames_at,
    reach_range,
    swivel_circle,
    violations_at,
)
from armik.kinematics.wang1999 import STRATEGIES, WangParameters, run_loop

Method = Literal["optimization", "rules", "middle"]
Side = Literal["right", "left"]
METHODS: tuple[str, ...] = ("optimization", "rules", "middle")
_PAPER_PARAMETERS = WangParameters()
#: Farther than this from the shoulder a "hand target" is a unit or frame mistake, not a reach.
MAX_TARGET_DISTANCE_M = 100.0


@dataclass(frozen=True, slots=True, eq=False)
class HandTarget:
    """A hand pose to reach: wrist centre and hand frame, body frame of the arm's side.

    Attributes:
        position_m: Wrist centre W, shape (3,), metres.
        R_shoulder_hand: Hand frame ``[u, v, w]`` (DESIGN.md), shape (3, 3).
    """

    position_m: FloatArray
    R_shoulder_hand: FloatArray

    def __post_init__(self) -> None:
        position = np.asarray(self.position_m, dtype=float)
        if position.shape != (3,) or not all(math.isfinite(x) for x in position.tolist()):
            raise InputError("target position must be 3 finite numbers (metres)")
        if max(abs(x) for x in position.tolist()) > MAX_TARGET_DISTANCE_M:
            raise InputError(
                f"target position {position.tolist()} m: a hand target lies within "
                f"{MAX_TARGET_DISTANCE_M:g} m of the shoulder (check the units: metres)"
            )
        object.__setattr__(self, "position_m", position)
        object.__setattr__(
            self, "R_shoulder_hand", check_rotation_matrix(self.R_shoulder_hand, "hand frame")
        )

    def mirrored(self) -> HandTarget:
        """The same pose seen as the other arm's (sagittal mirror)."""
        return HandTarget(mirror_point(self.position_m), mirror_hand_frame(self.R_shoulder_hand))


@dataclass(frozen=True, slots=True, eq=False)
class IKResult:
    """What ``solve`` found.

    Attributes:
        posture: The final posture (right-arm sense; see the module docstring for a left arm).
        converged: True when the hand pose is reached within tolerance inside every limit.
        method: ``"optimization"``, ``"rules"`` or ``"middle"``.
        iterations: Iterations of the behavioural loop (0 for the middle elbow).
        position_error_m: |W_target − W| at the end.
        orientation_error_rad: Angle between target and final hand frames.
        limits: Every limit's verdict on the final posture.
        active_limits: Limits that made step 5 pivot during the solve.
        fallback: None, ``"swivel"`` or ``"closest_in_limits"`` (module docstring).
        side: ``"right"`` or ``"left"``.
        body: The arm's segment lengths.
        path: The postures of every iteration, when asked for.
    """

    posture: ArmPosture
    converged: bool
    method: str
    iterations: int
    position_error_m: float
    orientation_error_rad: float
    limits: LimitReport
    active_limits: tuple[str, ...]
    fallback: str | None
    side: str
    body: ArmBody
    path: tuple[ArmPosture, ...] | None = None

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


def solve(
    target: HandTarget,
    start: ArmPosture | None = None,
    *,
    body: ArmBody,
    limits: JointLimits,
    method: Method = "optimization",
    side: Side = "right",
    params: WangParameters | None = None,
    record_path: bool = False,
) -> IKResult:
    """Predict the posture a person takes to put the hand at ``target``, from ``start``.

    Args:
        target: The hand pose, in the body frame of ``side`` (X negated for a left arm).
        start: Start posture in right-arm sense (default: the rest posture of DESIGN.md).
        body: Segment lengths.
        limits: Joint limits.
        method: Orientation strategy of Wang 1999 step 4, or ``"middle"`` for the middle elbow.
        side: Which arm.
        params: Solver parameters (default: the paper's).
        record_path: Keep every iteration's posture in the result.

    Raises:
        InputError: Unknown method or side.
    """
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if side not in ("right", "left"):
        raise InputError(f"unknown side {side!r}; choose right or left")
    params = params or _PAPER_PARAMETERS
    right_target = target.mirrored() if side == "left" else target
    start = start or rest_posture()
    if method == "middle":
        return _solve_middle(right_target, start, body, limits, params, side)
    x, y, z = right_target.position_m.tolist()
    W: Vec = (x, y, z)
    H = hand_gaps_from_design(right_target.R_shoulder_hand)
    outcome = run_loop(
        ChainState.from_posture(start),
        W,
        H,
        body.upper_arm_m,
        body.forearm_m,
        limits,
        params,
        STRATEGIES[method],
        record_path=record_path,
    )
    finite = outcome.state.is_finite()
    path = None
    if outcome.path is not None:
        path = tuple(s.to_posture() for s in outcome.path if s.is_finite())
    active = tuple(sorted(outcome.active_limits))
    if outcome.converged and finite:
        # The loop has just measured this state against the target: reuse, don't recompute.
        posture = outcome.state.to_posture()
        report = _report(outcome.state, limits)
        return IKResult(
            posture, report.ok, method, outcome.iterations, outcome.position_error_m,
            outcome.orientation_error_rad, report, active, None, side, body, path,
        )  # fmt: skip
    posture = outcome.state.to_posture() if finite else start
    fallback = None
    if params.swivel_fallback or not finite:
        posture, fallback = _swivel_fallback(right_target, posture, body, limits)
        if path is not None:
            path = (*path, posture)
    return _result(
        posture,
        right_target,
        body,
        limits,
        method,
        outcome.iterations,
        fallback,
        side,
        active,
        path,
        params,
    )


def _report(state: ChainState, limits: JointLimits) -> LimitReport:
    """Every limit's verdict on a state (the scalar twin of ``limits.check``)."""
    values = violations(state, compile_violations(limits))
    return LimitReport(
        tuple(LimitCheck(name, value) for name, value in zip(LIMIT_NAMES, values, strict=True))
    )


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
) -> IKResult:
    # Scalar twins of forward_kinematics / limits.check (tests/kinematics/test_chain.py keeps
    # them equal): this runs on every solve, and the numpy versions cost ~100 µs.
    state = ChainState.from_posture(posture)
    wrist = wrist_point(state, body.upper_arm_m, body.forearm_m)
    position_error = norm(sub(tuple(target.position_m.tolist()), wrist))
    _, orientation_error = rotvec(
        matmul_nt(hand_gaps_from_design(target.R_shoulder_hand), hand_frame(state))
    )
    report = _report(state, limits)
    converged = (
        position_error <= params.position_tolerance_m
        and orientation_error <= params.orientation_tolerance_rad
        and report.ok
    )
    if fallback == "closest_in_limits":
        converged = False
    return IKResult(
        posture,
        converged,
        method,
        iterations,
        position_error,
        orientation_error,
        report,
        active,
        fallback,
        side,
        body,
        path,
    )


def posture_on_circle(circle: SwivelCircle, H_design: FloatArray, psi: float) -> ArmPosture:
    """The posture with elbow at swivel angle ψ that holds the hand frame ``H_design``."""
    R_h = frames_at(circle, np.array([psi]))[0]
    flexion = circle.elbow_flexion_rad
    return ArmPosture(R_h, flexion, *distal_angles(R_h, flexion, H_design))


def _reachable_circle(
    target: HandTarget, body: ArmBody, limits: JointLimits
) -> tuple[SwivelCircle, bool]:
    """The swivel circle of the target, or of its projection onto the reachable shell."""
    near, far = reach_range(body.upper_arm_m, body.forearm_m, limits)
    W = target.position_m
    distance = float(np.linalg.norm(W))
    reachable = near <= distance <= far
    if not reachable:
        direction = W / distance if distance > 1e-9 else np.array([0.0, 1.0, 0.0])
        W = direction * min(max(distance, near), far)
    circle = swivel_circle(W, body.upper_arm_m, body.forearm_m)
    if circle is None:  # only at the exact shell edge with rounding: pull in by a hair
        circle = swivel_circle(W * (1.0 - 1e-9), body.upper_arm_m, body.forearm_m)
    assert circle is not None  # narrowing: the shell projection is reachable by construction
    return circle, reachable


def _swivel_fallback(
    target: HandTarget, reached: ArmPosture, body: ArmBody, limits: JointLimits
) -> tuple[ArmPosture, str]:
    """The feasible posture for the target nearest to ``reached``, or the closest in-limit one."""
    circle, reachable = _reachable_circle(target, body, limits)
    H_gaps = _gaps(target.R_shoulder_hand)
    psi_reached = circle.psi_of(forward_kinematics(reached, body).elbow)
    arcs = feasible_arcs(circle, H_gaps, limits)
    psi = closest_feasible(arcs, psi_reached)
    if psi is not None and reachable:
        return posture_on_circle(circle, target.R_shoulder_hand, psi), "swivel"
    return _closest_in_limits(circle, target, limits, psi, psi_reached), "closest_in_limits"


def _gaps(R_shoulder_hand: FloatArray) -> FloatArray:
    """The target hand frame in the solver's column order, as an array."""
    return array_from_mat(hand_gaps_from_design(R_shoulder_hand))


def _closest_in_limits(
    circle: SwivelCircle,
    target: HandTarget,
    limits: JointLimits,
    psi: float | None,
    psi_reached: float,
) -> ArmPosture:
    """An in-limit posture near the target: the least-violating ψ, clamped into every limit."""
    if psi is None:
        grid = np.linspace(-math.pi, math.pi, 720, endpoint=False)
        excess = np.clip(
            violations_at(circle, _gaps(target.R_shoulder_hand), grid, limits), 0, None
        )
        total = excess.sum(axis=1)
        # Prefer the least violation; among equals, the ψ nearest to where the loop got.
        distance = np.abs(np.angle(np.exp(1j * (grid - psi_reached))))
        psi = float(grid[np.lexsort((distance, total))[0]])
    return clamp_into_limits(posture_on_circle(circle, target.R_shoulder_hand, psi), limits)


def clamp_into_limits(posture: ArmPosture, limits: JointLimits) -> ArmPosture:
    """The posture with every anatomical angle pulled inside its limit (a no-op inside).

    Elevation is lowered into the cone, axial rotation, elbow and pronation clamped, and the
    wrist pulled radially onto the ellipse.
    """
    if limits.check(posture).ok:
        return posture
    a = anatomical_from_posture(posture)
    shrink = 1.0 - 1e-9
    elevation = min(a.elevation_rad, limits.shoulder_cone.max_elevation(a.plane_of_elevation_rad))
    low, high = limits.axial_rotation.bounds(a.plane_of_elevation_rad, elevation)
    axial = min(high, max(low, a.axial_rotation_rad))
    adduction, extension = a.wrist_adduction_rad, a.wrist_extension_rad
    w = limits.wrist
    value = w.value(adduction, extension)
    if value > 1.0:
        factor = shrink / math.sqrt(value)
        adduction = w.adduction_centre_rad + (adduction - w.adduction_centre_rad) * factor
        extension = w.extension_centre_rad + (extension - w.extension_centre_rad) * factor
    return posture_from_anatomical(
        AnatomicalAngles(
            a.plane_of_elevation_rad,
            elevation,
            axial,
            limits.elbow_flexion.clamp(a.elbow_flexion_rad),
            limits.forearm_pronation.clamp(a.pronation_rad),
            extension,
            adduction,
        )
    )


def _solve_middle(
    target: HandTarget,
    start: ArmPosture,
    body: ArmBody,
    limits: JointLimits,
    params: WangParameters,
    side: str,
) -> IKResult:
    """The middle of the feasible swivel arc (gaps.md §4), continuity with ``start``'s elbow."""
    circle, reachable = _reachable_circle(target, body, limits)
    psi_start = circle.psi_of(forward_kinematics(start, body).elbow)
    arcs = feasible_arcs(circle, _gaps(target.R_shoulder_hand), limits)
    arc = choose_arc(arcs, psi_start)
    if arc is not None and reachable:
        posture = posture_on_circle(circle, target.R_shoulder_hand, arc.middle_rad)
        fallback = None
    else:
        posture = _closest_in_limits(circle, target, limits, None, psi_start)
        fallback = "closest_in_limits"
    return _result(posture, target, body, limits, "middle", 0, fallback, side, (), None, params)


def solve_path(
    targets: Sequence[HandTarget],
    start: ArmPosture | None = None,
    *,
    body: ArmBody,
    limits: JointLimits,
    method: Method = "optimization",
    side: Side = "right",
    params: WangParameters | None = None,
) -> list[IKResult]:
    """Solve a sequence of hand poses, each warm-started from the previous posture.

    The first target is solved from ``start`` as ``solve`` does; the comfort posture of step 2 is
    imposed only there, so the arm moves continuously along the path (Wang 1999, Fig. 4).
    """
    params = params or WangParameters()
    following = replace(params, impose_comfort=False)
    results: list[IKResult] = []
    posture = start
    for index, target in enumerate(targets):
        result = solve(
            target,
            posture,
            body=body,
            limits=limits,
            method=method,
            side=side,
            params=params if index == 0 else following,
        )
        results.append(result)
        posture = result.posture
    return results
