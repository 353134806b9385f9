"""The IK solver: a hand target in, a human-like posture and a verdict out.

``Solver`` owns everything a solve needs besides the target: the arm (``body``, ``limits``), the
method and side, the parameters, the swivel prior, and the posture the next solve starts from
with the loop's own numbers for it. Every way in goes through it:

* ``Solver.solve(target)`` — one pose, from the current posture (warm: the last answer);
* ``Solver.update(position, R)`` — the same from raw arrays, the teleop loop's cycle;
* ``Solver.solve_path(targets)`` — a trajectory, each pose from the previous answer;
* ``solve(target, start, body=..., limits=...)`` and ``solve_path(...)`` — one-off calls that
  build a ``Solver`` for the occasion.

Every answer is an ``IKResult`` (``solve_steps``): converged by the behavioural loop (the paper's
prediction); or, when the loop stalls, the feasible posture on the swivel arc connected to where
it got (``fallback="swivel"``); or, when no in-limit posture holds the hand pose at all, the
closest in-limit posture (``fallback="closest_in_limits"``; ``converged`` only where its hand,
turned as near as the limits allow, still meets the tolerances).

A stream (a solve that goes on from the last answer) then moves the elbow a step along its arc
towards a swivel that depends on the target alone, so a closed hand path repeats: the prior's for
``"human"``, the anchor's for ``"rules"`` and ``"optimization"`` (``anchor_step``; not with
``trajectory_dependent=True``, the paper's loop alone).

A left arm is solved as the mirror image of a right arm (``side="left"``): inputs are mirrored
across the sagittal plane (X negated), outputs mirrored back; joint angles are those of the
mirrored right arm, which is what a mirror-built left rig needs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from armik.errors import InputError
from armik.kinematics._fast.chain import ChainState, chain_hand_from_values
from armik.kinematics._fast.frames import Mat, Vec
from armik.kinematics._fast.jit import defer_loading as defer_loading
from armik.kinematics._fast.loop import BoundLoop, sorted_active
from armik.kinematics._fast.wang1999 import LoopResult
from armik.kinematics.anchor_step import AnchorCycleCall
from armik.kinematics.anchor_step import warm_up as anchor_warm_up
from armik.kinematics.body import ArmBody
from armik.kinematics.fallback import chain_hand, reachable_circle
from armik.kinematics.frames import FloatArray, checked_rotation, mirror_point
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import ArmPosture, forward_kinematics, rest_posture
from armik.kinematics.prior_step import PriorCycleCall
from armik.kinematics.prior_step import warm_up as prior_warm_up
from armik.kinematics.solve_steps import IKResult as IKResult
from armik.kinematics.solve_steps import Method as Method
from armik.kinematics.solve_steps import Side as Side
from armik.kinematics.solve_steps import (
    behavioural_solve,
    check_method_and_side,
    check_types,
    solve_middle,
    toward_anchor,
    toward_hint,
    toward_prior,
)
from armik.kinematics.swivel import warm_up as swivel_warm_up
from armik.kinematics.swivel_prior import SwivelPrior
from armik.kinematics.target import HandTarget as HandTarget
from armik.kinematics.target import checked_elbow_hint, checked_position
from armik.kinematics.wang_parameters import WangParameters

#: How far a stream's answer swivels per pose towards its goal: the prior's swivel
#: (``"human"``) or the anchor's (``"rules"``, ``"optimization"``).
STREAM_PRIOR_STEP_RAD = math.radians(1.0)

#: The methods whose streams are anchored (``kinematics.anchor_step``) unless asked not to be.
ANCHORED_METHODS = ("rules", "optimization")


@dataclass(eq=False)
class Solver:
    """Solve hand targets for one arm, each warm-started from the previous answer.

    Attributes:
        body: Segment lengths.
        limits: Joint limits.
        method: ``"optimization"`` or ``"rules"`` (Wang 1999's strategies), ``"middle"`` (the
            middle of the feasible swivel arc) or ``"human"`` (the optimisation loop, then the
            elbow moved along its arc towards the swivel ``prior`` predicts).
        side: Which arm (targets in that side's body frame, X negated for a left arm).
        params: Solver parameters (default: the paper's). A stream usually wants
            ``impose_comfort=False`` (the arm is already in a natural posture), as ``solve_path``
            uses after its first pose.
        posture: The posture the next solve starts from (the last answer; rest at first).
        prior: The swivel prior of ``"human"`` (``armik.config.load_swivel_prior()``); its input
            includes the swivel of the posture the solver starts from.
        prior_step_rad: How far a stream's answer moves the elbow per solve towards its goal —
            the prior's swivel (``"human"``) or the anchor's (``"rules"``, ``"optimization"``:
            the loop's answer from the stream's start, ``kinematics.anchor_step``); None: all
            the way its arc allows (one-off solves). A step keeps a stream continuous and a
            closed hand path periodic.
        trajectory_dependent: For ``"rules"`` and ``"optimization"``: True streams the paper's
            loop alone, each answer from the previous one, whose elbow comes back swivelled
            round a closed hand path (Wang 1999 §4; docs/interpretations.md §15); False (the
            default) anchors the stream, so a closed path repeats lap after lap.
    """

    body: ArmBody
    limits: JointLimits
    method: Method = "optimization"
    side: Side = "right"
    params: WangParameters = field(default_factory=WangParameters)
    posture: ArmPosture = field(default_factory=rest_posture)
    prior: SwivelPrior | None = None
    prior_step_rad: float | None = STREAM_PRIOR_STEP_RAD
    trajectory_dependent: bool = False
    _state: ChainState | None = field(default=None, init=False, repr=False)
    _state_of: ArmPosture | None = field(default=None, init=False, repr=False)
    _first_posture: ArmPosture | None = field(default=None, init=False, repr=False)
    _start_out: tuple[float] | None = field(default=None, init=False, repr=False)
    _start_out_body: ArmBody | None = field(default=None, init=False, repr=False)
    _prior_cycle: PriorCycleCall | None = field(default=None, init=False, repr=False)
    _loop: BoundLoop | None = field(default=None, init=False, repr=False)
    _anchor: ChainState | None = field(default=None, init=False, repr=False)
    _anchor_cycle: AnchorCycleCall | None = field(default=None, init=False, repr=False)
    _last_wrist_target: Vec | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        check_method_and_side(self.method, self.side)  # fail here, not mid-stream
        check_types(
            ("body", self.body, ArmBody, "load_body().body"),
            ("limits", self.limits, JointLimits, "load_body().limits"),
            ("params", self.params, WangParameters, "WangParameters()"),
            ("prior", self.prior, (SwivelPrior, type(None)), "load_swivel_prior()"),
        )
        _check_start(self.posture)
        _check_step("prior_step_rad", self.prior_step_rad)
        check_types(("trajectory_dependent", self.trajectory_dependent, bool, "True or False"))
        if self.trajectory_dependent and self.method not in ANCHORED_METHODS:
            raise InputError(
                "trajectory_dependent=True is the paper's loop alone, for method 'optimization' "
                f"or 'rules', not {self.method!r} (whose streams it would leave as they are)"
            )
        if self.method == "human" and self.prior is None:
            raise InputError(
                "method 'human' needs its swivel prior: prior=armik.config.load_swivel_prior()"
            )
        self._first_posture = self.posture

    def _start_swivel_out(self) -> float:
        """The prior's start input from the posture the solver started from (``start_of``).

        Computed on first need (forward kinematics cost more than a warm solve), always of the
        first posture, so a stream's prior input stays fixed as its answers move on.
        """
        body = self._start_out_body
        if self._start_out is None or (body is not self.body and body != self.body):
            posture = self._first_posture if self._first_posture is not None else self.posture
            begin = forward_kinematics(posture, self.body)
            assert self.prior is not None  # narrowing: only "human" reads it, with its prior
            self._start_out = (self.prior.start_of(begin.elbow, begin.wrist),)
            self._start_out_body = self.body  # other segment lengths: the start read anew
        return self._start_out[0]

    def solve(
        self,
        target: HandTarget,
        start: ArmPosture | None = None,
        *,
        elbow_hint: FloatArray | None = None,
        hint_step_rad: float | None = None,
        record_path: bool = False,
    ) -> IKResult:
        """Solve ``target`` from ``start`` (default: the current posture); the answer is current.

        Args:
            target: The hand pose, in the body frame of ``side``.
            start: Start posture in right-arm sense (default: the current posture). The stream's
                own start — the anchor's and the prior's — stays the one it was made or
                ``reset`` with.
            elbow_hint: A measured elbow position (the side's body frame, metres): the answer
                then takes the in-limit swivel nearest it, whatever the method.
            hint_step_rad: With a hint, move the elbow at most this far along the swivel circle
                from where the method's answer has it, and only along its own feasible arc (a
                stream following a tracked elbow never jumps); None: straight to the in-limit
                swivel nearest the hint.
            record_path: Keep every iteration's posture in the result.

        Raises:
            InputError: A bad hint, or a ``hint_step_rad`` that is not a positive number (a
                negative one moved the elbow away from the hint).
        """
        if not isinstance(target, HandTarget):
            raise InputError(
                f"target must be a HandTarget(position, R), not {type(target).__name__} "
                "(or give the arrays to update)"
            )
        _check_step("hint_step_rad", hint_step_rad)
        hint = None if elbow_hint is None else checked_elbow_hint(elbow_hint)  # before any change
        if start is not None and start is not self.posture:
            _check_start(start, given=True)
            self.posture = start
        right = target.mirrored() if self.side == "left" else target
        previous = self._previous_answer()
        if self.method == "middle":
            result = solve_middle(
                right, self.posture, self.body, self.limits, self.params, self.side
            )
            self._state = None  # a jump of its middle is flagged by `_take`, as any answer's
        else:
            # A stream's hint is its goal: no draw to the prior or the anchor to pull against it.
            draw = hint is None or previous is None
            W, H = right.loop_terms()
            anchored = draw and self._anchors(previous) and not record_path
            short_cut = self._anchored_step(W, H) if anchored else None
            if short_cut is None:
                result = self._follow(W, H, lambda: right, record_path, draw)
            else:
                result = short_cut
        if hint is not None:
            hint = mirror_point(hint) if self.side == "left" else hint
            step_from = previous if self.method == "middle" else None
            result = toward_hint(
                result, right, hint, self.body, self.limits, self.params, hint_step_rad, step_from
            )
            self._state = None  # the posture moved: start the next solve from it
        x, y, z = right.position_m.tolist()
        return self._take(result, previous, (x, y, z))

    def update(
        self,
        position_m: FloatArray,
        R_shoulder_hand: FloatArray,
        start: ArmPosture | None = None,
    ) -> IKResult:
        """Solve the next hand pose, given as arrays, from ``start`` (default: the current posture).

        The teleop loop's cycle: ``solve(HandTarget(position_m, R_shoulder_hand), start)``
        without building the target unless a fallback needs it.

        Raises:
            InputError: A position or hand frame that ``HandTarget`` rejects, or a ``start``
                that is no ``ArmPosture``; the solver is left as it was.
        """
        position, W = checked_position(position_m)
        R, R_values = checked_rotation(R_shoulder_hand, "hand frame")
        if start is not None and start is not self.posture:
            _check_start(start)  # a rig's reading, as the teleop loop gives it: any angles
            self.posture = start
        if self.method == "middle":
            return self.solve(HandTarget(position, R))
        if self.side == "left":  # the right arm's cycle on the mirrored pose (module docstring)
            mirrored_W, mirrored_R = _mirrored_values(W, R_values)
            return self._update_right(
                mirrored_W, mirrored_R, lambda: HandTarget(position, R).mirrored()
            )
        return self._update_right(W, R_values, lambda: HandTarget(position, R))

    def _update_right(
        self, W: Sequence[float], R_values: list[float], target: Callable[[], HandTarget]
    ) -> IKResult:
        """``update`` on a right arm's pose as numbers; ``target`` builds it for a fallback."""
        target_W, H = (W[0], W[1], W[2]), chain_hand_from_values(R_values)
        previous = self._previous_answer()
        before = self._state if previous is not None else None  # its numbers, when kept
        if self._anchors(previous):
            result = self._anchored_step(target_W, H)
        elif self.method != "human":
            result = self._converged_step(target_W, H)
        else:
            result = self._prior_step(target_W, H) if self.prior_step_rad is not None else None
        if result is None:
            result = self._follow(target_W, H, target)
        return self._take(result, previous, target_W, before)

    def _anchors(self, previous: ArmPosture | None) -> bool:
        """True when this solve is an anchored stream's step (``kinematics.anchor_step``)."""
        return (
            previous is not None
            and self.method in ANCHORED_METHODS
            and not self.trajectory_dependent
        )

    def _anchor_state(self) -> ChainState:
        """The chain state of the stream's start, which the anchor's loop runs from."""
        if self._anchor is None:
            first = self._first_posture if self._first_posture is not None else self.posture
            self._anchor = ChainState.from_posture(first)
        return self._anchor

    def _anchor_step_rad(self) -> float:
        """``prior_step_rad``, or a whole turn for None (all the way the arc allows)."""
        return 2.0 * math.pi if self.prior_step_rad is None else self.prior_step_rad

    def _anchored_step(self, W: Vec, H: Mat) -> IKResult | None:
        """An anchored stream's cycle in one compiled call; None: ``_follow``, the long way."""
        key = (self.limits, self.params, self.body, self.method, self._anchor_step_rad())
        cycle = self._anchor_cycle
        if cycle is None or not cycle.binds(key):
            cycle = self._anchor_cycle = AnchorCycleCall(*key)
        moved = cycle(self._anchor_state(), self._start_state(), W, H, self.side)
        if moved is None:
            return None
        result, self._state = moved
        return result

    def _previous_answer(self) -> ArmPosture | None:
        """The last answer, when this solve goes on from it (a stream's step); else None."""
        if self._state_of is not None and self.posture is self._state_of:
            return self._state_of
        return None

    def _take(
        self,
        result: IKResult,
        previous: ArmPosture | None,
        wrist_target: Vec,
        before: ChainState | None = None,
    ) -> IKResult:
        """Make ``result`` the current posture, flagging a stream's answer that jumped.

        A stream through targets no in-limit posture holds takes, pose by pose, the posture
        closest to each: where the closest one moves to another part of the circle, or clamping
        swings the wrist round, the elbow or the wrist can leap tens of millimetres while the hand
        target moves one or two; the swivel alone (``fallback.DISCONTINUITY_RAD``) missed those.
        A converged answer can leap too: where the feasible arc splits under the elbow the loop
        may end across the gap (50 mm for an 8 mm hand step, random paths), and an
        elbow hint may name the other arc. Its wrist is on the target, so its elbow is measured:
        from the loop's numbers when both answers have them (``before``, the last answer's chain
        state, and the new one), a stream's usual cycle, else from the postures.
        """
        if (
            previous is not None
            and not result.discontinuity
            and self._last_wrist_target is not None
        ):
            target_step = math.dist(wrist_target, self._last_wrist_target)
            if result.fallback == "closest_in_limits":
                moved = _answer_moved_m(previous, result.posture, self.body)
            elif before is not None and self._state is not None and self._state is not before:
                a, b = before.R_h, self._state.R_h  # row-major: the humerus axis, R[2], R[5], R[8]
                moved = self.body.upper_arm_m * math.hypot(a[2] - b[2], a[5] - b[5], a[8] - b[8])
            else:  # the elbow is the humerus axis's far end: compare the axes, no kinematics
                axis = result.posture.R_shoulder_humerus[:, 2] - previous.R_shoulder_humerus[:, 2]
                moved = self.body.upper_arm_m * math.hypot(*axis.tolist())
            if moved > FALLBACK_JUMP_M + 2.0 * target_step:
                result = result._replace(discontinuity=True)
        self._last_wrist_target = wrist_target  # floats already: (W[0], W[1], W[2]) or tolist()
        self.posture = self._state_of = result.posture
        return result

    def _start_state(self) -> ChainState:
        """The chain state the next loop starts from: the loop's own, if the posture is its."""
        if self._state is not None and self._state_of is self.posture:
            return self._state
        return ChainState.from_posture(self.posture)

    def _converged_loop(
        self, W: Vec, H: Mat, strategy: str
    ) -> tuple[LoopResult, ChainState, tuple[str, ...]] | None:
        """The behavioural loop from the current posture, if it converges.

        Its numbers, its final state and the limits it had active; None when it does not
        converge (the caller takes ``_follow``: the loop is deterministic, so it runs the same
        again there).
        """
        body, bound = self.body, self._loop
        if bound is None or not bound.binds(
            self.limits, self.params, strategy, body.upper_arm_m, body.forearm_m
        ):
            bound = self._loop = BoundLoop(
                self.limits, self.params, strategy, body.upper_arm_m, body.forearm_m
            )
        out = bound(self._start_state(), W, H)
        final = ChainState(out.R_h, out.elbow, out.pronation, out.wrist_flexion,
                           out.wrist_abduction)  # fmt: skip
        if not (out.converged and final.is_finite()):
            return None
        active = sorted_active(out.active)
        return out, final, active

    def _converged_step(self, W: Vec, H: Mat) -> IKResult | None:
        """The behavioural loop's answer when it converges, built straight from its numbers.

        A stream's usual cycle: ``_follow`` gives the same answer, through the wrappers a
        fallback needs, which cost more than the loop itself. None when the loop does not
        converge.
        """
        converged = self._converged_loop(W, H, self.method)
        if converged is None:
            return None
        out, final, active = converged
        result = IKResult(
            final.to_posture(), max(out.violations) <= 0.0, self.method, out.iterations,
            out.position_error_m, out.orientation_error_rad, out.violations, active, None,
            self.side, self.body,
        )  # fmt: skip
        self._state = final
        return result

    def _prior_step(self, W: Vec, H: Mat) -> IKResult | None:
        """A ``"human"`` stream's cycle: the loop, then a step towards the prior (``prior_step``).

        The answer ``_follow`` gives, in one compiled call and without the scan of the whole
        swivel circle that costs it thirty loops. None when the loop does not converge or the
        step needs the arcs; the caller then takes ``_follow`` (the same loop again, then
        ``toward_prior``).
        """
        assert self.prior is not None and self.prior_step_rad is not None  # narrowing
        cycle = self._prior_cycle
        key = (self.limits, self.params, self.body, self.prior, self.prior_step_rad)
        if cycle is None or not cycle.binds(key):
            cycle = self._prior_cycle = PriorCycleCall(*key)
        moved = cycle(self._start_state(), W, H, self._start_swivel_out(), self.side)
        if moved is None:
            return None
        result, self._state = moved
        return result

    def solve_path(
        self, targets: Sequence[HandTarget], start: ArmPosture | None = None
    ) -> list[IKResult]:
        """Solve a sequence of hand poses, each warm-started from the previous answer.

        The first target is solved with these parameters (the comfort posture of step 2 imposed
        if they say so), every later one without it, so the arm moves continuously along the
        path (Wang 1999, Fig. 4). With ``"human"`` the first elbow moves all the way to the
        prior's swivel, every later one a step towards it; with ``"rules"`` and
        ``"optimization"`` every later one a step towards its anchor, the loop's answer from the
        path's start (``kinematics.anchor_step``), unless ``trajectory_dependent``. A ``start``
        given begins a new stream from it (``reset``); without one, a solver already streaming
        goes on, its first pose a step like every later one.
        """
        if not targets:
            return []
        if start is not None:
            _check_start(start, given=True)
            self.reset(start)
        params, step = self.params, self.prior_step_rad
        if self._previous_answer() is None:  # a fresh stream: its first pose all the way
            self.prior_step_rad = None
        try:
            results = [self.solve(targets[0])]
            self.params = replace(params, impose_comfort=False)
            self.prior_step_rad = STREAM_PRIOR_STEP_RAD if step is None else step
            results += [self.solve(target) for target in targets[1:]]
        finally:
            self.params, self.prior_step_rad = params, step
        return results

    def reset(self, posture: ArmPosture | None = None) -> None:
        """Start a new stream from ``posture`` (default: rest), forgetting the old one.

        ``posture`` becomes the stream's start too: the prior of ``"human"`` reads its swivel.
        """
        start = posture if posture is not None else rest_posture()
        _check_start(start)  # before anything changes: a bad one leaves the stream as it was
        self.posture = start
        self._state = self._state_of = None
        self._first_posture, self._start_out = self.posture, None
        self._anchor = None
        self._last_wrist_target = None

    def _follow(
        self,
        W: Vec,
        H: Mat,
        target: Callable[[], HandTarget],
        record_path: bool = False,
        draw: bool = True,
    ) -> IKResult:
        """The behavioural loop from the current posture (its chain state kept from last time).

        ``draw``: then the step towards the prior (``"human"``) or the anchor (a stream of the
        paper's strategies); False leaves the loop's answer (a stream following a hint).
        """
        state = self._start_state()
        human = self.method == "human"
        anchored = draw and self._anchors(self._previous_answer())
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
            record_path=record_path,
        )
        if human and not draw:
            result = result._replace(method="human")
        elif human:
            assert self.prior is not None  # narrowing: checked at construction
            result = toward_prior(
                result, target(), self._start_swivel_out(), self.body, self.limits, self.params,
                self.prior, self.prior_step_rad, self.posture,
            )  # fmt: skip
            final = None  # the posture moved: the next pose starts from it, not the loop's state
        elif anchored:
            result = toward_anchor(
                result, target(), W, H, self._anchor_state(), self.body, self.limits,
                self.params, self._anchor_step_rad(),
            )  # fmt: skip
            final = None  # as for "human"
        self._state = final
        return result


#: The elbow flexions a start posture may have: a little hyperextension (a measured arm, a rig's
#: calibration) is a usable start; bent past 180° the forearm would pass through the upper arm.
START_ELBOW_RANGE_RAD = (math.radians(-20.0), math.pi)


def _check_start(posture: object, given: bool = False) -> None:
    """Raise ``InputError`` unless ``posture`` is an ``ArmPosture`` (joint angles are not one).

    ``given``: a start the caller typed (``solve(start=...)``, ``armik solve``'s ``start``) must
    also be one an arm can take: an elbow outside `START_ELBOW_RANGE_RAD` is no arm's, and the
    loop started from it gave a different answer from every in-range start, without a word. A
    rig's own reading (the teleop loop's start) is taken as it is: its range is the rig's.
    """
    check_types(("start posture", posture, ArmPosture, "posture_from_joints({...}), radians"))
    assert isinstance(posture, ArmPosture)  # narrowing: checked above
    if given:
        check_plausible_start(posture)


def check_plausible_start(posture: ArmPosture) -> None:
    """Raise ``InputError`` for a start no arm can take (`START_ELBOW_RANGE_RAD`).

    For starts a user gives (the API's ``start``, ``armik solve``'s); see `_check_start`.
    """
    low, high = START_ELBOW_RANGE_RAD
    if not low <= posture.elbow_flexion_rad <= high:
        raise InputError(
            f"start posture: elbow_flexion {math.degrees(posture.elbow_flexion_rad):.1f}° is no "
            f"arm's (it may be {math.degrees(low):.0f}° to {math.degrees(high):.0f}°)"
        )


#: A stream's answer whose elbow (or, for a closest-in-limits answer, wrist) moves farther than
#: this plus twice the hand target's own move from the last answer has jumped (a continuous
#: answer moves with the target, a few millimetres a pose in a stream).
FALLBACK_JUMP_M = 0.02


def _answer_moved_m(previous: ArmPosture, posture: ArmPosture, body: ArmBody) -> float:
    """How far the elbow or the wrist moved from ``previous`` to ``posture``, the larger, metres."""
    before, now = forward_kinematics(previous, body), forward_kinematics(posture, body)
    return max(
        float(np.linalg.norm(now.elbow - before.elbow)),
        float(np.linalg.norm(now.wrist - before.wrist)),
    )


def _mirrored_values(W: Sequence[float], R_values: list[float]) -> tuple[Vec, list[float]]:
    """``mirror_point`` and ``mirror_hand_frame`` on plain numbers (row-major frame).

    X negated, and the frame's first row and last column; ``0.0 - x`` rather than ``-x``, so
    that a zero stays +0.0 as the matrix products of the array versions leave it.
    """
    r = R_values
    mirrored = [0.0 - r[0], 0.0 - r[1], r[2], r[3], r[4], 0.0 - r[5], r[6], r[7], 0.0 - r[8]]
    return (0.0 - W[0], W[1], W[2]), mirrored


#: The name the streaming API had; the same class.
StreamingSolver = Solver


def _check_step(name: str, step_rad: object) -> None:
    """A step along the swivel circle per solve: None (all the way) or a positive number.

    Raises:
        InputError: Anything else (a string, NaN, a negative step that would push away).
    """
    if step_rad is not None and (
        isinstance(step_rad, bool)
        or not isinstance(step_rad, (int, float))
        or not 0.0 < step_rad < math.inf
    ):
        raise InputError(f"{name} must be a positive number, got {step_rad!r}")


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
    elbow_hint: FloatArray | None = None,
    prior: SwivelPrior | None = None,
    hint_step_rad: float | None = None,
) -> IKResult:
    """Predict the posture a person takes to put the hand at ``target``, from ``start``.

    A one-off ``Solver(...).solve(...)``: see ``Solver`` for the arguments (``start`` defaults
    to the rest posture, ``params`` to the paper's; ``"human"`` moves the elbow all the way to
    the prior's swivel).

    Raises:
        InputError: Unknown method or side, ``"human"`` without a prior, or a bad hint.
    """
    params = _PAPER_PARAMETERS if params is None else params  # {} is a wrong type, not "none"
    if start is not None:
        _check_start(start, given=True)
    solver = Solver(
        body, limits, method=method, side=side, params=params,
        posture=start or rest_posture(), prior=prior, prior_step_rad=None,
    )  # fmt: skip
    return solver.solve(
        target, elbow_hint=elbow_hint, hint_step_rad=hint_step_rad, record_path=record_path
    )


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
    trajectory_dependent: bool = False,
) -> list[IKResult]:
    """A one-off ``Solver(...).solve_path(targets)`` from ``start`` (default: rest).

    ``trajectory_dependent``: the paper's stream for ``"rules"`` and ``"optimization"``, not
    anchored (``Solver``).
    """
    params = _PAPER_PARAMETERS if params is None else params  # {} is a wrong type, not "none"
    if start is not None:
        _check_start(start, given=True)
    solver = Solver(
        body, limits, method=method, side=side, params=params,
        posture=start or rest_posture(), prior=prior, trajectory_dependent=trajectory_dependent,
    )  # fmt: skip
    return solver.solve_path(targets)


_PAPER_PARAMETERS = WangParameters()


def warm_up(body: ArmBody, limits: JointLimits) -> None:
    """Load the compiled solver loop now, before time matters (a control loop's first cycle).

    The first solve of a process loads numba's cached machine code (about 0.2 s), or compiles it
    on the first run after an install (several seconds); without numba this costs nothing. Every
    compiled kernel is loaded, the fallbacks' and the human prior's too: a kernel first needed
    by a pose the loop cannot finish would otherwise compile inside a control cycle.
    """
    points = forward_kinematics(rest_posture(), body)
    target = HandTarget(points.wrist, points.R_shoulder_hand)
    solve(target, body=body, limits=limits)
    circle, _ = reachable_circle(target, body, limits)
    swivel_warm_up(circle, chain_hand(target.R_shoulder_hand), limits)
    x, y, z = (0.9 * float(c) for c in points.wrist)  # a wrist reached with the elbow bent
    prior_warm_up((x, y, z), target.R_shoulder_hand, body, limits)
    anchor_warm_up((x, y, z), target.loop_terms()[1], body, limits)
