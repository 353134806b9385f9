"""A human prior for the arm's one free choice: where, on its swivel circle, a person's elbow goes.

Once the wrist centre and the hand frame are fixed, only the elbow's swivel about the
shoulder–wrist axis is left (``swivel``). Measured people do not spread over the feasible arc:
they hold the elbow a little out from the lowest point, more so for high and far reaches, and
people who rest with the elbow out reach with it out (research note "human_swivel": the start
posture's swivel correlates with the final one, r = 0.5–0.66).

`SwivelPrior` is a ridge regression of the swivel on four numbers a solve always has:

* the direction of the wrist from the shoulder: its elevation (0 = level, > 0 up) and azimuth
  (0 = straight ahead, > 0 lateral), radians; angles, so that each coefficient reads as degrees
  of swivel per degree of target direction,
* the reach, shoulder–wrist distance over the arm's length,
* the swivel of the start posture (its elbow about its own shoulder–wrist axis); a start whose
  swivel is undefined (a straight or vertical arm, e.g. the rest posture) takes the training mean.

Swivels here are ``swivel_out``: zero at the lowest elbow, positive with the elbow out/up, which
is −ψ of the solver's circle (``swivel.SwivelCircle``). The coefficients are fitted by
``armik fit-prior`` on measured people and shipped in ``config/swivel_prior.toml`` with the hash of
the data and the command that made them; `armik.config.load_swivel_prior` reads them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from armik.errors import ConfigError
from armik.kinematics._fast.prior import prior_features_of, prior_swivel_out, prior_weight
from armik.kinematics.frames import FloatArray, wrap_angle

__all__ = [
    "PRIOR_FEATURES",
    "MIN_START_RADIUS_M",
    "SwivelPrior",
    "swivel_out_of",
    "swivel_frame",
    "prior_features",
    "fit_ridge",
]

PRIOR_FEATURES = ("wrist_elevation", "wrist_azimuth", "reach", "start_swivel_out")
"""The model's inputs, in order."""

MIN_START_RADIUS_M = 0.02
"""Below this elbow-circle radius (an almost straight arm) a start's swivel is undefined."""


def swivel_out_of(elbow_m: FloatArray, wrist_m: FloatArray) -> float | None:
    """The elbow's ``swivel_out`` about the shoulder–wrist axis (shoulder at the origin), radians.

    Zero at the lowest elbow, positive out/up; None when undefined: the arm nearly straight
    (circle radius below `MIN_START_RADIUS_M`) or the shoulder–wrist axis vertical.
    """
    frame = swivel_frame(wrist_m)
    if frame is None:
        return None
    n, u, v = frame
    elbow = np.asarray(elbow_m, dtype=float)
    radial = elbow - float(elbow @ n) * n
    if float(np.linalg.norm(radial)) < MIN_START_RADIUS_M:
        return None
    return math.atan2(float(radial @ v), float(radial @ u))


def swivel_frame(
    wrist_m: FloatArray, min_tilt_sin: float = 1e-6, min_distance_m: float = 1e-9
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """The axes ``swivel_out`` is counted in: (n, u, v) for a wrist (shoulder at the origin).

    ``n`` along the shoulder–wrist axis, ``u`` towards the lowest elbow (straight down, made
    normal to ``n``), ``v = u × n``. None when the wrist is within ``min_distance_m`` of the
    shoulder or the axis within ``asin(min_tilt_sin)`` of the vertical (no lowest elbow).
    """
    wrist = np.asarray(wrist_m, dtype=float)
    distance = float(np.linalg.norm(wrist))
    if distance < min_distance_m:
        return None
    n = wrist / distance
    down = np.array([0.0, 0.0, -1.0])
    u = down - float(down @ n) * n
    size = float(np.linalg.norm(u))
    if size < min_tilt_sin:
        return None
    u = u / size
    return n, u, np.cross(u, n)


def prior_features(
    wrist_m: FloatArray | tuple[float, float, float],
    arm_length_m: float,
    start_swivel_out_rad: float,
) -> NDArray[np.float64]:
    """The model's four inputs (`PRIOR_FEATURES`) for one solve."""
    return np.array(_features(wrist_m, arm_length_m, start_swivel_out_rad))


def _features(
    wrist_m: FloatArray | tuple[float, float, float],
    arm_length_m: float,
    start_swivel_out_rad: float,
) -> tuple[float, float, float, float]:
    """`prior_features` as floats (``_fast.prior.prior_features_of``, the one formula)."""
    x, y, z = (float(c) for c in wrist_m)
    return prior_features_of((x, y, z), arm_length_m, start_swivel_out_rad)


@dataclass(frozen=True, slots=True)
class SwivelPrior:
    """A fitted ridge regression from `prior_features` to ``swivel_out``, radians.

    Attributes:
        intercept_rad: Prediction at the training means.
        coefficients: Per feature, radians per standard deviation of that feature.
        means: Training mean of each feature.
        scales: Training standard deviation of each feature (> 0).
        start_swivel_default_rad: Stand-in for an undefined start swivel (training mean).
        ridge_lambda: The penalty it was fitted with (on standardised features).
        provenance: What it was fitted on and how (data hash, people, command), for the record.
    """

    intercept_rad: float
    coefficients: tuple[float, ...]
    means: tuple[float, ...]
    scales: tuple[float, ...]
    start_swivel_default_rad: float
    ridge_lambda: float = 10.0
    provenance: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        n = len(PRIOR_FEATURES)
        if not (len(self.coefficients) == len(self.means) == len(self.scales) == n):
            raise ConfigError(f"a swivel prior needs {n} coefficients, means and scales")
        numbers = (self.intercept_rad, *self.coefficients, *self.means, *self.scales)
        if not all(math.isfinite(x) for x in (*numbers, self.start_swivel_default_rad)):
            raise ConfigError("a swivel prior's numbers must be finite")
        if min(self.scales) <= 0.0:
            raise ConfigError("a swivel prior's feature scales must be positive")
        turns = (self.intercept_rad, *self.coefficients, self.start_swivel_default_rad)
        if max(abs(x) for x in turns) > 2.0 * math.pi:  # a swivel, or its change per deviation
            raise ConfigError("a swivel prior's intercept, coefficients and start swivel must "
                              "each be within ±360°")  # fmt: skip
        if not (math.isfinite(self.ridge_lambda) and self.ridge_lambda >= 0.0):
            raise ConfigError(f"a swivel prior's ridge_lambda {self.ridge_lambda!r} must be ≥ 0")

    @property
    def numbers(self) -> tuple[float, ...]:
        """The prior as ``_fast.prior.PRIOR_NUMBERS`` floats, as the compiled cycle takes it.

        Intercept, coefficients, means, scales.
        """
        return (self.intercept_rad, *self.coefficients, *self.means, *self.scales)

    def predict_out_rad(
        self,
        wrist_m: FloatArray | tuple[float, float, float],
        arm_length_m: float,
        start_swivel_out_rad: float | None,
    ) -> float:
        """The ``swivel_out`` a person would take for this wrist from this start, radians."""
        x, y, z = (float(c) for c in wrist_m)
        start = self.start_input(start_swivel_out_rad)
        return float(prior_swivel_out(self.numbers, (x, y, z), arm_length_m, start))

    def start_of(self, elbow_m: FloatArray, wrist_m: FloatArray) -> float:
        """The model's start input for a start posture's elbow and wrist (shoulder at the origin).

        The start's swivel (`swivel_out_of`), drawn towards the stand-in as its shoulder–wrist
        axis nears the vertical (``prior_weight``: there the swivel's zero spins with millimetres
        of the wrist), and the stand-in itself where the swivel is undefined. No measured start
        is that steep (34° of tilt and more), so on the data it is the swivel itself.
        """
        swivel = swivel_out_of(elbow_m, wrist_m)
        if swivel is None:
            return self.start_swivel_default_rad
        x, y, z = (float(c) for c in wrist_m)
        weight = prior_weight((x, y, z))
        default = self.start_swivel_default_rad
        return default + weight * wrap_angle(swivel - default)

    def start_input(self, start_swivel_out_rad: float | None) -> float:
        """The model's start-swivel input: the start's swivel, or the stand-in if undefined."""
        if start_swivel_out_rad is None:
            return self.start_swivel_default_rad
        return start_swivel_out_rad


def fit_ridge(
    features: NDArray[np.float64],
    swivel_out_rad: NDArray[np.float64],
    ridge_lambda: float = 10.0,
    provenance: tuple[tuple[str, str], ...] = (),
) -> SwivelPrior:
    """Fit a `SwivelPrior`: ridge on standardised features, intercept unpenalised.

    Args:
        features: Shape (N, 4), rows of `prior_features` (undefined start swivels already
            replaced by their mean).
        swivel_out_rad: Shape (N,), the measured swivels.
        ridge_lambda: Penalty on the standardised coefficients.
        provenance: Recorded with the prior.
    """
    X = np.asarray(features, dtype=float)
    y = np.asarray(swivel_out_rad, dtype=float)
    means = X.mean(axis=0)
    scales = X.std(axis=0)
    scales = np.where(scales > 1e-12, scales, 1.0)
    Z = (X - means) / scales
    intercept = float(y.mean())
    A = Z.T @ Z + ridge_lambda * np.eye(Z.shape[1])
    coefficients = np.linalg.solve(A, Z.T @ (y - intercept))
    return SwivelPrior(
        intercept_rad=intercept,
        coefficients=tuple(float(c) for c in coefficients),
        means=tuple(float(m) for m in means),
        scales=tuple(float(s) for s in scales),
        start_swivel_default_rad=float(means[-1]),
        ridge_lambda=ridge_lambda,
        provenance=provenance,
    )
