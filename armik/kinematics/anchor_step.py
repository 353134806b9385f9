"""A ``rules`` or ``optimization`` stream's cycle: the loop, then a step towards its anchor.

The paper's loop run from the previous answer carries the elbow round with the hand: on a closed
hand path it comes back swivelled, by the solid angle the path subtends and more (Wang 1999 §4,
docs/interpretations.md §15). A stream of the paper's strategies is therefore anchored: each
answer is the loop's from the previous one, then moved at most a step along its feasible arc
towards the *anchor*, the answer the same loop gives the same target from the stream's start.
The anchor is a function of the target alone, so the answers on a closed path repeat lap after
lap once the elbow has reached it; a step per pose keeps the stream continuous where the anchor
moves fast. ``Solver(trajectory_dependent=True)`` turns it off (the paper's stream as printed).

Two ways compute it, with the same answers (to the arc-end bisection's tolerance): the short
cut ``AnchorCycleCall``, one compiled call (``_fast.anchor``, the step checked on the short
stretch it takes, as ``prior_step`` explains for ``"human"``), which ``Solver.update`` and
``Solver.solve`` take; and ``solve_steps.toward_anchor`` with the arcs of the whole circle, for
the answers the short cut declines and for solves that record their path. A stream following an
elbow hint is not drawn to the anchor (the hint is its goal).
"""

from __future__ import annotations

from armik.kinematics._fast.anchor import ANCHORED_CYCLE
from armik.kinematics._fast.chain import ChainState
from armik.kinematics._fast.frames import Mat, Vec
from armik.kinematics._fast.jit import DirectCall
from armik.kinematics._fast.limits import limit_tables, packed_tables
from armik.kinematics._fast.loop import NO_PATH, settings_for
from armik.kinematics._fast.prior import PriorCycle
from armik.kinematics.body import ArmBody
from armik.kinematics.limits import JointLimits
from armik.kinematics.prior_step import cycle_result
from armik.kinematics.solve_steps import IKResult
from armik.kinematics.swivel import ARC_GRID_RAD, ARC_TOLERANCE_RAD, reach_range
from armik.kinematics.wang_parameters import WangParameters

__all__ = ["AnchorCycleCall", "AnchorKey"]

#: What a cycle is built from, in ``AnchorCycleCall``'s order (``binds`` compares one).
AnchorKey = tuple[JointLimits, WangParameters, ArmBody, str, float]


class AnchorCycleCall:
    """One arm's anchored stream cycle, with its limits, parameters, strategy and step fixed.

    Args:
        limits: Joint limits.
        params: Solver parameters.
        body: Segment lengths.
        strategy: ``"optimization"`` or ``"rules"``.
        step_rad: How far the elbow may swivel towards the anchor in one cycle.
    """

    __slots__ = ("key", "_compiled", "_python", "_direct")

    def __init__(
        self,
        limits: JointLimits,
        params: WangParameters,
        body: ArmBody,
        strategy: str,
        step_rad: float,
    ) -> None:
        self.key: AnchorKey = (limits, params, body, strategy, step_rad)
        settings, packed = settings_for(params, strategy)
        l1, l2 = float(body.upper_arm_m), float(body.forearm_m)
        near, far = reach_range(l1, l2, limits)
        tail = (l1, l2, NO_PATH, near, far, float(step_rad), ARC_GRID_RAD, ARC_TOLERANCE_RAD)
        self._compiled = (packed_tables(limits), packed, tail)
        self._python = (limit_tables(limits), settings, tail)
        self._direct = DirectCall(ANCHORED_CYCLE)

    def binds(self, key: AnchorKey) -> bool:
        """True when this is the cycle of ``key`` (limits, parameters, segments, strategy, step)."""
        limits, params, body, strategy, step_rad = key
        mine = self.key
        return (
            mine[0] is limits
            and mine[1] is params
            and mine[2] == body
            and mine[3] == strategy
            and mine[4] == step_rad
        )

    def __call__(
        self, anchor: ChainState, start: ChainState, W: Vec, H: Mat, side: str
    ) -> tuple[IKResult, ChainState] | None:
        """The answer for (``W``, ``H``) from ``start``, drawn towards the loop's from ``anchor``.

        None: the long way (``toward_anchor``).
        """
        chains = (*anchor.numbers(), *start.numbers(), W, H)
        tables, settings, tail = self._compiled
        python_tables, python_settings, _ = self._python
        out = PriorCycle._make(
            self._direct(
                (tables, settings, *chains, *tail), (python_tables, python_settings, *chains, *tail)
            )
        )
        _, params, body, strategy, _ = self.key
        return cycle_result(out, params, strategy, side, body)


def warm_up(W: Vec, H: Mat, body: ArmBody, limits: JointLimits) -> None:
    """Load (or compile) the cycle's kernel: a stream's step to (``W``, ``H``) from rest."""
    from armik.kinematics.posture import rest_posture

    rest = ChainState.from_posture(rest_posture())
    AnchorCycleCall(limits, WangParameters(), body, "optimization", 0.01)(rest, rest, W, H, "right")
