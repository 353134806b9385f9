"""Joint limits of the human arm (Wang 1999, Appendix A; docs/joint_limits.md), radians.

Each limit answers "inside?" and gives a signed violation (negative inside, positive outside,
radians), so step 5 of the solver can compare postures and reports can say "by how much":

* shoulder excursion cone: elevation θ ≤ θ_max(φ), θ_max periodic piecewise linear in the plane of
  elevation φ, united with an overhead cap (the arm within a few degrees of straight up is
  inside whatever the plane: φ is undefined there) — ``shoulder_limits.ShoulderCone``;
* humeral axial rotation: −ER(θ) ≤ τ ≤ IR(θ), piecewise linear in elevation, with τ measured in a
  chart that follows the arm overhead (the swing–twist τ of derivations.md §1 is singular straight
  up, where its zero turns with 2φ) — ``shoulder_limits.AxialRotationRange``;
* elbow flexion, forearm pronation: ranges;
* the wrist ellipse of Wang (1998) with the corrected variable assignment of derivations.md §5:
  first coordinate t_a (adduction, > 0 ulnar), second t_f (extension); its violation is the signed
  distance to the boundary along the ray from the ellipse centre.

The numbers and their sources are in ``config/body.toml`` and ``docs/joint_limits.md``. The tables
are plain data classes built from config (``armik.config``); each formula is written once, in
``_fast.limits``, which these classes and the compiled loop both call. A new limit shape is its
data class here and its formula there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from armik.errors import ConfigError
from armik.kinematics._fast.limits import (
    limit_tables,
    range_violation,
    violations_from_tables,
    wrist_axes,
    wrist_violation,
)
from armik.kinematics.posture import AnatomicalAngles, ArmPosture, anatomical_from_posture
from armik.kinematics.shoulder_limits import AxialRotationRange as AxialRotationRange
from armik.kinematics.shoulder_limits import ShoulderCone as ShoulderCone

LIMIT_NAMES: tuple[str, ...] = (
    "shoulder_cone",
    "shoulder_axial_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_ellipse",
)


@dataclass(frozen=True, slots=True)
class RangeLimit:
    """A one-dimensional range ``low ≤ x ≤ high``, radians.

    Attributes:
        low_rad: Lower bound, finite.
        high_rad: Upper bound, finite, ≥ ``low_rad``.
    """

    low_rad: float
    high_rad: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low_rad) and math.isfinite(self.high_rad)):
            raise ConfigError("range limit bounds must be finite")
        if self.low_rad > self.high_rad:
            raise ConfigError(f"range limit min {self.low_rad} > max {self.high_rad}")

    def violation(self, value_rad: float) -> float:
        """``max(low − x, x − high)``, radians (negative inside)."""
        return range_violation(self.low_rad, self.high_rad, value_rad)

    def clamp(self, value_rad: float) -> float:
        """``value_rad`` clamped into the range."""
        return min(self.high_rad, max(self.low_rad, value_rad))


@dataclass(frozen=True, slots=True)
class WristEllipse:
    """The wrist sinus of Wang (1998): an ellipse in (t_a, t_f), derivations.md §5, radians.

    Attributes:
        a_rad: Semi-axis along the direction α.
        b_rad: The other semi-axis.
        alpha_rad: Direction of the ``a`` axis in the (t_a, t_f) plane.
        adduction_centre_rad: Centre in t_a (the printed x0).
        extension_centre_rad: Centre in t_f (the printed y0).
    """

    a_rad: float
    b_rad: float
    alpha_rad: float
    adduction_centre_rad: float
    extension_centre_rad: float

    def __post_init__(self) -> None:
        values = (self.a_rad, self.b_rad, self.alpha_rad)
        if not all(math.isfinite(v) for v in values) or self.a_rad <= 0 or self.b_rad <= 0:
            raise ConfigError("wrist ellipse: semi-axes must be positive and finite")

    def _axes(self, adduction_rad: float, extension_rad: float) -> tuple[float, float]:
        return wrist_axes(
            math.cos(self.alpha_rad),
            math.sin(self.alpha_rad),
            self.adduction_centre_rad,
            self.extension_centre_rad,
            adduction_rad,
            extension_rad,
        )

    def value(self, adduction_rad: float, extension_rad: float) -> float:
        """The ellipse function E = (p/a)² + (q/b)²: ≤ 1 inside."""
        p, q = self._axes(adduction_rad, extension_rad)
        return (p / self.a_rad) ** 2 + (q / self.b_rad) ** 2

    def violation(self, adduction_rad: float, extension_rad: float) -> float:
        """Signed distance to the boundary along the ray from the centre, radians."""
        return wrist_violation(
            math.cos(self.alpha_rad),
            math.sin(self.alpha_rad),
            self.adduction_centre_rad,
            self.extension_centre_rad,
            1.0 / self.a_rad,
            1.0 / self.b_rad,
            adduction_rad,
            extension_rad,
        )

    def extension_range(self, adduction_rad: float) -> tuple[float, float] | None:
        """(min, max) t_f inside the ellipse at a given t_a, or None if t_a is outside."""
        c, s = math.cos(self.alpha_rad), math.sin(self.alpha_rad)
        dx = adduction_rad - self.adduction_centre_rad
        ia, ib = 1.0 / self.a_rad**2, 1.0 / self.b_rad**2
        # E(dy) = A dy² + B dy + C = 1 with p = dx c + dy s, q = −dx s + dy c.
        A = s * s * ia + c * c * ib
        B = 2.0 * dx * c * s * ia - 2.0 * dx * s * c * ib
        C = dx * dx * c * c * ia + dx * dx * s * s * ib - 1.0
        disc = B * B - 4.0 * A * C
        if disc < 0.0:
            return None
        root = math.sqrt(disc)
        y0 = self.extension_centre_rad
        return y0 + (-B - root) / (2.0 * A), y0 + (-B + root) / (2.0 * A)


class LimitCheck(NamedTuple):
    """One limit's verdict on a posture (a named tuple: built on every solve, so cheaply)."""

    name: str
    violation_rad: float

    @property
    def inside(self) -> bool:
        """True if the posture is inside this limit."""
        return self.violation_rad <= 0.0


@dataclass(frozen=True, slots=True)
class LimitReport:
    """Every limit's verdict on one posture, in ``LIMIT_NAMES`` order.

    Attributes:
        checks: One verdict (name, signed violation in radians) per limit.
    """

    checks: tuple[LimitCheck, ...]

    @property
    def ok(self) -> bool:
        """True if no limit is violated."""
        return all(check.violation_rad <= 0.0 for check in self.checks)  # NaN is not ok

    @property
    def violated(self) -> tuple[LimitCheck, ...]:
        """The violated limits."""
        return tuple(check for check in self.checks if not check.inside)

    @property
    def total_violation_rad(self) -> float:
        """Sum of the positive violations (derivations.md §3 step-5 measure), radians."""
        return sum(max(0.0, check.violation_rad) for check in self.checks)

    def __getitem__(self, name: str) -> LimitCheck:
        for check in self.checks:
            if check.name == name:
                return check
        raise KeyError(name)

    def describe(self) -> str:
        """A one-line summary, e.g. "ok" or "wrist_ellipse +3.1°, shoulder_cone +0.4°"."""
        if self.ok:
            return "ok"
        return ", ".join(
            f"{check.name} +{math.degrees(check.violation_rad):.1f}°" for check in self.violated
        )


@dataclass(frozen=True, slots=True, eq=False)
class JointLimits:
    """All limits of the arm model; build it with ``armik.config.load_body()``.

    Compared and hashed by identity (``eq=False``): the solver caches its compiled limit test per
    limits object, and hashing every table on each solve would cost more than the test.

    Attributes:
        shoulder_cone: Excursion cone of the upper arm, θ ≤ θ_max(φ), with the overhead cap.
        axial_rotation: Humeral axial rotation range −ER(θ) ≤ τ_b ≤ IR(θ).
        elbow_flexion: Elbow flexion range (0 = straight).
        forearm_pronation: Forearm pronation range ρ (> 0 pronation, 0 = mid-prone).
        wrist: The wrist ellipse in (t_a, t_f).
    """

    shoulder_cone: ShoulderCone
    axial_rotation: AxialRotationRange
    elbow_flexion: RangeLimit
    forearm_pronation: RangeLimit
    wrist: WristEllipse

    def violations(self, angles: AnatomicalAngles) -> tuple[float, float, float, float, float]:
        """Signed violations in ``LIMIT_NAMES`` order, radians (negative inside)."""
        return self.violations_of(
            angles.plane_of_elevation_rad,
            angles.elevation_rad,
            angles.axial_rotation_rad,
            angles.elbow_flexion_rad,
            angles.pronation_rad,
            angles.wrist_extension_rad,
            angles.wrist_adduction_rad,
        )

    def violations_of(
        self,
        plane_of_elevation_rad: float,
        elevation_rad: float,
        axial_rotation_rad: float,
        elbow_flexion_rad: float,
        pronation_rad: float,
        wrist_extension_rad: float,
        wrist_adduction_rad: float,
    ) -> tuple[float, float, float, float, float]:
        """``violations`` from the seven anatomical angles as plain floats."""
        return violations_from_tables(
            limit_tables(self),
            plane_of_elevation_rad,
            elevation_rad,
            axial_rotation_rad,
            elbow_flexion_rad,
            pronation_rad,
            wrist_extension_rad,
            wrist_adduction_rad,
        )

    def check(self, posture: ArmPosture | AnatomicalAngles) -> LimitReport:
        """Which limits a posture violates, and by how much."""
        angles = (
            posture if isinstance(posture, AnatomicalAngles) else anatomical_from_posture(posture)
        )
        return LimitReport(
            tuple(
                LimitCheck(name, value)
                for name, value in zip(LIMIT_NAMES, self.violations(angles), strict=True)
            )
        )

    def is_inside(self, posture: ArmPosture | AnatomicalAngles) -> bool:
        """True if the posture violates no limit."""
        return self.check(posture).ok
