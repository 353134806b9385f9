"""A simulated Protocol 1.0 firmware servo: AX-12A/18A, MX-28/64/106 on 1.0 firmware.

The control table comes from ``models.toml`` (`armik_hardware.model_data`); the bus semantics
(Status Return Level, Return Delay Time, Reg Write/Action, reply order) are `SimServo`'s. What
differs from the X series, after the eManual AX/MX pages:

* No Operating_Mode: CW_Angle_Limit = CCW_Angle_Limit = 0 is wheel mode (Moving_Speed sets the
  speed), anything else joint mode with the goal between the two limits. A goal outside them
  is refused with the Angle Limit bit.
* MX multi-turn mode: both limits 4095 (eManual "CW/CCW Angle Limit" of the MX 1.0 pages). Goal
  Position then runs -28 672 … 28 672 (seven turns either way), signed, and
  ``Present Position = real position / Resolution_Divider + Multi_Turn_Offset``; the goal is read
  the same way. Both registers are ignored in the other modes. The count is not kept through a
  power cycle here (the manual does not say what the firmware does).
* Moving_Speed 0 means "as fast as the motor goes" (`LegacyModel.max_rpm`), 1–1023 is the speed
  in `LegacyModel.speed_rpm` units. Present_Speed and Present_Load are sign-magnitude: bit 10 set
  means the clockwise (decreasing-position) direction.
* EEPROM (addresses below `LegacyModel.eeprom_end`) stays writable with torque on; Lock = 1
  locks it until power-off.
* There is no Hardware_Error_Status register: an alarm (overload, overheating, voltage) shows in
  the error bits of every status packet while it lasts; bits enabled in Shutdown also take the
  torque off. A reboot or power cycle clears it.
* Position does not fold at power-on: the AX/MX 1.0 encoder is absolute over one turn.
"""

from __future__ import annotations

import math

from armik_hardware.model_data import LegacyModel, legacy_models
from armik_hardware.protocol import ErrorCode
from armik_hardware.protocol1 import ErrorBit
from armik_hardware.sim.access import ServoFlags
from armik_hardware.sim.device import SimServo
from armik_hardware.sim.memory import Memory
from armik_hardware.sim.motion import step_position, step_velocity
from armik_hardware.sim.servo_model import Shaft

__all__ = ["LegacyServo", "LegacyShaft", "MULTI_TURN_LIMIT", "MULTI_TURN_SPAN", "goal_written"]

_CW_BIT = 0x400
_MAGNITUDE = 0x3FF
_HOLDING_LOAD = 8  # 0.8 % while holding; SimServo then writes the electrical model's load
MULTI_TURN_LIMIT = 4095
"""CW and CCW Angle Limit both at this value select MX multi-turn mode."""
MULTI_TURN_SPAN = 28_672
"""Goal/Present Position range in multi-turn mode: ±7 turns of 4096."""


class LegacyShaft(Shaft):
    """The shaft of a Protocol 1.0 firmware servo (no reverse bit, homing offset or folding).

    Args:
        memory: The servo's registers.
        model: Resolution and speed units of the model.
    """

    def __init__(self, memory: Memory, model: LegacyModel) -> None:
        super().__init__(memory)
        self.model = model

    @property
    def ticks_per_rev(self) -> float:
        """Position ticks per shaft turn (AX, XL-320: 1024 over 300°, so 1228.8)."""
        return self.model.ticks_per_rev

    @property
    def direction(self) -> int:
        """Always 1: Protocol 1.0 firmware has no reverse bit."""
        return 1

    def _ticks_s(self, rpm: float) -> float:
        return rpm * self.model.ticks_per_rev / 60.0

    def _units(self, ticks_s: float) -> int:
        return round(abs(ticks_s) * 60.0 / (self.model.ticks_per_rev * self.model.speed_rpm))

    @property
    def wheel_mode(self) -> bool:
        """True when both angle limits are 0 (endless turn, Moving_Speed drives)."""
        mem = self.memory
        return mem.get("CW_Angle_Limit") == 0 and mem.get("CCW_Angle_Limit") == 0

    @property
    def multi_turn(self) -> bool:
        """True in MX multi-turn mode: both angle limits 4095 on a model with a turn offset."""
        mem = self.memory
        return (
            mem.has("Multi_Turn_Offset")
            and mem.get("CW_Angle_Limit") == MULTI_TURN_LIMIT
            and mem.get("CCW_Angle_Limit") == MULTI_TURN_LIMIT
        )

    def _scale(self) -> tuple[int, int]:
        # (divider, offset) between shaft ticks and the position registers; (1, 0) but in
        # multi-turn mode, where Resolution_Divider and Multi_Turn_Offset apply.
        if not self.multi_turn:
            return 1, 0
        mem = self.memory
        return max(1, mem.get_or("Resolution_Divider", 1)), mem.get_or("Multi_Turn_Offset", 0)

    @property
    def present(self) -> int:
        """Present Position register value (0 … position_max; multi-turn: ±28 672)."""
        divider, offset = self._scale()
        if self.multi_turn:
            value = math.floor(self.motion.position_ticks / divider) + offset
            return max(-MULTI_TURN_SPAN, min(MULTI_TURN_SPAN, value))
        return max(0, min(self.model.position_max, round(self.motion.position_ticks)))

    def place(self, present: int) -> None:
        """Move the shaft (instantly, at rest) so Present Position reads `present`."""
        self.motion.position_ticks = self.shaft_from_position(present)
        self.motion.velocity_ticks_s = 0.0
        self.hold = None

    def shaft_from_position(self, position: float) -> float:
        """Shaft ticks for a position register value (the same number but in multi-turn)."""
        divider, offset = self._scale()
        return float((position - offset) * divider)

    def fold(self) -> None:
        """Nothing to fold: the position is absolute over the range."""

    def target(self) -> float:
        """Where the shaft is heading (joint mode), as a position register value."""
        if self.hold is not None:
            return self.hold
        mem = self.memory
        if self.multi_turn:
            return self.shaft_from_position(mem.get("Goal_Position"))
        low, high = mem.get("CW_Angle_Limit"), mem.get("CCW_Angle_Limit")
        return float(max(low, min(high, mem.get("Goal_Position"))))

    def plan_move(self, goal: int) -> None:
        """A new goal ends any hold."""
        self.hold = None

    def advance(self, dt_s: float, *, torque_on: bool) -> None:
        """Drive the shaft for `dt_s` seconds under the goal (joint mode) or speed (wheel)."""
        if dt_s <= 0.0:
            return
        if not torque_on:
            self.stop()
            return
        speed = self.memory.get("Moving_Speed")
        magnitude = speed & _MAGNITUDE
        if self.wheel_mode and self.hold is None:
            sign = -1.0 if speed & _CW_BIT else 1.0
            target = sign * self._ticks_s(magnitude * self.model.speed_rpm)
            step_velocity(self.motion, target, math.inf, dt_s)
            return
        rpm = magnitude * self.model.speed_rpm if magnitude else self.model.max_rpm
        step_position(self.motion, self.target(), self._ticks_s(rpm), math.inf, dt_s)

    def refresh(self, *, torque_on: bool, registered: bool, now_s: float) -> None:
        """Write Present_Position/Speed/Load, Moving and Registered from the shaft state."""
        mem = self.memory
        velocity = self.motion.velocity_ticks_s
        cw = _CW_BIT if velocity < 0 else 0
        mem.set("Present_Position", self.present)
        mem.set("Present_Speed", min(_MAGNITUDE, self._units(velocity)) | cw)
        mem.set_if("Present_Load", (_HOLDING_LOAD | cw) if torque_on else 0)
        moving = abs(velocity) > 1e-6 or (
            torque_on and not self.wheel_mode and abs(self.target() - self.present) >= 1
        )
        mem.set_if("Moving", int(moving))
        mem.set_if("Registered", int(registered))


def goal_written(memory: Memory, address: int, data: bytes) -> int | None:
    """The Goal_Position a write of ``data`` at ``address`` carries whole, or None."""
    goal = memory.table["Goal_Position"]
    if address <= goal.address and address + len(data) >= goal.address + goal.size:
        at = goal.address - address
        return int.from_bytes(data[at : at + goal.size], "little")
    return None


class LegacyServo(SimServo):
    """A stateful AX or MX servo on Protocol 1.0 firmware (model from ``models.toml``).

    Takes `SimServo`'s arguments; the model must be one of the Protocol 1.0 firmware models
    (``"ax-12a"``, ``"ax-18a"``, ``"mx-28-p1"``, ``"mx-64-p1"``, ``"mx-106-p1"``).

    Raises:
        ValueError: The model is not a Protocol 1.0 firmware model.
    """

    _required = ("ID", "Torque_Enable", "Goal_Position", "Present_Position", "Moving_Speed")
    _alarm = 0

    def _make_shaft(self) -> Shaft:
        model = legacy_models().get(self.memory.table.model_number)
        if model is None or model.name != self.memory.table.model_name or model.protocol != 1.0:
            raise ValueError(
                f"model {self.memory.table.model_name} is not a Protocol 1.0 firmware model "
                "(ax-12a, ax-18a, mx-28-p1, mx-64-p1, mx-106-p1)"
            )
        return LegacyShaft(self.memory, model)

    @property
    def hardware_error_bits(self) -> int:
        """Alarm bits in effect (Protocol 1.0 error-bit positions: 0 voltage, 2 heat, 5 load).

        The voltage bit is live, not latched: set while the supply lies outside
        Min/Max_Voltage_Limit (AX-12A eManual, Input Voltage Error), in every status packet.
        """
        volts = round(self.electrical.supply_v * 10.0)
        low = self.memory.get_or("Min_Voltage_Limit", 0)
        high = self.memory.get_or("Max_Voltage_Limit", 255)
        return self._alarm | (int(ErrorBit.VOLTAGE) if not low <= volts <= high else 0)

    @property
    def alert(self) -> bool:
        """True while an alarm is latched."""
        return self._alarm != 0

    def _boot(self) -> None:
        self._alarm = 0
        super()._boot()

    def raise_hardware_error(self, bits: int) -> None:
        """Latch alarm bits; a bit enabled in Shutdown also turns torque off."""
        with self._lock:
            self.update(self._clock())
            self._alarm |= bits
            if self._alarm & self.memory.get_or("Shutdown", 0) and self.torque_enabled:
                self.memory.set("Torque_Enable", 0)
                self._shaft.stop()
                self._record(False, "shutdown")

    def _flags(self) -> ServoFlags:
        # EEPROM is locked by the Lock register, not by torque; no modes, no watchdog.
        return ServoFlags(
            torque_on=self.memory.get_or("Lock", 0) == 1, mode=-1, watchdog_tripped=False
        )

    def write_bytes(self, address: int, data: bytes) -> ErrorCode:
        """Serve a Write; a joint-mode goal outside the angle limits is an Angle Limit error."""
        value = goal_written(self.memory, address, data)
        if value is not None:
            low = self.memory.get("CW_Angle_Limit")
            high = self.memory.get("CCW_Angle_Limit")
            multi_turn = isinstance(self._shaft, LegacyShaft) and self._shaft.multi_turn
            if (low, high) != (0, 0) and not multi_turn and not low <= value <= high:
                return ErrorCode.DATA_LIMIT
        return super().write_bytes(address, data)

    def _on_torque(self, old: bool, new: bool) -> None:
        if new and not old and self._alarm & self.memory.get_or("Shutdown", 0):
            self.memory.set("Torque_Enable", 0)
            return
        super()._on_torque(old, new)
