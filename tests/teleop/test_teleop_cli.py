"""`armik teleop` as a user runs it, against a simulated rig on a pseudo-terminal."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim import PtyServer
from armik_hardware.sim.rig_chain import chain_from_rig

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


@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_a_stop_signal_stops_cleanly_with_the_torque_policy(simulated_rig, stop):
    # SIGHUP: the terminal or SSH session the operator ran it in closed.
    chain, port = simulated_rig
    process = teleop(port, "--source", "motion:figure8", "--seconds", "30")
    wait_for_torque(chain)
    time.sleep(1.0)
    process.send_signal(stop)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 0, (process.returncode, out, err)  # all three: a rare flake
    assert f"STOPPED: {stop.name}" in out
    assert "Traceback" not in err
    # rest_then_off: every servo ends with torque off.
    assert all(servo.read("Torque_Enable") == 0 for servo in chain.servos)


def test_a_lost_servo_exits_1_naming_it(simulated_rig, tmp_path):
    from armik.teleop.recording import read_recording

    chain, port = simulated_rig
    record = tmp_path / "run.jsonl"
    process = teleop(port, "--source", "motion:figure8", "--seconds", "30", "--record", str(record))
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
    _, cycles = read_recording(record)  # the cycle that faulted never ended: the end line says it
    states = [cycle["state"] for cycle in cycles]
    assert "FAULT" not in states and cycles.end is not None
    assert cycles.end["final_state"] == "FAULT" and "elbow_flexion" in cycles.end["fault"]
    assert cycles.end["cycles"] == len(states)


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
    assert cycles.end is not None
    assert cycles.end["final_state"] == "STOPPED" and cycles.end["stop_reason"] == "end of input"
    assert cycles.end["error"] is None and cycles.end["cycles"] == cycles.cycles > 100
    assert all(servo.read("Torque_Enable") == 0 for servo in chain.servos)  # rest_then_off


def rig_file_with_policy(tmp_path: Path, policy: str) -> str:
    text = Path(RIG).read_text().replace('policy = "rest_then_off"', f'policy = "{policy}"')
    assert f'policy = "{policy}"' in text
    path = tmp_path / f"rig_{policy}.toml"
    path.write_text(text)
    return str(path)


def run_teleop(rig: str, port: str, *args: str) -> tuple[int, str, str]:
    process = subprocess.run(
        [sys.executable, "-m", "armik.cli", "teleop", "--rig", rig, "--port", port, *args],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    return process.returncode, process.stdout, process.stderr


def rest_ticks(rig_path: str) -> dict[int, float]:
    from armik_hardware.mapping import ticks_from_rad

    rig = load_rig(rig_path)
    rest = rig.torque.rest
    return {
        s.id: ticks_from_rad(rest.get(s.joint, 0.0), s.zero_ticks, s.direction, s.gear_ratio)
        for s in rig.servos
    }


def host_torque_offs(chain, since_s):
    return [
        e
        for e in chain.torque_events(since_s=since_s)
        if not e.enabled and e.cause == "write" and not e.redundant
    ]


@pytest.fixture
def gravity_rig():
    chain = chain_from_rig(load_rig(RIG), gravity=True)
    with PtyServer(chain, wire_timing=True) as server:
        yield chain, server.device_path


def test_teleop_again_after_hold_never_drops_the_arm(gravity_rig, tmp_path):
    chain, port = gravity_rig
    hold = rig_file_with_policy(tmp_path, "hold")
    code, out, err = run_teleop(hold, port, "--source", "motion:figure8", "--seconds", "2")
    assert code == 0, err
    raised = {s.id: s.present_position_ticks for s in chain.servos}
    assert all(s.torque_enabled for s in chain.servos)
    restart = chain.clock()
    code, out, err = run_teleop(hold, port, "--source", "motion:figure8", "--seconds", "1")
    assert code == 0, err
    assert chain.torque_events(since_s=restart) == ()  # the holding arm was never let go
    assert max(abs(s.present_position_ticks - raised[s.id]) for s in chain.servos) < 400
    # and the shipped policy lowers it to rest before any torque goes off
    lowering = chain.clock()
    code, out, err = run_teleop(RIG, port, "--source", "motion:figure8", "--seconds", "1")
    assert code == 0, err
    rest = rest_ticks(RIG)
    offs = host_torque_offs(chain, lowering)
    assert sorted(e.servo_id for e in offs) == list(range(1, 8))
    assert all(abs(e.present_ticks - rest[e.servo_id]) <= 35 for e in offs), offs


def test_an_overload_mid_run_lowers_the_other_joints_then_exits_1(gravity_rig):
    chain, port = gravity_rig
    process = teleop(port, "--source", "motion:figure8", "--seconds", "30")
    wait_for_torque(chain)
    time.sleep(2.0)
    fault_at = chain.clock()
    chain.inject(6, "overload")
    out, err = process.communicate(timeout=60)
    assert process.returncode == 1, err
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("armik:")]
    assert len(lines) == 1 and "servo ID 6 (wrist_flexion)" in lines[0], err
    wrist = [(e.cause, e.enabled) for e in chain.torque_events(since_s=fault_at) if e.servo_id == 6]
    assert wrist == [("shutdown", False)]  # the host never touched the faulty servo
    rest = rest_ticks(RIG)
    offs = host_torque_offs(chain, fault_at)
    assert sorted(e.servo_id for e in offs) == [1, 2, 3, 4, 5, 7]
    assert all(abs(e.present_ticks - rest[e.servo_id]) <= 35 for e in offs), offs


@pytest.mark.parametrize(
    ("sources", "says"),
    [
        (["left=udp://127.0.0.1:0", "left=udp://127.0.0.1:0"], "left= given twice"),
        (["middle=udp://127.0.0.1:0"], "'middle=' names no arm"),
        (["left="], "give a source after left="),
        # a user's trial: two unbound motions, the left arm idle and the right taking turns
        (["motion:figure8", "motion:steering_wheel"], "--source given 2 times without an arm"),
        (["right=motion:figure8", "motion:steering_wheel"], "given both bound and unbound"),
    ],
    ids=["one-arm-twice", "no-such-arm", "nothing-after", "two-unbound", "bound-and-unbound"],
)
def test_a_source_bound_wrongly_is_one_line_exit_2(sources, says, capsys):
    # Two streams into the left arm and none into the right was accepted: the right arm stayed
    # IDLE on "0 poses" while both hands drove the left (a user's trial).
    from armik.cli import main
    from armik.config import shipped_config_path

    args = [a for s in sources for a in ("--source", s)]
    rig = str(shipped_config_path("two_arms.toml"))
    assert main(["teleop", "--rig", rig, "--port", "/dev/null", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err


@pytest.mark.parametrize("rig_name", ["rig.toml", "two_arms.toml"])
def test_a_rate_too_slow_for_the_bus_watchdog_is_one_line_exit_2(rig_name, capsys):
    # 5 Hz is a 0.2 s cycle: the servos' 0.1 s watchdog would trip between any two goals.
    from armik.cli import main
    from armik.config import shipped_config_path

    rig = str(shipped_config_path(rig_name))
    args = ["--port", "/dev/null", "--source", "motion:figure8", "--seconds", "1"]
    assert main(["teleop", "--rig", rig, "--rate", "5", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "too slow for the servos' bus watchdog (0.1 s)" in err[0], err
    assert "run at least 20 Hz" in err[0]


def test_a_two_arm_recording_replayed_into_a_one_arm_rig_is_refused(tmp_path, capsys):
    # Its left arm's poses were dropped without a word (a user's trial).
    from armik.cli import main
    from armik.teleop.motions import MOTIONS
    from armik.teleop.pose import message_from_pose
    from armik.teleop.recording import RecordingWriter

    record = tmp_path / "both.jsonl"
    pose = MOTIONS["figure8"].pose_at(0.0)
    with RecordingWriter(record, rig_name="two_arms", rig_path=None, config={}) as rec:
        for k, arm in enumerate(["left", "right"] * 3):
            raw = message_from_pose(type(pose)(k / 100, pose.position_m, pose.R_body_hand))
            rec.write({"t": k / 100, "arm": arm, "state": "ENGAGED", "raw_pose": raw})
    assert main(["replay", str(record), "--rig", RIG, "--port", "/dev/null"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "two-arm recording (left, right)" in err[0] and "--rig" in err[0]


def test_a_one_arm_recording_replayed_into_a_two_arm_rig_is_refused(tmp_path, capsys):
    # A review: it ran, the right arm following and the left one idle; armik view refuses it.
    from armik.cli import main
    from armik.teleop.motions import MOTIONS
    from armik.teleop.pose import message_from_pose
    from armik.teleop.recording import RecordingWriter

    record = tmp_path / "one.jsonl"
    pose = MOTIONS["figure8"].pose_at(0.0)
    with RecordingWriter(record, rig_name="rig", rig_path=None, config={}) as rec:
        for k in range(4):
            raw = message_from_pose(type(pose)(k / 100, pose.position_m, pose.R_body_hand))
            rec.write({"t": k / 100, "state": "ENGAGED", "raw_pose": raw})
    two_arms = str(Path(RIG).parent / "two_arms.toml")
    assert main(["replay", str(record), "--rig", two_arms, "--port", "/dev/null"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "one-arm recording" in err[0] and "--rig" in err[0]


def test_a_terminal_that_closes_still_lowers_the_arm_then_turns_torque_off(simulated_rig):
    # A reviewer closed the terminal (an SSH drop): SIGHUP, then every write to the terminal
    # fails (EIO). The exit path's "lowering the arm to rest" line raised there, and the arm was
    # left holding mid-pose, torque on, exit 1. Seen from the simulator: every servo must end at
    # rest with its torque off (the rig's rest_then_off), as after `kill -HUP`.
    import os
    import pty

    chain, port = simulated_rig
    command = [sys.executable, "-m", "armik.cli", "teleop", "--rig", RIG, "--port", port,
               "--source", "motion:figure8", "--seconds", "30"]  # fmt: skip
    pid, terminal = pty.fork()
    if pid == 0:  # the child: a session of its own, the pty its controlling terminal
        os.execv(sys.executable, command)
    seen = b""
    deadline = time.monotonic() + 60.0
    while b"ENGAGED" not in seen and time.monotonic() < deadline:
        try:
            seen += os.read(terminal, 4096)
        except OSError:
            break
    assert b"ENGAGED" in seen, seen.decode(errors="replace")
    os.close(terminal)  # the terminal closes: SIGHUP to the session, EIO on every write after
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and os.waitpid(pid, os.WNOHANG) == (0, 0):
        time.sleep(0.1)
    # rest_then_off turns torque off only once the arm is at rest (no torque off away from it).
    holding = [servo.id for servo in chain.servos if servo.read("Torque_Enable") == 1]
    assert holding == [], f"left holding mid-pose: IDs {holding}"


def test_a_signal_while_lowering_keeps_the_summary_and_leaves_the_arm_holding(simulated_rig):
    # A review: SIGTERM during the lowering left stdout empty (no summary, and with it a fault
    # that had ended the run), stderr one line, exit 143.
    import threading

    chain, port = simulated_rig
    process = teleop(port, "--source", "motion:figure8", "--seconds", "3")
    lowering = threading.Event()
    lines = []

    def read():
        for line in process.stderr:
            lines.append(line)
            if "lowering" in line:
                lowering.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    assert lowering.wait(60), "".join(lines)
    time.sleep(0.5)  # part-way down (the move takes seconds)
    process.send_signal(signal.SIGTERM)
    out = process.stdout.read()
    process.wait(30)
    reader.join(10)
    assert process.returncode == 128 + signal.SIGTERM, (process.returncode, out, lines)
    assert "cycles" in out and "after the stop" in out and "left holding" in out
    assert "Traceback" not in "".join(lines)
    assert any(servo.read("Torque_Enable") == 1 for servo in chain.servos)  # held, not dropped


def one_arm_recording(path, rig_path, config):
    from armik.teleop.motions import MOTIONS
    from armik.teleop.pose import message_from_pose
    from armik.teleop.recording import RecordingWriter

    pose = MOTIONS["figure8"].pose_at(0.0)
    with RecordingWriter(path, rig_name="rig", rig_path=rig_path, config=config) as rec:
        for k in range(4):
            raw = message_from_pose(type(pose)(k / 100, pose.position_m, pose.R_body_hand))
            rec.write({"t": k / 100, "state": "ENGAGED", "raw_pose": raw})
    return path


def test_a_replay_without_rig_takes_the_recordings_own(tmp_path, capsys):
    # A review: replay took the shipped rig, not the one the header names (armik view takes
    # the header's). Here that rig has two arms, so taking it shows in the refusal.
    from armik.cli import main

    two_arms = str(Path(RIG).parent / "two_arms.toml")
    record = one_arm_recording(tmp_path / "one.jsonl", two_arms, {})
    assert main(["replay", str(record), "--port", "/dev/null"]) == 2
    err = capsys.readouterr().err
    assert "two_arms.toml has two arms" in err


@pytest.mark.parametrize("same", [True, False])
def test_a_replay_on_another_configuration_says_its_commands_will_differ(tmp_path, caplog, same):
    from armik.cli import main
    from armik.teleop.session import load_setup

    config = load_setup(RIG).raw if same else {"operator": {"scale": 2.0}}
    record = one_arm_recording(tmp_path / "one.jsonl", RIG, config)
    main(["replay", str(record), "--port", str(tmp_path / "no-such-port")])  # fails to open
    assert ("is not the configuration" in caplog.text) is not same, caplog.text


@pytest.fixture(scope="module")
def recorded_at_250_hz(tmp_path_factory):
    """A session's recording made with ``--rate 250`` (the rig's own rate is 100 Hz)."""
    import dataclasses

    from armik_hardware.sim import ManualClock, sim_port_handler

    from armik.teleop.motions import MOTIONS
    from armik.teleop.session import load_setup, run_session

    from .conftest import ListSource

    setup = load_setup(RIG)
    assert setup.teleop.rate_hz != 250.0
    clock = ManualClock()
    record = tmp_path_factory.mktemp("fast") / "fast.jsonl"
    poses = [MOTIONS["figure8"].pose_at(k / 250.0) for k in range(5)]
    run_session(setup, ListSource(poses), port_handler=sim_port_handler(
        chain_from_rig(setup.rig, clock=clock)), clock=clock, sleep=clock.advance,
        record=record, teleop=dataclasses.replace(setup.teleop, rate_hz=250.0))  # fmt: skip
    return record


@pytest.mark.parametrize("replay_rate", [None, 250.0])
def test_a_replay_at_another_rate_than_the_session_says_its_commands_will_differ(
    recorded_at_250_hz, tmp_path, caplog, replay_rate
):
    # The header hashed the rig file only: a session run with --rate 250 replayed at the rig's
    # 100 Hz filtered and speed-limited every pose differently, and nothing said so.
    from armik.cli import main

    rate = [] if replay_rate is None else ["--rate", str(replay_rate)]
    main(["replay", str(recorded_at_250_hz), "--rig", RIG, "--port", str(tmp_path / "no"), *rate])
    differs = "is not the configuration" in caplog.text
    assert differs is (replay_rate is None), caplog.text
