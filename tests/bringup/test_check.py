"""armik check: the read-only pre-flight against simulated rigs with injected problems."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Mapping
from pathlib import Path

import pytest
from armik_hardware.mapping import ticks_from_rad
from armik_hardware.rig import Rig
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim import HW_OVERLOAD, ManualClock, SimChain, SimServo, sim_port_handler

from armik.bringup import command
from armik.bringup.check import CheckReport, Finding, run_check
from armik.bringup.command import add_check_command
from armik.bringup.findings import format_findings
from armik.cli import _Parser
from armik.errors import ConfigError, UsageError

RIG_PATH = Path(__file__).resolve().parents[2] / "config" / "rig.toml"


@pytest.fixture
def rig() -> Rig:
    return load_rig(RIG_PATH)


def rig_chain(
    rig: Rig,
    initial: Mapping[int, Mapping[str, int]] | None = None,
    *,
    models: Mapping[int, str] | None = None,
    skip: tuple[int, ...] = (),
) -> SimChain:
    """Simulated servos of a rig, each at its zero posture unless `initial` says otherwise."""
    clock = ManualClock()
    models = models or {}
    servos = [
        SimServo(s.id, models.get(s.id, s.model), clock=clock)
        for s in rig.servos
        if s.id not in skip
    ]
    chain = SimChain(servos, clock)
    for spec in rig.servos:
        if spec.id in skip:
            continue
        servo = chain.servo(spec.id)
        values = {"Present_Position": spec.zero_ticks, **(initial or {}).get(spec.id, {})}
        position = values.pop("Present_Position")
        for name, value in values.items():
            servo.write(name, value)
        servo.write("Present_Position", position)  # last, as make_chain: the goal follows it
        servo.memory.set("Goal_Position", servo.read("Present_Position"))
    return chain


def find(report: CheckReport, check: str, where: str) -> Finding:
    hits = [f for f in report.findings if f.check == check and where in f.where]
    assert len(hits) == 1, report.findings
    return hits[0]


def test_clean_rig_is_ready(rig: Rig) -> None:
    report = run_check(rig, sim_port_handler(rig_chain(rig)))
    assert report.ready, format_findings(report.failures())
    assert set(report.joints_rad) == set(rig.joints)
    assert all(abs(a) < 1e-9 for a in report.joints_rad.values())
    assert find(report, "latency", "sim://chain").status == "OK"
    # Factory Return_Delay_Time etc. are listed as set at connect, without blocking.
    assert "Return_Delay_Time 250->0" in find(report, "settings", "ID 4 ").detail


@pytest.mark.parametrize(
    ("chain_kwargs", "check", "where", "words"),
    [
        ({"models": {7: "xm430-w350"}}, "model", "ID 7 ", "answers as xm430-w350"),
        ({"skip": (5,)}, "present", "ID 5 ", "no reply to ping"),
        ({"initial": {4: {"Torque_Enable": 1}}}, "torque", "ID 4 ", "EEPROM must change"),
        ({"initial": {2: {"Hardware_Error_Status": HW_OVERLOAD}}}, "hw error", "ID 2 ", "overload"),
        ({"initial": {4: {"Present_Position": 1024 - 200}}}, "position", "ID 4 ", "outside"),
        ({"initial": {6: {"Firmware_Version": 30}}}, "firmware", "ID 6 ", "need >= 38"),
        ({"initial": {1: {"Status_Return_Level": 0}}}, "reads", "ID 1 ", "not reads"),
    ],
    ids=[
        "wrong-model",
        "missing-id",
        "torque-on",
        "overload",
        "out-of-range",
        "old-firmware",
        "no-reads",
    ],
)
def test_injected_problem_fails(
    rig: Rig, chain_kwargs: dict[str, object], check: str, where: str, words: str
) -> None:
    report = run_check(rig, sim_port_handler(rig_chain(rig, **chain_kwargs)))  # type: ignore[arg-type]
    finding = find(report, check, where)
    assert finding.status == "FAIL" and words in finding.detail and finding.action
    assert "<" not in finding.action  # no placeholder left for the user to fill in (a review)
    assert not report.ready
    assert report.failures() == (finding,)


def test_a_servo_holding_with_the_rigs_settings_is_fine(rig: Rig) -> None:
    # What a run ending with policy "hold" leaves: configured servos, torque on.
    from armik_hardware.bus import DynamixelBus

    chain = rig_chain(rig)
    with DynamixelBus(rig.on_port("sim"), port_handler=sim_port_handler(chain)):
        pass
    chain.servo(4).write("Torque_Enable", 1)
    report = run_check(rig, sim_port_handler(chain))
    finding = find(report, "torque", "ID 4 ")
    assert finding.status == "OK" and "keeps it holding" in finding.detail
    assert report.ready, format_findings(report.failures())


def test_out_of_range_says_which_way(rig: Rig) -> None:
    report = run_check(rig, sim_port_handler(rig_chain(rig, {4: {"Present_Position": 900}})))
    finding = find(report, "position", "ID 4 ")
    assert "[0°, 142°]" in finding.detail and "raise it by 11°" in finding.action


def test_latency_timer_above_one_ms_warns(rig: Rig, tmp_path: Path) -> None:
    (tmp_path / "chain").mkdir()  # sim://chain resolves to a tty named "chain"
    (tmp_path / "chain" / "latency_timer").write_text("16\n")
    report = run_check(rig, sim_port_handler(rig_chain(rig)), sysfs_root=tmp_path)
    finding = find(report, "latency", "sim://chain")
    assert finding.status == "WARN" and "16 ms > 1 ms" in finding.detail
    assert "latency_timer" in finding.action
    assert report.ready  # slow, not unsafe


def test_out_of_the_box_offsets_are_read_as_the_bus_will(rig: Rig) -> None:
    # Homing_Offset 100: the servo reads 100 more now; connect resets it to 0.
    chain = rig_chain(rig, {3: {"Present_Position": 2048 + 100, "Homing_Offset": 100}})
    report = run_check(rig, sim_port_handler(chain))
    settings = find(report, "settings", "ID 3 ")
    assert settings.status == "WARN"
    assert settings.action.startswith("Homing_Offset changes what the servo reads at connect")
    assert find(report, "position", "ID 3 ").status == "OK"
    assert abs(report.joints_rad["shoulder_rotation"]) < 1e-9


def test_a_gripper_whose_reading_shifts_is_not_sent_to_calibrate() -> None:
    # A user's trial: a two-arm rig's gripper was told to "calibrate against those (armik
    # calibrate does)"; calibrate leaves grippers out (docs/teleop.md, the gripper).
    two = load_rig(RIG_PATH.with_name("two_arms.toml"))
    gripper = next(s for s in two.servos if s.joint == "right.gripper")
    start = gripper.zero_ticks + 100
    chain = rig_chain(two, {gripper.id: {"Present_Position": start, "Homing_Offset": 100}})
    settings = find(run_check(two, sim_port_handler(chain)), "settings", f"ID {gripper.id} ")
    assert settings.status == "WARN" and "calibrate against" not in settings.action
    assert "open and closed ticks off those" in settings.action


def test_range_near_the_encoder_seam_warns(rig: Rig) -> None:
    elbow = rig.servo("elbow_flexion")
    top = ticks_from_rad(elbow.max_rad, 0, 1, 1.0)
    moved = dataclasses.replace(elbow, zero_ticks=int(4095 - top - 10))
    servos = tuple(moved if s.joint == "elbow_flexion" else s for s in rig.servos)
    near = dataclasses.replace(rig, servos=servos)
    report = run_check(near, sim_port_handler(rig_chain(near)))
    finding = find(report, "seam", "ID 4 ")
    assert finding.status == "WARN" and "encoder seam" in finding.detail
    assert "reads about" in finding.action


def test_nothing_answers(rig: Rig) -> None:
    report = run_check(rig, sim_port_handler(rig_chain(rig, skip=tuple(range(1, 8)))))
    finding = find(report, "bus", "sim")
    assert "no configured servo answered" in finding.detail
    # A rig copied from rig.toml for MX servos still on 1.0 firmware answers nothing: the advice
    # names the protocol, not only the baud (a review).
    assert "protocol (2.0" in finding.action and "-p1" in finding.action


# --- the command -------------------------------------------------------------------------------


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = _Parser(prog="armik")
    commands = parser.add_subparsers(dest="command", parser_class=_Parser)
    add_check_command(commands)
    return parser.parse_args(argv)


def test_command_prints_table_posture_and_plot(
    rig: Rig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    chain = rig_chain(rig, {4: {"Present_Position": 2048}})  # elbow at 90°
    monkeypatch.setattr(command, "_open", lambda rig, port: sim_port_handler(chain))
    plot = tmp_path / "posture.png"
    args = _parse(["check", "--rig", str(RIG_PATH), "--plot", str(plot)])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert (
        "STATUS" in out
        and "elbow_flexion           90.0°" in out
        and out.rstrip().endswith("ready")
    )
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_two_arm_rig_shows_and_plots_each_arms_posture(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    path = RIG_PATH.parent / "two_arms.toml"
    arms = load_rig(path)
    left_elbow = arms.servo("left.elbow_flexion")
    ticks = ticks_from_rad(1.0, left_elbow.zero_ticks, left_elbow.direction, left_elbow.gear_ratio)
    chain = rig_chain(arms, {left_elbow.id: {"Present_Position": round(ticks)}})
    monkeypatch.setattr(command, "_open", lambda rig, port: sim_port_handler(chain))
    plot = tmp_path / "both.png"
    args = _parse(["check", "--rig", str(path), "--plot", str(plot)])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert "posture of the left and right arms drawn to" in out
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    left = out.index("joint angles, left arm")
    right = out.index("joint angles, right arm")
    assert "elbow_flexion           57.3°" in out[left:right]  # 1 rad, on the left arm only
    assert "elbow_flexion            0.0°" in out[right:]  # the right one at its zero
    assert "unknown" not in out


def test_command_exit_1_names_the_fix(
    rig: Rig, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    chain = rig_chain(rig, {4: {"Torque_Enable": 1}})
    monkeypatch.setattr(command, "_open", lambda rig, port: sim_port_handler(chain))
    args = _parse(["check", "--rig", str(RIG_PATH)])
    assert args.run(args) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "--lower-to-configure" in out and "NOT READY: 1 check(s) failed" in out


def test_command_port_that_does_not_open(capsys: pytest.CaptureFixture[str]) -> None:
    args = _parse(["check", "--rig", str(RIG_PATH), "--port", "/nonexistent/ttyUSB9"])
    assert args.run(args) == 1
    out = capsys.readouterr().out
    assert "does not open" in out and "no such device" in out


def test_command_bad_rig_is_a_config_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[servo.elbow_flexion]\nid = 4\n")
    args = _parse(["check", "--rig", str(bad)])
    with pytest.raises(ConfigError, match="missing key"):
        args.run(args)


def test_public_names_import() -> None:
    import armik.bringup as bringup

    assert all(getattr(bringup, name) for name in bringup.__all__)


@pytest.mark.parametrize("where", ["folder", "missing folder"])
def test_a_plot_that_cannot_be_written_is_refused_before_any_check(
    where: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Before: a folder was drawn to FOLDER.png ("drawn to FOLDER", exit 0), a missing folder
    # failed only after every check, with exit 1.
    opened = []
    monkeypatch.setattr(command, "_open", lambda rig, port: opened.append(port))
    plot = tmp_path if where == "folder" else tmp_path / "nowhere" / "x.png"
    args = _parse(["check", "--rig", str(RIG_PATH), "--plot", str(plot)])
    with pytest.raises(UsageError, match="--plot .*cannot write it"):
        args.run(args)
    assert opened == [] and not (tmp_path.parent / f"{tmp_path.name}.png").exists()


def test_a_plot_is_written_to_exactly_the_path_given(
    rig: Rig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(command, "_open", lambda rig, port: sim_port_handler(rig_chain(rig, {})))
    plot = tmp_path / "posture"  # no suffix: matplotlib alone would write posture.png
    args = _parse(["check", "--rig", str(RIG_PATH), "--plot", str(plot)])
    assert args.run(args) == 0
    assert f"drawn to {plot}\n" in capsys.readouterr().out
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_reversed_joint_at_its_zero_reads_0_0_degrees_not_minus_0_0():
    # direction -1 at the zero tick: the angle is -0.0, printed "-0.0°" (a user's trial).
    from armik_hardware.probe import ServoProbe

    from armik.bringup.check import _position

    spec = dataclasses.replace(load_rig(None).servos[3], direction=-1)
    probe = ServoProbe(spec.id, 1060, {"Present_Position": spec.zero_ticks})
    finding, _ = _position(spec, probe)
    assert f"{spec.zero_ticks} ticks = 0.0°" in finding.detail, finding.detail


def test_an_ax_rig_on_a_low_supply_is_not_ready_and_says_supply():
    # A review: check said "ready" with AX-12A servos at 5.5 V, below their 6.0 V minimum.
    from armik_hardware.sim.rig_chain import chain_from_rig

    ax = load_rig(Path(__file__).resolve().parents[2] / "config" / "rig-ax12.toml")
    chain = chain_from_rig(ax, clock=ManualClock())
    for servo in chain.servos:
        servo.electrical.supply_v = 5.5
    report = run_check(ax, sim_port_handler(chain))
    finding = find(report, "hw error", "ID 4 ")
    assert finding.status == "FAIL" and "supply" in finding.detail and not report.ready
    assert "power-cycle" not in finding.action  # a live condition: fix the supply


def test_a_servo_holding_through_a_voltage_error_is_reported_holding(rig: Rig) -> None:
    # A review: check said "(torque is shut down) ... power-cycle" under its own row "torque on
    # (holding)" for an X servo whose voltage error is not in its Shutdown mask.
    from armik_hardware.sim import ManualClock
    from armik_hardware.sim.rig_chain import chain_from_rig

    chain = chain_from_rig(rig, clock=ManualClock())
    servo = chain.servo(2)
    servo.write("Torque_Enable", 1)
    chain.inject(2, "voltage")
    assert servo.read("Torque_Enable") == 1  # the simulator: it holds
    finding = find(run_check(rig, sim_port_handler(chain)), "hw error", "ID 2 ")
    assert finding.status == "FAIL" and "still holds" in finding.detail
    assert "support the arm" in finding.action and "shut down" not in finding.detail


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ("rate_hz = nan", "rate_hz"),
        ("align_min_s = -5.0", "align_min_s"),
        # a user's trial: "ready", and teleop refused the rate for the bus watchdog (0.1 s)
        ("rate_hz = 5.0", "too slow for the servos' bus watchdog"),
    ],
)
def test_check_reads_the_rig_files_teleop_table_as_teleop_does(
    rig: Rig,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    line: str,
    words: str,
) -> None:
    # A review: check said "ready" (exit 0) on rig files that `armik teleop` refuses with exit 2.
    from armik.cli import build_parser

    text = RIG_PATH.read_text()
    key = line.split(" = ")[0]
    kept = [row for row in text.splitlines() if not row.startswith(f"{key} =")]
    at = kept.index("[teleop]") + 1
    bad = tmp_path / "bad_teleop.toml"
    bad.write_text("\n".join([*kept[:at], line, *kept[at:]]) + "\n")
    monkeypatch.setattr(command, "_open", lambda rig, port: sim_port_handler(rig_chain(rig)))
    args = build_parser().parse_args(["check", "--rig", str(bad)])
    assert args.run(args) == 1
    out = capsys.readouterr().out
    assert "rig file" in out and words in out and "NOT READY: 1 check(s) failed" in out
    good = build_parser().parse_args(["check", "--rig", str(RIG_PATH)])
    assert good.run(good) == 0
