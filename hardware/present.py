"""Reading the arm each cycle: one Sync Read, decoded per joint, with fault detection.

Per cycle: a Sync Read of Present_Position (or Present_Velocity..Present_Position) with retries
and per-servo fallback (`ServoIO.read_block`); every reply's error byte is checked for the alert
bit; a servo silent for longer than ``comm_fault_timeout_s`` raises; and every ``health_poll_s``
(0.1 s by default) one extra Sync Read of Torque_Enable..Hardware_Error_Status (7 bytes a servo)
finds hardware errors and servos that rebooted or browned out (torque off behind the host's
back). Models without Hardware_Error_Status (AX/MX on 1.0 firmware) show an alarm in the error bits
of every status packet; `ServoIO.alarm_bits` keeps them, and the status read is Torque_Enable only.
Each raise names its servo, so the bus can keep it out of the exit path.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping

from armik_hardware.control_table import ModelTable, Register
from armik_hardware.errors import (
    PortLost,
    RigError,
    ServoHardwareError,
    ServoNotResponding,
    ServoTorqueLost,
)
from armik_hardware.health import ALERT_BIT, ServoHealth
from armik_hardware.mapping import JointMapper
from armik_hardware.modes import present_ticks
from armik_hardware.register_map import RegisterMap, register_map
from armik_hardware.rig import Rig, ServoSpec
from armik_hardware.servo_bus import PresentState
from armik_hardware.servo_io import ServoIO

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


def _shared_role(
    maps: Mapping[int, RegisterMap], role: str, source: str, *, optional: bool = False
) -> Register | None:
    """The register of a role, the same in every model of the rig (None: no model has it).

    Raises:
        RigError: Some models have it and some do not, or they disagree on where it is.
    """
    regs = {m.reg(role) if m.has(role) else None for m in maps.values()}
    if regs == {None} and optional:
        return None
    if None in regs or len(regs) != 1:
        raise RigError(
            source, "servo.*.model", f"the rig's models disagree on their {role} register"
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

    Attributes:
        torque_expected: The servos should be holding (set by the bus while torque is on): a
            servo reading Torque_Enable = 0 then raises `ServoTorqueLost`.
        comm_fault_timeout_s: A servo silent this long raises (the rig's value, or more when
            the measured round trip calls for a longer reply timeout).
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
        maps = {i: register_map(t.model_number) for i, t in tables.items()}
        self._units = maps
        pos = shared_register(tables, "Present_Position", rig.source)
        parts = [pos]
        vel_reg = None
        if rig.bus.read_velocity:
            vel_reg = _shared_role(maps, "present_velocity", rig.source)
        if vel_reg is not None:  # X: just before the position; AX/MX 1.0: just after it
            parts.append(vel_reg)
        start = min(r.address for r in parts)
        end = max(r.address + r.size for r in parts)
        self.block = Register("present", start, end - start)
        self._pos_at = slice(pos.address - start, pos.address - start + pos.size)
        vel = parts[-1]
        self._vel_at = slice(vel.address - start, vel.address - start + vel.size)
        torque = shared_register(tables, "Torque_Enable", rig.source)
        # Models without Hardware_Error_Status (AX/MX 1.0) report alarms in every status packet's
        # error bits instead: the status read is then Torque_Enable alone.
        error = _shared_role(maps, "hardware_error", rig.source, optional=True)
        end = torque.address + 1 if error is None else error.address + 1
        self.status_block = Register("status", torque.address, end - torque.address)
        self._error_reg = error
        self._torque_reg = torque
        self.torque_expected = False
        self.comm_fault_timeout_s = rig.bus.comm_fault_timeout_s
        self._ticks: dict[str, int] = {}
        self._velocities: dict[str, float] = {}
        self._next_status_s = -math.inf

    def note_ticks(self, joint: str, ticks: int) -> None:
        """Record a position read elsewhere (torque-on), used until the first cycle's reading."""
        self._ticks[joint] = ticks

    def read(self, servos: Collection[ServoSpec] | None = None) -> PresentState:
        """Read one cycle (see the module docstring).

        Args:
            servos: Read only these (default: all); the others keep their last reading and are
                not checked (the exit path reads the healthy joints only).

        Raises:
            ServoNotResponding: A servo has been silent for longer than ``comm_fault_timeout_s``.
            ServoHardwareError: A servo's alert bit or Hardware_Error_Status is set.
            ServoTorqueLost: A servo that should hold reads Torque_Enable = 0.
        """
        io, bus = self.io, self.rig.bus
        specs = self.rig.servos if servos is None else tuple(servos)
        res = io.read_block([s.id for s in specs], self.block, bus.retries)
        now = io.now_s()
        stale = []
        for spec in specs:
            data = res.data.get(spec.id)
            if data is None:
                stale.append(spec.joint)
                continue
            raw = int.from_bytes(data[self._pos_at], "little")
            self._ticks[spec.joint] = present_ticks(spec, raw)
            if bus.read_velocity:
                vel = int.from_bytes(data[self._vel_at], "little")
                self._velocities[spec.joint] = self._mappers[spec.joint].rad_s_from_velocity(vel)
            if res.errors.get(spec.id, 0) & ALERT_BIT:
                self._raise_hardware_error(spec, self._read_error_status(spec))
        silent = [s for s in specs if self._health[s.id].silent_s(now) > self.comm_fault_timeout_s]
        if len(silent) == len(specs) > 1:  # not one servo: the bus (adapter, cable, power)
            quiet_ms = min(self._health[s.id].silent_s(now) for s in specs) * 1e3
            raise PortLost(
                str(io.port.getPortName()), f"no servo on it has answered for {quiet_ms:.0f} ms"
            )
        if silent:
            h = self._health[silent[0].id]
            raise ServoNotResponding(
                silent[0].id, silent[0].joint, h.silent_s(now), io.result_text(h.last_failure)
            )
        if now >= self._next_status_s:
            self._next_status_s = now + bus.health_poll_s
            self.check_status([s for s in specs if s.joint not in stale])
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

    def check_status(self, servos: Collection[ServoSpec]) -> None:
        """One Sync Read of Torque_Enable..Hardware_Error_Status: errors, reboots, brown-outs.

        A servo that rebooted (a brown-out restarts it too) comes back with its RAM at power-up
        values: torque off, so the joint is limp, and no status byte says so. Reading
        Torque_Enable is the only way to find out. Servos silent this cycle are not asked (each
        would cost a timeout): the silence check watches them.

        Raises:
            ServoHardwareError: A servo's Hardware_Error_Status is set.
            ServoTorqueLost: A servo that should hold reads Torque_Enable = 0.
        """
        if not servos:
            return
        res = self.io.read_block([s.id for s in servos], self.status_block, 0)
        for spec in servos:
            data = res.data.get(spec.id)
            if data is None:
                continue
            status = data[-1] if self._error_reg is not None else self.io.alarm_bits(spec.id)
            self._health[spec.id].hardware_error_status = status
            if status:
                self._raise_hardware_error(spec, status)
        for spec in servos:
            data = res.data.get(spec.id)
            if data is not None and self.torque_expected and data[0] == 0:
                raise ServoTorqueLost(spec.id, spec.joint)

    def hardware_errors(self) -> dict[str, tuple[str, ...]]:
        """Every servo's Hardware_Error_Status now, as words (empty if fine or unanswered).

        One Sync Read (with the per-servo fallback), not a read per servo: connect asks it of
        every servo before anything else.
        """
        reg = self._torque_reg if self._error_reg is None else self._error_reg
        res = self.io.read_block([s.id for s in self.rig.servos], reg, 0)
        words = {}
        for spec in self.rig.servos:
            data = res.data.get(spec.id)
            status = data[0] if data else 0
            if self._error_reg is None:  # the alarm bits of that reply's status packet
                status = self.io.alarm_bits(spec.id) if data else 0
            self._health[spec.id].hardware_error_status = status
            words[spec.joint] = self._units[spec.id].error_words(status)
        return words

    def _read_error_status(self, spec: ServoSpec) -> int:
        units = self._units[spec.id]
        if not units.has("hardware_error"):  # the alarm bits of the status packet just read
            status = self.io.alarm_bits(spec.id)
            self._health[spec.id].hardware_error_status = status
            return status
        value, _, _ = self.io.try_read(spec.id, units.reg("hardware_error"))
        status = value or 0
        self._health[spec.id].hardware_error_status = status
        return status

    def _raise_hardware_error(self, spec: ServoSpec, status: int) -> None:
        words = self._units[spec.id].error_words(status)
        torque, _, _ = self.io.try_read(spec.id, self._torque_reg)  # does it still hold?
        holding = None if torque is None else torque == 1
        raise ServoHardwareError(spec.id, spec.joint, status, words, holding)
