"""A ``"human"`` stream's cycle: the loop, then the elbow one step towards the prior's swivel.

``solve_steps.toward_prior`` moves an answer along its feasible swivel arc towards the swivel the
prior predicts. It finds that arc by scanning the whole circle (720 swivels, then a bisection of
the ends), which costs some thirty times the behavioural loop it follows. In a stream the move is
at most a degree from the loop's converged answer (``prior_step_rad``), so it is enough to ask
whether the limits hold *where the elbow goes*: the same grid question on the short stretch
between where it is and where it would be, and where a limit fails on it, the same bisection of
the arc's end (``_fast.swivel.step_towards``). The answer is ``toward_prior``'s: the same posture
when the step stays inside the arc, the arc's end to within the bisection's tolerance when it
reaches it; a wrist a hair beyond what the elbow's limits let it reach (the loop converges
within its 1 mm) is projected onto that shell, as ``toward_prior`` does. Only an answer that
reads a limit as crossed where it starts (on that shell the elbow sits on its extension limit,
read as crossed by rounding) makes the cycle answer None, for the caller to take
``toward_prior`` and its search of the whole circle.

The cycle is one compiled call (``_fast.prior.prior_cycle``): the loop, the step and the
measurement of the answer, with no Python between them. ``PriorCycleCall`` fixes one arm's
limits, parameters, segments, prior and step, and builds the result.
"""

from __future__ import annotations

import numpy as np

from armik.kinematics._fast.chain import ChainState, chain_hand_from_design
from armik.kinematics._fast.frames import Mat, Vec
from armik.kinematics._fast.jit import DirectCall
from armik.kinematics._fast.limits import limit_tables, packed_tables
from armik.kinematics._fast.loop import NO_PATH, settings_for, sorted_active
from armik.kinematics._fast.prior import PRIOR_CYCLE, PriorCycle
from armik.kinematics.body import ArmBody
from armik.kinematics.fallback import posture_on_circle
from armik.kinematics.frames import FloatArray
from armik.kinematics.limits import JointLimits
from armik.kinematics.solve_steps import IKResult, within_tolerance
from armik.kinematics.swivel import ARC_GRID_RAD, ARC_TOLERANCE_RAD, reach_range, swivel_circle
from armik.kinematics.swivel_prior import SwivelPrior
from armik.kinematics.wang_parameters import WangParameters

__all__ = ["CycleKey", "PriorCycleCall", "cycle_result"]

#: What a cycle is built from, in ``PriorCycleCall``'s order (``binds`` compares one).
CycleKey = tuple[JointLimits, WangParameters, ArmBody, SwivelPrior, float]


class PriorCycleCall:
    """One arm's ``"human"`` stream cycle, with its limits, parameters, prior and step fixed.

    Args:
        limits: Joint limits.
        params: Solver parameters (the loop runs the optimisation strategy with them).
        body: Segment lengths.
        prior: The swivel prior.
        step_rad: How far the elbow may swivel towards the prior in one cycle.
    """

    __slots__ = ("limits", "params", "body", "prior", "step_rad", "_compiled", "_python", "_direct")

    def __init__(
        self,
        limits: JointLimits,
        params: WangParameters,
        body: ArmBody,
        prior: SwivelPrior,
        step_rad: float,
    ) -> None:
        self.limits, self.params, self.body, self.prior = limits, params, body, prior
        self.step_rad = step_rad
        settings, packed = settings_for(params, "optimization")
        l1, l2 = float(body.upper_arm_m), float(body.forearm_m)
        near, far = reach_range(l1, l2, limits)
        numbers = prior.numbers
        prior_array = np.array(numbers, dtype=np.float64)
        self._compiled = (packed_tables(limits), packed, l1, l2, prior_array, near, far)
        self._python = (limit_tables(limits), settings, l1, l2, numbers, near, far)
        self._direct = DirectCall(PRIOR_CYCLE)

    def binds(self, key: CycleKey) -> bool:
        """True when this is the cycle of ``key``: (limits, parameters, segments, prior, step)."""
        limits, params, body, prior, step_rad = key
        return (
            self.limits is limits
            and self.params is params
            and self.body == body
            and self.prior is prior
            and self.step_rad == step_rad
        )

    def __call__(
        self, start: ChainState, W: Vec, H: Mat, start_out_rad: float | None, side: str
    ) -> tuple[IKResult, ChainState] | None:
        """The answer for (``W``, ``H``) from ``start`` and its chain state; None: the long way.

        ``start_out_rad`` is the stream's start swivel (the prior's input; None: undefined).
        """
        tables, settings, l1, l2, prior, near, far = self._compiled
        start_out = self.prior.start_input(start_out_rad)
        state = (*start.numbers(), W, H, l1, l2, NO_PATH, near, far)
        tail = (float(start_out), float(self.step_rad), ARC_GRID_RAD, ARC_TOLERANCE_RAD)
        python_tables, python_settings, _, _, python_prior, _, _ = self._python
        out = PriorCycle._make(
            self._direct(
                (tables, settings, *state, prior, *tail),
                (python_tables, python_settings, *state, python_prior, *tail),
            )
        )
        return cycle_result(out, self.params, "human", side, self.body)


def cycle_result(
    out: PriorCycle, params: WangParameters, method: str, side: str, body: ArmBody
) -> tuple[IKResult, ChainState] | None:
    """A stream cycle's answer as a result and the chain state it ends in; None: declined."""
    if not out.answered:
        return None
    answer = ChainState(out.R_h, out.elbow, out.pronation, out.wrist_flexion, out.wrist_abduction)
    converged = within_tolerance(
        params, out.position_error_m, out.orientation_error_rad, out.violations
    )
    result = IKResult(
        answer.to_posture(), converged, method, out.iterations, out.position_error_m,
        out.orientation_error_rad, out.violations, sorted_active(out.active), None, side, body,
    )  # fmt: skip
    return result, answer


#: A prior of the right shape for ``warm_up``: loading the kernel needs its types, not its fit.
_SHAPE_ONLY = SwivelPrior(0.0, (0.0,) * 4, (0.0,) * 4, (1.0,) * 4, 0.0)


def warm_up(W: Vec, R_shoulder_hand: FloatArray, body: ArmBody, limits: JointLimits) -> None:
    """Load (or compile) the cycle's kernel, from a posture on the circle of ``W`` (reachable)."""
    circle = swivel_circle(np.array(W), body.upper_arm_m, body.forearm_m)
    if circle is None:
        return
    start = ChainState.from_posture(posture_on_circle(circle, R_shoulder_hand, 0.0))
    H = chain_hand_from_design(R_shoulder_hand)
    PriorCycleCall(limits, WangParameters(), body, _SHAPE_ONLY, 0.01)(start, W, H, None, "right")
