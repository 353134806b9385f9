"""A rig's [gripper]: driven from the pose's gripper value, through the real SDK, in virtual time."""

from __future__ import annotations

import json
import math
import re

import pytest
from armik_hardware.errors import RigError
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim import ManualClock, sim_port_handler
from armik_hardware.sim.rig_chain import chain_from_rig

from armik.config import shipped_config_path
from armik.teleop.gripper import GripperCommand
from armik.teleop.loop import LoopState
from armik.teleop.motions import MOTIONS
from armik.teleop.pose import message_from_pose
from armik.teleop.recording import read_recording
from armik.teleop.replay import RecordingPoseSource
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import FilePoseSource

GRIPPER = """
[gripper]
id = 8
model = "xm430-w350"
open_deg = 180.0
closed_deg = 240.0
max_speed_deg_s = 360.0
current_limit_a = 0.4
"""
OPEN_TICKS = 2048.0  # 180° of 360° = 4096 ticks
CLOSED_TICKS = 2048.0 + 60.0 / 360.0 * 4096.0
STEP_TICKS = 360.0 * 0.01 / 360.0 * 4096.0  # max_speed_deg_s over one 100 Hz cycle

#: (until t, gripper value or None, enabled): open while the arm aligns, then close, no value,
#: a quarter closed, and the dead-man released while the value says closed.
SCHEDULE = ((2.0, 0.0, True), (2.6, 1.0, True), (3.2, None, True), (3.8, 0.25, True),
            (4.4, 1.0, False))  # fmt: skip
FAST_ALIGNING = ("align_speed_rad_s = 1.0 ", "align_speed_rad_s = 2.5 ")


def rig_with_gripper(tmp_path, extra=GRIPPER):
    path = tmp_path / "rig.toml"
    text = shipped_config_path("rig.toml").read_text().replace(*FAST_ALIGNING)
    assert FAST_ALIGNING[1] in text
    path.write_text(text + extra)
    return path


def poses_file(tmp_path):
    still = MOTIONS["figure8"].pose_at(0.0)
    lines = []
    for k in range(int(SCHEDULE[-1][0] * 100)):
        t = k / 100
        _, value, enabled = next(s for s in SCHEDULE if t < s[0])
        message = message_from_pose(still)
        message.update(t=t, enabled=enabled)
        if value is not None:
            message["gripper"] = value
        lines.append(json.dumps(message))
    path = tmp_path / "poses.jsonl"
    path.write_text("\n".join(lines) + "\n")
    return path


def run_virtual(setup, source_of, record):
    clock = ManualClock()
    chain = chain_from_rig(setup.rig, clock=clock)
    summary = run_session(
        setup, source_of(clock), port_handler=sim_port_handler(chain), clock=clock,
        sleep=clock.advance, record=record,
    )  # fmt: skip
    _, cycles = read_recording(record)
    return summary, chain, list(cycles)


@pytest.fixture(scope="module")
def gripper_run(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("gripper")
    setup = load_setup(rig_with_gripper(tmp_path))
    poses = poses_file(tmp_path)
    summary, chain, cycles = run_virtual(
        setup, lambda clock: FilePoseSource(poses, clock), tmp_path / "run.jsonl"
    )
    return setup, summary, chain, cycles, tmp_path


def gripper_ticks(cycles, since, until, key="commanded_ticks"):
    return [c[key]["gripper"] for c in cycles if since <= c["t"] < until]


def test_the_gripper_follows_the_value_within_its_rate_limit(gripper_run):
    _, summary, _, cycles, _ = gripper_run
    assert summary.final_state is LoopState.STOPPED and summary.fault is None
    engaged_at = next(c["t"] for c in cycles if c["state"] == "ENGAGED")
    assert engaged_at < 2.0  # aligned while the value said open
    ticks = [c["commanded_ticks"]["gripper"] for c in cycles]
    assert all(OPEN_TICKS - 1 <= t <= CLOSED_TICKS + 1 for t in ticks)
    assert (
        max(abs(b - a) for a, b in zip(ticks, ticks[1:], strict=False)) <= STEP_TICKS + 1
    )  # rate limit
    assert gripper_ticks(cycles, 0.0, 2.0) == pytest.approx([OPEN_TICKS] * 200, abs=1)
    # closing takes (683 ticks / 41 per cycle) 17 cycles, then it stays closed
    assert gripper_ticks(cycles, 2.2, 2.6) == pytest.approx([CLOSED_TICKS] * 40, abs=1)
    assert sum(OPEN_TICKS + 1 < t < CLOSED_TICKS - 1 for t in ticks[200:260]) >= 15  # no jump
    quarter = OPEN_TICKS + 0.25 * (CLOSED_TICKS - OPEN_TICKS)
    assert gripper_ticks(cycles, 3.4, 3.8) == pytest.approx([quarter] * 40, abs=1)


def test_a_missing_value_and_hold_keep_the_last_command(gripper_run):
    _, _, _, cycles, _ = gripper_run
    assert gripper_ticks(cycles, 2.6, 3.2) == pytest.approx([CLOSED_TICKS] * 60, abs=1)
    released = [c for c in cycles if 3.85 <= c["t"] < 4.4]
    assert {c["state"] for c in released} == {"HOLD"}  # dead-man released, value says closed
    quarter = OPEN_TICKS + 0.25 * (CLOSED_TICKS - OPEN_TICKS)
    assert [c["commanded_ticks"]["gripper"] for c in released] == pytest.approx(
        [quarter] * len(released), abs=1
    )


def test_the_servo_side_current_control_and_the_exit_at_open(gripper_run):
    _, _, chain, cycles, _ = gripper_run
    servo = next(s for s in chain.servos if s.id == 8)
    units = round(0.4 / 0.00269)  # XM430 current unit, about 2.69 mA
    assert (servo.read("Operating_Mode"), servo.read("Current_Limit")) == (5, units)
    assert servo.read("Goal_Current") == units
    closed = [c["present_ticks"]["gripper"] for c in cycles if 2.5 <= c["t"] < 3.2]
    assert min(closed) > CLOSED_TICKS - 15  # the simulated shaft got there
    offs = [e for e in chain.torque_events() if e.servo_id == 8 and not e.enabled]
    assert len(offs) == 1 and abs(offs[0].present_ticks - OPEN_TICKS) <= 35  # rest = open


def test_a_replay_sends_the_recorded_gripper_values_again(gripper_run):
    _, _, _, cycles, tmp_path = gripper_run
    recorded = [c["raw_pose"].get("gripper") for c in cycles if c["raw_pose"] is not None]
    clock = ManualClock()
    replay = RecordingPoseSource(tmp_path / "run.jsonl", clock)
    replayed = []
    while not replay.exhausted:
        pose = replay.poll()
        if pose is not None:
            replayed.append(pose.gripper)
        clock.advance(0.01)
    replay.close()

    def runs(values):  # the sequence with repeats collapsed: a replay poll may supersede one
        return [v for i, v in enumerate(values) if i == 0 or values[i - 1] != v]

    assert runs(replayed) == runs(recorded) == [0.0, 1.0, None, 0.25, 1.0]
    assert abs(len(replayed) - len(recorded)) <= 3


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        (GRIPPER.replace("open_deg", "opened_deg"), "gripper.opened_deg"),
        (GRIPPER.replace('"xm430-w350"', '"xl430-w250"'), "current_limit_a"),
        (GRIPPER.replace("240.0", "180.5"), "gripper.closed_deg"),
        (GRIPPER.replace("id = 8", "id = 7"), "duplicate IDs"),
        (GRIPPER.replace("max_speed_deg_s = 360.0\n", ""), "max_speed_deg_s"),
        # in the table's own units: 1023 units × 0.229 rpm × 6 °/s per rpm (it said rad/s)
        (
            GRIPPER.replace("= 360.0", "= 0.0"),
            "gripper.max_speed_deg_s: 0°/s outside (0, 1405.6]°/s",
        ),
    ],
    ids=["unknown-key", "no-current-control", "no-stroke", "id-taken", "missing-key", "speed"],
)
def test_a_bad_gripper_table_names_the_key(tmp_path, extra, key):
    with pytest.raises(RigError, match=re.escape(key)):
        load_rig(rig_with_gripper(tmp_path, extra))


def test_the_command_clamps_and_keeps_the_last_value():
    command = GripperCommand(math.radians(60.0))
    assert command.update(None) is None  # no value yet: the bus holds the servo where it is
    assert command.update(1.0) == pytest.approx(math.radians(60.0))
    assert command.update(None) == pytest.approx(math.radians(60.0))
    assert command.update(7.0) == pytest.approx(math.radians(60.0))  # clamped to closed
