"""The swivel circle of a hand pose and its feasible arcs (derivations.md §6).

For a fixed wrist centre W and hand frame, the elbow can only move on a circle about the
shoulder–wrist axis ``n``; the swivel angle ψ is a right-handed rotation about ``n`` (the sense of
Wang's Δθ_sw), zero at the lowest elbow. Every ψ fixes a whole posture; the joint limits cut the
circle into feasible arcs. This module scans ψ on a grid (``_fast.swivel``, compiled by numba),
refines each arc end by bisection, and answers: the arcs,
the middle elbow (middle of the chosen arc, as IKAN's ``choose_largest_range``), and the feasible
ψ closest to a wanted one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armik.kinematics._fast.chain import ChainState, chain_hand_from_design, distal_for_hand
from armik.kinematics._fast.frames import Mat, array_from_mat, mat_from_array
from armik.kinematics._fast.limits import limit_tables, packed_tables
from armik.kinematics._fast.swivel import (
    ON_AXIS_M,
    REFINE,
    SCAN,
    VIOLATIONS,
    CircleNumbers,
    humerus_at,
)
from armik.kinematics.frames import FloatArray, wrap_angle
from armik.kinematics.limits import JointLimits

_TWO_PI = 2.0 * math.pi
#: The grid `feasible_arcs` scans the circle with, and the tolerance its arc ends are bisected to.
ARC_GRID_RAD = math.radians(0.5)
ARC_TOLERANCE_RAD = math.radians(0.001)


@dataclass(frozen=True, slots=True, eq=False)
class SwivelCircle:
    """The elbow circle of a wrist position, body frame, metres.

    Attributes:
        wrist: W, shape (3,).
        normal: n = unit(W − S), the pivot axis a_sw, shape (3,).
        u: Reference direction (ψ = 0, lowest elbow), ⟂ n, shape (3,).
        v: n × u, shape (3,).
        centre: Circle centre, shape (3,).
        radius_m: Circle radius.
        elbow_flexion_rad: The elbow flexion every ψ shares (law of cosines).
        upper_arm_m: |SE|.
    """

    wrist: FloatArray
    normal: FloatArray
    u: FloatArray
    v: FloatArray
    centre: FloatArray
    radius_m: float
    elbow_flexion_rad: float
    upper_arm_m: float

    def elbow(self, psi: float) -> FloatArray:
        """Elbow centre at swivel angle ψ, shape (3,)."""
        return self.centre + self.radius_m * (math.cos(psi) * self.u + math.sin(psi) * self.v)

    def psi_of(self, point: FloatArray) -> float:
        """Swivel angle of the point's projection on the circle plane (an elbow, usually)."""
        d = np.asarray(point, dtype=float) - self.centre
        return math.atan2(float(d @ self.v), float(d @ self.u))

    def psi_of_arm(
        self,
        elbow: FloatArray,
        R_shoulder_humerus: FloatArray,
        elbow_flexion_rad: float = 0.0,
        wrist: FloatArray | None = None,
    ) -> float:
        """Swivel angle of an arm, from its elbow, or its humerus when the arm is nearly straight.

        By the elbow, unless that lies within `ON_AXIS_M` of this circle's shoulder–wrist axis,
        or of the arm's own (``wrist`` given: a start whose wrist is elsewhere): a nearly
        straight arm, whose elbow names no swivel. Then by the humerus's flexion axis (its first
        column, ``sin ψ u − cos ψ v`` on the circle), turned half a turn for a hyperextended
        elbow, whose elbow lies on the other side of that axis.

        At full reach humeral rotation and pronation turn the hand about one axis, so only their
        sum is fixed: a stream whose swivel was read off the elbow there split them anew each
        pose, and a rotation and a pronation leapt 50° in opposite ways in one step. A straight
        arm one degree off the target's axis (a hand moving 1 cm a cycle) is already 5 mm off it:
        hence the arm's own axis too.
        """
        E = np.asarray(elbow, dtype=float)
        d = E - self.centre
        x, y = float(d @ self.u), float(d @ self.v)
        own = math.inf
        if wrist is not None:
            W = np.asarray(wrist, dtype=float)
            length = float(np.linalg.norm(W))
            own = float(np.linalg.norm(np.cross(E, W))) / length if length > 1e-9 else 0.0
        if math.hypot(x, y) >= ON_AXIS_M and own >= ON_AXIS_M:
            return math.atan2(y, x)
        a = np.asarray(R_shoulder_humerus, dtype=float)[:, 0]
        psi = math.atan2(float(a @ self.u), -float(a @ self.v))
        return psi + math.pi if elbow_flexion_rad < 0.0 else psi


def reach_range(upper_arm_m: float, forearm_m: float, limits: JointLimits) -> tuple[float, float]:
    """(nearest, farthest) shoulder–wrist distance the elbow limits allow, metres."""
    lo = limits.elbow_flexion.low_rad
    hi = limits.elbow_flexion.high_rad

    def distance(flexion: float) -> float:
        l1, l2 = upper_arm_m, forearm_m
        return math.sqrt(max(0.0, l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * math.cos(flexion)))

    return distance(min(math.pi, hi)), distance(max(0.0, lo))


def swivel_circle(wrist: FloatArray, upper_arm_m: float, forearm_m: float) -> SwivelCircle | None:
    """The elbow circle for a wrist position, or None if the arm cannot reach it."""
    W = np.asarray(wrist, dtype=float)
    distance = math.sqrt(float(W @ W))
    l1, l2 = upper_arm_m, forearm_m
    if distance < 1e-9 or distance > l1 + l2 + 1e-12 or distance < abs(l1 - l2) - 1e-12:
        return None
    n = W / distance
    cos_beta = max(-1.0, min(1.0, (l1 * l1 + distance * distance - l2 * l2) / (2 * l1 * distance)))
    sin_beta = math.sqrt(max(0.0, 1.0 - cos_beta * cos_beta))
    reference = np.array([0.0, 0.0, -1.0])
    u = reference - float(reference @ n) * n
    if float(u @ u) < 1e-12:  # S–W vertical: fall back to forward (derivations.md §6 step 3)
        reference = np.array([0.0, 1.0, 0.0])
        u = reference - float(reference @ n) * n
    u = u / math.sqrt(float(u @ u))
    cos_flexion = (distance * distance - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    return SwivelCircle(
        wrist=W,
        normal=n,
        u=u,
        v=np.cross(n, u),
        centre=l1 * cos_beta * n,
        radius_m=l1 * sin_beta,
        elbow_flexion_rad=math.acos(max(-1.0, min(1.0, cos_flexion))),
        upper_arm_m=l1,
    )


def violations_at(
    circle: SwivelCircle, H_chain: FloatArray, psi: FloatArray, limits: JointLimits
) -> FloatArray:
    """Signed violations (``LIMIT_NAMES`` order, radians) at each ψ, shape (N, 5)."""
    arguments = (circle_numbers(circle), mat_from_array(H_chain), np.asarray(psi, dtype=float))
    values: FloatArray = VIOLATIONS.run(
        (_tables(limits, True), *arguments), (_tables(limits, False), *arguments)
    )
    return values


@dataclass(frozen=True, slots=True)
class SwivelArc:
    """A feasible arc ``[start, start + width]`` of swivel angles, radians.

    Attributes:
        start_rad: The arc's first ψ (turning right-handed about n), wrapped to [−π, π).
        width_rad: Its extent, in [0, 2π] (the whole circle: start −π, width 2π).
    """

    start_rad: float
    width_rad: float

    @property
    def end_rad(self) -> float:
        """The arc's end (may exceed π: arcs are unwrapped)."""
        return self.start_rad + self.width_rad

    @property
    def middle_rad(self) -> float:
        """The middle of the arc, wrapped to [−π, π) (derivations.md §6 step 8)."""
        return wrap_angle(self.start_rad + 0.5 * self.width_rad)

    def contains(self, psi: float) -> bool:
        """True if ψ lies on the arc."""
        return (psi - self.start_rad) % _TWO_PI <= self.width_rad + 1e-12

    def distance(self, psi: float) -> float:
        """Circular distance from ψ to the arc (0 on it)."""
        if self.contains(psi):
            return 0.0
        return min(abs(wrap_angle(psi - self.start_rad)), abs(wrap_angle(psi - self.end_rad)))

    def clamp(self, psi: float) -> float:
        """ψ if on the arc, else the nearer end."""
        if self.contains(psi):
            return psi
        to_start = abs(wrap_angle(psi - self.start_rad))
        to_end = abs(wrap_angle(psi - self.end_rad))
        return wrap_angle(self.start_rad if to_start <= to_end else self.end_rad)


def circle_numbers(circle: SwivelCircle) -> CircleNumbers:
    """The circle as the plain numbers of ``_fast.swivel``."""
    c, u, v = circle.centre.tolist(), circle.u.tolist(), circle.v.tolist()
    return (
        (c[0], c[1], c[2]),
        (u[0], u[1], u[2]),
        (v[0], v[1], v[2]),
        float(circle.radius_m),
        float(circle.upper_arm_m),
        float(circle.elbow_flexion_rad),
    )


def state_at(circle: SwivelCircle, H_chain: Mat, psi: float) -> ChainState:
    """The solver state at one swivel angle: the humerus there and the distal angles for ``H``."""
    R_h = humerus_at(circle_numbers(circle), psi)
    flexion = circle.elbow_flexion_rad
    return ChainState(R_h, flexion, *distal_for_hand(R_h, flexion, H_chain))


def _scan(
    limits: JointLimits, circle: SwivelCircle, H_chain: FloatArray, psi: FloatArray
) -> NDArray[np.bool_]:
    """Feasibility at every grid ψ (compiled; as Python without numba)."""
    arguments = (circle_numbers(circle), mat_from_array(H_chain), psi)
    ok: NDArray[np.bool_] = SCAN.run(
        (_tables(limits, True), *arguments), (_tables(limits, False), *arguments)
    )
    return ok


def _refine(
    limits: JointLimits,
    circle: SwivelCircle,
    H_chain: FloatArray,
    inside: FloatArray,
    outside: FloatArray,
    step_rad: float,
    tolerance_rad: float,
) -> list[float]:
    """Arc ends bisected to the tolerance (``_fast.swivel.refine_ends``)."""
    arguments = (circle_numbers(circle), mat_from_array(H_chain), inside, outside)
    ends: list[float] = REFINE.run(
        (_tables(limits, True), *arguments, step_rad, tolerance_rad),
        (_tables(limits, False), *arguments, step_rad, tolerance_rad),
    ).tolist()
    return ends


def warm_up(circle: SwivelCircle, H_chain: FloatArray, limits: JointLimits) -> None:
    """Load (or compile) the scan, bisection and violation kernels on a two-point grid."""
    psi = np.array([0.0, 0.1])
    _scan(limits, circle, H_chain, psi)
    _refine(limits, circle, H_chain, psi[:1], psi[1:], 0.1, 0.05)
    violations_at(circle, H_chain, psi, limits)


def _tables(limits: JointLimits, packed: bool) -> Any:
    return packed_tables(limits) if packed else limit_tables(limits)


def feasible_arcs(
    circle: SwivelCircle,
    H_chain: FloatArray,
    limits: JointLimits,
    *,
    grid_rad: float = ARC_GRID_RAD,
    tolerance_rad: float = ARC_TOLERANCE_RAD,
) -> list[SwivelArc]:
    """The feasible arcs of a hand pose (derivations.md §6 steps 5–6); empty if none.

    Arcs narrower than the grid can be missed; that is the price of a scan (0.5° by default).
    """
    count = max(8, int(math.ceil(_TWO_PI / grid_rad)))
    step = _TWO_PI / count
    psi: FloatArray = -math.pi + step * np.arange(count, dtype=float)
    ok = _scan(limits, circle, H_chain, psi)
    if ok.all():
        return [SwivelArc(-math.pi, _TWO_PI)]
    if not ok.any():
        return []
    # Circular runs of feasible samples: rising edges (False → True) start them.
    starts = np.flatnonzero(ok & ~np.roll(ok, 1))
    ends = np.flatnonzero(ok & ~np.roll(ok, -1))
    # Each boundary lies between a feasible and an infeasible sample, one grid step apart.
    inside = np.concatenate([psi[starts], psi[ends]])
    outside = np.concatenate([psi[starts] - step, psi[ends] + step])
    refined = _refine(limits, circle, H_chain, inside, outside, step, tolerance_rad)
    arc_starts, arc_ends = refined[: len(starts)], refined[len(starts) :]
    arcs = []
    for index, start in enumerate(arc_starts):
        # The run that starts at starts[index] ends at the first end index at or after it.
        following = np.flatnonzero(ends >= starts[index])
        j = int(following[0]) if following.size else 0
        width = (arc_ends[j] - start) % _TWO_PI
        arcs.append(SwivelArc(wrap_angle(float(start)), float(width)))
    return arcs


def feasible_width(
    wrist_m: FloatArray,
    R_shoulder_hand: FloatArray,
    upper_arm_m: float,
    forearm_m: float,
    limits: JointLimits,
) -> float:
    """Total width of the feasible swivel arcs of a hand pose, radians (0 if out of reach).

    A measure of how comfortable the pose is: how much room the limits leave the elbow.
    """
    circle = swivel_circle(wrist_m, upper_arm_m, forearm_m)
    if circle is None:
        return 0.0
    H = array_from_mat(chain_hand_from_design(R_shoulder_hand))
    return sum(arc.width_rad for arc in feasible_arcs(circle, H, limits))


def choose_arc(arcs: list[SwivelArc], psi_now: float | None) -> SwivelArc | None:
    """The arc containing ψ_now (continuity), else the widest (IKAN's choice), else None."""
    if not arcs:
        return None
    if psi_now is not None:
        for arc in arcs:
            if arc.contains(psi_now):
                return arc
    return max(arcs, key=lambda arc: arc.width_rad)


def nearest_arc(arcs: list[SwivelArc], psi_wanted: float) -> SwivelArc | None:
    """The feasible arc nearest to ψ_wanted (its ``clamp`` is the feasible ψ nearest), or None."""
    if not arcs:
        return None
    return min(arcs, key=lambda arc: arc.distance(psi_wanted))


def arc_holding(arcs: list[SwivelArc], psi: float) -> SwivelArc | None:
    """The arc that holds ψ, or ends within `ARC_GRID_RAD` of it; None if none does.

    An elbow a hair past an arc's end (rounding, or an end that shrank by a tenth of a degree
    since the last pose) is still on that arc: moving on along it is no jump.
    """
    arc = nearest_arc(arcs, psi)
    return arc if arc is not None and arc.distance(psi) <= ARC_GRID_RAD else None
