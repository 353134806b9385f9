"""Switching torque: on without a jump, off servo by servo, and the bus watchdog.

Torque-on follows docs/dynamixel.md, 'Life cycle of a session', with group transactions so that its
time does not grow with the number of servos or the USB adapter's latency (each reply can wait 16 ms
for an FTDI latency timer at its Linux default):

1. one Sync Read of every Present_Position; a joint outside its limits by more than
   `TORQUE_ON_MARGIN_RAD` refuses torque (pulling it to the limit would be a jump);
2. one Sync Write clearing Bus_Watchdog (a tripped servo refuses goals), one writing
   Goal_Position = present (a stale goal would make the arm jump there), one Sync Read checking
   the goals;
3. one Sync Write of Torque_Enable = 1, one Sync Read checking it;
4. one Sync Write arming Bus_Watchdog, one Sync Read checking it. Only this last read lies
   between arming the watchdog and the first goal, so start-up never outlasts the watchdog.

A Sync Write is never answered, so every step is checked by reading back. Models without a
Bus_Watchdog (AX/MX on 1.0 firmware) skip the watchdog steps. Torque-off and the
watchdog switch take the servos to act on: a faulty servo is left as it is (see
`armik_hardware.torque_policy`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Mapping

from armik_hardware.control_table import ModelTable, Register
from armik_hardware.errors import CommError, ServoMismatchError, ServoWatchdogTripped
from armik_hardware.mapping import JointMapper
from armik_hardware.modes import present_ticks
from armik_hardware.present import PresentReader, shared_register
from armik_hardware.register_map import register_map
from armik_hardware.rig import Rig, ServoSpec
from armik_hardware.servo_io import ServoIO

__all__ = ["TORQUE_ON_MARGIN_RAD", "WATCHDOG_TRIPPED", "TorqueSwitch"]

logger = logging.getLogger(__name__)

TORQUE_ON_MARGIN_RAD = math.radians(3.0)
"""How far outside its limits a joint may be at torque-on (it is then pulled to the limit)."""

WATCHDOG_TRIPPED = 0xFF
"""Bus_Watchdog reads -1 (one byte 0xFF) after it has expired."""


class TorqueSwitch:
    """Torque of a rig's servos, switched with group transactions.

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
        self._mappers = mappers
        self._reader = reader
        self._enabled = False
        self.watchdog_armed_s: float | None = None
        self._present = shared_register(tables, "Present_Position", rig.source)
        self._goal = shared_register(tables, "Goal_Position", rig.source)
        self._torque = shared_register(tables, "Torque_Enable", rig.source)
        # AX/MX on 1.0 firmware have no Bus_Watchdog (the rig then sets watchdog_timeout_s = 0).
        dogs = {register_map(t.model_number).has("watchdog") for t in tables.values()}
        self._watchdog: Register | None = (
            shared_register(tables, "Bus_Watchdog", rig.source) if dogs == {True} else None
        )

    @property
    def enabled(self) -> bool:
        """True once `on` has started (even if it failed half-way) and until `off`."""
        return self._enabled

    def forget(self) -> None:
        """Mark torque as off without bus traffic (after a reboot, which turns it off)."""
        self._enabled = False

    def on(self, servos: Iterable[ServoSpec] | None = None) -> None:
        """Enable torque without a jump (see the module docstring).

        Args:
            servos: The servos to switch on (default: all).

        Raises:
            ServoMismatchError: A joint is outside its limits (move it by hand), or a register
                did not read back as written.
            CommError: A servo stopped answering.
        """
        servos = self.rig.servos if servos is None else tuple(servos)
        raws = self.read_all(self._present, servos)
        present = {s.id: present_ticks(s, raws[s.id]) for s in servos}
        problems = [p for s in servos if (p := self._outside_limits(s, present[s.id]))]
        if problems:
            raise ServoMismatchError("cannot enable torque without a jump", problems)
        goals = {}
        for spec in servos:
            goals[spec.id] = self._mappers[spec.joint].seed(present[spec.id])
            self._reader.note_ticks(spec.joint, goals[spec.id])
        if self._watchdog is not None:
            self.io.sync_write(self._watchdog, {s.id: 0 for s in servos})
        self.io.sync_write(self._goal, goals)
        self._verify(self._goal, goals, "could not set goal = present")
        self._enabled = True  # from here on, the exit path must deal with torque again
        self.io.sync_write(self._torque, {s.id: 1 for s in servos})
        self._verify(self._torque, {s.id: 1 for s in servos}, "torque on failed")
        self.watchdog_armed_s = None
        counts = self.rig.bus.watchdog_counts
        if counts and self._watchdog is not None:
            # The servos' watchdogs run from here: the host's gap check counts from it too.
            self.watchdog_armed_s = self.io.now_s()
            self.io.sync_write(self._watchdog, {s.id: counts for s in servos})
            self._verify(self._watchdog, {s.id: counts for s in servos}, "arming the watchdog")
        logger.info("torque on at %s", ", ".join(f"ID {i}: {t}" for i, t in goals.items()))

    def _outside_limits(self, spec: ServoSpec, ticks: int) -> str | None:
        mapper = self._mappers[spec.joint]
        if mapper.is_within_limits(ticks, math.ceil(mapper.ticks_per_rad * TORQUE_ON_MARGIN_RAD)):
            return None
        lo, hi = sorted(math.degrees(mapper.rad_from_ticks(t)) for t in mapper.limits_ticks)
        at = math.degrees(mapper.rad_from_ticks(ticks))
        return (
            f"ID {spec.id} ({spec.joint}) at {at:.1f}° is outside its limits "
            f"[{lo:.1f}°, {hi:.1f}°]; with torque off, move it inside by hand"
        )

    def read_all(self, reg: Register, servos: Iterable[ServoSpec]) -> dict[int, int]:
        """One Sync Read of a register (with retries and per-servo fallback), by servo ID.

        Raises:
            CommError: Names every servo that did not answer.
        """
        specs = list(servos)
        res = self.io.read_block([s.id for s in specs], reg, self.rig.bus.retries)
        missing = [s for s in specs if s.id not in res.data]
        if missing:
            who = ", ".join(f"ID {s.id} ({s.joint})" for s in missing)
            raise CommError(f"no reply from {who} to a read of {reg.name}")
        return {i: int.from_bytes(data, "little") for i, data in res.data.items()}

    def _verify(self, reg: Register, want: Mapping[int, int], summary: str) -> None:
        servos = [s for s in self.rig.servos if s.id in want]
        got = self.read_all(reg, servos)
        mask = (1 << (8 * reg.size)) - 1
        if reg is self._watchdog:
            tripped = [s for s in servos if got[s.id] == WATCHDOG_TRIPPED]
            if tripped:  # the host stalled between arming and checking: the servos hold there
                gap_s = self.io.now_s() - (self.watchdog_armed_s or self.io.now_s())
                raise ServoWatchdogTripped(
                    [s.id for s in tripped], [s.joint for s in tripped], gap_s
                )
        problems = []
        for spec in servos:
            if got[spec.id] != want[spec.id] & mask:
                hint = ""
                if reg is self._goal:
                    hint = " (the servo refused it: a goal outside its Min/Max_Position_Limit?)"
                problems.append(
                    f"ID {spec.id} ({spec.joint}): {reg.name} reads {got[spec.id]} after writing "
                    f"{want[spec.id]}{hint}"
                )
        if problems:
            raise ServoMismatchError(summary, problems)

    def off(self, servos: Iterable[ServoSpec] | None = None) -> None:
        """Disable torque on some servos (default: all), each one tried even if another fails.

        Raises:
            CommError: Some servo could not be reached (the others are off).
        """
        self.io.release_port()
        failed = []
        for spec in self.rig.servos if servos is None else servos:
            try:
                self.io.write(spec.id, self._torque, 0)
            except CommError as err:
                failed.append(str(err))
        self._enabled = False
        if failed:
            raise CommError("torque off failed: " + "; ".join(failed))

    def disable_watchdog(self, servos: Iterable[ServoSpec] | None = None) -> list[ServoSpec]:
        """Write Bus_Watchdog = 0 (off; also clears a trip) on some servos (default: all).

        Each servo is written on its own and acknowledged, so that one that cannot be reached is
        known (logged at debug level: the exit path asks again, and says which it gave up on).
        Servos without a watchdog (AX, MX on Protocol 1.0, XL-320) have their Torque_Enable
        read instead: the exit path asks this of every servo to learn which still answer, and on
        those a silent one was reported holding.

        Returns:
            The servos that could not be reached.
        """
        self.io.release_port()
        unreachable: list[ServoSpec] = []
        for spec in self.rig.servos if servos is None else servos:
            try:
                if self._watchdog is None:
                    self.io.read(spec.id, self._torque)  # nothing to switch off: is it there?
                else:
                    self.io.write(spec.id, self._watchdog, 0)
            except CommError as err:
                logger.debug("could not switch the watchdog off: %s", err)
                unreachable.append(spec)
        return unreachable

    def check_watchdog(self, gap_s: float, servos: Iterable[ServoSpec] | None = None) -> None:
        """After a gap in traffic, check (one Sync Read) whether a servo's watchdog tripped.

        Tripped servos read Bus_Watchdog as -1 (0xFF) and answer goal writes with Data Range
        Error, which a sync write never hears, so only a read finds out.

        Args:
            gap_s: How long the host had not written, seconds (for the message).
            servos: The servos to ask (default: all).

        Raises:
            ServoWatchdogTripped: Names every tripped servo.
        """
        if self._watchdog is None:
            return
        res = self.io.read_block([s.id for s in self.rig.servos], self._watchdog, 0)
        tripped = [s for s in self.rig.servos if res.data.get(s.id, b"\x00")[0] == WATCHDOG_TRIPPED]
        if tripped:
            raise ServoWatchdogTripped([s.id for s in tripped], [s.joint for s in tripped], gap_s)
