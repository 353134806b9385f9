"""The servo side of a rig: typed, validated value objects for `config/rig.toml`.

Every value object checks itself in ``__post_init__`` (NaN, min > max, duplicate IDs, unknown
joint names, limits beyond the servo's modes), so a `Rig` that exists is a rig the bus can
drive. `load_rig` builds one from TOML and names the file and key of anything wrong. The armik
side owns the other sections of the same file (``[operator]``, ``[filter]``, ``[safety]``,
``[teleop]``); they are ignored here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal, TypeAlias

from armik_hardware.baud import register_from_baud
from armik_hardware.control_table import Register, model_table
from armik_hardware.current import check_current_control
from armik_hardware.errors import RigError, UnknownModelError
from armik_hardware.mapping import TICK_MIN, ticks_from_rad
from armik_hardware.register_map import register_map

__all__ = [
    "JOINT_NAMES",
    "GRIPPER",
    "SERVO_NAMES",
    "ARMS",
    "arm_of",
    "servo_order",
    "TorquePolicyName",
    "SUPPORTED_BAUDS",
    "WATCHDOG_STEP_S",
    "ServoSpec",
    "BusSpec",
    "TorquePolicy",
    "Rig",
]

JOINT_NAMES: tuple[str, ...] = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_abduction",
)
"""The joint names of armik's docs/algorithm.md, in their fixed order."""

GRIPPER = "gripper"
"""The name of the hand's servo: one more servo on the bus, after the arm's joints. Its angle is
the closing angle from open (0 = open), so 0 is also its rest."""
SERVO_NAMES: tuple[str, ...] = (*JOINT_NAMES, GRIPPER)
"""Every servo name a one-arm rig uses, in bus order."""

ARMS: tuple[str, ...] = ("left", "right")
"""The arms of a two-arm rig. Its servos are named ``ARM.NAME`` (``left.elbow_flexion``,
``right.gripper``): one bus can carry both arms, and a fault names the arm."""


def arm_of(name: str) -> tuple[str | None, str]:
    """A servo name split into its arm and its one-arm name: ``("left", "gripper")``.

    A one-arm rig's name has no arm: ``(None, "elbow_flexion")``. A name that is neither (an
    unknown arm or servo) comes back as ``(None, name)``, which `SERVO_NAMES` does not hold.
    """
    arm, dot, rest = name.partition(".")
    if dot and arm in ARMS and rest in SERVO_NAMES:
        return arm, rest
    return None, name


def servo_order(name: str) -> tuple[int, int]:
    """Where a servo comes in bus order: arm by arm (no arm first), joints in `SERVO_NAMES` order.

    Raises:
        ValueError: Not a servo name a rig may use.
    """
    arm, servo = arm_of(name)
    return (0 if arm is None else 1 + ARMS.index(arm), SERVO_NAMES.index(servo))


def _valid_name(name: str) -> bool:
    return name in SERVO_NAMES or arm_of(name)[0] is not None


TorquePolicyName: TypeAlias = Literal["hold", "rest_then_off", "off"]
_POLICIES = ("hold", "rest_then_off", "off")

SUPPORTED_BAUDS = (57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000)
"""Baud rates both the X series and dynamixel-sdk's port layer accept."""
WATCHDOG_STEP_S = 0.020
"""Bus_Watchdog unit: 20 ms per count, 1..127 counts."""
_RIG = "<rig>"
_EXTENDED_TICKS = 1_044_479  # extended position: reachable with a Homing_Offset (±255 turns)
#: Largest joint angle a range may name: one turn of the joint either way. An arm joint turns far
#: less; a gear train may turn its servo many times (``gear_ratio``), never the joint itself.
_JOINT_TURN_RAD = 2.0 * math.pi


def _check_finite(key: str, value: float) -> None:
    if not math.isfinite(value):
        raise RigError(_RIG, key, f"must be a finite number, got {value!r}")


def _check_range(key: str, value: float, lo: float, hi: float, unit: str = "") -> None:
    _check_finite(key, value)
    if not lo <= value <= hi:
        raise RigError(_RIG, key, f"{value!r}{unit} outside [{lo}{unit}, {hi}{unit}]")


@dataclass(frozen=True, slots=True)
class ServoSpec:
    """One servo and the joint it drives.

    Attributes:
        joint: Joint name, one of `JOINT_NAMES`.
        id: Bus ID, 0..252.
        model: Model name as dynamixel-sdk spells it, e.g. ``"xm430-w350"``.
        zero_ticks: Servo position at joint zero, ticks (0..4095; AX, XL-320: 0..1023).
        direction: +1 if servo ticks grow with the joint angle, else -1.
        gear_ratio: Servo turns per joint turn (> 0).
        min_rad: Lower joint limit, radians.
        max_rad: Upper joint limit, radians.
        max_speed_rad_s: Joint speed limit, rad/s (host rate limit and servo Velocity_Limit).
        max_accel_rad_s2: Joint acceleration for the servo's Profile_Acceleration, rad/s².
        current_limit_a: If set, the servo runs current-based position control with this
            current limit, amperes (compliance: a gripper's squeeze, an arm joint that gives
            way); only models with current control (`armik_hardware.modes`).
    """

    joint: str
    id: int
    model: str
    min_rad: float
    max_rad: float
    max_speed_rad_s: float
    zero_ticks: int = 2048
    direction: int = 1
    gear_ratio: float = 1.0
    max_accel_rad_s2: float = 20.0
    current_limit_a: float | None = None

    def __post_init__(self) -> None:
        if not _valid_name(self.joint):
            raise RigError(
                _RIG,
                "joint",
                f"unknown joint {self.joint!r}; valid: {', '.join(SERVO_NAMES)} (two arms: "
                "left.NAME, right.NAME)",
            )
        _check_range("id", self.id, 0, 252)
        try:
            units = register_map(self.model)
        except UnknownModelError as err:  # unknown, or refused (other units): one line
            raise RigError(_RIG, "model", str(err)) from err
        top = units.position_max
        _check_range("zero_ticks", self.zero_ticks, TICK_MIN, top)
        if self.direction not in (1, -1):
            raise RigError(_RIG, "direction", f"must be 1 or -1, got {self.direction!r}")
        _check_range("gear_ratio", self.gear_ratio, 0.01, 100.0)
        for key in ("min_rad", "max_rad"):
            value = getattr(self, key)
            _check_finite(key, value)
            if abs(value) > _JOINT_TURN_RAD:  # 142 for 142°: the host's clamp would be off
                raise RigError(
                    _RIG,
                    key,
                    f"{value:g} rad is {math.degrees(value):.0f}°, past a whole turn of the joint: "
                    f"degrees given as radians? ({value:g}° is {math.radians(value):.4f} rad)",
                )
        if self.min_rad > self.max_rad:
            raise RigError(
                _RIG, "min_rad", f"min_rad {self.min_rad} > max_rad {self.max_rad} (swap them?)"
            )
        servo_max_rad_s = units.fastest_rad_s / self.gear_ratio
        _check_finite("max_speed_rad_s", self.max_speed_rad_s)
        if not 0.0 < self.max_speed_rad_s <= servo_max_rad_s:
            raise RigError(
                _RIG,
                "max_speed_rad_s",
                f"{self.max_speed_rad_s} outside (0, {servo_max_rad_s:.3f}] rad/s "
                "(the servo's Velocity_Limit range at this gear ratio)",
            )
        _check_range("max_accel_rad_s2", self.max_accel_rad_s2, 0.1, 1000.0, " rad/s²")
        if self.current_limit_a is not None:  # the model's support: armik_hardware.current
            _check_range("current_limit_a", self.current_limit_a, 0.001, 10.0, " A")
            problem = check_current_control(self.model)
            if problem is not None:
                raise RigError(_RIG, "current_limit_a", problem)
        ends = [
            ticks_from_rad(a, self.zero_ticks, self.direction, self.gear_ratio, units.ticks_per_rev)
            for a in (self.min_rad, self.max_rad)
        ]
        if math.ceil(min(ends) - 1e-9) > math.floor(max(ends) + 1e-9):  # as JointMapper rounds
            tick_rad = 2 * math.pi / units.ticks_per_rev / self.gear_ratio
            raise RigError(
                _RIG,
                "min_rad/max_rad",
                f"[{self.min_rad}, {self.max_rad}] rad holds no whole servo tick (one tick is "
                f"{tick_rad:.5f} rad here), so no goal fits in it: widen it to at least one tick",
            )
        if min(ends) < TICK_MIN or max(ends) > top:  # multi-turn: armik_hardware.modes
            where = f"joint range maps to ticks [{min(ends):.0f}, {max(ends):.0f}]"
            if units.extended_mode is None:
                own = (
                    " (its firmware's own multi-turn mode, both angle limits 4095, is not driven)"
                    if units.table.has("Multi_Turn_Offset")
                    else ""
                )
                raise RigError(
                    _RIG,
                    "min_rad/max_rad",
                    f"{where}, outside the single-turn window [{TICK_MIN}, {top}], and "
                    f"{self.model} has no extended position (multi-turn) mode{own}; move "
                    "zero_ticks or narrow the range",
                )
            if max(abs(e) for e in ends) > _EXTENDED_TICKS:
                raise RigError(
                    _RIG,
                    "min_rad/max_rad",
                    f"{where}, beyond the ±255 turns of extended position mode",
                )


@dataclass(frozen=True, slots=True)
class BusSpec:
    """The serial bus and the timing of traffic on it.

    Attributes:
        port: Serial device, e.g. ``"/dev/ttyUSB0"``.
        baud: Baud rate, one of `SUPPORTED_BAUDS`.
        latency_timer_max_ms: Warn at connect if the USB adapter's latency timer is above this.
        cycle_s: Nominal control period, seconds; caps the rate limit's dt after a stall.
        retries: Extra attempts of a failed sync read before per-servo reads name the culprit.
        rx_timeout_s: How long to wait for one servo's status packet, seconds.
        comm_fault_timeout_s: A servo silent for this long raises `ServoNotResponding`.
        watchdog_timeout_s: Bus_Watchdog once torque is on (multiple of 20 ms); 0 turns it off.
        health_poll_s: Read every servo's Torque_Enable and Hardware_Error_Status at least this
            often (one extra Sync Read), seconds: how soon a reboot or a brown-out is found.
        read_velocity: Also read Present_Velocity each cycle.
        protocol: Dynamixel protocol of every servo on the bus, 2.0 or 1.0 (X series with
            Protocol_Type = 1; Protocol 1.0 has no Sync Read, so each cycle reads with one Bulk
            Read).
        adopt_calibration: Keep each servo's Homing_Offset and Drive_Mode reverse bit (another
            tool's calibration) and fold them into the joint mapping, instead of zeroing them
            at connect (`armik_hardware.adopt`).
    """

    port: str = "/dev/ttyUSB0"
    baud: int = 1_000_000
    latency_timer_max_ms: int = 1
    cycle_s: float = 0.01
    retries: int = 1
    rx_timeout_s: float = 0.02
    comm_fault_timeout_s: float = 0.1
    watchdog_timeout_s: float = 0.1
    health_poll_s: float = 0.1
    read_velocity: bool = False
    protocol: float = 2.0
    adopt_calibration: bool = False

    def __post_init__(self) -> None:
        if not self.port:
            raise RigError(_RIG, "port", "must not be empty (e.g. '/dev/ttyUSB0')")
        if self.protocol not in (1.0, 2.0):
            raise RigError(_RIG, "protocol", f"{self.protocol} not supported; valid: 1.0, 2.0")
        if self.baud not in SUPPORTED_BAUDS:
            valid = ", ".join(str(b) for b in SUPPORTED_BAUDS)
            raise RigError(_RIG, "baud", f"{self.baud} not supported; valid: {valid}")
        _check_range("latency_timer_max_ms", self.latency_timer_max_ms, 1, 255, " ms")
        _check_range("cycle_s", self.cycle_s, 1e-4, 1.0, " s")
        _check_range("retries", self.retries, 0, 10)
        _check_range("rx_timeout_s", self.rx_timeout_s, 1e-3, 1.0, " s")
        _check_range("comm_fault_timeout_s", self.comm_fault_timeout_s, self.rx_timeout_s, 5.0)
        _check_range("health_poll_s", self.health_poll_s, 1e-3, 60.0, " s")
        w = self.watchdog_timeout_s
        _check_range("watchdog_timeout_s", w, 0.0, 127 * WATCHDOG_STEP_S, " s")
        if abs(w / WATCHDOG_STEP_S - round(w / WATCHDOG_STEP_S)) > 1e-6:
            raise RigError(_RIG, "watchdog_timeout_s", f"{w} s is not a multiple of 0.02 s")
        if 0.0 < w < 2.0 * self.cycle_s:
            raise RigError(
                _RIG,
                "watchdog_timeout_s",
                f"{w} s is shorter than two cycles ({2 * self.cycle_s} s): it would trip while "
                "the loop runs; use 0 (off) or a longer timeout",
            )

    @property
    def watchdog_counts(self) -> int:
        """The Bus_Watchdog register value (20 ms units; 0 = off)."""
        return round(self.watchdog_timeout_s / WATCHDOG_STEP_S)


@dataclass(frozen=True, slots=True)
class TorquePolicy:
    """What happens to torque when the bus is closed (normally, on an exception or on SIGTERM).

    Attributes:
        policy: ``"hold"`` keeps torque on (the watchdog is turned off so the servos keep holding);
            ``"rest_then_off"`` lowers the arm to `rest_rad` (every joint at most
            `rest_speed_rad_s`, all arriving together), then turns torque off; if the arm does
            not get there it is left holding; ``"off"`` turns torque off at once (the arm goes
            limp). A faulty servo is left as it is under every policy.
        rest_rad: Rest posture, joint name -> radians; joints not listed stay where they are
            (and the other joints of their arm hold at rest: `torque_policy.release_at_rest`).
        rest_timeout_s: How long the joints may take to arrive after the planned move has
            ended, seconds; past it the arm is left holding instead of dropped.
        rest_speed_rad_s: Peak joint speed of the move to rest, rad/s (also capped at each
            joint's ``max_speed_rad_s``).
    """

    policy: TorquePolicyName = "off"
    rest_rad: tuple[tuple[str, float], ...] = field(default=())
    rest_timeout_s: float = 5.0
    rest_speed_rad_s: float = 0.5

    def __post_init__(self) -> None:
        if self.policy not in _POLICIES:
            raise RigError(
                _RIG, "policy", f"unknown policy {self.policy!r}; valid: {', '.join(_POLICIES)}"
            )
        seen: set[str] = set()
        for joint, angle in self.rest_rad:
            if not _valid_name(joint):
                raise RigError(_RIG, f"rest_rad.{joint}", f"unknown joint {joint!r}")
            if joint in seen:
                raise RigError(_RIG, f"rest_rad.{joint}", "listed twice")
            seen.add(joint)
            _check_finite(f"rest_rad.{joint}", angle)
        _check_range("rest_timeout_s", self.rest_timeout_s, 0.0, 60.0, " s")
        _check_range("rest_speed_rad_s", self.rest_speed_rad_s, 0.01, 10.0, " rad/s")

    @property
    def rest(self) -> dict[str, float]:
        """The rest posture as a dict, joint name -> radians."""
        return dict(self.rest_rad)


def _synced_registers(bus: BusSpec) -> tuple[tuple[str, bool], ...]:
    """What one Sync/Bulk Read or Write of the bus addresses in every servo at once.

    Register names (or register-map roles, lower case) with True where a model may lack it
    altogether (then every model must lack it): the goal and present positions and
    Torque_Enable (`DynamixelBus`, `armik_hardware.torque`), Hardware_Error_Status
    (`armik_hardware.present`), Present_Velocity when the cycle reads it. Bus_Watchdog is only
    written to models that all have one, and then at one address.
    """
    names = [("Goal_Position", False), ("Present_Position", False), ("Torque_Enable", False)]
    if bus.read_velocity:
        names.append(("present_velocity", False))
    names += [("hardware_error", True), ("watchdog", True)]
    return tuple(names)


def _synced_register(model: str, name: str) -> Register | None:
    """A model's register of a name or role (`_synced_registers`), or None if it has none."""
    if name.islower():
        units = register_map(model)
        return units.reg(name) if units.has(name) else None
    table = model_table(model)
    return table[name] if table.has(name) else None


def _where(reg: Register | None, name: str, named: bool) -> str:
    if reg is None:
        return f"no {name.replace('_', ' ')} register" if named else "without one"
    size = f"{reg.size} byte{'s' if reg.size != 1 else ''}"
    return (
        f"{reg.name} at address {reg.address} ({size})" if named else f"at {reg.address} ({size})"
    )


def _check_one_layout(servos: tuple[ServoSpec, ...], bus: BusSpec, source: str) -> None:
    """Refuse a rig whose models keep a synced register at different addresses or sizes.

    One Sync Read or Write takes one address and size for every servo, so the bus cannot drive
    an AX-12A beside an XM430 (Goal_Position at 30, 2 bytes; at 116, 4 bytes), nor an XL-320
    beside X servos on Protocol 2.0, nor an MX on 2.0 firmware beside AX servos on 1.0.

    Raises:
        RigError: One line naming the odd servos and their models, where each group keeps the
            register, and what to do.
    """
    for name, optional in _synced_registers(bus):
        groups: dict[tuple[int, int] | None, list[ServoSpec]] = {}
        regs: dict[tuple[int, int] | None, Register | None] = {}
        for spec in servos:
            reg = _synced_register(spec.model, name)
            if reg is None and not optional:
                continue  # the bus refuses a model without it (`Rig.check_drivable`)
            key = None if reg is None else (reg.address, reg.size)
            groups.setdefault(key, []).append(spec)
            regs[key] = reg
        if name == "watchdog" and None in groups:
            continue  # written only where every model has one (`armik_hardware.torque`)
        if len(groups) < 2:
            continue
        # "The others" are the largest group (the first one in bus order on a tie).
        keys = sorted(groups, key=lambda k: -len(groups[k]))
        odd = [*keys[1:], keys[0]]
        parts = []
        for n, key in enumerate(odd):
            members = groups[key]
            models = ", ".join(dict.fromkeys(s.model for s in members))
            where = _where(regs[key], name, n == 0 or regs[odd[0]] is None)
            if n == len(odd) - 1 and len(members) > 1:
                who = f"the others ({models})"
            elif len(members) == 1:
                who = f"the {members[0].joint} servo ({models})"
            else:
                names = [s.joint for s in members]
                who = f"the {', '.join(names[:-1])} and {names[-1]} servos ({models})"
            verb = ("keeps " if len(members) == 1 else "keep ") if n == 0 else ""
            if n == 0 and regs[key] is None:
                verb = "has " if len(members) == 1 else "have "
            parts.append(f"{who} {verb}{where}")
        raise RigError(
            source,
            f"servo.{groups[keys[1]][0].joint}.model",
            f"{', '.join(parts)}: one bus syncs one layout; use servos of one register layout",
        )


@dataclass(frozen=True, slots=True)
class Rig:
    """A whole servo rig: the bus, its servos (in `SERVO_NAMES` order) and the torque policy.

    Attributes:
        servos: One entry per servo; a rig may drive a subset of the seven joints, and a
            `GRIPPER`.
        bus: Bus settings.
        torque: Torque policy on close.
        source: Where the rig came from (a file path, or ``"<rig>"``), for messages.
    """

    servos: tuple[ServoSpec, ...]
    bus: BusSpec = field(default_factory=BusSpec)
    torque: TorquePolicy = field(default_factory=TorquePolicy)
    source: str = _RIG

    def __post_init__(self) -> None:
        if not self.servos:
            raise RigError(self.source, "servo", "a rig needs at least one servo")
        joints = [s.joint for s in self.servos]
        for name in set(joints):
            if joints.count(name) > 1:
                raise RigError(self.source, f"servo.{name}", "joint listed twice")
        ids = [s.id for s in self.servos]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            owners = [f"{s.joint}={s.id}" for s in self.servos if s.id in dup]
            raise RigError(self.source, "servo.*.id", f"duplicate IDs: {', '.join(owners)}")
        for servo in self.servos:
            spoken = model_table(servo.model).protocols
            if self.bus.protocol not in spoken:
                raise RigError(
                    self.source,
                    f"servo.{servo.joint}.model",
                    f"{servo.model} speaks Protocol {' or '.join(f'{p:.1f}' for p in spoken)}, "
                    f"but [bus] protocol = {self.bus.protocol:.1f}",
                )
        ordered = tuple(sorted(self.servos, key=lambda s: servo_order(s.joint)))
        _check_one_layout(ordered, self.bus, self.source)
        for servo in self.servos:
            try:
                register_from_baud(model_table(servo.model), self.bus.baud)
            except ValueError as err:  # XL-320 stops at 1 Mbps
                raise RigError(self.source, "bus.baud", f"{err} ({servo.joint})") from err
            if self.bus.watchdog_timeout_s and not register_map(servo.model).has("watchdog"):
                raise RigError(
                    self.source,
                    "bus.watchdog_timeout_s",
                    f"{servo.model} ({servo.joint}) has no Bus_Watchdog; set watchdog_timeout_s "
                    "= 0 (without it a servo holds its last goal if the host stops)",
                )
        object.__setattr__(self, "servos", ordered)
        by_joint = {s.joint: s for s in self.servos}
        for joint, angle in self.torque.rest_rad:
            spec = by_joint.get(joint)
            if spec is None:
                raise RigError(self.source, f"torque.rest_rad.{joint}", "joint has no servo")
            if not spec.min_rad <= angle <= spec.max_rad:
                raise RigError(
                    self.source,
                    f"torque.rest_rad.{joint}",
                    f"{angle} rad outside the joint limits [{spec.min_rad}, {spec.max_rad}] rad",
                )

    @property
    def joints(self) -> tuple[str, ...]:
        """Joint names driven by this rig, in `JOINT_NAMES` order."""
        return tuple(s.joint for s in self.servos)

    def check_drivable(self) -> None:
        """Check every servo's register map has what connect and the cycle need.

        The bus reads addresses, sizes and units from each model's register map
        (`armik_hardware.register_map`): X series, MX on either firmware, AX, XL-320.

        Raises:
            RigError: A servo's model lacks them (one line naming the model and the registers).
        """
        for spec in self.servos:
            missing = register_map(spec.model).missing()
            if missing:
                raise RigError(
                    self.source,
                    f"servo.{spec.joint}.model",
                    f"{spec.model} has no {', '.join(missing)}: the bus cannot drive it; it can "
                    "be scanned and set up",
                )

    def on_port(self, port: str) -> Rig:
        """The same rig reached through another serial device (``--port``, a simulator's pty)."""
        return replace(self, bus=replace(self.bus, port=port))

    def servo(self, joint: str) -> ServoSpec:
        """The servo driving a joint.

        Raises:
            KeyError: No servo drives that joint.
        """
        for spec in self.servos:
            if spec.joint == joint:
                return spec
        raise KeyError(f"no servo drives {joint!r}; this rig drives {', '.join(self.joints)}")

    def servo_by_id(self, servo_id: int) -> ServoSpec:
        """The servo with a bus ID.

        Raises:
            KeyError: No servo has that ID.
        """
        for spec in self.servos:
            if spec.id == servo_id:
                return spec
        raise KeyError(f"no servo with ID {servo_id} in this rig")

    @property
    def arm_servos(self) -> tuple[ServoSpec, ...]:
        """The servos of the arm's joints: every servo but the `GRIPPER` (or an arm's)."""
        return tuple(s for s in self.servos if arm_of(s.joint)[1] != GRIPPER)

    @property
    def arms(self) -> tuple[str, ...]:
        """The `ARMS` this rig's servos belong to; empty for a one-arm rig."""
        return tuple(a for a in ARMS if any(arm_of(s.joint)[0] == a for s in self.servos))

    def arm(self, side: str) -> Rig:
        """One arm of a two-arm rig as a one-arm rig: its servos under their one-arm names.

        The torque policy keeps only that arm's rest angles; the bus settings are shared.

        Raises:
            KeyError: The rig has no servo of that arm.
        """
        servos = tuple(
            replace(s, joint=arm_of(s.joint)[1]) for s in self.servos if arm_of(s.joint)[0] == side
        )
        if not servos:
            raise KeyError(f"no arm {side!r} in this rig (arms: {', '.join(self.arms) or '-'})")
        rest = tuple((arm_of(j)[1], a) for j, a in self.torque.rest_rad if arm_of(j)[0] == side)
        torque = replace(self.torque, rest_rad=rest)
        return replace(self, servos=servos, torque=torque)
