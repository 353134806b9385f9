"""Per-stage timing of the loop: live rate for the status line, percentiles for the summary."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from armik.teleop.ordering import TIME_WINDOW_S

#: The stages of one cycle: ``input`` (poll the source, map, filter, clutch), ``ik`` (the speed
#: limit, the solve and the checks on its answer), ``write`` (goals out), ``read`` (present in).
STAGES: tuple[str, ...] = ("input", "ik", "write", "read")


@dataclass(slots=True)
class CycleStats:
    """Durations of each loop stage (seconds), the input-to-command latency, and cycle starts.

    Attributes:
        durations: Each stage's duration per cycle, seconds, keyed by ``STAGES``.
        solving: The ``ik`` stage of the cycles that ran the IK, seconds: ``durations["ik"]``
            also holds the cycles that only waited or moved to the first pose, which cost next
            to nothing and would flatter the solve's cost.
        latencies: Pose arrival → goals written, seconds, per cycle that acted on a fresh pose.
        intervals: Time between consecutive pose arrivals, seconds (the input's jitter).
        lags: Each fresh pose's arrival − its sender's stamp, seconds, the two clocks' unknown
            offset included (``ages`` takes it out).
    """

    durations: dict[str, list[float]] = field(default_factory=lambda: {s: [] for s in STAGES})
    solving: list[float] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)
    intervals: list[float] = field(default_factory=list)
    lags: list[float] = field(default_factory=list)
    _starts: deque[float] = field(default_factory=lambda: deque(maxlen=101))
    _last_arrival_s: float | None = None
    _merged_ages: list[float] = field(default_factory=list)
    _clock_starts: list[int] = field(default_factory=list)  # where a new sender clock began

    def add(self, start_s: float, **durations_s: float) -> None:
        """One cycle: when it started and how long each stage took."""
        self._starts.append(start_s)
        for stage, value in durations_s.items():
            self.durations[stage].append(value)

    def add_latency(self, seconds: float) -> None:
        """Pose arrived → goals written, for a cycle that acted on a fresh pose."""
        self.latencies.append(seconds)

    def add_arrival(self, arrived_s: float, sent_s: float) -> None:
        """A fresh pose: when it arrived (loop clock) and its sender's time stamp.

        The two clocks differ by an unknown offset, so a pose's age (``ages``) is measured
        above the quickest pose of the run. The interval between arrivals shows the input's
        jitter.
        """
        lag = arrived_s - sent_s
        if self.lags and abs(lag - self.lags[-1]) > TIME_WINDOW_S:  # a restarted sender clock
            self._clock_starts.append(len(self.lags))
        self.lags.append(lag)
        if self._last_arrival_s is not None:
            self.intervals.append(arrived_s - self._last_arrival_s)
        self._last_arrival_s = arrived_s

    @property
    def ages(self) -> list[float]:
        """Each fresh pose's lag above the quickest of the whole run, seconds, then merged ones.

        The quickest is taken over the run, not so far: a first pose that came late reads its
        delay, not 0. That is what the network, the sender's queue or the operator's device
        added to the pose. A sender clock that jumped (`ordering.TIME_WINDOW_S`) starts a new
        stretch, measured above its own quickest: one pose stamped in epoch seconds among ones
        stamped from 0 read an age of 57 years.
        """
        ages: list[float] = []
        bounds = [0, *self._clock_starts, len(self.lags)]
        for start, end in zip(bounds, bounds[1:], strict=False):
            stretch = self.lags[start:end]
            quickest = min(stretch, default=0.0)
            ages += [lag - quickest for lag in stretch]
        return ages + self._merged_ages

    def merge_ages(self, other: CycleStats) -> None:
        """Pool another input's ages with these (each measured against its own clock)."""
        self._merged_ages.extend(other.ages)

    def recent_rate_hz(self) -> float:
        """Cycle rate over the last ~100 cycles."""
        if len(self._starts) < 2:
            return 0.0
        span = self._starts[-1] - self._starts[0]
        return (len(self._starts) - 1) / span if span > 0 else 0.0

    @staticmethod
    def percentiles_ms(values: list[float]) -> tuple[float, float, float]:
        """(p50, p99, max) in milliseconds; zeros when empty."""
        if not values:
            return 0.0, 0.0, 0.0
        array = np.asarray(values) * 1e3
        return (
            float(np.percentile(array, 50)),
            float(np.percentile(array, 99)),
            float(array.max()),
        )
