"""``armik check``: a pre-flight of a rig that writes nothing to the servos.

`run_check` probes every configured servo through `armik_hardware.probe` (Ping and Read only) and
returns one `Finding` per check and servo: the model and firmware answer, the EEPROM settings
that connect would write (it configures the servos; a pre-flight must not), torque (on means the
arm drops when connect turns it off), latched hardware errors, and whether each present position
lies inside its joint range, read the way the bus will read it after configuring. The report also
holds the joint posture those positions mean. Exit status 0 requires no FAIL; a WARN is shown
with its fix but does not block.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from armik_hardware.configure import register_plan
from armik_hardware.control_table import model_number_from_name, model_table
from armik_hardware.errors import after_hardware_error
from armik_hardware.mapping import JointMapper
from armik_hardware.port import SYSFS_USB_SERIAL, latency_advice, read_latency_timer_ms
from armik_hardware.probe import ServoProbe, bus_ticks, probe_servos
from armik_hardware.register_map import register_map
from armik_hardware.rig import GRIPPER, Rig, ServoSpec, arm_of
from dynamixel_sdk import PortHandler

from armik.bringup.findings import Finding, seam_problem

__all__ = ["Finding", "CheckReport", "MIN_FIRMWARE", "run_check"]

logger = logging.getLogger(__name__)

_READING_REGISTERS = ("Operating_Mode", "Homing_Offset", "Drive_Mode")
MIN_FIRMWARE = 38
"""Oldest X-series firmware supported: Bus_Watchdog (register 98), which the bus relies on, came
with firmware 38."""


@dataclass(frozen=True, slots=True)
class CheckReport:
    """The result of a pre-flight.

    Attributes:
        findings: Every finding, in check order.
        joints_rad: Joint name -> angle the present position means, radians (readable joints).
        probes: Bus ID -> what the servo answered.
    """

    findings: tuple[Finding, ...]
    joints_rad: Mapping[str, float] = field(default_factory=dict)
    probes: Mapping[int, ServoProbe] = field(default_factory=dict)

    @property
    def ready(self) -> bool:
        """True if no check failed (warnings do not block)."""
        return all(f.status != "FAIL" for f in self.findings)

    def failures(self) -> tuple[Finding, ...]:
        """The FAIL findings."""
        return tuple(f for f in self.findings if f.status == "FAIL")


def _who(spec: ServoSpec) -> str:
    return f"ID {spec.id} {spec.joint}"


def _latency(port_name: str, max_ms: int, sysfs_root: Path) -> Finding:
    timer = read_latency_timer_ms(port_name, sysfs_root)
    if timer is None:
        return Finding("latency", port_name, "OK", "no USB latency timer (not USB-serial): skipped")
    if timer > max_ms:
        return Finding(
            "latency",
            port_name,
            "WARN",
            f"USB latency timer {timer} ms > {max_ms} ms: every reply can wait that long",
            latency_advice(port_name),
        )
    return Finding("latency", port_name, "OK", f"USB latency timer {timer} ms")


def _identity(spec: ServoSpec, probe: ServoProbe, port_name: str) -> list[Finding]:
    where = _who(spec)
    if not probe.answered:
        return [
            Finding(
                "present",
                where,
                "FAIL",
                "no reply to ping",
                "check cable, power, ID and baud rate; list the bus: "
                f"armik scan --port {port_name}",
            )
        ]
    want = model_number_from_name(spec.model)
    if probe.model_number != want:
        return [
            Finding(
                "model",
                where,
                "FAIL",
                f"answers as {probe.model_name} ({probe.model_number}); the rig says {spec.model}",
                f"fix servo.{spec.joint}.model in the rig, or give this ID to the right servo",
            )
        ]
    found = [Finding("model", where, "OK", f"{spec.model}")]
    if "Present_Position" in probe.failed:
        found.append(
            Finding(
                "reads",
                where,
                "FAIL",
                f"answers ping but not reads ({probe.failed['Present_Position']}): "
                "Status_Return_Level 0?",
                "set Status_Return_Level to 2 (DYNAMIXEL Wizard), then check again",
            )
        )
        return found
    firmware = probe.get("Firmware_Version")
    need = min(MIN_FIRMWARE, register_map(spec.model).min_firmware)  # AX, XL-320: any
    if firmware is None or firmware < need:
        found.append(
            Finding(
                "firmware",
                where,
                "FAIL",
                f"firmware {firmware if firmware is not None else 'unreadable'} (need >= {need})",
                "update it with DYNAMIXEL Wizard 2.0 (firmware recovery)",
            )
        )
    else:
        found.append(Finding("firmware", where, "OK", f"firmware {firmware}"))
    return found


def _settings(spec: ServoSpec, probe: ServoProbe) -> Finding:
    table = model_table(spec.model)
    differ = []
    shifts = []
    for name, want in register_plan(spec, table):
        got = probe.get(name)
        if got != want:
            differ.append(f"{name} {got if got is not None else '?'}->{want}")
            if name in _READING_REGISTERS:
                shifts.append(name)
    if not differ:
        return Finding("settings", _who(spec), "OK", "EEPROM/RAM settings match the rig")
    detail = "will be set at connect: " + ", ".join(differ)
    if not shifts:
        return Finding("settings", _who(spec), "OK", detail)
    against = (  # `armik calibrate` leaves the gripper out: its ticks are read off check
        "read the gripper's open and closed ticks off those (armik calibrate leaves it out)"
        if arm_of(spec.joint)[1] == GRIPPER
        else "calibrate against those (armik calibrate does)"
    )
    return Finding(
        "settings",
        _who(spec),
        "WARN",
        detail,
        f"{'/'.join(shifts)} {'changes' if len(shifts) == 1 else 'change'} what the servo reads "
        f"at connect: positions here are shown as the bus will read them; {against}",
    )


def _eeprom_changes(spec: ServoSpec, probe: ServoProbe) -> list[str]:
    table = model_table(spec.model)
    return [
        f"{name} {probe.get(name)}->{want}"
        for name, want in register_plan(spec, table)
        if table[name].eeprom and probe.get(name) != want
    ]


def _state(spec: ServoSpec, probe: ServoProbe) -> list[Finding]:
    where = _who(spec)
    found = []
    if probe.get("Torque_Enable"):
        changes = _eeprom_changes(spec, probe)
        if changes:
            found.append(
                Finding(
                    "torque",
                    where,
                    "FAIL",
                    "torque is on (holding) and EEPROM must change ("
                    + ", ".join(changes)
                    + "), which needs torque off: connect refuses rather than drop the joint",
                    "run teleop with --lower-to-configure (lowers the arm to rest under control "
                    "first), or support the arm and turn torque off",
                )
            )
        else:
            found.append(
                Finding(
                    "torque",
                    where,
                    "OK",
                    "torque on (holding); its EEPROM matches the rig, so connect keeps it holding",
                )
            )
    else:
        found.append(Finding("torque", where, "OK", "torque off"))
    status = probe.get("Hardware_Error_Status")
    units = register_map(spec.model)
    if units.only_supply_alarm(units.error_words(status or 0)):
        found.append(  # AX/MX 1.0: a live bit, not a latched shutdown (Shutdown leaves it out)
            Finding(
                "hw error",
                where,
                "FAIL",
                "input voltage: the supply lies outside the servo's Min/Max_Voltage_Limit",
                "give the servos a supply within their limits (armik check shows it per servo)",
            )
        )
    elif status or probe.alert:
        words = ", ".join(units.error_words(status or 0)) or "alert bit set"
        holding = bool(probe.get("Torque_Enable"))
        found.append(
            Finding(
                "hw error",
                where,
                "FAIL",
                f"hardware error 0x{status or 0:02X}: {words} "
                + ("(the servo still holds)" if holding else "(torque is shut down)"),
                after_hardware_error(holding),
            )
        )
    else:
        found.append(Finding("hw error", where, "OK", "none"))
    return found


def _position(spec: ServoSpec, probe: ServoProbe) -> tuple[Finding, float | None]:
    where = _who(spec)
    ticks = bus_ticks(probe)
    if ticks is None:
        reason = probe.failed.get("Present_Position", "not read")
        return Finding("position", where, "FAIL", f"no position ({reason})", "check wiring"), None
    angle = JointMapper(spec).rad_from_ticks(ticks)
    lo, hi = spec.min_rad, spec.max_rad
    text = f"{ticks} ticks = {round(math.degrees(angle), 1) + 0.0:.1f}°"  # + 0.0: never "-0.0°"
    raw = probe.get("Present_Position")
    if raw is not None and raw != ticks:
        text += f" (reads {raw} now; Homing_Offset/Drive_Mode/turn reset at connect)"
    if lo <= angle <= hi:
        return Finding("position", where, "OK", text), angle
    # The reading is folded into one turn: the joint may sit past either end; name the nearer.
    past_hi = (angle - hi) % (2.0 * math.pi / spec.gear_ratio)
    past_lo = (lo - angle) % (2.0 * math.pi / spec.gear_ratio)
    move = (
        f"lower it by {math.degrees(past_hi):.0f}°"
        if past_hi < past_lo
        else (f"raise it by {math.degrees(past_lo):.0f}°")
    )
    limits = f"[{math.degrees(lo):.0f}°, {math.degrees(hi):.0f}°]"
    return (
        Finding(
            "position",
            where,
            "FAIL",
            f"{text} outside the joint range {limits}",
            f"move the joint by hand into range ({move}), or recalibrate (armik calibrate)",
        ),
        angle,
    )


def run_check(
    rig: Rig, port_handler: PortHandler, *, sysfs_root: Path = SYSFS_USB_SERIAL
) -> CheckReport:
    """Pre-flight a rig on an open port, reading only.

    Args:
        rig: The rig to check.
        port_handler: An open `dynamixel_sdk.PortHandler` (a real port or the simulator's).
        sysfs_root: Where the USB latency timers are (a parameter for tests).

    Returns:
        The findings, the joint angles of the present posture, and the raw probes.
    """
    port_name = str(port_handler.getPortName())
    findings = [Finding("port", port_name, "OK", f"open at {port_handler.getBaudRate()} baud")]
    findings.append(_latency(port_name, rig.bus.latency_timer_max_ms, sysfs_root))
    extra = sorted({name for s in rig.servos for name, _ in register_plan(s, model_table(s.model))})
    probes = probe_servos(
        port_handler, {s.id: s.model for s in rig.servos}, extra, protocol=rig.bus.protocol
    )
    if not any(p.answered for p in probes.values()):
        findings.append(
            Finding(
                "bus",
                port_name,
                "FAIL",
                "no configured servo answered",
                f"check power, wiring, the baud rate ({rig.bus.baud} in the rig) and the "
                f"protocol ({rig.bus.protocol:.1f}; MX servos on 1.0 firmware are the "
                f"-p1 models); armik scan --port {port_name} finds both",
            )
        )
    joints_rad: dict[str, float] = {}
    for spec in rig.servos:
        probe = probes[spec.id]
        identity = _identity(spec, probe, port_name)
        findings += identity
        if any(f.status == "FAIL" and f.check in ("present", "model", "reads") for f in identity):
            continue
        findings.append(_settings(spec, probe))
        findings += _state(spec, probe)
        finding, angle = _position(spec, probe)
        findings.append(finding)
        if angle is not None and spec in rig.arm_servos:  # the posture is the arm's
            joints_rad[spec.joint] = angle
        seam = seam_problem(spec, spec.zero_ticks, spec.direction)
        if seam is not None:
            findings.append(seam)
    for f in findings:
        if f.status != "OK":
            logger.info("%s %s %s: %s", f.status, f.check, f.where, f.detail)
    return CheckReport(tuple(findings), joints_rad, probes)
