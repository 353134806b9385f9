"""`DynamixelBus`: the rig's servos behind one sync write and one sync read per cycle.

Life cycle (dynamixel.md §7)::

    with DynamixelBus(rig) as bus:        # open, check IDs/models, configure (torque off)
        bus.torque_on()                   # present -> goal -> torque on -> verify, then watchdog
        while running:
            sent = bus.write_goals(goals_rad)     # clamped, rate-limited; returns what was sent
            state = bus.read_present()            # positions, stale joints; raises on a fault
    # exit: the rig's torque policy, on every path (normal, exception, SIGTERM)

Faults raise (the loop stops and the exit path applies the torque policy): a servo silent for
longer than ``comm_fault_timeout_s`` raises `ServoNotResponding`; an alert bit or a non-zero
Hardware_Error_Status raises `ServoHardwareError`. A single lost or garbled reply does not raise:
the sync read is retried, then per-servo reads name the servo, and its reading is marked stale.
Everything runs on the caller's thread; the bus is not thread-safe (nor is the SDK).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from types import TracebackType
from typing import TYPE_CHECKING

from dynamixel_sdk import PortHandler

from hardware.configure import check_models, configure_servo
from hardware.control_table import Register, model_table
from hardware.errors import BusError, CommError, ServoMismatchError
from hardware.health import ServoHealth, ServoHealthSnapshot
from hardware.mapping import JointCommandResult, JointMapper
from hardware.port import check_latency_timer, open_port
from hardware.present import PresentReader, shared_register
from hardware.rig import Rig, ServoSpec
from hardware.scan import ScanResult, broadcast_scan
from hardware.servo_bus import PresentState, ServoBus
from hardware.servo_io import ServoIO
from hardware.sigterm import SigtermGuard
from hardware.torque import TorqueSwitch
from hardware.torque_policy import apply_torque_policy

__all__ = ["DynamixelBus"]

logger = logging.getLogger(__name__)

_NOT_OPEN = "the bus is not open: call connect() (or use `with DynamixelBus(...)`)"


class DynamixelBus:
    """A rig's Dynamixel servos on one serial bus (Protocol 2.0, dynamixel-sdk underneath).

    Args:
        rig: The rig (servos, bus settings, torque policy).
        port_handler: An already open `dynamixel_sdk.PortHandler` (e.g. the simulator's); by
            default the bus opens ``rig.bus.port`` itself and closes it on exit.
        sleep: How to wait one cycle while moving to rest (injectable for simulated time).
        handle_sigterm: In the main thread, turn SIGTERM into `SystemExit` while the bus is open
            as a context manager, so that the exit path runs.
    """

    def __init__(
        self,
        rig: Rig,
        *,
        port_handler: PortHandler | None = None,
        sleep: Callable[[float], object] = time.sleep,
        handle_sigterm: bool = True,
    ) -> None:
        self.rig = rig
        self.sleep = sleep
        self._port = port_handler
        self._own_port = port_handler is None
        self._sigterm = SigtermGuard(enabled=handle_sigterm)
        self._tables = {s.id: model_table(s.model) for s in rig.servos}
        self._goal_reg = shared_register(self._tables, "Goal_Position", rig.source)
        self._mappers = {s.joint: JointMapper(s) for s in rig.servos}
        self._health: dict[int, ServoHealth] = {}
        self._io: ServoIO | None = None
        self._configured = False
        self._switch: TorqueSwitch | None = None
        self._last_write_s: float | None = None
        self._reader: PresentReader | None = None
        self._closed_at_s = 0.0

    # -- state -------------------------------------------------------------------------------

    @property
    def joints(self) -> tuple[str, ...]:
        """Joint names, in rig order."""
        return self.rig.joints

    @property
    def io(self) -> ServoIO:
        """Transactions on the open port.

        Raises:
            BusError: The bus is not open.
        """
        if self._io is None:
            raise BusError(_NOT_OPEN)
        return self._io

    @property
    def torque_enabled(self) -> bool:
        """True once `torque_on` has started (even if it failed half-way) and until `torque_off`."""
        return self._switch is not None and self._switch.enabled

    @property
    def configured(self) -> bool:
        """True once `configure` has succeeded."""
        return self._configured

    def mapper(self, joint: str) -> JointMapper:
        """The joint↔tick mapper of a joint (limits, counters)."""
        return self._mappers[joint]

    def health(self) -> dict[str, ServoHealthSnapshot]:
        """Per-joint comm and hardware-error counters (a copy; still available after close)."""
        now = self._io.now_s() if self._io is not None else self._closed_at_s
        return {h.joint: h.snapshot(now) for h in self._health.values()}

    def _reg(self, spec: ServoSpec, name: str) -> Register:
        return self._tables[spec.id][name]

    # -- connect -----------------------------------------------------------------------------

    def open(self) -> None:
        """Open the port (unless one was given), check its USB latency timer, reset counters.

        Raises:
            PortOpenError: The port could not be opened (the message says what to do next).
        """
        bus = self.rig.bus
        if self._port is None:
            self._port = open_port(bus.port, bus.baud)
        check_latency_timer(str(self._port.getPortName()), bus.latency_timer_max_ms)
        self._health = {}
        self._io = ServoIO(self._port, self._health, bus.retries, bus.rx_timeout_s)
        now = self._io.now_s()
        self._health.update({s.id: ServoHealth(s.id, s.joint, now) for s in self.rig.servos})
        self._reader = PresentReader(self.rig, self._io, self._tables, self._mappers, self._health)
        self._switch = TorqueSwitch(self.rig, self._io, self._tables, self._mappers, self._reader)

    def connect(self) -> None:
        """Open the port, check every configured ID and model, and configure the servos.

        Raises:
            PortOpenError: The port could not be opened.
            ServoMismatchError: A servo is missing, of the wrong model, or failed read-back.
            CommError: A servo stopped answering during configuration.
        """
        if self._io is None:
            self.open()
        self.verify_ids()
        self.configure()

    def ping(self, servo_id: int) -> int | None:
        """The model number of a servo, or None if it does not answer."""
        model, _ = self.io.ping(servo_id)
        return model

    def scan(self) -> list[ScanResult]:
        """Broadcast-ping the bus: every servo that answers, by ID.

        Raises:
            CommError: The scan failed at the protocol level.
        """
        return broadcast_scan(self.io.port)

    def verify_ids(self) -> None:
        """Check that every configured ID answers with the configured model.

        Raises:
            ServoMismatchError: Names each missing or wrong servo.
        """
        problems = check_models(self.io, self.rig.servos)
        if problems:
            raise ServoMismatchError(
                f"servos do not match the rig {self.rig.source} "
                f"(list the bus with `armik scan --port {self.io.port.getPortName()}`)",
                problems,
            )

    def configure(self) -> None:
        """Turn torque off and write and verify each servo's configuration (`hardware.configure`).

        Raises:
            ServoMismatchError: A register did not read back as written.
            CommError: A servo stopped answering.
        """
        for spec in self.rig.servos:
            on, _ = self.io.read(spec.id, self._reg(spec, "Torque_Enable"))
            if on:
                logger.warning(
                    "ID %d (%s) had torque on at connect: turning it off to configure "
                    "(the joint goes limp)",
                    spec.id,
                    spec.joint,
                )
        self.torque_off()
        self._configured = False
        problems: list[str] = []
        for spec in self.rig.servos:
            problems += configure_servo(self.io, spec, self._tables[spec.id])
        if problems:
            raise ServoMismatchError("servo configuration failed", problems)
        for spec in self.rig.servos:  # fresh mappers (unseeded), in place: the reader shares them
            mapper = JointMapper(spec)
            # configure_servo wrote these into Min/Max_Position_Limit and read them back
            mapper.set_servo_limits(*mapper.joint_limits_ticks)
            self._mappers[spec.joint] = mapper
        self._configured = True

    # -- torque ------------------------------------------------------------------------------

    def torque_on(self) -> None:
        """Enable torque without a jump (`hardware.torque.TorqueSwitch.on`).

        Raises:
            BusError: The bus is not configured.
            ServoMismatchError: A joint is outside its limits (move it by hand), or a register
                did not read back as written.
            CommError: A servo stopped answering.
        """
        if not self._configured:
            raise BusError("configure the bus before torque_on() (connect() does)")
        switch = self._switch_or_raise()
        switch.on()
        # Counted from the first servo's watchdog: if arming the rest took longer than the
        # watchdog, the first write_goals checks for trips instead of sending goals into them.
        armed = switch.watchdog_armed_s
        self._last_write_s = armed if armed is not None else self.io.now_s()

    def torque_off(self) -> None:
        """Disable torque on every servo (each one tried, even if another fails).

        Raises:
            BusError: The bus is not open.
            CommError: Some servo could not be reached (the others are off).
        """
        self._last_write_s = None
        self._switch_or_raise().off()

    def disable_watchdog(self) -> None:
        """Write Bus_Watchdog = 0 on every servo (best effort), so that they hold indefinitely.

        Raises:
            BusError: The bus is not open.
        """
        self._switch_or_raise().disable_watchdog()

    def _switch_or_raise(self) -> TorqueSwitch:
        if self._switch is None:
            raise BusError(_NOT_OPEN)
        return self._switch

    def reboot(self, servo_id: int) -> None:
        """Reboot one servo (clears a hardware-error shutdown). Only on explicit request.

        The servo comes back with torque off and RAM reset: call `configure` and `torque_on`
        again before streaming.

        Raises:
            CommError: The reboot instruction was not acknowledged.
        """
        result, _ = self.io.ph.reboot(self.io.port, servo_id)
        self.io.port.is_using = False
        if result != 0:
            raise CommError(f"reboot of servo ID {servo_id} failed: {self.io.result_text(result)}")
        self._configured = False
        self._switch_or_raise().forget()
        logger.warning("servo ID %d rebooted: configure() and torque_on() again", servo_id)

    # -- the cycle ---------------------------------------------------------------------------

    def write_goals(
        self, goals_rad: Mapping[str, float], dt_s: float | None = None
    ) -> dict[str, JointCommandResult]:
        """Clamp and rate-limit one cycle's joint goals and send them in one Sync Write.

        Args:
            goals_rad: Joint name -> goal, radians. Joints left out hold their last goal.
            dt_s: Time since the previous write, seconds; by default measured on the bus clock
                and capped at two nominal cycles (so a stall never allows a big step).

        Returns:
            Joint name -> what was actually sent (ticks, radians, active clamps).

        Raises:
            BusError: Torque is off.
            ValueError: A joint name the rig does not drive.
            CommError: The instruction could not be sent.
            ServoWatchdogTripped: The gap since the last write exceeded the bus watchdog and
                some servo tripped (it stopped and ignores goals).
        """
        if not self.torque_enabled:
            raise BusError("torque is off: call torque_on() before write_goals()")
        unknown = set(goals_rad) - set(self._mappers)
        if unknown:
            raise ValueError(f"unknown joints {sorted(unknown)}; the rig drives {self.joints}")
        now = self.io.now_s()
        last = now if self._last_write_s is None else self._last_write_s
        watchdog_s = self.rig.bus.watchdog_timeout_s
        if watchdog_s and now - last >= watchdog_s:
            self._switch_or_raise().check_watchdog(now - last)
        if dt_s is None:
            dt_s = min(max(now - last, 0.0), 2.0 * self.rig.bus.cycle_s)
        sent = {
            joint: (mapper.command(goals_rad[joint], dt_s) if joint in goals_rad else mapper.hold())
            for joint, mapper in self._mappers.items()
        }
        self.io.sync_write(
            self._goal_reg, {self.rig.servo(j).id: r.sent_ticks for j, r in sent.items()}
        )
        self._last_write_s = now
        return sent

    def read_present(self) -> PresentState:
        """One Sync Read of present positions (and velocities), with per-servo error bytes.

        Returns:
            The reading; joints whose reply failed this cycle are listed as stale.

        Raises:
            BusError: The bus is not open.
            ServoNotResponding: A servo has been silent for longer than ``comm_fault_timeout_s``.
            ServoHardwareError: A servo's alert bit or Hardware_Error_Status is set.
        """
        return self._reader_or_raise().read()

    def hardware_errors(self) -> dict[str, tuple[str, ...]]:
        """Read every servo's Hardware_Error_Status now: joint -> words (empty if fine).

        Raises:
            BusError: The bus is not open.
        """
        return self._reader_or_raise().hardware_errors()

    def _reader_or_raise(self) -> PresentReader:
        if self._reader is None:
            raise BusError(_NOT_OPEN)
        return self._reader

    # -- exit --------------------------------------------------------------------------------

    def close(self) -> None:
        """Apply the torque policy (if configured) and close the port if the bus opened it.

        Raises:
            BusError: The torque policy could not be applied (the port is closed anyway).
        """
        try:
            if self._io is not None and self._configured:
                self._io.release_port()
                apply_torque_policy(self)
        finally:
            if self._io is not None:
                self._closed_at_s = self._io.now_s()
            if self._own_port and self._port is not None:
                self._port.closePort()
                self._port = None
            self._io = None
            self._reader = None
            self._switch = None

    def __enter__(self) -> DynamixelBus:
        self._sigterm.install()
        try:
            self.connect()
        except BaseException:
            self._exit_quietly()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            try:
                self.close()
            finally:
                self._sigterm.restore()
        else:
            logger.error("leaving the bus on %s: applying torque policy", exc_type.__name__)
            self._exit_quietly()

    def _exit_quietly(self) -> None:
        try:
            self.close()
        except BusError as err:  # the original exception matters more; keep this one in the log
            logger.error("torque policy on exit failed: %s", err)
        finally:
            self._sigterm.restore()


if TYPE_CHECKING:  # mypy checks here that DynamixelBus satisfies the ServoBus protocol

    def _is_servo_bus(bus: DynamixelBus) -> ServoBus:
        return bus
