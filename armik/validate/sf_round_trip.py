"""Soechting & Flanders' (1989) pointing postures, given back as hand poses: whose swivel is SF's?

People the methods were never fitted on: SF's regressions give a whole arm for a fingertip
target. Each is built as a hand pose (the hand along the SF forearm, the thumb as far up as it
turns, the wrist at the SF forearm's end) for 60 targets in front of the shoulder (reach 0.45,
0.55, 0.65 m; elevation −40° to +40°; azimuth −20° to +40°), solved from rest. The answer's
swivel is compared with SF's (mean absolute error) and regressed on the target's elevation
(SF's own swivel rises with it). Wang's paper gives no swivel for pointing; the issue's bar for
``human`` is ≤ 15° and 0.1–1.0 degree of swivel per degree of elevation. A constant swivel is
scored too: the error alone barely tells a method from a guess here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armik.kinematics.body import ArmBody
from armik.kinematics.limits import JointLimits
from armik.kinematics.solver import Method, solve
from armik.kinematics.swivel_prior import SwivelPrior, swivel_out_of
from armik.kinematics.target import HandTarget
from armik.validate.soechting_flanders import (
    dark_regressions,
    forearm_direction,
    target_coordinates,
    upper_arm_direction,
)

REACHES_M = (0.45, 0.55, 0.65)
ELEVATIONS_DEG = (-40.0, -20.0, 0.0, 20.0, 40.0)
AZIMUTHS_DEG = (-20.0, 0.0, 20.0, 40.0)


@dataclass(frozen=True, slots=True)
class SfPose:
    """One SF pointing posture as a hand pose.

    Attributes:
        target: The wrist centre and hand frame (body frame, right arm).
        swivel_out_rad: SF's elbow swivel about the shoulder–wrist axis (0 = lowest, > 0 out/up).
        elevation_rad: The wrist's elevation seen from the shoulder.
    """

    target: HandTarget
    swivel_out_rad: float
    elevation_rad: float


def sf_pointing_poses(body: ArmBody) -> tuple[SfPose, ...]:
    """The 60 SF postures (module docstring), with ``body``'s segment lengths."""
    poses = []
    for reach in REACHES_M:
        for elevation in np.radians(ELEVATIONS_DEG):
            for azimuth in np.radians(AZIMUTHS_DEG):
                c = math.cos(elevation)
                fingertip = reach * np.array(
                    [c * math.sin(azimuth), c * math.cos(azimuth), math.sin(elevation)]
                )
                angles = dark_regressions(target_coordinates(fingertip))
                elbow = body.upper_arm_m * upper_arm_direction(angles)
                u = forearm_direction(angles)
                wrist = elbow + body.forearm_m * u
                v = np.array([0.0, 0.0, 1.0]) - u[2] * u  # the thumb as far up as it goes
                v /= np.linalg.norm(v)
                swivel = swivel_out_of(elbow, wrist)
                if swivel is None:
                    continue
                hand = np.column_stack([u, v, np.cross(u, v)])
                height = math.asin(float(wrist[2] / np.linalg.norm(wrist)))
                poses.append(SfPose(HandTarget(wrist, hand), swivel, height))
    return tuple(poses)


@dataclass(frozen=True, slots=True)
class RoundTrip:
    """How one predictor does on the SF postures.

    Attributes:
        name: The method (or ``"constant"``).
        mean_abs_error_rad: Mean |swivel − SF's swivel|.
        slope: Degrees of the predicted swivel per degree of wrist elevation (least squares).
        reached: Postures answered inside the limits within the tolerances (None: no solver).
        total: Postures.
    """

    name: str
    mean_abs_error_rad: float
    slope: float
    reached: int | None
    total: int


def round_trip(
    method: Method,
    poses: tuple[SfPose, ...],
    body: ArmBody,
    limits: JointLimits,
    prior: SwivelPrior | None = None,
) -> RoundTrip:
    """Solve every pose from rest with ``method`` and score its swivels against SF's."""
    swivels, reached = [], 0
    for pose in poses:
        result = solve(pose.target, body=body, limits=limits, method=method, prior=prior)
        reached += int(result.converged)
        got = swivel_out_of(result.points.elbow, result.points.wrist)
        swivels.append(math.nan if got is None else got)
    return _scored(method, poses, np.array(swivels), reached)


def reference_round_trip(poses: tuple[SfPose, ...]) -> RoundTrip:
    """SF's own swivels scored the same way: no error, and the rise to compare with."""
    swivels = np.array([p.swivel_out_rad for p in poses])
    return _scored("sf1989", poses, swivels, None)


def constant_round_trip(poses: tuple[SfPose, ...], swivel_out_rad: float) -> RoundTrip:
    """The same scores for one swivel everywhere (``baselines.best_constant_swivel``)."""
    return _scored("constant", poses, np.full(len(poses), swivel_out_rad), None)


def _scored(
    name: str, poses: tuple[SfPose, ...], swivels: NDArray[np.float64], reached: int | None
) -> RoundTrip:
    sf = np.array([p.swivel_out_rad for p in poses])
    elevation = np.degrees([p.elevation_rad for p in poses])
    errors = np.abs(np.angle(np.exp(1j * (swivels - sf))))
    known = np.isfinite(swivels)  # a straight arm has no swivel
    slope = float(np.polyfit(elevation[known], np.degrees(swivels[known]), 1)[0])
    return RoundTrip(name, float(np.nanmean(errors)), slope, reached, len(poses))


__all__ = [
    "RoundTrip",
    "SfPose",
    "constant_round_trip",
    "reference_round_trip",
    "round_trip",
    "sf_pointing_poses",
]
