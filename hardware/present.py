"""Reading the arm each cycle: one Sync Read, decoded per joint, with fault detection.

Per cycle: a Sync Read of Present_Position (or Present_Velocity..Present_Position) with retries
and per-servo fallback (`ServoIO.read_block`); every reply's error byte is checked for the alert
bit; a servo silent for longer than ``comm_fault_timeout_s`` raises; and at most one extra read
of Hardware_Error_Status (the most overdue servo) keeps every servo's register 70 polled at
least every ``health_poll_s``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from hardware.control_table import ModelTable, Register
from hardware.errors import RigError, ServoHardwareError, ServoNotResponding
from hardware.health import ALERT_BIT, ServoHealth, hardware_error_words
from hardware.mapping import JointMapper, fold_ticks, signed32
from hardware.rig import Rig, ServoSpec
from hardware.servo_bus import PresentState
from hardware.servo_io import ServoIO

__all__ = ["shared_register", "PresentReader"]


def shared_register(tables: Mapping[int, ModelTable], name: str, source: str) -> Register:
    """The register all models of a rig have at the same address and size.

    Raises:
        RigError: The rig mixes models that disagree (one Sync Read/Write needs one address).
    """
    regs = {table[name] for table in tables.values()}
    if len(regs) != 1:
        raise RigError(
            source,
            "servo.*.model",
            f"models disagree on {name}: {sorted(regs, key=lambda r: r.address)}",
        )
    return regs.pop()


class PresentReader:
    """Per-cycle reading of a rig's servos.

    Args:
        rig: The rig.
        io: Transactions on the open port.
        tables: Control table by servo ID.
        mappers: Joint mappers by joint name (shared with the bus, which re-creates them).
        health: Counters by servo ID.
    """

    def __init__(
        self,
        rig: Rig,
        io: ServoIO,
        tables: Mapping[int, ModelTable],
        mappers: Mapping[str, JointMapper],
        health: Mapping[int, ServoHealth],
    ) -> None:
        self.rig = rig
        self.io = io
        self._tables = tables
        self._mappers = mappers
        self._health = health
        first = "Present_Velocity" if rig.bus.read_velocity else "Present_Position"
        start = shared_register(tables, first, rig.source).address
        pos = shared_register(tables, "Present_Position", rig.source)
        self.block = Register("present", start, pos.address + pos.size - start)
        self._ticks: dict[str, int] = {}
        self._velocities: dict[str, float] = {}
        self._next_poll_s: dict[int, float] = {}

    def note_ticks(self, joint: str, ticks: int) -> None:
        """Record a position read elsewhere (torque-on), used until the first cycle's reading."""
        self._ticks[joint] = ticks

    def read(self) -> PresentState:
        """Read one cycle (see the module docstring).

        Raises:
            ServoNotResponding: A servo has been silent for longer than ``comm_fault_timeout_s``.
            ServoHardwareError: A servo's alert bit or Hardware_Error_Status is set.
        """
        io, bus = self.io, self.rig.bus
        res = io.read_block([s.id for s in self.rig.servos], self.block, bus.retries)
        now = io.now_s()
        stale = []
        for spec in self.rig.servos:
            data = res.data.get(spec.id)
            if data is None:
                stale.append(spec.joint)
                continue
            self._ticks[spec.joint] = fold_ticks(signed32(int.from_bytes(data[-4:], "little")))
            if bus.read_velocity:
                vel = int.from_bytes(data[:4], "little")
                self._velocities[spec.joint] = self._mappers[spec.joint].rad_s_from_velocity(vel)
            if res.errors.get(spec.id, 0) & ALERT_BIT:
                self._raise_hardware_error(spec, self._read_status(spec))
        for spec in self.rig.servos:
            h = self._health[spec.id]
            if h.silent_s(now) > bus.comm_fault_timeout_s:
                text = io.result_text(h.last_failure)
                raise ServoNotResponding(spec.id, spec.joint, h.silent_s(now), text)
        self._poll_hardware_error(now)
        return PresentState(
            t_s=now,
            positions_rad={
                j: (m.rad_from_ticks(self._ticks[j]) if j in self._ticks else math.nan)
                for j, m in self._mappers.items()
            },
            ticks=dict(self._ticks),
            velocities_rad_s=dict(self._velocities),
            stale=tuple(stale),
        )

    def hardware_errors(self) -> dict[str, tuple[str, ...]]:
        """Read every servo's Hardware_Error_Status now: joint -> words (empty if fine)."""
        return {s.joint: hardware_error_words(self._read_status(s)) for s in self.rig.servos}

    def _read_status(self, spec: ServoSpec) -> int:
        reg = self._tables[spec.id]["Hardware_Error_Status"]
        value, _, _ = self.io.try_read(spec.id, reg)
        status = value or 0
        self._health[spec.id].hardware_error_status = status
        return status

    def _raise_hardware_error(self, spec: ServoSpec, status: int) -> None:
        raise ServoHardwareError(spec.id, spec.joint, status, hardware_error_words(status))

    def _poll_hardware_error(self, now: float) -> None:
        # At most one extra transaction per cycle: the servo whose poll is most overdue.
        due = min(self.rig.servos, key=lambda s: self._next_poll_s.get(s.id, -math.inf))
        if self._next_poll_s.get(due.id, -math.inf) > now:
            return
        self._next_poll_s[due.id] = now + self.rig.bus.health_poll_s
        status = self._read_status(due)
        if status:
            self._raise_hardware_error(due, status)
