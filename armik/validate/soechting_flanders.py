"""Soechting & Flanders (1989) "dark" regressions: arm angles from the target location.

Soechting and Flanders measured where people put the arm when pointing, in the dark, to
remembered targets, and fitted the arm's orientation angles as linear functions of the target's
shoulder-centred spherical coordinates (degrees, centimetres):

    θ = −4.0 + 1.10 R + 0.90 ψ          η = 13.2 + 0.86 χ + 0.11 ψ
    β = 39.4 + 0.54 R − 1.06 ψ          α = −10.0 + 1.08 χ − 0.35 ψ

with R the distance from the shoulder to the fingertip (cm), ψ the target's elevation (up > 0)
and χ its azimuth, both seen from the shoulder; θ, η the upper arm's elevation from the downward
vertical and its yaw from anterior; β, α the forearm's elevation from the upward vertical and its
yaw. These are a baseline never fitted to armik's data.

Conventions here (body frame of docs/algorithm.md: X lateral, Y anterior, Z up, right arm):

* **Azimuth and yaw are positive towards lateral (+X, to the right of a right arm).** The issue
  text does not say which way SF count them. With this sign the intercepts say that, pointing
  straight ahead, the upper arm yaws 13° out and the forearm 10° back in — the elbow sits lateral
  of the shoulder–finger line, as people hold it. The opposite sign would put the elbow medial,
  under the chest, for every forward reach; on the shipped data its elbows are 40–55° of swivel
  too far in on every task. So the lateral sign is taken.
* The target is the measured **index fingertip** landmark (FTP) of the key frame: the data have
  one, and SF's targets were touched with the fingertip. In ``drink_grasp`` the fingers curl
  round the cup, so R is then shorter than a pointing finger's would be.
* The SF elbow direction is ``e_h = (sin θ sin η, sin θ cos η, −cos θ)``. It is not used as is:
  it is **projected onto the row's own swivel circle** (``project_onto_circle``: the circle point
  nearest ``S + L1·e_h``), so the SF baseline holds the measured wrist and is scored like every
  other predictor. The forearm angles β, α are computed (and tested) but not needed for that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armik.errors import InputError
from armik.kinematics.swivel import SwivelCircle


@dataclass(frozen=True, slots=True)
class TargetCoordinates:
    """A target seen from the shoulder, in the units of the regressions.

    Attributes:
        distance_cm: R, shoulder to target.
        elevation_deg: ψ, above the horizontal through the shoulder (> 0 up).
        azimuth_deg: χ, from anterior in the horizontal plane (> 0 lateral).
    """

    distance_cm: float
    elevation_deg: float
    azimuth_deg: float


@dataclass(frozen=True, slots=True)
class ArmAngles:
    """The SF arm orientation angles.

    Attributes:
        upper_arm_elevation_deg: θ, from the downward vertical (0 = hanging).
        upper_arm_yaw_deg: η, from anterior (> 0 lateral).
        forearm_elevation_deg: β, from the upward vertical (0 = pointing up).
        forearm_yaw_deg: α, from anterior (> 0 lateral).
    """

    upper_arm_elevation_deg: float
    upper_arm_yaw_deg: float
    forearm_elevation_deg: float
    forearm_yaw_deg: float


def target_coordinates(target_m: NDArray[np.float64]) -> TargetCoordinates:
    """R, ψ, χ of a target point relative to the shoulder (the origin), body frame, metres.

    Raises:
        InputError: The target is at the shoulder.
    """
    x, y, z = (float(c) for c in target_m)
    distance = math.sqrt(x * x + y * y + z * z)
    if distance < 1e-9:
        raise InputError("a Soechting-Flanders target at the shoulder has no direction")
    return TargetCoordinates(
        distance_cm=distance * 100.0,
        elevation_deg=math.degrees(math.asin(max(-1.0, min(1.0, z / distance)))),
        azimuth_deg=math.degrees(math.atan2(x, y)),
    )


def dark_regressions(target: TargetCoordinates) -> ArmAngles:
    """The SF (1989) "dark" regressions (module docstring)."""
    r, psi, chi = target.distance_cm, target.elevation_deg, target.azimuth_deg
    return ArmAngles(
        upper_arm_elevation_deg=-4.0 + 1.10 * r + 0.90 * psi,
        upper_arm_yaw_deg=13.2 + 0.86 * chi + 0.11 * psi,
        forearm_elevation_deg=39.4 + 0.54 * r - 1.06 * psi,
        forearm_yaw_deg=-10.0 + 1.08 * chi - 0.35 * psi,
    )


def upper_arm_direction(angles: ArmAngles) -> NDArray[np.float64]:
    """Unit shoulder→elbow direction from θ and η, body frame, shape (3,)."""
    theta = math.radians(angles.upper_arm_elevation_deg)
    eta = math.radians(angles.upper_arm_yaw_deg)
    return np.array(
        [math.sin(theta) * math.sin(eta), math.sin(theta) * math.cos(eta), -math.cos(theta)]
    )


def forearm_direction(angles: ArmAngles) -> NDArray[np.float64]:
    """Unit elbow→wrist direction from β and α, body frame, shape (3,)."""
    beta = math.radians(angles.forearm_elevation_deg)
    alpha = math.radians(angles.forearm_yaw_deg)
    return np.array(
        [math.sin(beta) * math.sin(alpha), math.sin(beta) * math.cos(alpha), math.cos(beta)]
    )


def project_onto_circle(circle: SwivelCircle, direction: NDArray[np.float64]) -> float:
    """The swivel ψ (derivations.md §6 sense) of the circle point nearest ``S + L1·direction``.

    Every circle point is ``L1`` from the shoulder, so the nearest one is the one whose direction
    from the shoulder has the largest dot product with ``direction``: ψ = atan2(d·v, d·u).
    """
    return math.atan2(float(direction @ circle.v), float(direction @ circle.u))


def sf_elbow(circle: SwivelCircle, fingertip_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """The SF upper-arm direction for a fingertip target, projected onto ``circle``, shape (3,).

    Raises:
        InputError: The fingertip is at the shoulder.
    """
    angles = dark_regressions(target_coordinates(fingertip_m))
    return np.asarray(circle.elbow(project_onto_circle(circle, upper_arm_direction(angles))))
