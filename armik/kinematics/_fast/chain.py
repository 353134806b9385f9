"""The arm chain on scalar state: the solver's view of ``ArmPosture``.

Same conventions as ``posture.py`` (derivations.md §1), but the hand frame is kept in the chain
column order ``H' = [dorsal, radial, proximal]`` (``H' = H · HAND_FROM_CHAINᵀ``), which saves a
product per step, and matrices are row-major 9-tuples (``_fast.frames``). The public API converts
at its edges.

The ``*_of`` functions take the chain's numbers and are ``@jitable`` (the numba loop of
``wang1999`` calls them); the functions on a ``ChainState`` are the same for Python callers.
Inside the compiled code a posture travels as a ``Chain``, the immutable twin of ``ChainState``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from armik.kinematics._fast.frames import (
    Mat,
    Vec,
    array_from_mat,
    mat_from_array,
    matmul,
    matmul_tn,
    post_rotate,
    rotation_about,
)
from armik.kinematics._fast.jit import jitable
from armik.kinematics._fast.limits import (
    LimitTables,
    ViolationFunction,
    Violations,
    violations_from_tables,
)
from armik.kinematics.frames import FloatArray
from armik.kinematics.posture import HAND_FROM_CHAIN, ArmPosture

_HAND_FROM_CHAIN: Mat = mat_from_array(HAND_FROM_CHAIN)


class Chain(NamedTuple):
    """A posture on plain numbers, as the compiled steps take and return it.

    The fields of ``ChainState`` (radians; ``R_h`` row-major) in a named tuple, which numba
    builds, passes and returns as a plain record: a step's answer is read by name, not by index.
    """

    R_h: Mat
    elbow: float
    pronation: float
    wrist_flexion: float
    wrist_abduction: float


@dataclass(slots=True)
class ChainState:
    """A mutable posture for the solver loop (radians; ``R_h`` row-major)."""

    R_h: Mat
    elbow: float
    pronation: float
    wrist_flexion: float
    wrist_abduction: float

    @classmethod
    def from_posture(cls, posture: ArmPosture) -> ChainState:
        """The scalar state of a posture."""
        return cls(
            mat_from_array(posture.R_shoulder_humerus),
            posture.elbow_flexion_rad,
            posture.forearm_pronation_rad,
            posture.wrist_flexion_rad,
            posture.wrist_abduction_rad,
        )

    def is_finite(self) -> bool:
        """True when every value is a finite number (a guard against numerical breakdown)."""
        # A sum of bounded numbers is finite exactly when each is (NaN and ±inf propagate).
        return math.isfinite(
            sum(self.R_h) + self.elbow + self.pronation + self.wrist_flexion + self.wrist_abduction
        )

    def to_posture(self) -> ArmPosture:
        """The public posture of this state (its values must be finite: see ``is_finite``)."""
        return ArmPosture._trusted(
            array_from_mat(self.R_h),
            self.elbow,
            self.pronation,
            self.wrist_flexion,
            self.wrist_abduction,
        )

    def numbers(self) -> Chain:
        """This state as the compiled steps take it, its angles as Python floats.

        Floats, not whatever a posture held (numpy scalars, an int): a stream cycle calls the
        kernel's machine code, which is found only for float64 arguments (``jit.DirectCall``).
        """
        return Chain(
            self.R_h, float(self.elbow), float(self.pronation), float(self.wrist_flexion),
            float(self.wrist_abduction),
        )  # fmt: skip

    def copy(self) -> ChainState:
        """An independent copy."""
        return ChainState(
            self.R_h, self.elbow, self.pronation, self.wrist_flexion, self.wrist_abduction
        )


def chain_hand_from_design(R_shoulder_hand: FloatArray) -> Mat:
    """A hand frame ``[u, v, w]`` as the solver's ``H' = [dorsal, radial, proximal]``.

    ``H' = R · HAND_FROM_CHAINᵀ = [w, v, −u]``: a signed column permutation (tested against the
    product), taken without one.
    """
    return chain_hand_from_values(R_shoulder_hand.ravel().tolist())


def chain_hand_from_values(r: list[float]) -> Mat:
    """``chain_hand_from_design`` of a hand frame given as 9 row-major floats."""
    return (r[2], r[1], -r[0], r[5], r[4], -r[3], r[8], r[7], -r[6])


def design_hand_from_chain(H: Mat) -> FloatArray:
    """The solver's hand frame back as the ``[u, v, w]`` of docs/algorithm.md, shape (3, 3)."""
    return array_from_mat(matmul(H, _HAND_FROM_CHAIN))


@jitable
def elbow_frame_of(R_h: Mat, elbow: float) -> Mat:
    """``R_h · Rx(φ_ef)``: the forearm frame before pronation."""
    return post_rotate(R_h, 0, elbow)


@jitable
def forearm_frame_of(R_h: Mat, elbow: float, pronation: float) -> Mat:
    """``R_h Rx(φ_ef) Rz(ρ)``: columns dorsal, radial, proximal (``a_ep`` = third column)."""
    return post_rotate(post_rotate(R_h, 0, elbow), 2, pronation)


@jitable
def hand_frame_of(
    R_h: Mat, elbow: float, pronation: float, wrist_flexion: float, wrist_abduction: float
) -> Mat:
    """The solver's hand frame ``H'`` (chain column order: dorsal, radial, proximal)."""
    F = forearm_frame_of(R_h, elbow, pronation)
    return post_rotate(post_rotate(F, 1, wrist_flexion), 0, wrist_abduction)


@jitable
def wrist_of(R_h: Mat, elbow: float, upper_arm_m: float, forearm_m: float) -> Vec:
    """Wrist centre W, body frame, metres."""
    R = R_h
    c, s = math.cos(elbow), math.sin(elbow)
    # −(R_h Rx(φ)) e_z = s · R_h[:,1] − c · R_h[:,2] is the forearm direction.
    return (
        -upper_arm_m * R[2] + forearm_m * (s * R[1] - c * R[2]),
        -upper_arm_m * R[5] + forearm_m * (s * R[4] - c * R[5]),
        -upper_arm_m * R[8] + forearm_m * (s * R[7] - c * R[8]),
    )


@jitable
def distal_for_hand(R_h: Mat, elbow: float, H: Mat) -> tuple[float, float, float]:
    """(pronation, wrist flexion, wrist abduction) that make the hand frame ``H`` (§0 inverse)."""
    M = matmul_tn(elbow_frame_of(R_h, elbow), H)
    s = -M[6]
    return (
        math.atan2(M[3], M[0]),
        math.asin(-1.0 if s < -1.0 else (1.0 if s > 1.0 else s)),
        math.atan2(M[7], M[8]),
    )


@jitable
def shoulder_anatomy(R_h: Mat) -> tuple[float, float, float]:
    """(plane of elevation, elevation, axial rotation) of a humerus frame (``posture`` §0)."""
    ex, ey = -R_h[2], -R_h[5]
    elevation = math.atan2(math.sqrt(ex * ex + ey * ey), R_h[8])
    plane = math.atan2(ey, ex)
    kx, ky = math.sin(plane), -math.cos(plane)
    cos_t, sin_t = math.cos(elevation), math.sin(elevation)
    k = 1.0 - cos_t
    # Columns 0 and 1 of the swing rotation (axis (kx, ky, 0), angle θ), dotted with R_h[:,0].
    ax, ay, az = R_h[0], R_h[3], R_h[6]
    t00 = (cos_t + kx * kx * k) * ax + ky * kx * k * ay - ky * sin_t * az
    t10 = kx * ky * k * ax + (cos_t + ky * ky * k) * ay + kx * sin_t * az
    return plane, elevation, math.atan2(t10, t00)


@jitable
def violations_of_angles(
    tables: LimitTables,
    R_h: Mat,
    elbow: float,
    pronation: float,
    wrist_flexion: float,
    wrist_abduction: float,
) -> Violations:
    """Signed violations (``LIMIT_NAMES`` order, radians, negative inside) of a chain posture."""
    plane, elevation, axial = shoulder_anatomy(R_h)
    return violations_from_tables(
        tables, plane, elevation, axial, elbow, pronation, -wrist_flexion, -wrist_abduction
    )


@jitable
def chain_hand(c: Chain) -> Mat:
    """``hand_frame_of`` a ``Chain``."""
    return hand_frame_of(c.R_h, c.elbow, c.pronation, c.wrist_flexion, c.wrist_abduction)


@jitable
def chain_violations(tables: LimitTables, c: Chain) -> Violations:
    """``violations_of_angles`` of a ``Chain``."""
    return violations_of_angles(
        tables, c.R_h, c.elbow, c.pronation, c.wrist_flexion, c.wrist_abduction
    )


# --- the same on a ChainState, for Python callers ------------------------------------------------


def elbow_frame(state: ChainState) -> Mat:
    """``R_h · Rx(φ_ef)``: the forearm frame before pronation."""
    return elbow_frame_of(state.R_h, state.elbow)


def wrist_point(state: ChainState, upper_arm_m: float, forearm_m: float) -> Vec:
    """Wrist centre W, body frame, metres."""
    return wrist_of(state.R_h, state.elbow, upper_arm_m, forearm_m)


def elbow_point(state: ChainState, upper_arm_m: float) -> Vec:
    """Elbow centre E, body frame, metres."""
    R = state.R_h
    return (-upper_arm_m * R[2], -upper_arm_m * R[5], -upper_arm_m * R[8])


def forearm_frame(state: ChainState) -> Mat:
    """``R_h Rx(φ_ef) Rz(ρ)``: columns dorsal, radial, proximal (``a_ep`` = third column)."""
    return forearm_frame_of(state.R_h, state.elbow, state.pronation)


def hand_frame(state: ChainState) -> Mat:
    """The solver's hand frame ``H'`` (chain column order: dorsal, radial, proximal)."""
    return hand_frame_of(
        state.R_h, state.elbow, state.pronation, state.wrist_flexion, state.wrist_abduction
    )


def set_distal_for_hand(state: ChainState, H: Mat) -> None:
    """Set pronation and wrist angles so that the hand frame becomes ``H`` (derivations.md §1)."""
    state.pronation, state.wrist_flexion, state.wrist_abduction = distal_for_hand(
        state.R_h, state.elbow, H
    )


def pivot(state: ChainState, axis: Vec, angle: float, *, hold_hand: bool) -> None:
    """Rotate the arm about the shoulder–wrist axis (Wang's a_sw), which keeps the wrist.

    With ``hold_hand`` the hand frame stays fixed and the distal angles absorb the motion (the
    self-motion of step 5); without it the hand is carried (the pivot of step 4).
    """
    H = hand_frame(state) if hold_hand else None
    state.R_h = matmul(rotation_about(axis, angle), state.R_h)
    if H is not None:
        set_distal_for_hand(state, H)


def violations(state: ChainState, violation_of: ViolationFunction) -> Violations:
    """Signed violations (``LIMIT_NAMES`` order, radians, negative inside) of a state.

    ``violation_of`` is ``_fast.limits.compile_violations(limits)``, compiled once per solve.
    """
    plane, elevation, axial = shoulder_anatomy(state.R_h)
    return violation_of(
        plane,
        elevation,
        axial,
        state.elbow,
        state.pronation,
        -state.wrist_flexion,
        -state.wrist_abduction,
    )
