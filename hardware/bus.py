"""`DynamixelBus`: the rig's servos behind one sync write and one sync read per cycle.

Life cycle (docs/dynamixel.md, 'Life cycle of a session')::

    with DynamixelBus(rig) as bus:        # open + lock the port, check IDs/models, configure
        bus.torque_on()                   # present -> goal -> torque on -> verify, then watchdog
        while running:
            sent = bus.write_goals(goals_rad)     # clamped, rate-limited; returns what was sent
            state = bus.read_present()            # positions, stale joints; raises on a fault
    # exit: the rig's torque policy, on every path (normal, exception, SIGTERM)

A real arm has gravity, so the bus never takes torque off a holding joint behind the user's back:

* servos found holding at connect (torque on: a previous run ended with ``hold``) keep holding;
  only their RAM is configured. If one needs an EEPROM change the bus refuses, naming it, unless
  it was asked to lower the arm to rest under control first (``lower_to_configure``);
* a fault names its servos (`ServoFault.servo_ids`); from then on the bus leaves them alone and
  the exit path applies the torque policy to the healthy ones only (`armik_hardware.torque_policy`).

Faults raise (the loop stops and the exit path applies the torque policy): a servo silent for
longer than ``comm_fault_timeout_s`` raises `ServoNotResponding`; an alert bit or a non-zero
Hardware_Error_Status raises `ServoHardwareError`; a servo that rebooted or browned out (found by
the status read every ``health_poll_s``) raises `ServoTorqueLost`. A single lost or garbled
reply does not raise: the sync read is retried, then per-servo reads name the servo, and its
reading is marked stale. Everything runs on the caller's thread; the bus is not thread-safe (nor
is the SDK).
"""

from __future__ import annotations

import dataclasses
import logging
import statistics
import time
from collections.abc import Callable, Iterable, Mapping
from types import TracebackType
from typing import TYPE_CHECKING

from armik_hardware.adopt import REVERSE_BIT, adopted_spec
from armik_hardware.configure import check_models, configure_servo, eeprom_changes
from armik_hardware.control_table import Register, model_table
from armik_hardware.eeprom_backup import EepromGuard
from armik_hardware.errors import (
    BusError,
    CommError,
    ServoFault,
    ServoMismatchError,
    ServoWatchdogTripped,
    after_hardware_error,
    left_limp,
)
from armik_hardware.health import ServoHealth, ServoHealthSnapshot
from armik_hardware.mapping import JointCommandResult, JointMapper, signed32
from armik_hardware.modes import needs_multi_turn, plan_turns
from armik_hardware.port import check_latency_timer, latency_advice, open_port
from armik_hardware.present import PresentReader, shared_register
from armik_hardware.register_map import register_map
from armik_hardware.rig import Rig, ServoSpec
from armik_hardware.scan import ScanResult, broadcast_scan
from armik_hardware.servo_bus import PresentState, ServoBus
from armik_hardware.servo_io import ServoIO
from armik_hardware.sigterm import SigtermGuard
from armik_hardware.telemetry import TelemetryMonitor, TelemetryPoller
from armik_hardware.torque import TorqueSwitch
from armik_hardware.torque_policy import (
    INTERRUPTED_LOWERING,
    apply_torque_policy,
    move_to_rest,
    release_at_rest,
)
from dynamixel_sdk import PortHandler

__all__ = ["DynamixelBus"]

logger = logging.getLogger(__name__)


def _never_raising(notify: Callable[[str], object]) -> Callable[[str], None]:
    """``notify`` with its errors logged and dropped, so telling never breaks the exit path."""

    def tell(text: str) -> None:
        try:
            notify(text)
        except Exception as err:  # the arm comes first: any display failure is only logged
            logger.debug("could not tell %r: %s", text, err)

    return tell


_NOT_OPEN = "the bus is not open: call connect() (or use `with DynamixelBus(...)`)"

SLOW_HEALTH_POLL_S = 0.1
"""Status reads farther apart than this leave a rebooted servo unnoticed for more than 0.2 s."""

SLOW_REPLY_S = 0.005
"""A ping slower than this means a slow adapter (an FTDI latency timer above 1 ms, most often)."""


class DynamixelBus:
    """A rig's Dynamixel servos on one serial bus (Protocol 2.0, dynamixel-sdk underneath).

    Args:
        rig: The rig (servos, bus settings, torque policy).
        port_handler: An already open `dynamixel_sdk.PortHandler` (e.g. the simulator's); by
            default the bus opens ``rig.bus.port`` itself and closes it on exit.
        sleep: How to wait one cycle while moving to rest (injectable for simulated time).
        handle_sigterm: In the main thread, turn SIGTERM into `SystemExit` while the bus is open
            as a context manager, so that the exit path runs.
        lower_to_configure: If a servo found holding needs an EEPROM change, lower the holding
            joints to the rest posture under control and turn their torque off there, then
            configure (instead of refusing).
        notify: Told, in a sentence, what the exit path does with the arm while it takes time
            (lowering it to rest); the command line shows it, so a pause is not a hang. An
            error it raises is logged and dropped: a terminal that has closed (writes fail
            with EIO) must not stop the arm being put down.
    """

    def __init__(
        self,
        rig: Rig,
        *,
        port_handler: PortHandler | None = None,
        sleep: Callable[[float], object] = time.sleep,
        handle_sigterm: bool = True,
        lower_to_configure: bool = False,
        notify: Callable[[str], object] | None = None,
    ) -> None:
        self.rig = rig
        self.lower_to_configure = lower_to_configure
        self.notify = _never_raising(notify) if notify is not None else (lambda text: None)
        self.sleep = sleep
        self._port = port_handler
        self._own_port = port_handler is None
        self._sigterm = SigtermGuard(enabled=handle_sigterm)
        rig.check_drivable()
        self._tables = {s.id: model_table(s.model) for s in rig.servos}
        self._goal_reg = shared_register(self._tables, "Goal_Position", rig.source)
        self._specs = {s.id: s for s in rig.servos}  # in the servos' terms (see `_adopt`)
        self._mappers = {s.joint: JointMapper(s) for s in rig.servos}
        self._health: dict[int, ServoHealth] = {}
        self._io: ServoIO | None = None
        self._configured = False
        self._switch: TorqueSwitch | None = None
        self._last_write_s: float | None = None
        self._reader: PresentReader | None = None
        self._closed_at_s = 0.0
        self._faulted: dict[int, str] = {}
        self._limp: set[int] = set()  # faulted servos known to have no torque (`limp`)
        self._watchdog_armed = False
        self._telemetry: TelemetryPoller | None = None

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

    @property
    def faulted(self) -> dict[str, str]:
        """Joints whose servo faulted this session -> why; the bus no longer commands them."""
        return {self.rig.servo_by_id(i).joint: why for i, why in self._faulted.items()}

    def active_servos(self) -> tuple[ServoSpec, ...]:
        """The servos the bus still drives: every servo but the faulted ones."""
        return tuple(s for s in self.rig.servos if s.id not in self._faulted)

    @property
    def limp(self) -> frozenset[str]:
        """Faulted joints known to have no torque (shut down, rebooted, never turned on).

        The others faulted may still hold their joint where it is (a silent servo, an error
        its Shutdown register leaves out): the torque policy keeps the other joints of their
        arm holding.
        """
        return frozenset(self.rig.servo_by_id(i).joint for i in self._limp)

    def mark_faulted(self, servos: Iterable[ServoSpec], why: str, limp: bool = False) -> None:
        """Stop driving some servos: no goals, no reads, no torque change from here on.

        ``limp``: their torque is known to be off (`limp`).
        """
        for spec in servos:
            self._faulted.setdefault(spec.id, why)
            if limp:
                self._limp.add(spec.id)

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
        if bus.health_poll_s > SLOW_HEALTH_POLL_S:
            logger.warning(
                "[bus] health_poll_s = %g s: a servo that reboots or browns out (its joint goes "
                "limp) is found only that late; %g s or less finds it within 0.2 s",
                bus.health_poll_s,
                SLOW_HEALTH_POLL_S,
            )
        self._health = {}
        self._io = ServoIO(
            self._port,
            self._health,
            bus.retries,
            bus.rx_timeout_s,
            protocol=bus.protocol,
            bulk_read=all(register_map(s.model).bulk_read for s in self.rig.servos),
        )
        # Non-destructive connect: each servo's EEPROM is backed up before the first write.
        self._io.eeprom_guard = EepromGuard(
            self._tables.get, context={"port": str(self._port.getPortName()), "baud": bus.baud}
        )
        now = self._io.now_s()
        self._health.update(
            {
                s.id: ServoHealth(s.id, s.joint, now, register_map(s.model).error_bits)
                for s in self.rig.servos
            }
        )
        self._reader = PresentReader(self.rig, self._io, self._tables, self._mappers, self._health)
        self._switch = TorqueSwitch(self.rig, self._io, self._tables, self._mappers, self._reader)
        self._telemetry = TelemetryPoller(self.rig, self._io, self._tables)

    def connect(self) -> None:
        """Open the port, check every configured ID and model, and configure the servos.

        Connecting twice is harmless: a configured bus is left as it is.

        Raises:
            PortOpenError: The port could not be opened, or another program holds it.
            ServoMismatchError: A servo is missing, of the wrong model, failed read-back, or
                holds the arm with torque on and needs an EEPROM change.
            CommError: A servo stopped answering during configuration.
        """
        if self._configured:
            logger.debug("connect(): already connected")
            return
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
        """Check that every configured ID answers with the configured model, and time the pings.

        A slow adapter (an FTDI latency timer at the 16 ms Linux default) makes every reply that
        much later; the reply timeout is then derived from the measured round trip, so that
        replies are not taken for lost ones, and a one-line warning says how to fix it.

        Raises:
            ServoMismatchError: Names each missing or wrong servo.
        """
        round_trips: list[float] = []
        problems = check_models(self.io, self.rig.servos, round_trips)
        if problems:
            raise ServoMismatchError(
                f"servos do not match the rig {self.rig.source} "
                f"(list the bus with `armik scan --port {self.io.port.getPortName()}`)",
                problems,
            )
        if round_trips:
            self._fit_timeouts(statistics.median(round_trips))

    def _fit_timeouts(self, round_trip_s: float) -> None:
        """Reply timeout from the median ping (one slow ping is a hiccup, not the adapter)."""
        bus, io, reader = self.rig.bus, self.io, self._reader_or_raise()
        needed_s = 2.0 * round_trip_s + 0.005
        if needed_s > bus.rx_timeout_s:
            io.rx_timeout_ms = needed_s * 1e3
            reader.comm_fault_timeout_s = max(bus.comm_fault_timeout_s, 3.0 * needed_s)
        # A ping (10 bytes out, 14 back) and an unconfigured servo's 0.5 ms return delay.
        expected_s = 24 * 10.0 / bus.baud + 0.0005
        silent_cycle_s = (2 + bus.retries) * io.rx_timeout_ms / 1e3
        if bus.watchdog_timeout_s and silent_cycle_s > bus.watchdog_timeout_s:
            logger.warning(
                "at %.0f ms per reply timeout, a servo that goes silent stalls a cycle for "
                "%.0f ms, longer than the %.0f ms bus watchdog: the healthy servos would stop "
                "too; lower the adapter's latency (%s) or raise [bus] watchdog_timeout_s",
                io.rx_timeout_ms,
                silent_cycle_s * 1e3,
                bus.watchdog_timeout_s * 1e3,
                latency_advice(str(io.port.getPortName())),
            )
        if round_trip_s - expected_s > SLOW_REPLY_S:
            port = str(io.port.getPortName())
            logger.warning(
                "replies take %.1f ms on %s (a USB latency timer above 1 ms?): reply timeout "
                "%.0f ms, fault after %.0f ms of silence; fix: %s",
                round_trip_s * 1e3,
                port,
                io.rx_timeout_ms,
                reader.comm_fault_timeout_s * 1e3,
                latency_advice(port),
            )

    def configure(self) -> None:
        """Write and verify each servo's configuration (`armik_hardware.configure`); torque kept.

        Servos with torque off are configured in full. Servos found holding (torque on) keep
        holding: goal = present, RAM settings only. If such a servo needs an EEPROM change, the
        bus refuses (one line naming the servo and the cells) or, with ``lower_to_configure``,
        first lowers the holding joints to rest under control and turns their torque off there.

        Raises:
            ServoMismatchError: A servo has a latched hardware error, a register did not read
                back as written, or a holding servo needs an EEPROM change.
            CommError: A servo stopped answering.
        """
        self._configured = False
        latched = self._reader_or_raise().hardware_errors()
        if any(latched.values()):
            supply_only = all(
                not words or register_map(self.rig.servo(j).model).only_supply_alarm(words)
                for j, words in latched.items()
            )
            if supply_only:  # AX/MX 1.0 flag it live in every reply: nothing is latched
                raise ServoMismatchError(
                    "the supply lies outside the servos' Min/Max_Voltage_Limit: fix the supply",
                    [
                        f"ID {self.rig.servo(j).id} ({j}): input voltage"
                        for j, w in latched.items()
                        if w
                    ],
                )
            torque = self._reg(self.rig.servos[0], "Torque_Enable")
            lines = []
            for joint, words in latched.items():
                if words:
                    spec = self.rig.servo(joint)
                    holds = self.io.read(spec.id, torque)[0] == 1
                    lines.append(
                        f"ID {spec.id} ({joint}): {', '.join(words)}; {after_hardware_error(holds)}"
                    )
            raise ServoMismatchError(
                "a servo has a latched hardware error (only a reboot clears it)", lines
            )
        keep = self._adopt()
        torque = self._reg(self.rig.servos[0], "Torque_Enable")
        holding = [s for s in self.rig.servos if self.io.read(s.id, torque)[0]]
        held_ids = [s.id for s in holding]
        keep = plan_turns(self.io, self.rig, self._specs, self._tables, keep, held_ids)
        changes = {
            s.id: eeprom_changes(self.io, self._specs[s.id], self._tables[s.id], **keep[s.id])
            for s in holding
        }
        blocked = [s for s in holding if changes[s.id]]
        if blocked and not self.lower_to_configure:
            raise ServoMismatchError(
                "servos hold the arm with torque on, and their EEPROM must change (armik writes "
                "EEPROM only with torque off); run again with --lower-to-configure to lower the "
                "arm to rest under control first, or support the arm and turn their torque off",
                [
                    f"ID {s.id} ({s.joint}): " + ", ".join(str(c) for c in changes[s.id])
                    for s in blocked
                ],
            )
        if blocked:
            self._lower_holding_joints(holding)
            holding = []
        if holding:
            logger.info(
                "%s found holding (torque on): kept holding, RAM settings only",
                ", ".join(f"ID {s.id} ({s.joint})" for s in holding),
            )
        problems: list[str] = []
        held = {s.id for s in holding}
        for spec in self.rig.servos:
            problems += configure_servo(
                self.io,
                self._specs[spec.id],
                self._tables[spec.id],
                holding=spec.id in held,
                **keep[spec.id],
            )
        if problems:
            raise ServoMismatchError("servo configuration failed", problems)
        self._fresh_mappers()
        for mapper in self._mappers.values():
            # configure_servo wrote these into Min/Max_Position_Limit and read them back
            mapper.set_servo_limits(*mapper.joint_limits_ticks)
        if self._telemetry is not None:
            self._telemetry.read_voltage_ranges(self.rig.servos)
        self._configured = True

    def _fresh_mappers(self) -> None:
        # Unseeded mappers, replaced in place: the reader and the switch share the dict.
        for spec in self.rig.servos:
            self._mappers[spec.joint] = JointMapper(self._specs[spec.id])

    def _adopt(self) -> dict[int, dict[str, int]]:
        """With ``[bus] adopt_calibration``: keep each servo's offset and reverse bit.

        Reads Homing_Offset and Drive_Mode, and puts the rig's entries in the servo's terms
        (`armik_hardware.adopt.adopted_spec`) for the mappers and the register plan.

        Returns:
            Per servo ID, the ``homing`` and ``drive_mode`` the plan keeps (0 without adopt).

        Raises:
            AdoptError: A servo's calibration cannot be folded into the mapping (one line).
        """
        self._specs = {s.id: s for s in self.rig.servos}
        keep = {s.id: {"homing": 0, "drive_mode": 0} for s in self.rig.servos}
        if not self.rig.bus.adopt_calibration:
            return keep
        for spec in self.rig.servos:
            if not register_map(spec.model).has("homing_offset"):
                continue  # AX/MX 1.0, XL-320: no offset or reverse bit to keep
            homing = signed32(self.io.read(spec.id, self._reg(spec, "Homing_Offset"))[0])
            drive = self.io.read(spec.id, self._reg(spec, "Drive_Mode"))[0] & REVERSE_BIT
            self._specs[spec.id] = adopted_spec(spec, homing, drive)
            keep[spec.id] = {"homing": homing, "drive_mode": drive}
            if homing or drive:
                logger.info(
                    "ID %d (%s): adopted Homing_Offset %d, Drive_Mode %d (zero_ticks %d -> %d)",
                    spec.id, spec.joint, homing, drive, spec.zero_ticks,
                    self._specs[spec.id].zero_ticks,
                )  # fmt: skip
        return keep

    def _lower_holding_joints(self, holding: list[ServoSpec]) -> None:
        """Take control of the holding servos, lower them to rest, turn their torque off there.

        Their position limits are still the old ones (EEPROM), so the mappers use those.

        Raises:
            BusError: The arm did not reach rest (it is left holding there), or a servo failed.
        """
        self._fresh_mappers()
        for spec in holding:
            if needs_multi_turn(spec):
                continue  # its position limits do not apply (extended position mode)
            units = register_map(spec.model)
            lo, _ = self.io.read(spec.id, units.reg("min_position"))
            hi, _ = self.io.read(spec.id, units.reg("max_position"))
            self._mappers[spec.joint].set_servo_limits(signed32(lo), signed32(hi))
        self.mark_faulted([s for s in self.rig.servos if s not in holding], "not holding", True)
        before = set(self.faulted)
        lowered = False
        try:
            self._start_torque(holding)
            self.notify("servos hold the arm and need an EEPROM change: lowering it to rest first")
            outcome = move_to_rest(self)
            if not outcome.arrived or outcome.unlisted:
                why = [f"{j} {d:.0f}° from rest" for j, d in outcome.away_deg.items()]
                why += [f"{j} has no rest angle" for j in outcome.unlisted]
                raise BusError(
                    f"could not lower the arm to rest to configure it ({', '.join(why)}): it is "
                    "left holding where it stopped; support it and turn torque off, then connect "
                    "again"
                )
            release = release_at_rest(self, outcome)
            lost = {j: w for j, w in self.faulted.items() if j not in before}
            if lost:  # the arm is not configured: start-up stops, and says why
                others = []
                if release.released:
                    others.append(f"{', '.join(release.released)} at rest, torque off")
                if release.kept:
                    others.append(release.kept_note())
                raise BusError(
                    f"{', '.join(lost)} faulted while lowering the arm to configure it "
                    f"({'; '.join(lost.values())}); "
                    + "; ".join([*others, ""])
                    + "support the arm, fix the fault, then connect again"
                )
            lowered = True
        except (KeyboardInterrupt, SystemExit) as stop:  # the operator's stop: say where it left
            logger.error(
                "stopped by %s while lowering the arm to configure it: it is left holding where "
                "it stopped (torque on); support it and turn torque off, then connect again",
                _stop_name(stop),
            )
            raise
        finally:
            if not lowered:  # a failure or Ctrl-C: the arm stays held, and nothing else acts on it
                self._leave_holding()
            self._faulted.clear()
            self._limp.clear()

    def _leave_holding(self) -> None:
        """Stop controlling without touching torque: watchdog off, so the servos hold for good."""
        try:
            self.disable_watchdog(self.active_servos())
        except BusError as err:
            logger.error("could not switch the watchdog off: %s", err)
        self._switch_or_raise().forget()
        self._reader_or_raise().torque_expected = False

    # -- torque ------------------------------------------------------------------------------

    def torque_on(self) -> None:
        """Enable torque without a jump (`armik_hardware.torque.TorqueSwitch.on`).

        Raises:
            BusError: The bus is not configured.
            ServoMismatchError: A joint is outside its limits (move it by hand), or a register
                did not read back as written.
            CommError: A servo stopped answering.
        """
        if not self._configured:
            raise BusError("configure the bus before torque_on() (connect() does)")
        self._start_torque(self.active_servos())

    def _start_torque(self, servos: Iterable[ServoSpec]) -> None:
        switch = self._switch_or_raise()
        switch.on(servos)
        self._reader_or_raise().torque_expected = True
        self._watchdog_armed = switch.watchdog_armed_s is not None
        # Counted from the servos' watchdog: if the checks after arming took longer than the
        # watchdog, the first write_goals checks for trips instead of sending goals into them.
        armed = switch.watchdog_armed_s
        self._last_write_s = armed if armed is not None else self.io.now_s()

    def torque_off(self, servos: Iterable[ServoSpec] | None = None) -> None:
        """Disable torque on some servos (default: all), each one tried even if another fails.

        Raises:
            BusError: The bus is not open.
            CommError: Some servo could not be reached (the others are off).
        """
        self._last_write_s = None
        self._reader_or_raise().torque_expected = False
        self._switch_or_raise().off(servos)

    def disable_watchdog(self, servos: Iterable[ServoSpec] | None = None) -> list[ServoSpec]:
        """Write Bus_Watchdog = 0 (off, and a trip cleared) on some servos (default: all).

        Servos without a watchdog (AX, MX on Protocol 1.0, XL-320) are asked their Torque_Enable
        instead (`TorqueSwitch.disable_watchdog`), so that the answer says who still answers.

        Returns:
            The servos that could not be reached.

        Raises:
            BusError: The bus is not open.
        """
        self._watchdog_armed = False
        return self._switch_or_raise().disable_watchdog(servos)

    def _switch_or_raise(self) -> TorqueSwitch:
        if self._switch is None:
            raise BusError(_NOT_OPEN)
        return self._switch

    def reboot(self, servo_id: int) -> None:
        """Reboot one servo (clears a hardware-error shutdown). Only on explicit request.

        The servo comes back with torque off and RAM reset; the bus stops driving it (as after a
        fault), the others go on under the torque policy. Connect again to drive it.

        Raises:
            CommError: The reboot instruction was not acknowledged.
        """
        result, _ = self.io.ph.reboot(self.io.port, servo_id)
        self.io.port.is_using = False
        if result != 0:
            text = self.io.result_text(result)
            raise CommError(
                f"reboot of servo ID {servo_id} failed: {text}",
                servo_id=servo_id, result_code=int(result), result_text=text,
            )  # fmt: skip
        self.mark_faulted([self.rig.servo_by_id(servo_id)], "rebooted on request", limp=True)
        logger.warning(
            "servo ID %d rebooted (torque off, RAM reset): the bus leaves it alone from here; "
            "connect again to drive it",
            servo_id,
        )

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
            Joint name -> what was actually sent (ticks, radians, active clamps); faulted
            joints are no longer commanded and are left out.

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
        if self._watchdog_armed and now - last >= watchdog_s:
            try:
                self._switch_or_raise().check_watchdog(now - last, self.active_servos())
            except ServoWatchdogTripped:
                self._last_write_s = None
                raise
        if dt_s is None:
            dt_s = min(max(now - last, 0.0), 2.0 * self.rig.bus.cycle_s)
        active = self.active_servos()
        if not active:  # every servo faulted: nothing to send (an empty Sync Write is an error)
            return {}
        sent = {
            s.joint: (
                self._mappers[s.joint].command(goals_rad[s.joint], dt_s)
                if s.joint in goals_rad
                else self._mappers[s.joint].hold()
            )
            for s in active
        }
        self.io.sync_write(self._goal_reg, {s.id: sent[s.joint].sent_ticks for s in active})
        self._last_write_s = now
        return sent

    def read_present(self) -> PresentState:
        """One Sync Read of present positions (and velocities), with per-servo error bytes.

        Faulted servos are no longer read (their last reading stays in the state).

        Returns:
            The reading; joints whose reply failed this cycle are listed as stale.

        Raises:
            BusError: The bus is not open.
            ServoNotResponding: A servo has been silent for longer than ``comm_fault_timeout_s``.
            ServoHardwareError: A servo's alert bit or Hardware_Error_Status is set.
            ServoTorqueLost: A servo that should hold reads Torque_Enable = 0 (it rebooted).
        """
        try:
            state = self._reader_or_raise().read(self.active_servos())
        except ServoFault as fault:
            self._mark_fault(fault)
            raise
        if self._telemetry is None:
            return state
        answered = [s for s in self.active_servos() if s.joint not in state.stale]
        return dataclasses.replace(state, telemetry=self._telemetry.poll(answered))

    def check_health(self) -> None:
        """Read the driven servos' Torque_Enable and Hardware_Error_Status now, not at the poll.

        Raises:
            ServoHardwareError: A servo's Hardware_Error_Status is set (the bus marks it).
            ServoTorqueLost: A servo that should hold reads Torque_Enable = 0 (marked too).
        """
        try:
            self._reader_or_raise().check_status(self.active_servos())
        except ServoFault as fault:
            self._mark_fault(fault)
            raise

    def _mark_fault(self, fault: ServoFault) -> None:
        """Stop driving the servos a fault names; limp if the fault took their torque."""
        faulty = [self.rig.servo_by_id(i) for i in fault.servo_ids]
        self.mark_faulted(faulty, str(fault), limp=left_limp(fault))

    @property
    def telemetry(self) -> TelemetryMonitor:
        """This session's telemetry extremes and warnings (still available after close)."""
        return self._telemetry.monitor if self._telemetry is not None else TelemetryMonitor()

    def reseed(self, state: PresentState) -> None:
        """Restart every active joint's rate limit from a reading (before a move from there).

        After a watchdog trip, say, a servo holds where it stopped, not at its last goal; a move
        rate-limited from that goal would first head back towards it.
        """
        for spec in self.active_servos():
            if spec.joint in state.ticks and spec.joint not in state.stale:
                self._mappers[spec.joint].seed(state.ticks[spec.joint])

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
        """Apply the torque policy and close the port if the bus opened it.

        The policy applies only if this session turned torque on: servos it never took over
        (found holding, or torque-on refused) are left exactly as they were found.

        Raises:
            BusError: The torque policy could not be applied (the port is closed anyway).
        """
        try:
            if self._io is not None and self.torque_enabled:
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
            if self.torque_enabled and getattr(exc, INTERRUPTED_LOWERING, False):
                arms = " and ".join(f"the {a} arm" for a in self.rig.arms) or "this arm"
                logger.error("the lowering of another bus was stopped: %s left holding too", arms)
                try:
                    self._leave_holding()  # a stop the operator gave twice is for every arm
                finally:
                    self._exit_quietly()  # the port closed and the signal guard restored
                return
            if self.torque_enabled and isinstance(exc, (KeyboardInterrupt, SystemExit)):
                logger.warning(
                    "stopped by %s with torque on: applying the torque policy", _stop_name(exc)
                )
            elif self.torque_enabled:
                logger.error("leaving the bus on an error (%s): applying the torque policy", exc)
            self._exit_quietly()

    def _exit_quietly(self) -> None:
        try:
            self.close()
        except BusError as err:  # the original exception matters more; keep this one in the log
            logger.error("torque policy on exit failed: %s", err)
        finally:
            self._sigterm.restore()


def _stop_name(stop: BaseException) -> str:
    """What stopped the session, for the log: a signal's name (`SignalExit`), Ctrl-C or an exit."""
    plain = "Ctrl-C" if isinstance(stop, KeyboardInterrupt) else "an exit"
    return str(getattr(stop, "signal_name", plain))


if TYPE_CHECKING:  # mypy checks here that DynamixelBus satisfies the ServoBus protocol

    def _is_servo_bus(bus: DynamixelBus) -> ServoBus:
        return bus
