"""Solving a stream of hand poses, each from the previous answer: teleoperation and paths.

``solve(target, start)`` sets up everything on every call: the method and side checks, the start
posture's conversion to the loop's numbers, the parameter lookup. A control loop at 500 Hz asks
the same question with the same settings thousands of times, each target a step from the last,
so ``StreamingSolver`` does that setup once and keeps the loop's own state between poses. Its
answers are ``solve``'s, warm-started from the previous posture (tests compare them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from armik.errors import InputError
from armik.kinematics._fast.chain import ChainState, hand_gaps_from_values
from armik.kinematics._fast.frames import Mat, Vec
from armik.kinematics._fast.wang1999 import WangParameters
from armik.kinematics.body import ArmBody
from armik.kinematics.frames import FloatArray, checked_rotation
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import ArmPosture, forward_kinematics, rest_posture
from armik.kinematics.solver import (
    IKResult,
    Method,
    Side,
    behavioural_solve,
    check_method_and_side,
    solve,
    toward_prior,
)
from armik.kinematics.swivel_prior import SwivelPrior, swivel_out_of
from armik.kinematics.target import HandTarget, checked_position


@dataclass(eq=False)
class StreamingSolver:
    """Follow a stream of hand targets, each solved warm from the previous answer.

    Attributes:
        body: Segment lengths.
        limits: Joint limits.
        method: ``"optimization"``, ``"rules"``, ``"middle"`` or ``"human"`` (the optimisation
            loop, then each answer's elbow drawn towards the prior's swivel by at most
            ``prior_step_rad`` along its arc: human-like, and periodic on a closed hand path).
        side: Which arm (targets in that side's body frame, as for ``solve``).
        params: Solver parameters for every pose; a stream usually wants
            ``impose_comfort=False`` (the arm is already in a natural posture), as ``solve_path``
            uses after its first pose.
        posture: The posture the next pose starts from (the last answer; rest at first).
        prior: The swivel prior of ``"human"`` (``armik.config.load_swivel_prior()``).
        prior_step_rad: How far ``"human"`` swivels the elbow towards the prior per pose.
    """

    body: ArmBody
    limits: JointLimits
    method: Method = "optimization"
    side: Side = "right"
    params: WangParameters = field(default_factory=WangParameters)
    posture: ArmPosture = field(default_factory=rest_posture)
    prior: SwivelPrior | None = None
    prior_step_rad: float = math.radians(1.0)
    _state: ChainState | None = field(default=None, init=False, repr=False)
    _state_of: ArmPosture | None = field(default=None, init=False, repr=False)
    _start_out: float | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        check_method_and_side(self.method, self.side)  # fail here, not mid-stream
        if self.method == "human" and self.prior is None:
            raise InputError(
                "method 'human' needs its swivel prior: prior=armik.config.load_swivel_prior()"
            )
        begin = forward_kinematics(self.posture, self.body)
        self._start_out = swivel_out_of(begin.elbow, begin.wrist)

    def update(self, position_m: FloatArray, R_shoulder_hand: FloatArray) -> IKResult:
        """Solve the next hand pose from the current posture and make its answer current.

        Raises:
            InputError: A position or hand frame that ``HandTarget`` rejects.
        """
        position, W = checked_position(position_m)
        R, R_values = checked_rotation(R_shoulder_hand, "hand frame")
        if self.method in ("middle", "human") or self.side == "left":
            return self.solve(HandTarget(position, R))
        # HandTarget's checks, done above without building one unless the fallback needs it.
        return self._follow(
            (W[0], W[1], W[2]), hand_gaps_from_values(R_values), lambda: HandTarget(position, R)
        )

    def solve(self, target: HandTarget, start: ArmPosture | None = None) -> IKResult:
        """Solve ``target`` from ``start`` (default: the current posture).

        The answer becomes the current posture.
        """
        if start is not None and start is not self.posture:
            self.posture = start
        if self.method == "middle":
            result = solve(
                target,
                self.posture,
                body=self.body,
                limits=self.limits,
                method=self.method,
                side=self.side,
                params=self.params,
            )
            self.posture = result.posture
            return result
        right = target.mirrored() if self.side == "left" else target  # as solve does
        return self._follow(*right.loop_terms(), lambda: right)

    def _follow(self, W: Vec, H: Mat, target: Callable[[], HandTarget]) -> IKResult:
        """The behavioural loop from the current posture (its chain state kept from last time)."""
        state = self._state if self._state_of is self.posture else None
        if state is None:
            state = ChainState.from_posture(self.posture)
        human = self.method == "human"
        result, final = behavioural_solve(
            W,
            H,
            state,
            target,
            self.posture,
            body=self.body,
            limits=self.limits,
            method="optimization" if human else self.method,
            side=self.side,
            params=self.params,
        )
        if human:
            assert self.prior is not None  # narrowing: checked at construction
            result = toward_prior(
                result, target(), self._start_out, self.body, self.limits, self.params,
                self.prior, self.prior_step_rad,
            )  # fmt: skip
            final = None  # the posture moved: the next pose starts from it, not the loop's state
        self.posture, self._state, self._state_of = result.posture, final, result.posture
        return result

    def reset(self, posture: ArmPosture | None = None) -> None:
        """Start the next pose from ``posture`` (default: rest), forgetting the stream."""
        self.posture = posture if posture is not None else rest_posture()
        self._state = self._state_of = None


def solve_path(
    targets: Sequence[HandTarget],
    start: ArmPosture | None = None,
    *,
    body: ArmBody,
    limits: JointLimits,
    method: Method = "optimization",
    side: Side = "right",
    params: WangParameters | None = None,
    prior: SwivelPrior | None = None,
) -> list[IKResult]:
    """Solve a sequence of hand poses, each warm-started from the previous posture.

    The first target is solved from ``start`` as ``solve`` does; the comfort posture of step 2 is
    imposed only there, so the arm moves continuously along the path (Wang 1999, Fig. 4). With
    ``method="human"`` the prior chooses the first elbow, and every later one is drawn towards
    it step by step (``StreamingSolver``).
    """
    if not targets:
        return []
    params = params or WangParameters()
    first = solve(
        targets[0], start, body=body, limits=limits, method=method, side=side, params=params,
        prior=prior,
    )  # fmt: skip
    stream = StreamingSolver(
        body,
        limits,
        method=method,
        side=side,
        params=replace(params, impose_comfort=False),
        posture=start or rest_posture(),
        prior=prior,
    )
    stream.reset(first.posture)
    results = [first, *(stream.solve(target) for target in targets[1:])]
    return results
