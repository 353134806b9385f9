"""The in-limit turn of forearm and wrist that holds the hand nearest a wanted orientation.

Where no in-limit posture holds the hand pose (``fallback.closest_in_limits``), the posture that
holds the wrist nearest the target still leaves three joints free: forearm pronation and the two
wrist angles turn the hand about the wrist centre without moving it. Clamping each of them into
its limit on its own (``fallback.clamp_into_limits``) keeps the angles the target asked for as far
as each limit lets it, but that is not the nearest orientation the limits allow: a review found a
hand turned 158° from its target where the same shoulder and elbow hold it 13° off (this search)
and random sampling found 17°.

``turned_nearest`` searches those three joints instead. The hand frame is
``A · Rz(ρ) · Ry(wf) · Rx(wa) · C`` (``ArmPosture.R_shoulder_hand``), with ``A`` the humerus and
elbow, ``C`` the hand's column order; the rotation angle to a target ``H`` falls as
``tr(C Hᵀ A · Rz Ry Rx)`` rises, so a grid over the pronation range and the wrist ellipse is
scored in one array product, and its best point is polished by scipy's SLSQP inside the same
bounds. The answer is never turned further than the posture it started from.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from armik.kinematics.frames import FloatArray, rot_x, rot_y, rot_z
from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import HAND_FROM_CHAIN, ArmPosture

__all__ = ["turned_nearest"]

#: Inside each limit by this much (as ``fallback.CLAMP_MARGIN_RAD``), so a round trip stays in.
MARGIN_RAD = 1e-9
#: The grid: pronation values across the range, and rings x spokes of the wrist ellipse.
PRONATION_STEPS = 37
WRIST_RINGS = 6
WRIST_SPOKES = 24


def turned_nearest(posture: ArmPosture, R_target: FloatArray, limits: JointLimits) -> ArmPosture:
    """``posture`` with forearm and wrist turned to hold the hand nearest ``R_target`` in limits.

    The shoulder and elbow stay, so the wrist centre stays where it is. Returns ``posture``
    itself when no in-limit turn holds the hand nearer (or its own distal angles are outside
    their limits: only the clamp that made it decides those).
    """
    if not limits.check(posture).ok:
        return posture
    M = HAND_FROM_CHAIN @ np.asarray(R_target, dtype=float).T @ posture.R_shoulder_humerus
    M = M @ rot_x(posture.elbow_flexion_rad)
    pronation = limits.forearm_pronation
    low, high = pronation.low_rad + MARGIN_RAD, pronation.high_rad - MARGIN_RAD
    if high < low:  # a forearm that (almost) cannot turn: held at the middle of its range
        low = high = 0.5 * (pronation.low_rad + pronation.high_rad)
    wrist = _WristDisk(limits)
    rho = np.linspace(low, high, PRONATION_STEPS)
    u, v = wrist.grid()
    flexion, abduction = wrist.joint_angles(u, v)
    scores = np.einsum("pij,kji->pk", M @ _rz(rho), _ry(flexion) @ _rx(abduction))
    p, k = np.unravel_index(int(np.argmax(scores)), scores.shape)
    start = np.array([rho[p], u[k], v[k]])

    def score(x: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        f, a = wrist.joint_angle(x)
        value, d_rho, d_f, d_a = _trace_and_slopes(M, float(x[0]), f, a)
        (fu, fv), (au, av) = wrist.slopes
        return -value, -np.array([d_rho, d_f * fu + d_a * au, d_f * fv + d_a * av])

    polished = minimize(
        score,
        start,
        jac=True,
        method="SLSQP",
        bounds=[(low, high), (-1.0, 1.0), (-1.0, 1.0)],
        constraints=[
            {
                "type": "ineq",
                "fun": lambda x: wrist.inside - x[1] ** 2 - x[2] ** 2,
                "jac": lambda x: np.array([0.0, -2.0 * x[1], -2.0 * x[2]]),
            }
        ],
        options={"ftol": 1e-12, "maxiter": 100},
    )
    best = posture
    best_trace = _trace_and_slopes(
        M, posture.forearm_pronation_rad, posture.wrist_flexion_rad, posture.wrist_abduction_rad
    )[0]
    for x in (polished.x, start):
        if not np.all(np.isfinite(x)):
            continue
        f, a = wrist.joint_angle(x)
        trace = _trace_and_slopes(M, float(x[0]), f, a)[0]
        if trace <= best_trace + 1e-12:
            continue
        turned = ArmPosture(
            posture.R_shoulder_humerus, posture.elbow_flexion_rad, float(x[0]), f, a
        )
        if limits.check(turned).ok:
            best, best_trace = turned, trace
    return best


def _trace_and_slopes(
    M: FloatArray, rho: float, flexion: float, abduction: float
) -> tuple[float, float, float, float]:
    """``tr(M · Rz(ρ) · Ry(wf) · Rx(wa))`` (the search's score) and its slopes along ρ, wf, wa."""
    z, y, x = rot_z(rho), rot_y(flexion), rot_x(abduction)
    cp, sp = math.cos(rho), math.sin(rho)
    cf, sf = math.cos(flexion), math.sin(flexion)
    ca, sa = math.cos(abduction), math.sin(abduction)
    dz = np.array([[-sp, -cp, 0.0], [cp, -sp, 0.0], [0.0, 0.0, 0.0]])
    dy = np.array([[-sf, 0.0, cf], [0.0, 0.0, 0.0], [-cf, 0.0, -sf]])
    dx = np.array([[0.0, 0.0, 0.0], [0.0, -sa, -ca], [0.0, ca, -sa]])
    Mz = M @ z
    yx = y @ x
    return (
        float(np.trace(Mz @ yx)),
        float(np.trace(M @ dz @ yx)),
        float(np.trace(Mz @ dy @ x)),
        float(np.trace(Mz @ y @ dx)),
    )


class _WristDisk:
    """The wrist ellipse as a unit disk: (u, v) → wrist flexion and abduction, radians."""

    def __init__(self, limits: JointLimits) -> None:
        e = limits.wrist
        self._e = e
        self._c, self._s = math.cos(e.alpha_rad), math.sin(e.alpha_rad)
        self.inside = (1.0 - 1e-9) ** 2  # u² + v² at most this: the clamp's shrink
        # d(flexion, abduction)/d(u, v): flexion = −extension, abduction = −adduction
        self.slopes = (
            (-e.a_rad * self._s, -e.b_rad * self._c),
            (-e.a_rad * self._c, e.b_rad * self._s),
        )

    def grid(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Points spread over the disk: its centre and rings of spokes out to its edge."""
        radius = math.sqrt(self.inside) * np.linspace(1.0 / WRIST_RINGS, 1.0, WRIST_RINGS)
        angle = np.linspace(0.0, 2.0 * math.pi, WRIST_SPOKES, endpoint=False)
        r, t = (a.ravel() for a in np.meshgrid(radius, angle))
        return np.append(r * np.cos(t), 0.0), np.append(r * np.sin(t), 0.0)

    def joint_angles(
        self, u: NDArray[np.float64], v: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(wrist_flexion, wrist_abduction) of disk points: the ellipse's axes turned by α."""
        e = self._e
        p, q = e.a_rad * u, e.b_rad * v
        adduction = e.adduction_centre_rad + p * self._c - q * self._s
        extension = e.extension_centre_rad + p * self._s + q * self._c
        return -extension, -adduction  # flexion = −extension, abduction = −adduction

    def joint_angle(self, x: NDArray[np.float64]) -> tuple[float, float]:
        """``joint_angles`` of the search's point ``x = (ρ, u, v)``, as floats."""
        flexion, abduction = self.joint_angles(x[1:2], x[2:3])
        return float(flexion[0]), float(abduction[0])


def _rz(angles: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((len(angles), 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1], out[:, 2, 2] = c, -s, s, c, 1.0
    return out


def _ry(angles: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((len(angles), 3, 3))
    out[:, 0, 0], out[:, 0, 2], out[:, 2, 0], out[:, 2, 2], out[:, 1, 1] = c, s, -s, c, 1.0
    return out


def _rx(angles: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((len(angles), 3, 3))
    out[:, 1, 1], out[:, 1, 2], out[:, 2, 1], out[:, 2, 2], out[:, 0, 0] = c, -s, s, c, 1.0
    return out
