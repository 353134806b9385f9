"""A paper strategy's stream cycle in one compiled call: the loop, then a step to the anchor.

Wang's loop run from the previous answer is trajectory dependent (Wang 1999 §4): round a closed
hand path the elbow comes back swivelled (docs/interpretations.md §15). A ``rules`` or
``optimization`` stream therefore draws each answer, a step at a time, towards its *anchor*: the
answer the same loop gives the same target from the stream's start posture, a function of the
target alone. ``anchored_cycle`` runs the loop twice — from the stream's current posture (the
answer) and from its start (the anchor) — and moves the answer at most ``step_rad`` along its
feasible arc towards the anchor's swivel on the same circle (``prior.step_on_circle``, the
``"human"`` stream's step), then measures it. Both loops end on the target's circle, so the two
swivels are compared on one circle and no reference direction is needed. Where the loop from the
start does not converge, the answer is the loop's from the current posture, as the paper has it.

It answers in ``prior.PriorCycle``'s shape; ``kinematics.anchor_step`` drives it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from armik.kinematics._fast.frames import Mat, Vec, wrap_angle
from armik.kinematics._fast.jit import CompiledKernel, jitable
from armik.kinematics._fast.limits import LimitTables, unpack_tables
from armik.kinematics._fast.prior import (
    PriorCycle,
    answer_circle,
    cycle_tuple,
    declined_cycle,
    loop_answer,
    loop_finite,
    measured_cycle,
    step_on_circle,
)
from armik.kinematics._fast.settings import LoopSettings, unpack_settings
from armik.kinematics._fast.swivel import swivel_of
from armik.kinematics._fast.wang1999 import behaviour_loop


@jitable
def anchored_cycle(
    t: LimitTables,
    s: LoopSettings,
    anchor_R_h: Mat,
    anchor_elbow: float,
    anchor_pronation: float,
    anchor_wrist_flexion: float,
    anchor_wrist_abduction: float,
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
    step_rad: float,
    grid_rad: float,
    tolerance_rad: float,
) -> PriorCycle:
    """The loop from the posture to (``W``, ``H``), one step towards the loop's from the anchor.

    ``answered`` is False when the loop from the posture does not converge (or ends on a
    non-finite posture), or the step must be left to the search of the whole circle: the caller
    then solves the long way.
    """
    r = behaviour_loop(
        t, s, R_h, elbow, pronation, wrist_flexion, wrist_abduction, W, H, upper_arm_m,
        forearm_m, path,
    )  # fmt: skip
    if not (r.converged and loop_finite(r)):
        return declined_cycle(r)
    a = behaviour_loop(
        t, s, anchor_R_h, anchor_elbow, anchor_pronation, anchor_wrist_flexion,
        anchor_wrist_abduction, W, H, upper_arm_m, forearm_m, path,
    )  # fmt: skip
    step = loop_answer(r)  # the loop from the start did not converge: no anchor to step to
    if a.converged and loop_finite(a):
        ok, circle = answer_circle(W, upper_arm_m, forearm_m, near_m, far_m)
        if not ok:
            return declined_cycle(r)
        turn = wrap_angle(swivel_of(circle, a.R_h) - swivel_of(circle, r.R_h))
        step = step_on_circle(t, circle, H, r.R_h, turn, step_rad, grid_rad, tolerance_rad)
    return measured_cycle(r, step, W, H, upper_arm_m, forearm_m)


def packed_anchored_cycle(
    tables: NDArray[np.float64],
    settings: NDArray[np.float64],
    anchor_R_h: Mat,
    anchor_elbow: float,
    anchor_pronation: float,
    anchor_wrist_flexion: float,
    anchor_wrist_abduction: float,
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
    step_rad: float,
    grid_rad: float,
    tolerance_rad: float,
) -> tuple[Any, ...]:
    """``anchored_cycle`` on packed tables and settings: numba's entry point.

    Every argument is spelt out (no ``*args``): ``jit.DirectCall`` finds the machine code by
    the flat types of the arguments. A plain tuple out, in ``PriorCycle`` order, for the reason
    ``wang1999.packed_loop`` gives.
    """
    c = anchored_cycle(
        unpack_tables(tables), unpack_settings(settings), anchor_R_h, anchor_elbow,
        anchor_pronation, anchor_wrist_flexion, anchor_wrist_abduction, R_h, elbow, pronation,
        wrist_flexion, wrist_abduction, W, H, upper_arm_m, forearm_m, path, near_m, far_m,
        step_rad, grid_rad, tolerance_rad,
    )  # fmt: skip
    return cycle_tuple(c)


#: ``anchored_cycle`` and its compiled twin.
ANCHORED_CYCLE = CompiledKernel(packed_anchored_cycle, python=anchored_cycle)
