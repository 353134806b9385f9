"""The ``armik check`` and ``armik calibrate`` commands: argument parsing, terminal, files.

This module owns the terminal for both commands (the table, the posture, the prompts, the
diff); the checks and the calibration themselves live in `armik.bringup.check` and
`armik.bringup.calibrate` and only log. Exit codes (README): 0 ready / written, 1 a
runtime failure or a failed check (each with what to do next), 2 bad usage or a bad rig or
answers file (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from armik_hardware.errors import BusError, PortOpenError, RigError
from armik_hardware.port import open_port
from armik_hardware.rig import JOINT_NAMES, Rig, arm_of
from armik_hardware.rig_toml import load_rig, rig_from_dict
from dynamixel_sdk import PortHandler

from armik.bringup.calibrate import (
    READY_WORDS,
    SKIP_WORDS,
    CalibrationStep,
    may_be_skipped,
    run_calibration,
)
from armik.bringup.check import CheckReport, run_check
from armik.bringup.findings import Finding, format_findings
from armik.bringup.posture_plot import plot_posture
from armik.bringup.rigfile import replace_servo_values, unified_diff
from armik.config import TEXT_ENCODING, check_writable, shipped_config_path, shipped_rig_notice
from armik.errors import ArmikError, ConfigError, InputError

__all__ = [
    "add_check_command",
    "add_calibrate_command",
    "ScriptedPrompt",
    "load_answers",
    "terminal_prompt",
]

CHECK_EXAMPLE = """example:
  armik check --rig my_rig.toml --port /dev/ttyUSB0 --plot preflight.png
  armik check --port /tmp/dxl        # the shipped rig (armik init-rig writes a copy to edit)
"""
CALIBRATE_EXAMPLE = """example:
  armik calibrate --rig my_rig.toml --port /dev/ttyUSB0 --out my_rig.new.toml
  armik calibrate --rig my_rig.toml --answers steps.toml   # scripted: answers = ["ready", ...]
"""


def _say(text: str = "") -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _load(path: str | None) -> Rig:
    try:
        return load_rig(path)
    except RigError as err:
        raise ConfigError(str(err)) from err


def _rig_path(args: argparse.Namespace) -> str:
    """``--rig``, or the shipped rig file (said on stderr) when it is not given."""
    if args.rig is not None:
        return str(args.rig)
    sys.stderr.write(shipped_rig_notice(args.command) + "\n")
    return str(shipped_config_path("rig.toml"))


def arms_of(joints_rad: Mapping[str, float]) -> dict[str | None, dict[str, float]]:
    """Servo name -> angle, split by arm (None: a one-arm rig) under one-arm joint names."""
    by_arm: dict[str | None, dict[str, float]] = {}
    for name, value in joints_rad.items():
        arm, joint = arm_of(name)
        by_arm.setdefault(arm, {})[joint] = value
    return by_arm


def _print_posture(joints_rad: Mapping[str, float]) -> None:
    for arm, joints in arms_of(joints_rad).items():
        which = "" if arm is None else f", {arm} arm"
        _say(f"\njoint angles{which} (as the bus will read them):")
        for name in JOINT_NAMES:
            value = joints.get(name)
            shown = "unknown" if value is None else f"{math.degrees(value):7.1f}°"
            _say(f"  {name:<20} {shown}")


def _open(rig: Rig, port: str) -> PortHandler:
    return open_port(port, rig.bus.baud)


def _run_check(args: argparse.Namespace) -> int:
    check_writable(args.plot, "--plot")
    path = _rig_path(args)
    rig = _load(path)
    port_name = args.port or rig.bus.port
    try:
        port = _open(rig, port_name)
    except PortOpenError as err:
        report = CheckReport((Finding("port", port_name, "FAIL", "does not open", str(err)),))
    else:
        try:
            report = run_check(rig, port)
        except BusError as err:
            sys.stderr.write(f"armik check: {err}\n")
            return 1
        finally:
            port.closePort()
    report = replace(report, findings=(*_rig_file_findings(args, path), *report.findings))
    _say(format_findings(report.findings))
    if report.joints_rad:
        _print_posture(report.joints_rad)
    if args.plot and report.joints_rad:
        by_arm = arms_of(report.joints_rad)
        plot_posture(by_arm, args.plot)
        names = " and ".join(sorted(str(arm) for arm in by_arm))
        which = "" if None in by_arm else f" of the {names} arm{'s' if len(by_arm) > 1 else ''}"
        _say(f"\nposture{which} drawn to {args.plot}")
    failures = report.failures()
    _say("\nready" if report.ready else f"\nNOT READY: {len(failures)} check(s) failed (see above)")
    return 0 if report.ready else 1


def _rig_file_findings(args: argparse.Namespace, path: str) -> tuple[Finding, ...]:
    """The rig file's other tables as the session reads them (``[teleop]``, ``[operator]``, …).

    ``armik teleop`` refuses a rate or a limit of NaN, a negative time, an infinite speed; a
    check that read only the servos' tables said "ready" for such a file.
    """
    session_reads = getattr(args, "session_reads", None)
    if session_reads is None:
        return ()
    try:
        session_reads(path)
    except ArmikError as err:
        return (Finding("rig file", path, "FAIL", str(err), "fix it: armik teleop refuses it"),)
    read = "[teleop], [operator] and [filter] as armik teleop reads them"
    return (Finding("rig file", path, "OK", read),)


def add_check_command(
    commands: argparse._SubParsersAction[Any],
    session_reads: Callable[[str], object] | None = None,
) -> None:
    """Register ``armik check`` on the CLI's subcommands.

    ``session_reads(path)`` reads a rig file as a teleop session does (raising ``ArmikError``
    on a bad table): the CLI passes it in, since this package sits below ``armik.teleop``.
    """
    parser = commands.add_parser(
        "check",
        help="pre-flight a rig without writing to the servos",
        description="Read-only pre-flight: the rig file as teleop reads it, port, USB latency "
        "timer, IDs/models/firmware, the settings connect would write, torque, hardware errors, "
        "present positions and the posture they mean. Exit 0 only when every check passes "
        "(warnings allowed).",
        epilog=CHECK_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--rig", metavar="FILE", help="rig TOML file (default: the shipped one)")
    parser.add_argument("--port", help="serial device (default: the rig's [bus] port)")
    parser.add_argument("--plot", metavar="FILE", help="draw the present posture to a PNG")
    parser.set_defaults(run=_run_check, session_reads=session_reads)


# --- calibrate -----------------------------------------------------------------------------------


def terminal_prompt(step: CalibrationStep) -> str:
    """Ask the operator on the terminal; Enter means done, ``s`` skips an optional step.

    Anything else is asked again: taken as "done", a "no" recorded the posture wherever the
    arm happened to be.

    Raises:
        InputError: Standard input is closed (exit 2, as ``setup-servos`` on the same).
    """
    hint = "Enter when done, s + Enter to skip" if step.optional else "press Enter when done"
    question = f"\n{step.instruction}\n  [{hint}] "
    while True:
        try:
            answer = input(question)
        except EOFError as err:
            raise InputError("no answer (stdin closed); script the steps with --answers") from err
        said = answer.strip().lower()
        if said in READY_WORDS:
            return "ready"
        if said in SKIP_WORDS and step.optional:
            return "skip"
        if said in SKIP_WORDS:  # a required skip ended the whole session, answers and all
            question = "  this step cannot be skipped: do it, then press Enter "
        else:  # "no", "quit": was taken as done, and the posture recorded wherever the arm was
            question = f"  {answer.strip()!r} not understood: {hint} (Ctrl-C stops) "


def load_answers(path: str) -> list[tuple[str | None, str]]:
    """Read an answers script: ``answers = ["ready", {step = "zero", answer = "ready"}, ...]``.

    TOML, or JSON if the file ends in ``.json`` (a list, or an object with ``answers``).

    Returns:
        (expected step key or None, answer) per step, in order.

    Raises:
        InputError: The file is missing or malformed (the message names the file and entry).
    """
    try:
        text = Path(path).read_text(encoding=TEXT_ENCODING)
        data: Any = json.loads(text) if path.endswith(".json") else tomllib.loads(text)
    except OSError as err:
        raise InputError(f"cannot read the answers file {path}: {err.strerror}") from err
    except (ValueError, tomllib.TOMLDecodeError) as err:
        kind = "JSON" if path.endswith(".json") else "TOML"
        raise InputError(f"{path}: not valid {kind}: {err}") from err
    items = data.get("answers") if isinstance(data, dict) else data
    if not isinstance(items, list):
        raise InputError(f'{path}: expected a list `answers = ["ready", ...]`')
    out: list[tuple[str | None, str]] = []
    for number, item in enumerate(items, start=1):
        if isinstance(item, str):
            out.append((None, item))
        elif isinstance(item, dict) and isinstance(item.get("answer", "ready"), str):
            unknown = sorted(set(item) - {"step", "answer"})
            if unknown:  # {answr = "skip"} was taken as "ready": a range end recorded, not skipped
                raise InputError(
                    f"{path}: answer {number}: unknown key {unknown[0]!r} (give step and answer)"
                )
            step = item.get("step")
            out.append((str(step) if step is not None else None, str(item.get("answer", "ready"))))
        else:
            raise InputError(f"{path}: answer {number}: expected a string or {{step, answer}}")
        step, said = out[-1][0], out[-1][1].strip().lower()
        if said not in READY_WORDS and said not in SKIP_WORDS:  # found before any step runs
            words = ", ".join(repr(w) for w in (*READY_WORDS, *SKIP_WORDS) if w)
            raise InputError(
                f"{path}: answer {number} {out[-1][1]!r} is not an answer: give one of {words}"
            )
        if said in SKIP_WORDS and step is not None and not may_be_skipped(step):
            raise InputError(
                f"{path}: answer {number}: step {step!r} cannot be skipped (only a range end, "
                "<joint>.min or <joint>.max, can)"
            )
    return out


class ScriptedPrompt:
    """A `Prompt` that replays answers; `on_step` (e.g. a test moving simulated servos) runs first.

    Args:
        answers: (expected step key or None, answer) per step, in order (`load_answers`).
        on_step: Called with each step before its answer is given: what the operator "does".
    """

    def __init__(
        self,
        answers: Sequence[tuple[str | None, str]],
        on_step: Callable[[CalibrationStep], None] | None = None,
    ) -> None:
        self._answers = list(answers)
        self._next = 0
        self._on_step = on_step

    def __call__(self, step: CalibrationStep) -> str:
        """The next answer, after `on_step` has run.

        Raises:
            InputError: The script has run out, or names another step.
        """
        if self._next >= len(self._answers):
            raise InputError(f"the answers script ended before step {step.key}")
        key, answer = self._answers[self._next]
        self._next += 1
        if key is not None and key != step.key:
            raise InputError(
                f"answer {self._next} is for step {key!r}, but the step is {step.key!r}"
            )
        if self._on_step is not None:
            self._on_step(step)
        return answer


def _on_arm(finding: Finding, arm: str | None) -> Finding:
    """A finding of one arm's calibration, its servo named as the two-arm rig names it."""
    if arm is None:
        return finding
    where = re.sub(r"^(ID \d+ )?", lambda m: f"{m.group(0)}{arm}.", finding.where, count=1)
    return replace(finding, where=where)


def _default_out(rig_path: str, shipped: bool = False) -> str:
    path = Path(rig_path)
    if shipped:  # never next to the installed package's file: in the current folder
        return path.stem + ".calibrated.toml"
    return str(path.with_name(path.stem + ".calibrated.toml"))


def _run_calibrate(args: argparse.Namespace) -> int:
    rig_path = _rig_path(args)
    rig = _load(rig_path)
    text = Path(rig_path).read_text(encoding=TEXT_ENCODING)
    prompt = ScriptedPrompt(load_answers(args.answers)) if args.answers else terminal_prompt
    out = args.out or _default_out(rig_path, shipped=args.rig is None)
    check_writable(out, "--out")  # before the operator moves the arm through every step
    port_name = args.port or rig.bus.port
    findings: list[Finding] = []
    edits: dict[str, dict[str, int]] = {}
    try:
        port = _open(rig, port_name)
        try:
            for arm in rig.arms or (None,):  # a two-arm rig: one arm after the other
                if arm is not None:
                    _say(f"\n--- the {arm} arm ({arm}.* servos) ---")
                part = rig if arm is None else rig.arm(arm)
                result = run_calibration(part, port, prompt, ranges=not args.no_ranges)
                findings += [_on_arm(f, arm) for f in result.findings]
                prefix = "" if arm is None else f"{arm}."
                edits.update({prefix + joint: values for joint, values in result.edits().items()})
        finally:
            port.closePort()
    except BusError as err:
        sys.stderr.write(f"armik calibrate: {err}\n")
        return 1
    _say(format_findings(tuple(findings)))
    if any(f.status == "FAIL" for f in findings):
        _say("\ncalibration FAILED: the rig file was not written (fix the FAIL lines above)")
        return 1
    new_text = replace_servo_values(text, edits)
    try:
        rig_from_dict(tomllib.loads(new_text), out)
    except RigError as err:
        sys.stderr.write(f"armik calibrate: the calibrated rig would be invalid: {err}\n")
        return 1
    try:
        Path(out).write_text(new_text, encoding="utf-8")
    except OSError as err:
        raise ArmikError(f"cannot write {out}: {err.strerror}") from err
    diff = unified_diff(text, new_text, rig_path, out)
    _say("\n" + (diff or "no change: the rig was already calibrated\n") + f"written: {out}")
    return 0


def add_calibrate_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik calibrate`` on the CLI's subcommands."""
    parser = commands.add_parser(
        "calibrate",
        help="record zero ticks and directions with the arm moved by hand (torque off)",
        description="Guided calibration with torque off (never switched): zero posture, one "
        "positive move per joint, optionally both ends of travel. Writes a new rig file with the "
        "new zero_ticks and direction, every comment kept, and prints the diff.",
        epilog=CALIBRATE_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--rig", metavar="FILE", help="rig TOML file (default: the shipped one)")
    parser.add_argument("--port", help="serial device (default: the rig's [bus] port)")
    parser.add_argument("--out", metavar="FILE", help="output rig (default: <rig>.calibrated.toml)")
    parser.add_argument("--answers", metavar="FILE", help="scripted answers (TOML or JSON)")
    parser.add_argument("--no-ranges", action="store_true", help="skip the ends-of-travel steps")
    parser.set_defaults(run=_run_calibrate)
