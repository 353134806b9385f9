"""Switching torque: on without a jump, off on every servo, and the bus watchdog.

Torque-on follows dynamixel.md §4.5/§7.4: read each Present_Position, write Goal_Position equal
to it (a stale goal from an earlier session would otherwise make the arm jump there), enable
torque, read everything back, and only then arm the Bus_Watchdog (it is monitored only while
torque is on). A joint found outside its limits by more than `TORQUE_ON_MARGIN_RAD` refuses
torque: pulling it to the limit would be the jump this sequence exists to avoid.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping

from hardware.control_table import ModelTable, Register
from hardware.errors import CommError, ServoMismatchError, ServoWatchdogTripped
from hardware.mapping import JointMapper, fold_ticks, signed32
from hardware.present import PresentReader
from hardware.rig import Rig, ServoSpec
from hardware.servo_io import ServoIO

__all__ = ["TORQUE_ON_MARGIN_RAD", "TorqueSwitch"]

logger = logging.getLogger(__name__)

TORQUE_ON_MARGIN_RAD = math.radians(3.0)
"""How far outside its limits a joint may be at torque-on (it is then pulled to the limit)."""


class TorqueSwitch:
    """Torque of every servo of a rig, switched together.

    Args:
        rig: The rig.
        io: Transactions on the open port.
        tables: Control table by servo ID.
        mappers: Joint mappers by joint name (seeded here at torque-on).
        reader: The cycle reader (told the positions read at torque-on).
    """

    def __init__(
        self,
        rig: Rig,
        io: ServoIO,
        tables: Mapping[int, ModelTable],
        mappers: Mapping[str, JointMapper],
        reader: PresentReader,
    ) -> None:
        self.rig = rig
        self.io = io
        self._tables = tables
        self._mappers = mappers
        self._reader = reader
        self._enabled = False
        self.watchdog_armed_s: float | None = None

    @property
    def enabled(self) -> bool:
        """True once `on` has started (even if it failed half-way) and until `off`."""
        return self._enabled

    def forget(self) -> None:
        """Mark torque as off without bus traffic (after a reboot, which turns it off)."""
        self._enabled = False

    def _reg(self, spec: ServoSpec, name: str) -> Register:
        return self._tables[spec.id][name]

    def on(self) -> None:
        """Enable torque without a jump: present -> goal, enable, verify, then the watchdog.

        Raises:
            ServoMismatchError: A joint is outside its limits (move it by hand), or a register
                did not read back as written.
            CommError: A servo stopped answering.
        """
        problems: list[str] = []
        goals: dict[int, int] = {}
        for spec in self.rig.servos:
            raw, _ = self.io.read(spec.id, self._reg(spec, "Present_Position"))
            ticks = fold_ticks(signed32(raw))
            mapper = self._mappers[spec.joint]
            if not mapper.is_within_limits(
                ticks, math.ceil(mapper.ticks_per_rad * TORQUE_ON_MARGIN_RAD)
            ):
                lo, hi = (math.degrees(mapper.rad_from_ticks(t)) for t in mapper.limits_ticks)
                at = math.degrees(mapper.rad_from_ticks(ticks))
                problems.append(
                    f"ID {spec.id} ({spec.joint}) at {at:.1f}° is outside its limits "
                    f"[{lo:.1f}°, {hi:.1f}°]; with torque off, move it inside by hand"
                )
            goals[spec.id] = ticks
        if problems:
            raise ServoMismatchError("cannot enable torque without a jump", problems)
        for spec in self.rig.servos:
            goals[spec.id] = self._mappers[spec.joint].seed(goals[spec.id])
            self._reader.note_ticks(spec.joint, goals[spec.id])
            self._write_verified(spec, "Goal_Position", goals[spec.id], problems)
        if problems:
            raise ServoMismatchError("could not set goal = present", problems)
        self._enabled = True  # from here on, the exit path must take torque off again
        for spec in self.rig.servos:
            self._write_verified(spec, "Torque_Enable", 1, problems)
        counts = self.rig.bus.watchdog_counts
        self.watchdog_armed_s = None
        if counts and not problems:
            # The first servo's watchdog runs from here: the host's gap check must count from it.
            self.watchdog_armed_s = self.io.now_s()
            for spec in self.rig.servos:
                self._write_verified(spec, "Bus_Watchdog", counts, problems)
        if problems:
            raise ServoMismatchError("torque on failed", problems)
        logger.info("torque on at %s", ", ".join(f"ID {i}: {t}" for i, t in goals.items()))

    def _write_verified(self, spec: ServoSpec, name: str, value: int, problems: list[str]) -> None:
        reg = self._reg(spec, name)
        error = self.io.write(spec.id, reg, value)
        got, _ = self.io.read(spec.id, reg)
        if error & 0x7F or signed32(got) != value:
            problems.append(f"ID {spec.id} ({spec.joint}): {name} = {value} reads back {got}")

    def off(self) -> None:
        """Disable torque on every servo (each one tried, even if another fails).

        Raises:
            CommError: Some servo could not be reached (the others are off).
        """
        self.io.release_port()
        failed = []
        for spec in self.rig.servos:
            try:
                self.io.write(spec.id, self._reg(spec, "Torque_Enable"), 0)
            except CommError as err:
                failed.append(str(err))
        self._enabled = False
        if failed:
            raise CommError("torque off failed: " + "; ".join(failed))

    def disable_watchdog(self) -> None:
        """Write Bus_Watchdog = 0 on every servo (best effort), so that they hold indefinitely."""
        for spec in self.rig.servos:
            try:
                self.io.write(spec.id, self._reg(spec, "Bus_Watchdog"), 0)
            except CommError as err:
                logger.warning("could not switch the watchdog off: %s", err)

    def check_watchdog(self, gap_s: float) -> None:
        """After a gap in traffic, check whether any servo's Bus_Watchdog has tripped.

        Tripped servos read Bus_Watchdog as -1 (0xFF) and answer goal writes with Data Range
        Error, which a sync write never hears, so only a read finds out.

        Args:
            gap_s: How long the host had not written, seconds (for the message).

        Raises:
            ServoWatchdogTripped: Names every tripped servo.
        """
        tripped = []
        for spec in self.rig.servos:
            value, _, _ = self.io.try_read(spec.id, self._reg(spec, "Bus_Watchdog"))
            if value == 0xFF:
                tripped.append(spec)
        if tripped:
            raise ServoWatchdogTripped([s.id for s in tripped], [s.joint for s in tripped], gap_s)
