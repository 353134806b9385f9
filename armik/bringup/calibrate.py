"""``armik calibrate``: find each servo's zero ticks and direction with the arm moved by hand.

Torque stays off throughout: every reading first verifies it is off, and nothing is ever written
to a servo. The operator is asked (through an injectable `Prompt`) to:

1. place the arm in the zero posture (docs/algorithm.md); every servo's ticks are recorded;
2. joint by joint, move to a named positive position (`POSITIVE_MOVES_DEG`): the sign of the tick
   change is the direction, its size checks the gear ratio (warned when > 25 % off);
3. optionally move each joint to both ends of its travel: the recorded range is compared with
   the rig limits, the human limits, and the encoder seam.

Readings are converted to what the bus reads once it has configured the servo (Homing_Offset 0,
Drive_Mode 0: `armik_hardware.probe.unwrapped_bus_ticks`), so an out-of-box rig calibrates to
the values the bus needs; deltas use the continuous count of a torque-off servo (seam-safe).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TypeAlias

from armik_hardware.control_table import model_number_from_name
from armik_hardware.mapping import fold_ticks
from armik_hardware.probe import ServoProbe, read_positions, unwrapped_bus_ticks
from armik_hardware.register_map import register_map
from armik_hardware.rig import Rig, ServoSpec
from dynamixel_sdk import PortHandler

from armik.bringup.findings import (
    Finding,
    human_ranges_rad,
    range_findings,
    seam_problem,
    travel_seam_problem,
)
from armik.errors import CalibrationError

__all__ = [
    "POSITIVE_MOVES_DEG",
    "RATIO_TOLERANCE",
    "CalibrationStep",
    "Prompt",
    "JointCalibration",
    "CalibrationResult",
    "calibration_steps",
    "run_calibration",
]

logger = logging.getLogger(__name__)

POSITIVE_MOVES_DEG: dict[str, tuple[float, str]] = {
    "shoulder_flexion": (90.0, "raise the straight arm forward to horizontal (about 90°)"),
    "shoulder_abduction": (
        90.0,
        "raise the straight arm sideways, away from the body, to horizontal (about 90°)",
    ),
    "shoulder_rotation": (
        45.0,
        "upper arm hanging, elbow bent: swing the forearm towards the belly (internal "
        "rotation) by about 45°",
    ),
    "elbow_flexion": (90.0, "flex the elbow to about 90° (forearm horizontal, pointing forward)"),
    "forearm_pronation": (45.0, "turn the palm down (thumb inwards) by about 45°"),
    "wrist_flexion": (45.0, "bend the hand towards the palm side by about 45°"),
    "wrist_abduction": (20.0, "tilt the hand towards the thumb (radial deviation) by about 20°"),
}
"""Joint -> (nominal angle in degrees, instruction) of the positive move; positive directions
as in `armik.kinematics.posture.JOINT_POSITIVE_DIRECTION`."""

RATIO_TOLERANCE = 0.25
"""Warn when the measured gear ratio is off the rig's by more than this fraction."""
_MOVED_MIN = 0.3  # below this fraction of the expected move, the joint "did not move"
ZERO_INSTRUCTION = (
    "place the arm in the zero posture: hanging straight down, elbow extended, forearm "
    "semi-pronated (thumb forward), wrist neutral"
)


@dataclass(frozen=True, slots=True)
class CalibrationStep:
    """One thing the operator is asked to do.

    Attributes:
        key: ``"zero"``, ``"<joint>.positive"``, ``"<joint>.min"`` or ``"<joint>.max"``.
        joint: The joint concerned (None for the zero posture).
        instruction: What to do, for the terminal.
        optional: True if the operator may answer ``"skip"`` (range ends).
    """

    key: str
    joint: str | None
    instruction: str
    optional: bool = False


Prompt: TypeAlias = Callable[[CalibrationStep], str]
"""Shows a step and returns once the operator has done it: ``"ready"`` or ``"skip"``."""


@dataclass(frozen=True, slots=True)
class JointCalibration:
    """What the calibration found for one joint.

    Attributes:
        joint: Joint name.
        servo_id: Bus ID.
        zero_ticks: Bus reading in the zero posture, 0..4095.
        direction: +1 if ticks grow with the joint angle, else -1.
        gear_ratio_measured: Servo turns per joint turn from the positive move.
        range_rad: Recorded (lower end, upper end) angles in the new calibration, or None.
    """

    joint: str
    servo_id: int
    zero_ticks: int
    direction: int
    gear_ratio_measured: float
    range_rad: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class CalibrationResult:
    """The calibration: per-joint values and the findings (warnings, failures) on the way.

    Attributes:
        joints: One per arm joint whose positive move registered (a FAIL leaves it out).
        findings: Every check on the way (``OK``, ``WARN``, ``FAIL``); any ``FAIL`` means not
            ``ok`` (the rig file is not written).
    """

    joints: tuple[JointCalibration, ...]
    findings: tuple[Finding, ...]

    @property
    def ok(self) -> bool:
        """True if nothing failed (the rig file may be written)."""
        return all(f.status != "FAIL" for f in self.findings)

    def edits(self) -> dict[str, dict[str, int]]:
        """Joint -> rig-file keys to replace (``zero_ticks``, ``direction``)."""
        return {
            j.joint: {"zero_ticks": j.zero_ticks, "direction": j.direction} for j in self.joints
        }


def may_be_skipped(key: str) -> bool:
    """True for a step the operator may skip: a range end (``<joint>.min``, ``<joint>.max``).

    The zero posture and each joint's positive direction are what the calibration is for.
    """
    return key.rpartition(".")[2] in ("min", "max")


def calibration_steps(rig: Rig, *, ranges: bool = True) -> list[CalibrationStep]:
    """Every step of a calibration of `rig`, in the order they are asked."""
    steps = [CalibrationStep("zero", None, ZERO_INSTRUCTION)]
    for spec in rig.arm_servos:  # a gripper's open/closed angles are set in [gripper]
        _, text = POSITIVE_MOVES_DEG[spec.joint]
        steps.append(CalibrationStep(f"{spec.joint}.positive", spec.joint, f"{spec.joint}: {text}"))
        if ranges:
            for end, limit in (("min", spec.min_rad), ("max", spec.max_rad)):
                steps.append(
                    CalibrationStep(
                        f"{spec.joint}.{end}",
                        spec.joint,
                        f"{spec.joint}: move to its {'lower' if end == 'min' else 'upper'} end "
                        f"of travel (rig limit {math.degrees(limit):.0f}°), or skip",
                        optional=may_be_skipped(f"{spec.joint}.{end}"),
                    )
                )
    return steps


class _Reader:
    """Reads the rig's servos, refusing to go on if one is missing, wrong, or has torque on."""

    def __init__(self, rig: Rig, port: PortHandler) -> None:
        self.rig = rig
        self.port = port

    def read(self) -> dict[int, ServoProbe]:
        probes = read_positions(
            self.port, {s.id: s.model for s in self.rig.servos}, protocol=self.rig.bus.protocol
        )
        for spec in self.rig.servos:
            probe = probes[spec.id]
            who = f"ID {spec.id} ({spec.joint})"
            if not probe.answered:
                raise CalibrationError(f"{who} does not answer; run `armik check` first")
            if probe.model_number != model_number_from_name(spec.model):
                raise CalibrationError(
                    f"{who} is a {probe.model_name}, the rig says {spec.model}; run `armik check`"
                )
            if probe.get("Torque_Enable") != 0:
                raise CalibrationError(
                    f"{who} has torque on (or unreadable): calibration moves the arm by hand and "
                    "never switches torque (turning it off would drop the arm); support the arm, "
                    "power-cycle the servos, then calibrate again"
                )
            if probe.get("Present_Position") is None:
                raise CalibrationError(f"{who}: Present_Position could not be read")
        return probes

    def ticks(self, spec: ServoSpec) -> int:
        probe = self.read()[spec.id]
        return unwrapped_bus_ticks(probe, probe.get("Present_Position") or 0)


#: Answers that mean a step is done (Enter alone is ""), at the terminal and in a script.
READY_WORDS = ("", "ready", "done", "y", "yes", "ok")
#: Answers that skip an optional step.
SKIP_WORDS = ("s", "skip")


def _ask(prompt: Prompt, step: CalibrationStep) -> bool:
    """Run one step; True if done, False if skipped."""
    answer = prompt(step).strip().lower()
    if answer in READY_WORDS:
        return True
    if answer in SKIP_WORDS and step.optional:
        return False
    allowed = "'ready' or 'skip'" if step.optional else "'ready'"
    raise CalibrationError(f"step {step.key}: answer {answer!r} not understood; expected {allowed}")


def _ticks_per_rev(spec: ServoSpec) -> float:
    return register_map(spec.model).ticks_per_rev  # 4096; AX, XL-320: 1024 over 300 degrees


def _ticks_per_rad(spec: ServoSpec) -> float:
    return spec.gear_ratio * _ticks_per_rev(spec) / (2.0 * math.pi)


def _positive(
    spec: ServoSpec, zero: int, moved: int, findings: list[Finding]
) -> tuple[int, float] | None:
    """Direction and measured gear ratio from the positive move (None if it did not move)."""
    nominal_rad = math.radians(POSITIVE_MOVES_DEG[spec.joint][0])
    expected = _ticks_per_rad(spec) * nominal_rad
    delta = moved - zero
    units = register_map(spec.model)
    full_turn = units.position_max + 1 == units.ticks_per_rev  # AX: a dead zone, no seam
    if full_turn and expected < units.position_max / 2:  # under half a turn: the shorter way
        half = (units.position_max + 1) // 2
        delta = (delta + half) % (2 * half) - half
    where = f"ID {spec.id} {spec.joint}"
    if abs(delta) < _MOVED_MIN * expected:
        findings.append(
            Finding(
                "direction",
                where,
                "FAIL",
                f"moved {abs(delta)} ticks, expected about {expected:.0f}",
                "check the horn/coupling and that this joint was moved, then calibrate again",
            )
        )
        return None
    direction = 1 if delta > 0 else -1
    ratio = abs(delta) / (_ticks_per_rev(spec) * nominal_rad / (2.0 * math.pi))
    if abs(ratio / spec.gear_ratio - 1.0) > RATIO_TOLERANCE:
        findings.append(
            Finding(
                "gear ratio",
                where,
                "WARN",
                f"{abs(delta)} ticks for about {math.degrees(nominal_rad):.0f}° = ratio "
                f"{ratio:.2f}, the rig says {spec.gear_ratio:g}",
                "repeat the move closer to the named angle; if it persists fix gear_ratio",
            )
        )
    flipped = " (flipped)" if direction != spec.direction else ""
    findings.append(Finding("direction", where, "OK", f"direction {direction:+d}{flipped}"))
    return direction, ratio


def run_calibration(
    rig: Rig,
    port_handler: PortHandler,
    prompt: Prompt,
    *,
    ranges: bool = True,
    human: Mapping[str, tuple[float | None, float | None]] | None = None,
) -> CalibrationResult:
    """Calibrate zero ticks and directions of every servo with the arm moved by hand.

    Args:
        rig: The rig (IDs, models, gear ratios, limits).
        port_handler: An open `dynamixel_sdk.PortHandler` (a real port or the simulator's).
        prompt: Shows each step and returns when the operator has done it.
        ranges: Also ask for both ends of each joint's travel.
        human: Joint -> human (low, high) limits in radians, None where unknown; default
            `armik.bringup.findings.human_ranges_rad` of the shipped body.

    Returns:
        The per-joint values and the findings.

    Raises:
        CalibrationError: A servo is missing, of the wrong model, has torque on, or the operator's
            answer is not understood.
    """
    if human is None:
        human = human_ranges_rad()
    reader = _Reader(rig, port_handler)
    steps = {s.key: s for s in calibration_steps(rig, ranges=ranges)}
    reader.read()  # refuse before the first prompt if torque is on or a servo is missing
    _ask(prompt, steps["zero"])
    zero_probes = reader.read()
    zeros = {
        s.id: unwrapped_bus_ticks(zero_probes[s.id], zero_probes[s.id].get("Present_Position") or 0)
        for s in rig.servos
    }
    findings: list[Finding] = []
    joints: list[JointCalibration] = []
    for spec in rig.arm_servos:
        zero = zeros[spec.id]
        _ask(prompt, steps[f"{spec.joint}.positive"])
        found = _positive(spec, zero, reader.ticks(spec), findings)
        if found is None:
            continue
        direction, ratio = found
        zero_folded = fold_ticks(zero)
        ends: list[float] = []
        for end in ("min", "max") if ranges else ():
            if _ask(prompt, steps[f"{spec.joint}.{end}"]):
                ends.append(direction * (reader.ticks(spec) - zero) / _ticks_per_rad(spec))
        range_rad = (ends[0], ends[1]) if len(ends) == 2 else None
        if range_rad is not None:
            range_findings(spec, range_rad, human, findings)
        seam = seam_problem(spec, zero_folded, direction)
        if seam is None and range_rad is not None:
            seam = travel_seam_problem(spec, zero_folded, direction, range_rad)
        if seam is not None:
            findings.append(seam)
        joints.append(
            JointCalibration(spec.joint, spec.id, zero_folded, direction, ratio, range_rad)
        )
    for f in findings:
        if f.status != "OK":
            logger.info("%s %s %s: %s", f.status, f.check, f.where, f.detail)
    return CalibrationResult(tuple(joints), tuple(findings))
