"""The in-limit turn of forearm and wrist that holds the hand nearest a wanted orientation.

Where no in-limit posture holds the hand pose (``fallback.closest_in_limits``), the posture that
holds the wrist nearest the target still leaves three joints free: forearm pronation and the two
wrist angles turn the hand about the wrist centre without moving it. Clamping each of them into
its limit on its own (``fallback.clamp_into_limits``) keeps the angles the target asked for as far
as each limit lets it, but that is not the nearest orientation the limits allow: a review found a
hand turned 158° from its target where the same shoulder and elbow could hold it 17° off.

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

from armik.kinematics.frames import FloatArray, rot_x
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
    M = HAND_FROM_CHAIN @ np.asarray(R_target, dtype=float).T @ posture.R_shoulder_humerus
    M = M @ rot_x(posture.elbow_flexion_rad)
    pronation = limits.forearm_pronation
    low, high = pronation.low_rad + MARGIN_RAD, pronation.high_rad - MARGIN_RAD
    wrist = _WristDisk(limits)
    rho = np.linspace(low, high, PRONATION_STEPS)
    u, v = wrist.grid()
    flexion, abduction = wrist.joint_angles(u, v)
    scores = np.einsum("pij,kji->pk", M @ _rz(rho), _ry(flexion) @ _rx(abduction))
    p, k = np.unravel_index(int(np.argmax(scores)), scores.shape)
    start = np.array([rho[p], u[k], v[k]])

    def score(x: NDArray[np.float64]) -> float:
        f, a = wrist.joint_angles(x[1:2], x[2:3])
        return -float(np.trace(M @ _rz(x[0:1])[0] @ (_ry(f) @ _rx(a))[0]))

    polished = minimize(
        score,
        start,
        method="SLSQP",
        bounds=[(low, high), (-1.0, 1.0), (-1.0, 1.0)],
        constraints=[{"type": "ineq", "fun": lambda x: wrist.inside - x[1] ** 2 - x[2] ** 2}],
        options={"ftol": 1e-12, "maxiter": 100},
    )
    best = posture
    best_trace = float(np.trace(M @ _rz(np.array([posture.forearm_pronation_rad]))[0]
                                @ (_ry(np.array([posture.wrist_flexion_rad]))
                                   @ _rx(np.array([posture.wrist_abduction_rad])))[0]))  # fmt: skip
    if not limits.check(posture).ok:
        return posture
    for x in (polished.x, start):
        f, a = wrist.joint_angles(x[1:2], x[2:3])
        turned = ArmPosture(
            posture.R_shoulder_humerus, posture.elbow_flexion_rad, float(x[0]), float(f[0]),
            float(a[0]),
        )  # fmt: skip
        trace = -score(x)
        if trace > best_trace + 1e-12 and limits.check(turned).ok:
            best, best_trace = turned, trace
    return best


class _WristDisk:
    """The wrist ellipse as a unit disk: (u, v) → wrist flexion and abduction, radians."""

    def __init__(self, limits: JointLimits) -> None:
        e = limits.wrist
        self._e = e
        self._c, self._s = math.cos(e.alpha_rad), math.sin(e.alpha_rad)
        self.inside = (1.0 - 1e-9) ** 2  # u² + v² at most this: the clamp's shrink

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
