"""`armik teleop` as a user runs it, against a simulated rig on a pseudo-terminal."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hardware.rig import load_rig
from hardware.sim import PtyServer
from hardware.sim.rig_chain import chain_from_rig

RIG = str(Path(__file__).resolve().parents[2] / "config" / "rig.toml")


@pytest.fixture
def simulated_rig():
    chain = chain_from_rig(load_rig(RIG))
    with PtyServer(chain, wire_timing=True) as server:
        yield chain, server.device_path


def teleop(port, *args):
    return subprocess.Popen(
        [sys.executable, "-m", "armik.cli", "teleop", "--rig", RIG, "--port", port, *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def wait_for_torque(chain, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(servo.read("Torque_Enable") == 1 for servo in chain.servos):
            return
        time.sleep(0.05)
    raise AssertionError("torque never came on")


def test_sigterm_stops_cleanly_with_the_torque_policy(simulated_rig):
    chain, port = simulated_rig
    process = teleop(port, "--source", "motion:figure8", "--seconds", "30")
    wait_for_torque(chain)
    time.sleep(1.0)
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 0, err
    assert "STOPPED: SIGTERM" in out
    assert "Traceback" not in err
    # rest_then_off: every servo ends with torque off.
    assert all(servo.read("Torque_Enable") == 0 for servo in chain.servos)


def test_a_lost_servo_exits_1_naming_it(simulated_rig):
    chain, port = simulated_rig
    process = teleop(port, "--source", "motion:figure8", "--seconds", "30")
    wait_for_torque(chain)
    time.sleep(0.5)
    chain.inject(4, "silent")
    out, err = process.communicate(timeout=30)
    assert process.returncode == 1
    lines = [
        line
        for line in err.strip().splitlines()
        if line.startswith("armik:") and "ERROR" not in line
    ]
    assert len(lines) == 1 and "4" in lines[0] and "elbow_flexion" in lines[0], err
    assert "Traceback" not in err


def test_a_missing_port_is_one_line_exit_1():
    process = teleop("/dev/armik-no-such-port", "--source", "motion:figure8")
    out, err = process.communicate(timeout=60)
    assert process.returncode == 1
    assert len(err.strip().splitlines()) == 1 and "could not open" in err


def test_a_bad_source_is_exit_2():
    process = teleop("/dev/null", "--source", "tcp://nowhere:1")
    out, err = process.communicate(timeout=60)
    assert process.returncode == 2 and "unsupported scheme" in err


def test_teleop_from_a_pose_file_with_a_recording(simulated_rig, tmp_path):
    import json

    from armik.teleop.motions import MOTIONS
    from armik.teleop.pose import message_from_pose
    from armik.teleop.recording import read_recording

    chain, port = simulated_rig
    motion = MOTIONS["figure8"]
    poses = tmp_path / "poses.jsonl"
    with poses.open("w") as out:
        for k in range(300):  # 3 s at 100 Hz, the first second held still
            pose = motion.pose_at(max(0.0, k / 100 - 1.0))
            message = message_from_pose(type(pose)(k / 100, pose.position_m, pose.R_body_hand))
            out.write(json.dumps(message, default=list) + "\n")
    record = tmp_path / "run.jsonl"
    process = teleop(port, "--source", str(poses), "--record", str(record))
    out, err = process.communicate(timeout=60)
    assert process.returncode == 0, err
    assert "STOPPED: end of input" in out
    header, cycles = read_recording(record)
    states = {cycle["state"] for cycle in cycles}
    assert "ENGAGED" in states or "ALIGNING" in states
    assert all(servo.read("Torque_Enable") == 0 for servo in chain.servos)  # rest_then_off
