"""The shoulder's limits: the excursion cone with its overhead cap, and humeral axial rotation.

Both are tables in the anatomical angles of derivations.md §1 (plane of elevation φ, elevation θ,
axial rotation τ), with signed violations in radians (negative inside). These classes hold the
tables and check them; the formulas are written once, in ``_fast.limits``, which the compiled loop
calls on the same numbers. ``limits.JointLimits`` holds both with the arm's other limits.
Straight up is where both need care: φ is undefined there, and the swing–twist τ's zero turns
with 2φ; the cone's cap and the axial range's overhead chart are how they stay defined
(docs/joint_limits.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from armik.errors import ConfigError
from armik.kinematics._fast.limits import (
    axial_bounds,
    axial_chart_offset,
    axial_violation,
    cone_max_elevation,
    cone_violation,
    wrap,
)

_TWO_PI = 2.0 * math.pi


def _check_table(what: str, xs: tuple[float, ...], *columns: tuple[float, ...]) -> None:
    if len(xs) < 2:
        raise ConfigError(f"{what}: needs at least two table points")
    if any(not math.isfinite(x) for col in (xs, *columns) for x in col):
        raise ConfigError(f"{what}: table values must be finite numbers")
    if any(b <= a for a, b in zip(xs, xs[1:], strict=False)):
        raise ConfigError(f"{what}: breakpoints must be strictly increasing")
    for col in columns:
        if len(col) != len(xs):
            raise ConfigError(f"{what}: every column needs {len(xs)} values, got {len(col)}")


@dataclass(frozen=True, slots=True)
class ShoulderCone:
    """Excursion cone θ ≤ θ_max(φ), periodic piecewise linear in φ, or the overhead cap.

    A table in φ cannot describe the arm near straight up, where every plane of elevation meets
    (and the arm goes past vertical in flexion and abduction): the cap makes every direction
    within ``overhead_cap_rad`` of straight up inside, whatever φ reads.

    Attributes:
        plane_rad: Breakpoints φ, strictly increasing, spanning less than one turn.
        max_elevation_rad: θ_max at each breakpoint.
        overhead_cap_rad: Radius of the overhead cap around straight up (0 = no cap).
    """

    plane_rad: tuple[float, ...]
    max_elevation_rad: tuple[float, ...]
    overhead_cap_rad: float = 0.0

    def __post_init__(self) -> None:
        _check_table("shoulder cone", self.plane_rad, self.max_elevation_rad)
        if self.plane_rad[-1] - self.plane_rad[0] >= _TWO_PI:
            raise ConfigError("shoulder cone: breakpoints must span less than 360°")
        if not (math.isfinite(self.overhead_cap_rad) and 0.0 <= self.overhead_cap_rad < math.pi):
            raise ConfigError("shoulder cone: the overhead cap must be in [0°, 180°)")

    @property
    def cap_start_rad(self) -> float:
        """Lowest elevation of the overhead cap, π − cap (+inf without a cap), radians."""
        return math.pi - self.overhead_cap_rad if self.overhead_cap_rad > 0.0 else math.inf

    def max_elevation(self, plane_of_elevation_rad: float) -> float:
        """θ_max(φ) of the table (the cap aside), radians; the table wraps around the full turn."""
        return cone_max_elevation(self.plane_rad, self.max_elevation_rad, plane_of_elevation_rad)

    def violation(self, plane_of_elevation_rad: float, elevation_rad: float) -> float:
        """``min(θ − θ_max(φ), (π − cap) − θ)``, radians (negative inside).

        Outside, the distance along the meridian to the nearer of the table and the cap.
        """
        return cone_violation(
            self.plane_rad,
            self.max_elevation_rad,
            self.cap_start_rad,
            plane_of_elevation_rad,
            elevation_rad,
        )

    def clamp_elevation(
        self, plane_of_elevation_rad: float, elevation_rad: float, margin_rad: float = 0.0
    ) -> float:
        """The elevation moved along its meridian to ``margin_rad`` inside the cone, if closer."""
        if self.violation(plane_of_elevation_rad, elevation_rad) <= -margin_rad:
            return elevation_rad
        top = self.max_elevation(plane_of_elevation_rad)
        cap = self.cap_start_rad
        if cap - elevation_rad < elevation_rad - top:
            return cap + margin_rad
        return top - margin_rad


@dataclass(frozen=True, slots=True)
class AxialRotationRange:
    """Humeral axial rotation −ER(θ) ≤ τ_b ≤ IR(θ), piecewise linear in elevation θ.

    τ_b is the twist in a chart that follows the arm: ``τ_b = wrap(τ − 2 s(θ) wrap(φ − φ_top))``
    with τ the swing–twist from the hanging arm (derivations.md §1) and s(θ) rising linearly from 0
    at ``overhead_from_rad`` to 1 at ``overhead_to_rad``. Below ``overhead_from_rad`` τ_b = τ, the
    chart of the clinical tables (0° and 90° of abduction). From ``overhead_to_rad`` up, τ_b is
    the swing–twist from the arm raised straight up in the plane φ_top: near straight up, a
    fixed humerus reads τ − 2φ = constant whatever φ, so τ_b is defined there, where τ is not.
    The range is compared on the circle: ``|wrap(τ_b − centre)| − half-width``.

    Attributes:
        elevation_rad: Breakpoints θ, strictly increasing.
        internal_rad: IR(θ), the largest internal rotation.
        external_rad: ER(θ), the largest external rotation (a positive number).
        overhead_plane_rad: φ_top, the plane whose straight-up arm is the overhead chart's zero.
        overhead_from_rad: Elevation where the chart starts turning (+inf: never, plain τ).
        overhead_to_rad: Elevation where the chart is the overhead chart.
    """

    elevation_rad: tuple[float, ...]
    internal_rad: tuple[float, ...]
    external_rad: tuple[float, ...]
    overhead_plane_rad: float = math.pi / 4
    overhead_from_rad: float = math.inf
    overhead_to_rad: float = math.inf

    def __post_init__(self) -> None:
        _check_table("axial rotation", self.elevation_rad, self.internal_rad, self.external_rad)
        for ir, er in zip(self.internal_rad, self.external_rad, strict=True):
            if not 0.0 < ir + er < _TWO_PI:
                raise ConfigError("axial rotation: internal + external must be in (0°, 360°)")
        start, end = self.overhead_from_rad, self.overhead_to_rad
        if not math.isfinite(self.overhead_plane_rad) or math.isnan(start) or math.isnan(end):
            raise ConfigError("axial rotation: the overhead chart's numbers must be numbers")
        if math.isfinite(start) and not (math.isfinite(end) and start < end):
            raise ConfigError("axial rotation: overhead blend must rise over a finite range")

    def chart_offset(self, plane_of_elevation_rad: float, elevation_rad: float) -> float:
        """``2 s(θ) wrap(φ − φ_top)``: τ − τ_b, radians."""
        return axial_chart_offset(
            self.overhead_plane_rad,
            self.overhead_from_rad,
            self.overhead_to_rad,
            plane_of_elevation_rad,
            elevation_rad,
        )

    def bounds(self, plane_of_elevation_rad: float, elevation_rad: float) -> tuple[float, float]:
        """(−ER(θ), IR(θ)) carried into the chart of τ, radians (low < high; may pass ±π)."""
        return axial_bounds(
            self.elevation_rad,
            self.internal_rad,
            self.external_rad,
            self.overhead_plane_rad,
            self.overhead_from_rad,
            self.overhead_to_rad,
            plane_of_elevation_rad,
            elevation_rad,
        )

    def violation(
        self, plane_of_elevation_rad: float, elevation_rad: float, axial_rotation_rad: float
    ) -> float:
        """Signed distance on the circle from τ to the range, radians (negative inside).

        Equal to ``max(τ − high, low − τ)`` whenever τ is within 180° of the range's centre.
        """
        low, high = self.bounds(plane_of_elevation_rad, elevation_rad)
        return axial_violation(low, high, axial_rotation_rad)

    def clamp(
        self,
        plane_of_elevation_rad: float,
        elevation_rad: float,
        axial_rotation_rad: float,
        margin_rad: float = 0.0,
    ) -> float:
        """τ moved along the circle to ``margin_rad`` inside the range, if closer, radians."""
        low, high = self.bounds(plane_of_elevation_rad, elevation_rad)
        centre, half = 0.5 * (low + high), 0.5 * (high - low)
        offset = wrap(axial_rotation_rad - centre)
        if abs(offset) <= half - margin_rad:
            return axial_rotation_rad
        return centre + math.copysign(half - margin_rad, offset)
