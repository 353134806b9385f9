"""The newcomer path, outside the repository: init-rig, the shipped rig, send-test, teleop."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from armik_hardware.mapping import rad_from_ticks
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim import PtyServer
from armik_hardware.sim.rig_chain import chain_from_rig

from armik.bringup.bus_commands import sim_chain
from armik.cli import build_parser, main
from armik.config import shipped_config_path
from armik.kinematics.posture import forward_kinematics, posture_from_joints
from armik.teleop.motions import MOTIONS, with_lead_in
from armik.teleop.recording import read_recording
from armik.teleop.send_test import LEAD_IN_S, gripper_at, message_at, udp_address

SHIPPED = shipped_config_path("rig.toml")


def test_init_rig_writes_a_commented_copy_and_never_overwrites(tmp_path, monkeypatch, capsys):
    import os

    monkeypatch.chdir(tmp_path)
    old_mask = os.umask(0o022)
    try:
        assert main(["init-rig", "my_rig.toml"]) == 0
    finally:
        os.umask(old_mask)
    assert (tmp_path / "my_rig.toml").stat().st_mode & 0o777 == 0o644  # as any file: not 0600
    text = (tmp_path / "my_rig.toml").read_text()
    assert text.startswith("# my_rig.toml: your rig")
    assert text.endswith(SHIPPED.read_text())  # every shipped comment kept
    copy, shipped = load_rig(tmp_path / "my_rig.toml"), load_rig(SHIPPED)
    assert copy.servos == shipped.servos and copy.torque == shipped.torque
    (tmp_path / "my_rig.toml").write_text("# edited\n" + text)
    capsys.readouterr()
    assert main(["init-rig", "my_rig.toml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0] and "--force" in err[0]
    assert (tmp_path / "my_rig.toml").read_text().startswith("# edited")  # untouched
    assert main(["init-rig", "my_rig.toml", "--force"]) == 0
    assert not (tmp_path / "my_rig.toml").read_text().startswith("# edited")


def test_init_rig_ax12_writes_the_shipped_protocol_1_rig(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["init-rig", "--ax12", "my_ax.toml"]) == 0
    text = (tmp_path / "my_ax.toml").read_text()
    assert text.startswith("# my_ax.toml: your rig")
    assert text.endswith(shipped_config_path("rig-ax12.toml").read_text())
    rig = load_rig(tmp_path / "my_ax.toml")
    assert rig.bus.protocol == 1.0 and {s.model for s in rig.servos} == {"ax-12a"}
    capsys.readouterr()
    assert main(["init-rig", "--ax12", "--two-arms", "other.toml"]) == 2  # one rig at a time
    assert "not allowed with" in capsys.readouterr().err
    assert not (tmp_path / "other.toml").exists()


def test_init_rig_into_a_missing_folder_is_one_line_exit_2(tmp_path, capsys):
    assert main(["init-rig", str(tmp_path / "nowhere" / "rig.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["check", "--port", "/dev/armik-no-such-port"],
        ["teleop", "--port", "/dev/armik-no-such-port", "--source", "motion:figure8"],
    ],
    ids=["check", "teleop"],
)
def test_without_rig_the_shipped_rig_is_used_and_said(argv, capsys):
    assert main(argv) == 1  # the shipped rig loaded; only the port is missing
    err = capsys.readouterr().err
    said = [line for line in err.splitlines() if "no rig file given" in line]
    assert len(said) == 1 and str(SHIPPED) in said[0] and "armik init-rig" in said[0]


def test_calibrate_of_the_shipped_rig_writes_into_the_current_folder():
    from armik.bringup.command import _default_out

    assert _default_out(str(SHIPPED), shipped=True) == "rig.calibrated.toml"
    assert _default_out("/some/where/my_rig.toml") == "/some/where/my_rig.calibrated.toml"


def test_sim_rig_alone_serves_the_shipped_rig(capsys):
    args = build_parser().parse_args(["sim", "--rig", "--link", "/tmp/x"])
    assert args.rig == "" and args.link == "/tmp/x"
    chain = sim_chain(args)
    assert [s.id for s in chain.servos] == [s.id for s in load_rig(SHIPPED).servos]
    assert "no rig file given" in capsys.readouterr().err
    plain = sim_chain(build_parser().parse_args(["sim", "--ids", "1-3"]))
    assert [s.id for s in plain.servos] == [1, 2, 3]


def test_send_test_messages_follow_the_motion_and_the_gripper():
    motion = with_lead_in(MOTIONS["figure8"], LEAD_IN_S)
    start, later = message_at(motion, 0.0, 0), message_at(motion, LEAD_IN_S + 1.0, 7)
    assert start["gripper"] == 0.0 and later["seq"] == 7
    assert later["gripper"] == pytest.approx(0.5, abs=1e-3)  # a quarter of the 4 s period
    assert gripper_at(LEAD_IN_S + 2.0) == pytest.approx(1.0)  # closed half-way
    expected = MOTIONS["figure8"].pose_at(1.0).position_m
    assert np.allclose(later["position"], expected)
    with pytest.raises(Exception, match="udp://HOST:PORT"):
        udp_address("tcp://127.0.0.1:9870")


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _armik(*args: str, cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "armik.cli", *args],
        cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def _wrist_from_ticks(rig, ticks: dict[str, float]) -> np.ndarray:
    joints = {
        s.joint: rad_from_ticks(ticks[s.joint], s.zero_ticks, s.direction, s.gear_ratio)
        for s in rig.arm_servos
        if s.joint in ticks
    }
    from armik.config import load_body

    return forward_kinematics(posture_from_joints(joints), load_body().body).wrist


#: A user's edits of the copy: a gripper, a brisk start-up move, and an arm left holding at the
#: end (the test's time: lowering to rest takes seconds, and other tests cover it).
EDITS = (
    ("align_speed_rad_s = 1.0 ", "align_speed_rad_s = 2.5 "),
    ('policy = "rest_then_off"', 'policy = "hold"'),
    ("# [gripper]\n# id = 8\n", "[gripper]\nid = 8\n"),
    ('# model = "xm430-w350"\n# open_deg', 'model = "xm430-w350"\nopen_deg'),
    ("# closed_deg", "closed_deg"),
    ("# max_speed_deg_s", "max_speed_deg_s"),
    ("# current_limit_a", "current_limit_a"),
)


def test_init_rig_teleop_and_send_test_from_an_empty_folder(tmp_path):
    """The README's live path: the arm on a simulated rig follows send-test's poses."""
    assert main(["init-rig", str(tmp_path / "my_rig.toml")]) == 0
    text = (tmp_path / "my_rig.toml").read_text()
    for old, new in EDITS:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    (tmp_path / "my_rig.toml").write_text(text)
    rig = load_rig(tmp_path / "my_rig.toml")
    assert rig.joints[-1] == "gripper"
    port = _free_udp_port()
    to = f"udp://127.0.0.1:{port}"
    with PtyServer(chain_from_rig(rig), wire_timing=True) as server:
        # 6 s of loop: a busy host runs it at 40 Hz, and at least 80 cycles must follow the hand
        teleop = _armik(
            "teleop", "--rig", "my_rig.toml", "--port", server.device_path, "--source", to,
            "--seconds", "6", "--record", "run.jsonl", cwd=tmp_path,
        )  # fmt: skip
        sender = _armik("send-test", "--to", to, "--seconds", "15", cwd=tmp_path)
        try:
            out, err = teleop.communicate(timeout=60)
        finally:
            sender.terminate()
            sender.communicate(timeout=10)
    assert teleop.returncode == 0, err
    assert "Traceback" not in err
    _, cycles = read_recording(tmp_path / "run.jsonl")
    engaged = [c for c in cycles if c["state"] == "ENGAGED" and c["raw_pose"] is not None]
    assert len(engaged) > 80, out
    moved = [np.array(c["raw_pose"]["position"]) for c in engaged]
    assert max(np.linalg.norm(p - moved[0]) for p in moved) > 0.05  # the hand really moved
    # Where the servos stand puts the wrist where the operator's hand was (filter lag aside).
    errors = [
        np.linalg.norm(_wrist_from_ticks(rig, c["present_ticks"]) - p)
        for c, p in zip(engaged[-60:], moved[-60:], strict=True)
    ]
    assert float(np.median(errors)) < 0.03, errors
    values = {c["raw_pose"].get("gripper") for c in engaged}
    assert len(values) > 10  # send-test's gripper values arrived with the poses
    gripper = [c["present_ticks"]["gripper"] for c in engaged]
    assert max(gripper) - min(gripper) > 40  # and the simulated gripper servo moved with them


def test_send_test_rejects_a_bad_address(capsys):
    assert main(["send-test", "--to", "127.0.0.1:9870"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "udp://HOST:PORT" in err[0]


def test_the_readme_commands_need_no_repository():
    """Every `armik` line of the README's shell blocks runs from an empty folder after install."""
    import re

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```bash\n(.*?)```", readme, flags=re.DOTALL)
    lines = [ln.split("  #")[0].rstrip() for block in blocks for ln in block.splitlines()]
    commands = [ln for ln in lines if re.search(r"(^|&& )armik ", ln)]
    assert len(commands) > 20
    assert [ln for ln in commands if "config/" in ln] == []  # no file of the repository
    rigs = {m for ln in lines for m in re.findall(r"--rig (\S+)", ln)}
    assert rigs == {"my_rig.toml"}, rigs  # the one file the README's init-rig writes
    first_use = min(i for i, ln in enumerate(lines) if "--rig my_rig.toml" in ln)
    assert lines.index("armik init-rig my_rig.toml") < first_use
