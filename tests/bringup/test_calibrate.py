"""armik calibrate: recover zero ticks, directions and ranges from a simulated out-of-box rig."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path

import pytest
from armik_hardware.mapping import TICKS_PER_REV
from armik_hardware.rig import Rig, ServoSpec
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim import ManualClock, SimChain, SimServo, sim_port_handler

from armik.bringup import command
from armik.bringup.calibrate import (
    POSITIVE_MOVES_DEG,
    CalibrationResult,
    CalibrationStep,
    calibration_steps,
    run_calibration,
)
from armik.bringup.command import ScriptedPrompt, add_calibrate_command, load_answers
from armik.bringup.findings import Finding
from armik.cli import _Parser
from armik.errors import CalibrationError, InputError

RIG_PATH = Path(__file__).resolve().parents[2] / "config" / "rig.toml"
# The true calibration of the simulated arm (bus frame), unlike the rig file's.
ZERO_SHIFT = {1: 37, 2: -50, 3: 100, 4: 12, 5: -80, 6: 5, 7: 60}
FLIPPED = {2, 5, 6}
# How each servo comes out of the box: offsets and drive modes connect will reset.
BOX = {1: {"Homing_Offset": 300}, 2: {"Drive_Mode": 1}, 5: {"Homing_Offset": -150, "Drive_Mode": 1}}
MULTI_TURN = {3: TICKS_PER_REV}  # a torque-off servo whose count went once round


@pytest.fixture
def rig() -> Rig:
    return load_rig(RIG_PATH)


class Arm:
    """A simulated arm: joint angles in, raw Present_Position of each out-of-box servo out."""

    def __init__(self, rig: Rig, truth: Mapping[int, tuple[int, int]]) -> None:
        clock = ManualClock()
        self.rig = rig
        self.truth = truth  # id -> (zero_ticks, direction) in the bus frame
        self.chain = SimChain([SimServo(s.id, s.model, clock=clock) for s in rig.servos], clock)
        for spec in rig.servos:
            for name, value in BOX.get(spec.id, {}).items():
                self.chain.servo(spec.id).write(name, value)
        self.angles = {s.joint: 0.3 for s in rig.servos}  # anywhere before the zero step
        self.apply()

    def raw(self, spec: ServoSpec, angle: float) -> int:
        zero, direction = self.truth[spec.id]
        bus = zero + direction * spec.gear_ratio * angle * TICKS_PER_REV / (2 * math.pi)
        bus = round(bus) + MULTI_TURN.get(spec.id, 0)
        box = BOX.get(spec.id, {})
        homing = box.get("Homing_Offset", 0)
        return homing - bus if box.get("Drive_Mode", 0) & 1 else bus + homing

    def apply(self) -> None:
        for spec in self.rig.servos:
            self.chain.servo(spec.id).write(
                "Present_Position", self.raw(spec, self.angles[spec.joint])
            )

    def move(self, **angles_deg: float) -> None:
        self.angles.update({k: math.radians(v) for k, v in angles_deg.items()})
        self.apply()


def operator(
    arm: Arm, ends_deg: Mapping[str, tuple[float, float]]
) -> Callable[[CalibrationStep], None]:
    """What a careful operator does at each step."""

    def act(step: CalibrationStep) -> None:
        if step.joint is None:
            arm.move(**{j: 0.0 for j in arm.angles})
        elif step.key.endswith(".positive"):
            arm.move(**{step.joint: POSITIVE_MOVES_DEG[step.joint][0] * 1.1})  # roughly there
        elif step.key.endswith(".min"):
            arm.move(**{step.joint: ends_deg[step.joint][0]})
        else:
            arm.move(**{step.joint: ends_deg[step.joint][1]})

    return act


def truth_for(rig: Rig) -> dict[int, tuple[int, int]]:
    return {
        s.id: (s.zero_ticks + ZERO_SHIFT[s.id], -s.direction if s.id in FLIPPED else s.direction)
        for s in rig.servos
    }


def rig_ends_deg(rig: Rig) -> dict[str, tuple[float, float]]:
    return {s.joint: (math.degrees(s.min_rad) + 1, math.degrees(s.max_rad) - 1) for s in rig.servos}


def calibrate(
    rig: Rig, arm: Arm, ends: Mapping[str, tuple[float, float]], **kw: object
) -> CalibrationResult:
    steps = calibration_steps(rig, ranges=kw.get("ranges", True))  # type: ignore[arg-type]
    prompt = ScriptedPrompt([(s.key, "ready") for s in steps], operator(arm, ends))
    return run_calibration(rig, sim_port_handler(arm.chain), prompt, **kw)  # type: ignore[arg-type]


def warnings(result: CalibrationResult, check: str) -> list[Finding]:
    return [f for f in result.findings if f.check == check and f.status != "OK"]


def test_recovers_zero_direction_and_range_of_an_out_of_box_rig(rig: Rig) -> None:
    truth = truth_for(rig)
    ends = rig_ends_deg(rig)
    result = calibrate(rig, Arm(rig, truth), ends)
    assert result.ok, result.findings
    for joint in result.joints:
        zero, direction = truth[joint.servo_id]
        assert abs(joint.zero_ticks - zero) <= 1 and joint.direction == direction
        spec = rig.servo(joint.joint)
        tick_rad = 2 * math.pi / (TICKS_PER_REV * spec.gear_ratio)
        assert joint.range_rad is not None
        for got, want in zip(joint.range_rad, ends[joint.joint], strict=True):
            assert abs(got - math.radians(want)) <= tick_rad
        assert abs(joint.gear_ratio_measured - 1.1 * spec.gear_ratio) < 0.01
    assert not warnings(result, "gear ratio") and not warnings(result, "range")
    assert result.edits()["shoulder_abduction"]["direction"] == truth[2][1]


def test_human_limits_warning(rig: Rig) -> None:
    result = calibrate(
        rig, Arm(rig, truth_for(rig)), rig_ends_deg(rig), human={"elbow_flexion": (0.0, 1.0)}
    )
    (finding,) = warnings(result, "human")
    assert (
        "ID 4 elbow_flexion" in finding.where
        and "exceed the human range [0°, 57°]" in finding.detail
    )


def test_gear_ratio_off_and_travel_narrower_than_the_rig(rig: Rig) -> None:
    arm = Arm(rig, truth_for(rig))
    ends = {**rig_ends_deg(rig), "elbow_flexion": (0.0, 100.0)}
    act = operator(arm, ends)

    def sloppy(step: CalibrationStep) -> None:
        act(step)
        if step.key == "wrist_flexion.positive":
            arm.move(wrist_flexion=POSITIVE_MOVES_DEG["wrist_flexion"][0] * 1.6)

    steps = calibration_steps(rig)
    prompt = ScriptedPrompt([(s.key, "ready") for s in steps], sloppy)
    result = run_calibration(rig, sim_port_handler(arm.chain), prompt, human={})
    (ratio,) = warnings(result, "gear ratio")
    assert "ID 6" in ratio.where and "ratio 1.60" in ratio.detail
    (narrow,) = warnings(result, "range")
    assert (
        "ID 4" in narrow.where
        and "travels [0°, 100°]" in narrow.detail
        and "push on its stop" in narrow.detail
    )


def test_inside_out_range_warns(rig: Rig) -> None:
    ends = {**rig_ends_deg(rig), "wrist_abduction": (25.0, -15.0)}
    result = calibrate(rig, Arm(rig, truth_for(rig)), ends)
    (finding,) = warnings(result, "range")
    assert "inside out" in finding.detail and "ID 7" in finding.where


def test_seam_inside_the_range_warns_with_a_new_zero(rig: Rig) -> None:
    truth = truth_for(rig)
    truth[4] = (3000, 1)  # elbow 0..142° from tick 3000 crosses 4095 -> 0
    result = calibrate(rig, Arm(rig, truth), rig_ends_deg(rig), ranges=False)
    assert result.ok  # the XM430 runs it multi-turn; single-turn keeps the servo's own limits
    (seam,) = [f for f in result.findings if f.check == "seam"]
    assert seam.status == "WARN" and "ID 4" in seam.where and "crosses 4095->0" in seam.detail
    assert "runs multi-turn" in seam.detail
    lo_hi = 1615  # 142° in ticks
    assert f"reads about {round(4095 / 2 - lo_hi / 2)} ticks (now 3000)" in seam.action


def test_joint_that_does_not_move_fails(rig: Rig) -> None:
    arm = Arm(rig, truth_for(rig))
    act = operator(arm, rig_ends_deg(rig))

    def forgetful(step: CalibrationStep) -> None:
        if step.key != "elbow_flexion.positive":
            act(step)

    prompt = ScriptedPrompt(
        [(s.key, "ready") for s in calibration_steps(rig, ranges=False)], forgetful
    )
    result = run_calibration(rig, sim_port_handler(arm.chain), prompt, ranges=False)
    (fail,) = [f for f in result.findings if f.status == "FAIL"]
    assert "ID 4" in fail.where and "moved 0 ticks" in fail.detail
    assert "elbow_flexion" not in result.edits()


def test_torque_on_refuses_before_any_prompt(rig: Rig) -> None:
    arm = Arm(rig, truth_for(rig))
    arm.chain.servo(3).write("Torque_Enable", 1)
    asked: list[str] = []
    with pytest.raises(CalibrationError, match=r"ID 3 \(shoulder_rotation\) has torque on"):
        run_calibration(rig, sim_port_handler(arm.chain), lambda s: asked.append(s.key) or "ready")
    assert not asked
    assert arm.chain.servo(3).read("Torque_Enable") == 1  # left alone: never switched


def test_skip_only_optional_steps(rig: Rig) -> None:
    arm = Arm(rig, truth_for(rig))
    with pytest.raises(CalibrationError, match="step zero: answer 'skip'"):
        run_calibration(rig, sim_port_handler(arm.chain), lambda s: "skip")
    answers = ["ready" if not s.optional else "skip" for s in calibration_steps(rig)]
    prompt = ScriptedPrompt([(None, a) for a in answers], operator(arm, rig_ends_deg(rig)))
    result = run_calibration(rig, sim_port_handler(arm.chain), prompt)
    assert result.ok and all(j.range_rad is None for j in result.joints)


def test_scripted_prompt_checks_step_names() -> None:
    prompt = ScriptedPrompt([("zero", "ready")])
    with pytest.raises(InputError, match="is for step 'zero'"):
        prompt(CalibrationStep("elbow_flexion.positive", "elbow_flexion", "x"))
    with pytest.raises(InputError, match="ended before step zero"):
        ScriptedPrompt([])(CalibrationStep("zero", None, "x"))


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("a.toml", 'answers = ["ready", {step = "elbow_flexion.min", answer = "skip"}]'),
        ("a.json", '["ready", {"step": "elbow_flexion.min", "answer": "skip"}]'),
    ],
    ids=["toml", "json"],
)
def test_load_answers(tmp_path: Path, name: str, text: str) -> None:
    (tmp_path / name).write_text(text)
    assert load_answers(str(tmp_path / name)) == [(None, "ready"), ("elbow_flexion.min", "skip")]


@pytest.mark.parametrize(
    ("entry", "says"),
    [
        ('{step = "elbow_flexion.max", answr = "skip"}', "unknown key 'answr'"),  # was "ready"
        ('{step = "zero", answer = "skip"}', "step 'zero' cannot be skipped"),  # was at its step
        ('{step = "elbow_flexion.positive", answer = "s"}', "step 'elbow_flexion.positive' cannot"),
    ],
)
def test_an_answer_calibrate_cannot_take_is_refused_when_the_file_is_read(
    tmp_path: Path, entry: str, says: str
) -> None:
    (tmp_path / "a.toml").write_text(f'answers = ["ready", {entry}]')
    with pytest.raises(InputError, match=f"answer 2: {says}"):
        load_answers(str(tmp_path / "a.toml"))


def test_load_answers_rejects_garbage(tmp_path: Path) -> None:
    (tmp_path / "a.toml").write_text("answers = 3")
    with pytest.raises(InputError, match="expected a list"):
        load_answers(str(tmp_path / "a.toml"))
    # A word calibrate does not take was found only at its step, with the steps before it done.
    (tmp_path / "a.toml").write_text('answers = ["ready", " OK ", {step = "zero", answer = "no"}]')
    with pytest.raises(InputError, match=r"answer 3 'no' is not an answer: give one of 'ready'"):
        load_answers(str(tmp_path / "a.toml"))


# --- the command -------------------------------------------------------------------------------


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = _Parser(prog="armik")
    commands = parser.add_subparsers(dest="command", parser_class=_Parser)
    add_calibrate_command(commands)
    return parser.parse_args(argv)


def test_command_writes_a_calibrated_rig_with_comments_and_a_diff(
    rig: Rig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    source = tmp_path / "rig.toml"
    source.write_text(RIG_PATH.read_text(encoding="utf-8"), encoding="utf-8")
    truth = truth_for(rig)
    arm = Arm(rig, truth)
    monkeypatch.setattr(command, "_open", lambda rig, port: sim_port_handler(arm.chain))
    monkeypatch.setattr(
        command,
        "ScriptedPrompt",
        functools.partial(ScriptedPrompt, on_step=operator(arm, rig_ends_deg(rig))),
    )
    answers = tmp_path / "answers.toml"
    answers.write_text("answers = [" + ", ".join(['"ready"'] * len(calibration_steps(rig))) + "]\n")
    args = _parse(["calibrate", "--rig", str(source), "--answers", str(answers)])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    written = tmp_path / "rig.calibrated.toml"
    assert f"+++ {written}" in out and f"written: {written}" in out
    new = written.read_text(encoding="utf-8")
    old_comments = [
        line for line in source.read_text().splitlines() if line.lstrip().startswith("#")
    ]
    assert old_comments == [line for line in new.splitlines() if line.lstrip().startswith("#")]
    calibrated = load_rig(written)
    for spec in calibrated.servos:
        assert (spec.zero_ticks, spec.direction) == truth[spec.id]
        old = rig.servo(spec.joint)
        assert (
            dataclasses.replace(old, zero_ticks=spec.zero_ticks, direction=spec.direction) == spec
        )
    assert tomllib.loads(new)["torque"] == tomllib.loads(source.read_text())["torque"]


def test_command_does_not_write_after_a_failure(
    rig: Rig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    arm = Arm(rig, truth_for(rig))  # nobody moves it: every positive step fails
    monkeypatch.setattr(command, "_open", lambda rig, port: sim_port_handler(arm.chain))
    answers = tmp_path / "a.json"
    answers.write_text('{"answers": ' + str(["ready"] * 8).replace("'", '"') + "}")
    out = tmp_path / "out.toml"
    args = _parse(
        [
            "calibrate",
            "--rig",
            str(RIG_PATH),
            "--answers",
            str(answers),
            "--no-ranges",
            "--out",
            str(out),
        ]
    )
    assert args.run(args) == 1
    assert "rig file was not written" in capsys.readouterr().out and not out.exists()


def test_travel_across_the_seam_beyond_the_limits_warns(rig: Rig) -> None:
    truth = truth_for(rig)
    spec = rig.servo("wrist_abduction")
    top = round(spec.max_rad * TICKS_PER_REV / (2 * math.pi))
    truth[7] = (4095 - top - 100, 1)  # limits clear the seam by 100 ticks
    ends = {**rig_ends_deg(rig), "wrist_abduction": (-15.0, math.degrees(spec.max_rad) + 20)}
    result = calibrate(rig, Arm(rig, truth), ends)
    (seam,) = [f for f in result.findings if f.check == "seam"]
    assert seam.status == "WARN" and "travel beyond the rig limits crosses" in seam.detail
    assert result.ok


def test_terminal_prompt(monkeypatch: pytest.MonkeyPatch) -> None:
    step = CalibrationStep("elbow_flexion.min", "elbow_flexion", "move it", optional=True)
    monkeypatch.setattr("builtins.input", lambda text: "s")
    assert command.terminal_prompt(step) == "skip"
    monkeypatch.setattr("builtins.input", lambda text: "")
    assert command.terminal_prompt(step) == "ready"

    def closed(text: str) -> str:
        raise EOFError

    monkeypatch.setattr("builtins.input", closed)
    # An input error (exit 2), as setup-servos says on the same: it was 1 (a review).
    with pytest.raises(InputError, match="--answers"):
        command.terminal_prompt(step)


def test_a_two_arm_rig_is_calibrated_arm_after_arm_into_its_arm_tables(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    source = tmp_path / "arms.toml"
    source.write_text((RIG_PATH.parent / "two_arms.toml").read_text(encoding="utf-8"))
    rig = load_rig(source)
    assert rig.arms == ("left", "right")
    truth = {  # a gripper is not calibrated (it has no zero posture): it keeps its values
        s.id: (s.zero_ticks, s.direction)
        if s.joint.endswith("gripper")
        else (s.zero_ticks + 7 * (s.id % 10) - 20, -s.direction if s.id in (12, 5) else s.direction)
        for s in rig.servos
    }
    arm = Arm(rig, truth)
    arms = iter(rig.arms)  # the command calibrates left, then right, each from the zero posture
    side = ""

    def act(step: CalibrationStep) -> None:
        nonlocal side
        if step.joint is None:
            side = next(arms)
            arm.move(**{j: 0.0 for j in arm.angles if j.startswith(f"{side}.")})
        else:
            arm.move(**{f"{side}.{step.joint}": POSITIVE_MOVES_DEG[step.joint][0] * 1.1})

    monkeypatch.setattr(command, "_open", lambda rig, port: sim_port_handler(arm.chain))
    monkeypatch.setattr(command, "ScriptedPrompt", functools.partial(ScriptedPrompt, on_step=act))
    steps = sum(len(calibration_steps(rig.arm(a), ranges=False)) for a in rig.arms)
    answers = tmp_path / "answers.toml"
    answers.write_text("answers = [" + ", ".join(['"ready"'] * steps) + "]\n")
    args = _parse(["calibrate", "--rig", str(source), "--answers", str(answers), "--no-ranges"])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert "--- the left arm" in out and "--- the right arm" in out
    assert "ID 12 left.shoulder_abduction" in out  # findings name the servo as the rig does
    written = tmp_path / "arms.calibrated.toml"
    calibrated = load_rig(written)
    for spec in calibrated.servos:
        assert (spec.zero_ticks, spec.direction) == truth[spec.id], spec.joint
    assert "[arm.left.servo.elbow_flexion]" in written.read_text()


def test_s_at_a_required_step_asks_again_instead_of_ending_the_session(monkeypatch):
    # docs/hardware.md: "or type s to skip". Typed at a required step it raised "answer 'skip'
    # not understood" and the calibration ended, every answer given so far lost.
    step = CalibrationStep("elbow_flexion.positive", "elbow_flexion", "bend it", optional=False)
    asked: list[str] = []
    answers = iter(["s", "skip", ""])
    monkeypatch.setattr("builtins.input", lambda text: asked.append(text) or next(answers))
    assert command.terminal_prompt(step) == "ready"
    assert len(asked) == 3 and all("cannot be skipped" in text for text in asked[1:])


def test_an_answer_that_is_not_done_is_asked_again_not_taken_as_done(monkeypatch):
    # A review: "no", "quit" and "abort" were each taken as "done", and the step's posture was
    # recorded wherever the arm happened to be.
    step = CalibrationStep("elbow_flexion.positive", "elbow_flexion", "bend it", optional=True)
    asked: list[str] = []
    answers = iter(["no", "quit", "abort", "done"])
    monkeypatch.setattr("builtins.input", lambda text: asked.append(text) or next(answers))
    assert command.terminal_prompt(step) == "ready"
    assert len(asked) == 4 and all("not understood" in text for text in asked[1:])
    assert "'abort' not understood" in asked[3] and "Ctrl-C stops" in asked[3]


def test_a_script_answer_means_what_the_same_word_at_the_terminal_means():
    # A review: the terminal took "done" or "yes" as done, an --answers script stopped the
    # session at that step with "not understood".
    from armik.bringup.calibrate import _ask

    step = CalibrationStep("elbow_flexion.positive", "elbow_flexion", "bend it", optional=True)
    for word in ("done", "yes", "OK", ""):
        assert _ask(lambda _step, w=word: w, step) is True
    assert _ask(lambda _step: "s", step) is False
