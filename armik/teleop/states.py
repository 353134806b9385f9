"""The loop's vocabulary: its states, its settings, what it reports live and at the end."""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from armik_hardware.errors import PortLost

from armik.errors import ConfigError, check_known_keys
from armik.teleop.stats import CycleStats

if TYPE_CHECKING:
    from armik.teleop.source_base import SourceStats


class LoopState(enum.Enum):
    """The loop's states (their names appear in logs, status lines and recordings)."""

    IDLE = "IDLE"
    ALIGNING = "ALIGNING"
    ENGAGED = "ENGAGED"
    HOLD = "HOLD"
    STOPPED = "STOPPED"
    FAULT = "FAULT"


#: The fastest control rate a rig may ask for (``[teleop] rate_hz``, ``--rate``).
MAX_RATE_HZ = 1000.0

#: Upper bounds of the safety settings, far beyond any rig's use: a larger value does not tune a
#: guard, it turns it off (``stale_timeout_s = 1e9`` never holds on lost input,
#: ``max_hand_speed_m_s = 1e9`` lets an input glitch through as a leap).
SAFETY_MAXIMA = {
    "stale_timeout_s": (10.0, "s"),
    "max_hand_speed_m_s": (10.0, "m/s"),  # a thrown ball's hand: about 5 m/s
    "max_hand_turn_rad_s": (60.0, "rad/s"),
    "align_speed_rad_s": (10.0, "rad/s"),  # an XM430's no-load speed is about 5 rad/s
    "align_min_s": (60.0, "s"),
}


def _is_number(value: object) -> bool:
    """An int or float, not a bool (TOML's ``true`` is no time or speed)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass(frozen=True, slots=True)
class TeleopConfig:
    """Loop settings (the rig's ``[teleop]`` table); safety features are on by default.

    Attributes:
        rate_hz: Control rate.
        stale_timeout_s: No fresh pose for this long → HOLD.
        max_hand_speed_m_s: Speed limit of the commanded wrist target.
        max_hand_turn_rad_s: Angular speed limit of the commanded hand frame.
        align_speed_rad_s: Peak joint speed of the start-up move.
        align_min_s: Shortest start-up move.
        max_joint_jump_rad: An IK answer that moves any joint farther than this from the last
            commanded posture in one cycle is not taken: near a limit the feasible postures can
            lie elsewhere on the swivel circle, and swinging there is not "following" — hold.
        method: IK strategy: ``human`` (the optimisation loop with the elbow drawn towards the
            shipped swivel prior: human-like, and a repeated hand path gives the same answers
            lap after lap), ``optimization`` or ``rules`` (Wang 1999's own; their elbow creeps
            on a repeated path), ``middle``.
        side: Which arm the rig is (``right`` or ``left``).
    """

    rate_hz: float = 100.0
    stale_timeout_s: float = 0.25
    max_hand_speed_m_s: float = 1.0
    max_hand_turn_rad_s: float = 4.0
    align_speed_rad_s: float = 0.6
    align_min_s: float = 1.0
    max_joint_jump_rad: float = 0.3
    method: str = "human"
    side: str = "right"

    def __post_init__(self) -> None:
        for name in (
            "rate_hz",
            "stale_timeout_s",
            "max_hand_speed_m_s",
            "max_hand_turn_rad_s",
            "align_speed_rad_s",
            "max_joint_jump_rad",
        ):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise ConfigError.of_key(
                    f"teleop.{name}", f" = {value!r}: must be a positive number"
                )
        for name, (highest, unit) in SAFETY_MAXIMA.items():
            value = getattr(self, name)
            if _is_number(value) and value > highest:
                raise ConfigError.of_key(
                    f"teleop.{name}",
                    f" = {value!r}: at most {highest:g} {unit} (a larger one turns the guard off)",
                )
        if self.rate_hz > MAX_RATE_HZ:
            raise ConfigError.of_key(
                "teleop.rate_hz", f" = {self.rate_hz!r}: at most {MAX_RATE_HZ:g} Hz"
            )
        if self.max_joint_jump_rad > math.pi:  # goals are taken in the nearest turn: ≤ π apart
            raise ConfigError.of_key(
                "teleop.max_joint_jump_rad",
                f" = {self.max_joint_jump_rad!r}: at most π "
                "(a larger one would never refuse a jump)",
            )
        value = self.align_min_s
        if not (_is_number(value) and math.isfinite(value) and value >= 0):
            raise ConfigError.of_key("teleop.align_min_s", f" = {value!r}: must be a number ≥ 0")
        if self.method not in ("optimization", "rules", "middle", "human"):
            raise ConfigError.of_key(
                "teleop.method", f" {self.method!r}: optimization, rules, middle or human"
            )
        if self.side not in ("right", "left"):
            raise ConfigError.of_key("teleop.side", f" {self.side!r}: right or left")

    @classmethod
    def from_table(cls, table: Mapping[str, object]) -> TeleopConfig:
        """Build from a ``[teleop]`` table; unknown keys are rejected.

        Raises:
            ConfigError: An unknown key or a bad value.
        """
        check_known_keys("teleop", table, sorted(cls.__dataclass_fields__))
        return cls(**table)  # type: ignore[arg-type]

    @property
    def period_s(self) -> float:
        """One cycle, seconds."""
        return 1.0 / self.rate_hz

    def check_bus_watchdog(self, watchdog_timeout_s: float) -> None:
        """Refuse a rate whose cycle outlasts the servos' bus watchdog (0: no watchdog).

        Each cycle's goals feed the watchdog; a cycle as long as its timeout trips it, and every
        servo stops where it is.

        Raises:
            ConfigError: The rate is too slow for ``watchdog_timeout_s``.
        """
        if watchdog_timeout_s > 0 and self.period_s >= watchdog_timeout_s:
            raise ConfigError(
                f"control rate {self.rate_hz:g} Hz is too slow for the servos' bus watchdog "
                f"({watchdog_timeout_s:g} s): run at least {2.0 / watchdog_timeout_s:g} Hz, or "
                "raise [bus] watchdog_timeout_s in the rig file"
            )


@dataclass(slots=True)
class LoopStatus:
    """What the live status line shows, updated every cycle.

    Attributes:
        state: The loop's state (two arms: the session's).
        reason: Why it is in that state (``"following"``, ``"stale input"``, …); two arms: each
            arm's, joined.
        rate_hz: Cycle rate over the last ~100 cycles.
        latency_ms: Pose arrival → goals written, milliseconds.
        clamped: Joints whose goal the hardware layer clamped this cycle (two arms: in ``arms``).
        bus_ok: No bus trouble lately (``bus == "bus OK"``).
        cycles: Cycles run so far.
        bus: ``"bus OK"``, or the recent bus trouble per servo (`armik.teleop.bus_watch`).
        telemetry: Servo telemetry (hottest, lowest voltage, largest current, warnings); empty
            without telemetry.
        arms: A two-arm session's arms: (arm, its state, reason and clamps); empty for one arm.
    """

    state: LoopState
    reason: str
    rate_hz: float
    latency_ms: float
    clamped: tuple[str, ...]
    bus_ok: bool
    cycles: int
    bus: str = "bus OK"
    telemetry: str = ""  # hottest, lowest voltage, largest current, warnings
    arms: tuple[tuple[str, LoopStatus], ...] = ()
    """A two-arm session's arms: (arm, its state, reason and clamps); empty for one arm."""


@dataclass(slots=True)
class LoopSummary:
    """What a run did: counts, timings, why it ended.

    Attributes:
        cycles: Cycles run.
        duration_s: From the start of the run to its end.
        deadline_misses: Cycles that ended after their deadline (the next ones do not catch up).
        final_state: The state the run ended in (two arms: the session's).
        stop_reason: Why it ended: ``"ran 10 s"``, ``"end of input"``, ``"servo fault"``,
            ``"Ctrl-C"`` or a signal's name.
        fault: The servo fault's message, or None.
        state_cycles: Cycles spent in each state, by state name.
        hold_reasons: How often HOLD was entered, by reason.
        ik_not_converged: Cycles whose IK answer did not converge (held).
        ik_refused: Answers not taken: a joint jump over ``max_joint_jump_rad``, a goal beyond
            the rig's range, or a feasible arc that closed or split (held).
        target_limited: Cycles in which the target speed limit was active.
        clamps: Cycles in which the hardware layer clamped each joint's goal, by joint.
        stats: Per-stage durations, latencies and input timing.
        source_received: Messages the sources read (valid or not).
        source_dropped: Messages rejected: malformed, or dropped by the loop (another arm's, or
            unusable by the mapping).
        source_unknown_fields: Valid messages with fields armik does not read.
        source_superseded: Messages skipped because a newer one came before the cycle read them.
        source_out_of_order: Poses skipped by the loop because they arrived after a newer one
            had been followed (`armik.teleop.ordering`).
        bus: The session's bus trouble per servo (`armik.teleop.bus_watch.bus_totals`); empty
            until the session sets it.
        telemetry: Servo telemetry summary rows (name, value) (``armik_hardware.telemetry``).
        arms: A two-arm session's arms: each arm's states, holds, IK, clamps and poses; empty
            for one.
        after_stop: What failed after the loop stopped, in the torque policy (a joint lost
            while lowering, rest not reached: the arm is left holding), or None.
    """

    cycles: int = 0
    duration_s: float = 0.0
    deadline_misses: int = 0
    final_state: LoopState = LoopState.IDLE
    stop_reason: str = ""
    fault: str | None = None
    state_cycles: dict[str, int] = field(default_factory=dict)
    hold_reasons: dict[str, int] = field(default_factory=dict)
    ik_not_converged: int = 0
    ik_refused: int = 0
    target_limited: int = 0
    clamps: dict[str, int] = field(default_factory=dict)
    stats: CycleStats = field(default_factory=CycleStats)
    source_received: int = 0
    source_dropped: int = 0
    source_unknown_fields: int = 0
    source_superseded: int = 0
    source_out_of_order: int = 0
    bus: str = ""
    telemetry: tuple[tuple[str, str], ...] = ()  # summary rows (armik_hardware.telemetry)
    arms: dict[str, LoopSummary] = field(default_factory=dict)
    """A two-arm session's arms: each arm's states, holds, IK, clamps and poses; empty for one."""
    after_stop: str | None = None

    @property
    def rate_hz(self) -> float:
        """Achieved cycle rate."""
        return self.cycles / self.duration_s if self.duration_s > 0 else 0.0

    def take_source_stats(self, stats: SourceStats, dropped_by_loop: int) -> None:
        """The input counters at the end of a run: the sources' own and the loop's drops."""
        self.source_received = stats.received
        self.source_dropped = stats.dropped + dropped_by_loop
        self.source_unknown_fields = stats.unknown_fields
        self.source_superseded = stats.superseded


#: The stop reason of a run whose serial port failed under it (a ``PortLost`` fault).
PORT_LOST = "port lost"


def fault_stop_reason(fault: BaseException) -> str:
    """A loop's stop reason after a fault: ``PORT_LOST`` for the port itself, else a servo's."""
    return PORT_LOST if isinstance(fault, PortLost) else "servo fault"


def stop_signal_name(stop: BaseException) -> str:
    """A loop's stop reason when it was interrupted: ``"Ctrl-C"``, or the stop signal's name.

    The bus turns SIGTERM and SIGHUP into ``armik_hardware.sigterm.SignalExit`` (its exit path,
    the torque policy, then runs); any other ``SystemExit`` is an exit the program asked for.
    """
    if isinstance(stop, KeyboardInterrupt):
        return "Ctrl-C"
    name = getattr(stop, "signal_name", None)
    return name if isinstance(name, str) else "exit requested"
