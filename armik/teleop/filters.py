"""One Euro filters (Casiez, Roussel & Vogel, CHI 2012) for hand positions and orientations.

The One Euro filter is a first-order low-pass whose cutoff rises with speed, so a still hand is
smoothed hard (jitter removed) and a fast hand is followed with little lag. Per sample, with
``dt`` the time since the previous one and ``α(f) = 1 / (1 + 1 / (2π f dt))``::

    d      = (x − x̂_prev) / dt            # speed from the previous *filtered* value (as in the
                                          # paper; some implementations use the raw sample)
    d̂      = d̂_prev + α(d_cutoff) (d − d̂_prev)
    cutoff = min_cutoff + beta · |d̂|
    x̂      = x̂_prev + α(cutoff) (x − x̂_prev)

For a position vector, ``|d̂|`` is the speed of the whole vector (one cutoff for all axes, so the
filter does not bend the path). For an orientation the same steps run in the tangent space of
SO(3): ``x − x̂_prev`` is the rotation vector of ``R̂_prevᵀ R`` (the log map, robust up to 180°; a
relative rotation beyond 180° is the shorter one the other way), the speed is its norm over
``dt``, and the update is ``R̂ = R̂_prev exp(α δ)``, so the output stays on the geodesic. The state
is a rotation matrix, which has no q ≡ −q ambiguity; quaternions are never averaged
component-wise.

Variable ``dt`` is handled by recomputing ``α`` per sample; the first sample passes through; a
sample with ``dt ≤ 0`` (a duplicate or reordered one) is ignored and the previous output returned.

Defaults (``PoseFilterParams``): position ``min_cutoff 1.0 Hz, beta 5.0 s/m``, orientation
``min_cutoff 1.0 Hz, beta 0.5 s/rad``, ``d_cutoff 1.0 Hz``. Casiez et al. advise tuning
``min_cutoff`` for jitter at rest first, then ``beta`` for lag in motion, and ``d_cutoff = 1 Hz``.
Hand-tracking teleop has been tuned to about ``min_cutoff 0.8 Hz, beta 2`` (almond-bot/axol
PR #165; docs/teleop.md, 'The chain'). Our beta is per unit of our speed: at a moderate hand speed
of 0.5 m/s the position cutoff becomes 3.5 Hz (time constant ≈ 45 ms), at 1 m/s 6 Hz; a wrist
turning at 2 rad/s gets 2 Hz. Users want the filter tunable and switchable (same section), hence
``enabled``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from armik.errors import ConfigError, check_known_keys
from armik.kinematics.frames import rotation_about, rotvec_from_matrix
from armik.teleop.pose import HandPose

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class OneEuroParams:
    """Parameters of one One Euro filter.

    Attributes:
        min_cutoff_hz: Cutoff at zero speed, Hz (lower = smoother at rest, more lag).
        beta: Cutoff increase per unit of speed, Hz per (unit/s): s/m for positions, s/rad for
            orientations (higher = less lag in fast motion).
        d_cutoff_hz: Cutoff of the speed estimate's own low-pass, Hz.

    Raises:
        ConfigError: A cutoff is not positive and finite, or beta is negative.
    """

    min_cutoff_hz: float = 1.0
    beta: float = 0.5
    d_cutoff_hz: float = 1.0

    def __post_init__(self) -> None:
        for name in ("min_cutoff_hz", "d_cutoff_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(
                    f"filter {name} = {value!r}: must be a positive frequency (Hz)", key=name
                )
        if not (math.isfinite(self.beta) and self.beta >= 0.0):
            raise ConfigError(f"filter beta = {self.beta!r}: must be ≥ 0", key="beta")


@dataclass(frozen=True, slots=True)
class PoseFilterParams:
    """Parameters of ``PoseFilter`` (see the module docstring for the defaults' rationale).

    Attributes:
        position: One Euro parameters for the wrist position (beta in s/m).
        orientation: One Euro parameters for the hand orientation (beta in s/rad).
        enabled: False passes poses through unchanged.
    """

    position: OneEuroParams = field(default_factory=lambda: OneEuroParams(1.0, 5.0, 1.0))
    orientation: OneEuroParams = field(default_factory=lambda: OneEuroParams(1.0, 0.5, 1.0))
    enabled: bool = True

    @classmethod
    def from_table(cls, table: Mapping[str, object]) -> PoseFilterParams:
        """Build from a rig's ``[filter]`` table; missing keys keep the defaults.

        Example::

            [filter]
            enabled = true
            position = { min_cutoff_hz = 1.0, beta = 5.0, d_cutoff_hz = 1.0 }
            orientation = { min_cutoff_hz = 1.0, beta = 0.5, d_cutoff_hz = 1.0 }

        Raises:
            ConfigError: An unknown key or a value of the wrong type or range.
        """
        check_known_keys("filter", table, ("enabled", "position", "orientation"))
        defaults = cls()
        enabled = table.get("enabled", True)
        if not isinstance(enabled, bool):
            raise ConfigError.of_key("filter.enabled", f" = {enabled!r}: must be true or false")
        parts = {}
        for name in ("position", "orientation"):
            sub = table.get(name, {})
            if not isinstance(sub, Mapping):
                raise ConfigError.of_key(f"filter.{name}", ": must be a table")
            check_known_keys(f"filter.{name}", sub, ("min_cutoff_hz", "beta", "d_cutoff_hz"))
            for key, value in sub.items():
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ConfigError.of_key(
                        f"filter.{name}.{key}", f" = {value!r}: must be a number"
                    )
            try:
                parts[name] = replace(
                    getattr(defaults, name), **{k: float(v) for k, v in sub.items()}
                )
            except ConfigError as err:  # OneEuroParams' own range check: its table is this one
                raise ConfigError(f"[filter.{name}] {err}", key=f"filter.{name}.{err.key}") from err
        return cls(position=parts["position"], orientation=parts["orientation"], enabled=enabled)


CLOCK_RESET_S = 1.0
"""A sample this much older than the last means the sender's clock restarted: the filter starts
again from it (a datagram a little out of order is ignored, as before; no datagram arrives a
second late that the stale-input watchdog has not already held on)."""


def smoothing_factor(cutoff_hz: float, dt_s: float) -> float:
    """Smoothing factor of a first-order low-pass at ``cutoff_hz`` for a ``dt_s`` step."""
    return 1.0 / (1.0 + 1.0 / (2.0 * math.pi * cutoff_hz * dt_s))


class _AdaptiveGain:
    """The part of One Euro shared by the vector and the SO(3) filter.

    Time keeping, the speed estimate and its low-pass, and the speed-dependent smoothing factor.
    The filters own the value and its difference (``x − x̂`` for vectors, the log map on SO(3)).
    """

    def __init__(self, params: OneEuroParams) -> None:
        self.params = params
        self.t_s: float | None = None
        self._speed: FloatArray = np.zeros(0)

    def start(self, t_s: float, size: int) -> None:
        """Begin at ``t_s`` with zero speed (the first sample passes through)."""
        self.t_s, self._speed = t_s, np.zeros(size)

    def must_start(self, t_s: float) -> bool:
        """True before the first sample, and once the sender's clock went back (a restart).

        Back by more than ``CLOCK_RESET_S`` (a restarted sender, a reloaded WebXR page): samples
        older than the last would otherwise all be ignored, the arm standing still while
        "following".
        """
        return self.t_s is None or t_s < self.t_s - CLOCK_RESET_S

    def gain(self, t_s: float, delta: FloatArray) -> float | None:
        """Smoothing factor for a step of ``delta`` from the previous output at ``t_s``.

        Returns ``None`` (sample to be ignored) when ``t_s`` is not after the previous sample.
        """
        assert self.t_s is not None  # narrowing: callers start() first
        dt = t_s - self.t_s
        if dt <= 0.0:
            return None
        p = self.params
        self._speed = self._speed + smoothing_factor(p.d_cutoff_hz, dt) * (delta / dt - self._speed)
        self.t_s = t_s
        return smoothing_factor(p.min_cutoff_hz + p.beta * float(np.linalg.norm(self._speed)), dt)


class OneEuroVector:
    """One Euro filter of a vector signal (e.g. a position in metres), shape (n,)."""

    def __init__(self, params: OneEuroParams) -> None:
        self._gain = _AdaptiveGain(params)
        self._value: FloatArray = np.zeros(0)

    def reset(self) -> None:
        """Forget the state; the next sample passes through."""
        self._gain.t_s = None

    def update(self, t_s: float, value: FloatArray) -> FloatArray:
        """Filter one sample taken at ``t_s`` seconds; returns the filtered value (a new array)."""
        x = np.asarray(value, dtype=np.float64)
        if self._gain.must_start(t_s):
            self._gain.start(t_s, x.size)
            self._value = x.copy()
        else:
            delta = x - self._value
            alpha = self._gain.gain(t_s, delta)
            if alpha is not None:
                self._value = self._value + alpha * delta
            if not np.all(np.isfinite(self._value)):  # never left broken: start again here
                self._gain.start(t_s, x.size)
                self._value = x.copy()
        return self._value.copy()


class OneEuroRotation:
    """One Euro filter on SO(3), in the tangent space of the previous output (module docstring).

    Works on rotation matrices, shape (3, 3) (a scipy ``Rotation`` is accepted too), with the
    log/exp maps of ``armik.kinematics.frames``: scipy's ``Rotation`` costs ~0.2 ms per
    conversion, too much for a 100 Hz loop that has other work to do.
    """

    def __init__(self, params: OneEuroParams) -> None:
        self._gain = _AdaptiveGain(params)
        self._value: FloatArray = np.eye(3)

    def reset(self) -> None:
        """Forget the state; the next sample passes through."""
        self._gain.t_s = None

    def update(self, t_s: float, value: FloatArray | Rotation) -> FloatArray:
        """Filter one orientation taken at ``t_s`` seconds; returns the filtered matrix (3, 3)."""
        R = value.as_matrix() if isinstance(value, Rotation) else np.asarray(value, np.float64)  # noqa: N806
        if self._gain.must_start(t_s):
            self._gain.start(t_s, 3)
            self._value = R.copy()
        else:
            delta = rotvec_from_matrix(self._value.T @ R)  # local frame of the previous output
            alpha = self._gain.gain(t_s, delta)
            angle = float(np.linalg.norm(delta))
            if alpha is not None and angle > 0.0:
                self._value = self._value @ rotation_about(delta / angle, alpha * angle)
        return self._value.copy()


SENDER_STEP_MAX_S = 1.0
"""A step of the sender's ``t`` longer than this is a restarted or jumping clock, not time."""


@dataclass(slots=True)
class FilterClock:
    """The time the pose filter runs on: the sender's ``t`` while it advances, else arrival.

    A sender's clock may not advance (a ROS bridge with ``use_sim_time`` and no /clock sends one
    ``t`` for ever; a coarse one repeats it) or may go back (a second browser taking over with
    its own page clock). The filter ignores a sample whose time does not advance, so on such a
    stream the target froze while the loop said "following". Here each pose's time advances by
    the sender's step when that is between 0 and `SENDER_STEP_MAX_S`, else by the time between
    the two poses' arrivals on the loop's clock (none known: not at all).

    Attributes:
        stalled: Poses timed by their arrival because the sender's ``t`` did not advance.
    """

    stalled: int = 0
    _t_s: float | None = None
    _arrived_s: float | None = None
    _now_s: float = 0.0

    def reset(self) -> None:
        """Forget the last pose: the next one starts the clock afresh."""
        self._t_s = self._arrived_s = None

    def time_of(self, pose: HandPose) -> float:
        """The filter's time for ``pose`` (seconds; never decreases)."""
        if self._t_s is not None:
            step = pose.t_s - self._t_s
            if not 0.0 < step <= SENDER_STEP_MAX_S:
                self.stalled += step <= 0.0
                arrived, before = pose.received_s, self._arrived_s
                step = arrived - before if arrived is not None and before is not None else 0.0
            self._now_s += max(0.0, step)
        self._t_s, self._arrived_s = pose.t_s, pose.received_s
        return self._now_s


class PoseFilter:
    """One Euro filtering of a ``HandPose`` stream: position and orientation, switchable.

    The output keeps the input's ``t_s`` and ``enabled`` (a dead-man release is never delayed).
    The filters run on `FilterClock`'s time, so a sender whose ``t`` sticks is still followed.
    """

    def __init__(self, params: PoseFilterParams | None = None) -> None:
        self.params = params if params is not None else PoseFilterParams()
        self._position = OneEuroVector(self.params.position)
        self._orientation = OneEuroRotation(self.params.orientation)
        self.clock = FilterClock()

    def reset(self) -> None:
        """Forget the state (e.g. after a long gap); the next pose passes through."""
        self._position.reset()
        self._orientation.reset()
        self.clock.reset()

    def filter(self, pose: HandPose) -> HandPose:
        """Filter one pose; returns it unchanged when the filter is disabled."""
        if not self.params.enabled:
            return pose
        stalled = self.clock.stalled
        t_s = self.clock.time_of(pose)
        if self.clock.stalled == 1 and stalled == 0:
            logger.warning(
                'the sender\'s "t" did not advance (t = %g s, after the same or a later one): '
                "timing its poses by when they arrive instead",
                pose.t_s,
            )
        position = self._position.update(t_s, pose.position_m)
        orientation = self._orientation.update(t_s, pose.R_body_hand)
        return pose.derived(position_m=position, R_body_hand=orientation)
