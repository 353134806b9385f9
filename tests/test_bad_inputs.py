"""Inputs a user gets wrong, refused in one line before anything is run or written.

Each case is one a review met as a new user would: an output onto the file a command reads,
degrees typed where radians go, a safety setting turned off by a huge number. The command is
run through ``armik.cli.main`` (in-process, its exit code and stderr read); what the command
would have destroyed or run is checked to be untouched.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import socket
import time
from pathlib import Path

import pytest

from armik.cli import main


def _poses(path: Path, count: int = 50) -> Path:
    with path.open("w") as out:
        for k in range(count):
            pose = {"t": k * 0.01, "position": [0.05, 0.35, -0.15],
                    "orientation": {"quat_wxyz": [1, 0, 0, 0]}, "enabled": True}  # fmt: skip
            out.write(json.dumps(pose) + "\n")
    return path


def _one_line(capsys: pytest.CaptureFixture[str], says: str) -> None:
    err = [line for line in capsys.readouterr().err.strip().splitlines() if line]
    assert len(err) == 1 and says in err[0], err


@pytest.mark.parametrize("bound", ["", "right="])
def test_teleop_refuses_to_record_onto_its_own_pose_file(tmp_path, capsys, bound, monkeypatch):
    poses = _poses(tmp_path / "poses.jsonl")
    before = poses.read_bytes()
    monkeypatch.chdir(tmp_path)  # the same file named two ways: relative and absolute
    args = ["teleop", "--port", "/dev/null", "--source", f"{bound}poses.jsonl"]
    assert main([*args, "--record", str(poses), "--seconds", "1"]) == 2
    _one_line(capsys, "is the --source file")
    assert poses.read_bytes() == before


def test_replay_refuses_to_record_onto_the_recording_it_plays(tmp_path, capsys):
    recording = tmp_path / "run.jsonl"
    recording.write_text('{"not": "read"}\n')
    assert main(["replay", str(recording), "--port", "/dev/null", "--record", str(recording)]) == 2
    _one_line(capsys, "is the recording file")
    assert recording.read_text() == '{"not": "read"}\n'


def test_demo_refuses_a_plot_and_a_recording_in_one_file(tmp_path, capsys):
    same = tmp_path / "run.out"
    assert main(["demo", "--record", str(same), "--plot", str(same)]) == 2
    _one_line(capsys, "is the --plot file")
    assert not same.exists()


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("max_rad = 2.4784", "max_rad = 142.0", "servo.elbow_flexion.max_rad"),  # 142° as rad
        ("min_rad = -1.5708", "min_rad = -90", "servo.shoulder_flexion.min_rad"),
    ],
)
def test_a_rig_range_in_degrees_is_refused_naming_the_key(tmp_path, capsys, old, new, key):
    # Accepted, it switched the host's range clamp off (142 rad is 22 turns) and put the servo
    # in multi-turn mode, where it ignores its own angle limits.
    from armik.config import shipped_config_path

    shipped = shipped_config_path("rig.toml").read_text(encoding="utf-8")
    assert old in shipped
    rig = tmp_path / "rig.toml"
    rig.write_text(shipped.replace(old, new, 1))
    assert main(["check", "--rig", str(rig), "--port", "/dev/null"]) == 2
    _one_line(capsys, f"{key}: {float(new.split('= ')[1]):g} rad is")


def _rig_copy(tmp_path: Path) -> Path:
    import shutil

    from armik.config import shipped_config_path

    rig = tmp_path / "rig.toml"
    shutil.copy(shipped_config_path("rig.toml"), rig)
    return rig


@pytest.mark.parametrize(
    ("postures", "out", "says"),
    [
        ("hanging", None, "two or three different postures"),
        ("hanging,hanging", None, "two or three different postures"),
        ("hanging,forward", "/no/such/folder/rig.toml", "--out /no/such/folder/rig.toml"),
    ],
)
def test_operator_calibrate_refuses_before_the_operator_holds_a_posture(
    tmp_path, capsys, postures, out, says
):
    # The source does not exist: reaching it (the operator holding the first posture) would say
    # so; the error must come first. Before, it came after the postures were held.
    rig = _rig_copy(tmp_path)
    args = ["operator-calibrate", "--rig", str(rig), "--postures", postures,
            "--source", str(tmp_path / "not-read.jsonl")]  # fmt: skip
    assert main([*args, *(["--out", out] if out else [])]) == 2
    _one_line(capsys, says)


def test_calibrate_refuses_an_unwritable_out_before_the_arm_is_moved(tmp_path, capsys):
    rig = _rig_copy(tmp_path)
    out = "/no/such/folder/rig.calibrated.toml"
    assert main(["calibrate", "--rig", str(rig), "--port", "/dev/null", "--out", out]) == 2
    _one_line(capsys, f"--out {out}: cannot write it")


@pytest.mark.parametrize("name", ["rig.toml", "body.toml", "swivel_prior.toml", "two_arms.toml"])
def test_a_config_file_saved_with_a_byte_order_mark_reads_as_without(tmp_path, name):
    # Windows' Notepad saves UTF-8 with a byte-order mark; TOML has none, and the files were
    # refused as "not valid TOML ... line 1, column 1".
    from armik_hardware.rig_toml import load_bus_rigs

    from armik.config import load_body, load_swivel_prior, shipped_config_path
    from armik.teleop.session import load_setup

    shipped = shipped_config_path(name)
    marked = tmp_path / name
    marked.write_bytes(b"\xef\xbb\xbf" + shipped.read_bytes())
    if name == "body.toml":
        ours, theirs = load_body(marked), load_body(shipped)
        assert ours.body == theirs.body
        for field in dataclasses.fields(ours.limits):
            assert getattr(ours.limits, field.name) == getattr(theirs.limits, field.name)
    elif name == "swivel_prior.toml":
        assert load_swivel_prior(marked).numbers == load_swivel_prior(shipped).numbers
    else:
        ours_rigs, their_rigs = load_bus_rigs(marked), load_bus_rigs(shipped)
        assert [r.servos for r in ours_rigs] == [r.servos for r in their_rigs]
        assert load_setup(marked).teleop == load_setup(shipped).teleop


def test_a_udp_source_on_port_0_says_the_port_it_listens_on(capsys):
    # It bound a port of the system's choosing and never said which: nothing could reach it,
    # and the arm waited for its first pose for ever.

    from armik.teleop.command import open_source

    source = open_source(argparse.Namespace(source="udp://127.0.0.1:0", cert=None, key=None))
    try:
        said = re.search(
            r"listening for poses on udp://127\.0\.0\.1:(\d+)", capsys.readouterr().err
        )
        assert said is not None
        port = int(said.group(1))
        assert port > 0
        pose = {
            "t": 0.0,
            "position": [0.05, 0.35, -0.15],
            "orientation": {"quat_wxyz": [1, 0, 0, 0]},
        }
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            sender.sendto(json.dumps(pose).encode(), ("127.0.0.1", port))
        deadline = time.monotonic() + 2.0
        received = None
        while received is None and time.monotonic() < deadline:
            received = source.poll()
            time.sleep(0.01)
        assert received is not None  # the port it named is the one it reads
    finally:
        source.close()


@pytest.mark.parametrize("step", [-0.0175, "0.0175", float("nan"), 0.0, True])
def test_a_prior_step_that_is_no_positive_number_is_refused(step):
    # A negative step pushed the elbow away from the prior, silently; a string was taken.
    import armik
    from armik.config import load_body, load_swivel_prior
    from armik.errors import InputError

    shipped = load_body()
    with pytest.raises(InputError, match="prior_step_rad must be a positive number"):
        armik.Solver(shipped.body, shipped.limits, method="human", prior=load_swivel_prior(),
                     prior_step_rad=step)  # fmt: skip


def test_a_posture_angle_that_is_no_number_is_an_input_error_not_a_value_error():
    import numpy as np

    import armik
    from armik.errors import InputError

    with pytest.raises(
        InputError, match=r"elbow_flexion_rad must be a number \(radians\), got 'a'"
    ):
        armik.ArmPosture(np.eye(3), "a", 0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("comfort_pronation_rad", 100.0),  # 100° given as radians
        ("orientation_tolerance_rad", 5.0),
        ("orientation_step_rad", 5.0),  # Wang's 5° as radians
        ("pivot_step_rad", 4.0),
    ],
)
def test_a_solver_angle_past_half_a_turn_is_refused(name, value):
    from armik.errors import ConfigError
    from armik.kinematics import WangParameters

    with pytest.raises(ConfigError, match=f"solver parameter {name} = "):
        WangParameters(**{name: value})


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("overhead_blend_deg = [90, 170]", "overhead_blend_deg = [-1000, 1000]",
         "limits.axial_rotation.overhead_blend_deg"),
        ("overhead_plane_deg = 45", "overhead_plane_deg = 1e300",
         "limits.axial_rotation.overhead_plane_deg"),
    ],
)  # fmt: skip
def test_an_axial_rotation_overhead_number_no_arm_can_mean_is_refused(tmp_path, old, new, key):
    # Both were taken: the blend changed the answers (shoulder flexion 90°, not converged).
    from armik.config import load_body, shipped_config_path
    from armik.errors import ConfigError

    shipped = shipped_config_path("body.toml").read_text(encoding="utf-8")
    assert f"\n{old}" in shipped  # the key's own line, not its comment
    body = tmp_path / "body.toml"
    body.write_text(shipped.replace(f"\n{old}", f"\n{new}", 1))
    with pytest.raises(ConfigError) as caught:
        load_body(body)
    assert caught.value.key == key and "outside" in str(caught.value)


@pytest.mark.parametrize(
    "command",
    [
        ["setup-servos", "--rig", "-", "--port", "/dev/null", "--from-baud", "12345"],  # for ever
        ["setup-servos", "--rig", "-", "--port", "/dev/null", "--from-baud", "0"],
        ["sim", "--baud", "0"],  # served at 1 Mbps, silently
        ["scan", "--port", "/dev/null", "--baud", "12345"],
    ],
)
def test_a_baud_no_dynamixel_servo_runs_at_is_refused_first(capsys, command):
    assert main(command) == 2
    option = command[-2]
    _one_line(capsys, f"{option} {command[-1]}: not a Dynamixel baud rate")


def test_send_test_at_a_slow_rate_stops_at_its_run_length():
    # At 0.05 Hz it slept a whole period past the end: --seconds 1 ran 20.8 s.
    from armik.teleop.motions import MOTIONS
    from armik.teleop.send_test import send_motion

    now = [0.0]

    def sleep(s: float) -> None:
        now[0] += s

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as listener:
        listener.bind(("127.0.0.1", 0))
        report = send_motion(MOTIONS["figure8"], listener.getsockname(), 1.0, 0.05,
                             clock=lambda: now[0], sleep=sleep)  # fmt: skip
    assert report.sent == 1 and now[0] == pytest.approx(1.0)


def test_a_source_that_is_no_regular_file_says_so_not_no_such_file(capsys):
    assert main(["teleop", "--port", "/dev/null", "--source", "/dev/null"]) == 2
    _one_line(capsys, "source '/dev/null': not a regular file")


def test_init_rig_force_replaces_a_file_never_a_device(tmp_path, capsys):
    # As root it replaced /dev/full with a text file. A folder stands in for the device here.
    folder = tmp_path / "not-a-file"
    folder.mkdir()
    assert main(["init-rig", str(folder), "--force"]) == 2
    _one_line(capsys, "is not a regular file")
    assert folder.is_dir()


def test_a_start_point_metres_away_is_refused_as_a_unit_slip(tmp_path):
    from armik.errors import InputError

    lines = tmp_path / "targets.jsonl"
    start = (
        '{"elbow": [0, 0, -10.0], "wrist": [0, 0, -20.0], "hand_matrix": [[1,0,0],[0,1,0],[0,0,1]]}'
    )
    lines.write_text(
        '{"position": [0.1, 0.3, -0.2], "orientation": {"quat_wxyz": [1, 0, 0, 0]}, '
        f'"start": {start}}}\n'
    )
    from armik.cli import build_parser

    args = build_parser().parse_args(["solve", str(lines)])
    with pytest.raises(InputError) as caught:
        args.run(args)
    assert caught.value.field == "start.elbow" and "10 m from the shoulder" in str(caught.value)


def test_a_zmq_source_on_a_host_that_does_not_exist_is_refused(capsys):
    # ZeroMQ connects in the background: the arm waited in IDLE for ever, saying nothing.
    pytest.importorskip("zmq")
    assert main(["teleop", "--port", "/dev/null", "--source", "zmq://nosuchhost.invalid:5556"]) == 2
    _one_line(capsys, "cannot find host 'nosuchhost.invalid'")


@pytest.mark.parametrize(
    ("old", "new", "says"),
    [
        ("intercept_deg = 17.430489", "intercept_deg = 1e300", "within ±360°"),
        ("[0.879605,", "[1e300,", "within ±360°"),
        ("ridge_lambda = 10", "ridge_lambda = -10", "ridge_lambda -10.0 must be ≥ 0"),
    ],
)
def test_a_swivel_prior_number_no_fit_can_give_is_refused(tmp_path, old, new, says):
    from armik.config import load_swivel_prior, shipped_config_path
    from armik.errors import ConfigError

    shipped = shipped_config_path("swivel_prior.toml").read_text(encoding="utf-8")
    assert old in shipped
    prior = tmp_path / "prior.toml"
    prior.write_text(shipped.replace(old, new, 1))
    with pytest.raises(ConfigError, match=says) as caught:
        load_swivel_prior(prior)
    assert caught.value.path == str(prior)
