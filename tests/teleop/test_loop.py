"""The teleoperation loop end to end: real dynamixel-sdk against the simulated rig.

Most tests run in virtual time (the simulator's ManualClock drives the loop, the bus and the
pose source, so nothing sleeps); one runs over a pseudo-terminal in real time, one from UDP.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time

import numpy as np
import pytest
from armik_hardware.mapping import ticks_from_rad
from armik_hardware.sim import ManualClock, sim_port_handler
from armik_hardware.sim.process import SimulatorProcess
from armik_hardware.sim.rig_chain import chain_from_rig

from armik.errors import ConfigError
from armik.teleop.loop import LoopState, TeleopConfig
from armik.teleop.motions import MOTIONS
from armik.teleop.pose import message_from_pose
from armik.teleop.recording import read_recording
from armik.teleop.replay import RecordingPoseSource
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import FilePoseSource, MotionSource, UdpPoseSource

FIGURE8 = MOTIONS["figure8"]


@pytest.fixture
def setup():
    return load_setup()


@pytest.fixture
def virtual(setup):
    """A simulated rig, its port handler and a clock shared by sim, bus, loop and sources."""
    clock = ManualClock()
    chain = chain_from_rig(setup.rig, clock=clock)
    return chain, sim_port_handler(chain), clock


def write_poses(path, poses):
    path.write_text("".join(json.dumps(message_from_pose(p), default=list) + "\n" for p in poses))
    return path


def motion_poses(seconds, rate_hz=100.0, hold_s=0.0, transform=None):
    poses = []
    for k in range(int(seconds * rate_hz)):
        t = k / rate_hz
        pose = FIGURE8.pose_at(max(0.0, t - hold_s))
        if transform is not None:
            pose = transform(t, pose)
        poses.append(type(pose)(t, pose.position_m, pose.R_body_hand, pose.enabled))
    return poses


def run_virtual(setup, virtual, source, **kwargs):
    chain, port, clock = virtual
    return run_session(setup, source, port_handler=port, clock=clock, sleep=clock.advance, **kwargs)


def tick_limits(setup):
    limits = {}
    for spec in setup.rig.servos:
        ends = [
            ticks_from_rad(a, spec.zero_ticks, spec.direction, spec.gear_ratio)
            for a in (spec.min_rad, spec.max_rad)
        ]
        limits[spec.joint] = (min(ends), max(ends), spec)
    return limits


def test_follows_a_pose_file_end_to_end(setup, virtual, tmp_path):
    poses = write_poses(tmp_path / "poses.jsonl", motion_poses(6.0, hold_s=2.5))
    record = tmp_path / "run.jsonl"
    summary = run_virtual(setup, virtual, FilePoseSource(poses, virtual[2]), record=record)
    assert summary.final_state is LoopState.STOPPED and summary.stop_reason == "end of input"
    assert summary.state_cycles["ENGAGED"] > 200
    assert summary.ik_not_converged == 0 and summary.fault is None
    header, reader = read_recording(record)
    cycles = list(reader)
    assert header.version == 2 and len(cycles) == summary.cycles
    assert reader.end is not None and reader.end["stop_reason"] == "end of input"
    limits = tick_limits(setup)
    for cycle in cycles:
        for joint, ticks in cycle["commanded_ticks"].items():
            low, high, _ = limits[joint]
            assert low - 1 <= ticks <= high + 1, (joint, ticks)
    # The servos really moved: at the end, present is within a few ticks of commanded.
    last = cycles[-1]
    for joint, ticks in last["commanded_ticks"].items():
        assert abs(last["present_ticks"][joint] - ticks) < 40, joint
    states = [c["state"] for c in cycles]
    assert states[0] in ("IDLE", "ALIGNING") and "ENGAGED" in states
    # The IK's own timing counts the cycles that solved, not those that waited or aligned.
    solved = sum(c["ik"] is not None for c in cycles)
    aligning = summary.state_cycles["ALIGNING"]
    assert len(summary.stats.solving) == solved == summary.cycles - aligning


def test_a_glitch_jump_never_becomes_a_jump_in_servo_commands(setup, virtual, tmp_path):
    def glitch(t, pose):
        if 4.0 <= t < 4.3:  # the tracker reports the hand 0.25 m off for 0.3 s
            return type(pose)(t, pose.position_m + np.array([0.25, 0.0, 0.0]), pose.R_body_hand)
        return pose

    poses = write_poses(tmp_path / "glitch.jsonl", motion_poses(6.0, hold_s=2.5, transform=glitch))
    record = tmp_path / "run.jsonl"
    summary = run_virtual(setup, virtual, FilePoseSource(poses, virtual[2]), record=record)
    assert summary.target_limited > 0  # the target limiter caught it
    _, cycles = read_recording(record)
    cycles = list(cycles)
    limits = tick_limits(setup)
    period = setup.teleop.period_s
    for before, after in zip(cycles, cycles[1:], strict=False):
        for joint, ticks in after["commanded_ticks"].items():
            spec = limits[joint][2]
            per_cycle = spec.max_speed_rad_s * period * 4096 / (2 * math.pi) * spec.gear_ratio
            assert abs(ticks - before["commanded_ticks"][joint]) <= per_cycle + 1, joint


class ScriptedSource:
    """Poses until ``stop_s``, then silence (not exhausted): a tracker that lost the hand."""

    def __init__(self, clock, poses_until_s, end_s, pose_fn):
        self.clock, self.until, self.end, self.pose_fn = clock, poses_until_s, end_s, pose_fn
        self.start = None
        self.received = 0

    def poll(self):
        now = self.clock()
        self.start = now if self.start is None else self.start
        t = now - self.start
        if t > self.until:
            return None
        self.received += 1
        return self.pose_fn(t)

    @property
    def exhausted(self):
        return self.start is not None and self.clock() - self.start > self.end

    def stats(self):
        from armik.teleop.sources import SourceStats

        return SourceStats(self.received, 0, 0)

    def close(self):
        pass


def held_goals(record, state, reason):
    _, cycles = read_recording(record)
    return [c["commanded_ticks"] for c in cycles if c["state"] == state and c["reason"] == reason]


def test_stale_input_holds_the_last_posture(setup, virtual, tmp_path):
    clock = virtual[2]
    source = ScriptedSource(clock, 4.0, 6.0, lambda t: FIGURE8.pose_at(max(0.0, t - 2.5)))
    record = tmp_path / "run.jsonl"
    summary = run_virtual(setup, virtual, source, record=record)
    assert summary.hold_reasons.get("stale input") == 1
    held = held_goals(record, "HOLD", "stale input")
    assert len(held) > 100
    assert all(goals == held[0] for goals in held)  # nothing moves while the input is stale


def test_unreachable_target_holds_and_says_so(setup, virtual, tmp_path):
    def pose(t):
        base = FIGURE8.pose_at(0.0)
        if t > 3.5:  # the operator reaches 1 m away: no posture holds that
            return type(base)(t, np.array([0.0, 1.0, 0.0]), base.R_body_hand)
        return base

    source = ScriptedSource(virtual[2], 6.0, 6.0, pose)
    record = tmp_path / "run.jsonl"
    summary = run_virtual(setup, virtual, source, record=record)
    assert summary.ik_not_converged > 0
    reasons = {c["reason"] for c in read_recording(record)[1]}
    assert "IK not converged" in reasons or "IK would jump (at a limit)" in reasons
    _, cycles = read_recording(record)
    holding = [c for c in cycles if c["state"] == "HOLD"]
    assert holding, "the loop never held"
    assert all(c["commanded_ticks"] == holding[-1]["commanded_ticks"] for c in holding[-20:])


def test_a_nan_message_is_dropped_and_the_loop_goes_on(setup, virtual, tmp_path):
    poses = motion_poses(4.0, hold_s=2.5)
    path = write_poses(tmp_path / "poses.jsonl", poses)
    lines = path.read_text().splitlines()
    lines.insert(
        300, '{"t": 3.0, "position": [0, NaN, 0], "orientation": {"quat_wxyz": [1,0,0,0]}}'
    )
    lines.insert(301, "not json at all")
    path.write_text("\n".join(lines) + "\n")
    summary = run_virtual(setup, virtual, FilePoseSource(path, virtual[2]))
    assert summary.source_dropped == 2
    assert summary.final_state is LoopState.STOPPED and summary.stop_reason == "end of input"


def test_a_lost_servo_faults_naming_it(setup, virtual):
    chain, _, clock = virtual

    class Saboteur(MotionSource):
        def poll(self):
            if clock() > 3.0 and not getattr(self, "done", False):
                chain.inject(4, "silent")
                self.done = True
            return super().poll()

    summary = run_virtual(setup, virtual, Saboteur(FIGURE8, clock, duration_s=6.0))
    assert summary.final_state is LoopState.FAULT
    assert "4" in summary.fault and "elbow_flexion" in summary.fault


def test_recording_replays_to_the_same_commands_across_a_sender_that_restarted(setup, tmp_path):
    # The sender restarts its clock 4 s in (a second `armik send-test`, say). A review: the
    # replay scheduled the recording's poses by the sender's t, not by the session times they
    # came at, so it played the second run as one burst and ended "end of input" early.
    def session(source_factory, record):
        clock = ManualClock()
        chain = chain_from_rig(setup.rig, clock=clock)
        run_session(setup, source_factory(clock), port_handler=sim_port_handler(chain), clock=clock,
                    sleep=clock.advance, record=record, duration_s=10.0)  # fmt: skip
        return [c["commanded_ticks"] for c in read_recording(record)[1]]

    poses = [
        p if p.t_s < 4.0 else p.derived(t_s=p.t_s - 4.0) for p in motion_poses(6.0, hold_s=2.5)
    ]
    sent = write_poses(tmp_path / "poses.jsonl", poses)
    first = session(lambda clock: FilePoseSource(sent, clock), tmp_path / "first.jsonl")
    again = session(
        lambda clock: RecordingPoseSource(tmp_path / "first.jsonl", clock), tmp_path / "again.jsonl"
    )
    assert 550 < len(first) < 1000  # the whole 6 s (the file plays on across the restart)
    assert again[: len(first)] == first[: len(again)]
    assert abs(len(first) - len(again)) <= 2


def test_over_a_pseudo_terminal_in_real_time(setup, tmp_path):
    from dataclasses import replace

    # The shipped 0.1 s fault budget and bus watchdog are for a rig; a shared test machine may
    # pause a process that long (the integration is under test here, not the machine's
    # real-time behaviour: a CI run on a loaded host tripped the watchdog, and a fresh-venv run
    # on one lost every try of a 20 ms read at connect).
    bus = replace(
        setup.rig.bus, comm_fault_timeout_s=1.0, watchdog_timeout_s=0.5, rx_timeout_s=0.05,
        retries=3,
    )  # fmt: skip
    rig = replace(setup.rig, bus=bus)
    with SimulatorProcess(setup.rig_path, baud=setup.rig.bus.baud) as simulator:
        on_pty = replace(setup, rig=rig.on_port(simulator.device_path))
        fast = replace(setup.teleop, align_min_s=0.3, align_speed_rad_s=3.0)
        summary = run_session(
            on_pty, MotionSource(FIGURE8, time.monotonic, duration_s=2.0), teleop=fast
        )
        simulator_exit = simulator.exit_code
    assert summary.final_state is LoopState.STOPPED, (summary.fault, simulator_exit)
    assert summary.state_cycles.get("ENGAGED", 0) > 20
    assert summary.rate_hz > 50


def test_from_udp_on_loopback(setup, virtual):
    source = UdpPoseSource("127.0.0.1", 0)
    host, port = source.address
    stop = threading.Event()

    def sender():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            start = time.monotonic()
            while not stop.is_set() and time.monotonic() - start < 20:
                pose = FIGURE8.pose_at(0.0)
                out.sendto(json.dumps(message_from_pose(pose), default=list).encode(), (host, port))
                time.sleep(0.005)

    thread = threading.Thread(target=sender, daemon=True)
    thread.start()
    try:
        chain, port_handler, clock = virtual

        def sleep(seconds):  # virtual time for the bus, a little real time for the sender
            clock.advance(seconds)
            time.sleep(seconds / 4)

        summary = run_session(setup, source, port_handler=port_handler, clock=clock, sleep=sleep,
                              duration_s=3.0)  # fmt: skip
    finally:
        stop.set()
        thread.join(timeout=5)
    assert summary.source_received > 10
    assert summary.state_cycles.get("ENGAGED", 0) > 10


def test_config_rejects_unknown_keys():
    from armik.errors import ConfigError

    # Said as [filter] and [operator] say it (it read "; known: [...]", a Python list).
    with pytest.raises(
        ConfigError, match=r"^\[teleop\]: unknown key 'rate' \(valid keys: .*rate_hz"
    ):
        TeleopConfig.from_table({"rate": 100})
    with pytest.raises(ConfigError, match="rate_hz"):
        TeleopConfig.from_table({"rate_hz": -1})


@pytest.mark.parametrize(("table", "near"), [("telop", "teleop"), ("operater", "operator")])
def test_a_misspelt_rig_table_is_refused_naming_the_right_one(tmp_path, table, near):
    from armik.config import shipped_config_path
    from armik.errors import ConfigError

    rig = tmp_path / "rig.toml"
    rig.write_text(f"[{table}]\nrate_hz = 50\n\n" + shipped_config_path("rig.toml").read_text())
    with pytest.raises(ConfigError, match=rf"unknown table \[{table}\]; did you mean \[{near}\]"):
        load_setup(rig)


def test_joint_goals_are_unwrapped_and_checked_against_the_rig(setup, virtual):
    """179° → −179° is 2° more flexion, not a 358° swing; past the rig's range it is refused."""
    from armik.kinematics.posture import posture_from_joints
    from armik.teleop.loop import TeleopLoop

    loop = TeleopLoop(
        MotionSource(FIGURE8, virtual[2]), None, body=setup.body.body, limits=setup.body.limits,
        joint_ranges={s.joint: (s.min_rad, s.max_rad) for s in setup.rig.servos},
    )  # fmt: skip
    loop._goals = {"shoulder_flexion": math.radians(179.0), "elbow_flexion": 0.5}
    goals = loop._unwrapped_goals(
        posture_from_joints({"shoulder_flexion": math.radians(-179.0), "elbow_flexion": 0.5})
    )
    assert math.degrees(goals["shoulder_flexion"]) == pytest.approx(181.0)
    assert loop._outside_range(goals) == "shoulder_flexion"  # the rig stops at 180°
    goals = loop._unwrapped_goals(
        posture_from_joints({"shoulder_flexion": math.radians(178.0), "elbow_flexion": 0.5})
    )
    assert math.degrees(goals["shoulder_flexion"]) == pytest.approx(178.0)
    assert loop._outside_range(goals) is None


def test_releasing_the_dead_man_holds_still(setup, virtual, tmp_path):
    def release(t, pose):
        if 4.0 <= t < 5.5:  # released while the hand keeps moving 10 cm
            moved = pose.position_m + np.array([0.1, 0.0, 0.0]) * (t - 4.0) / 1.5
            return type(pose)(t, moved, pose.R_body_hand, False)
        return pose

    poses = write_poses(
        tmp_path / "deadman.jsonl", motion_poses(7.0, hold_s=2.5, transform=release)
    )
    record = tmp_path / "run.jsonl"
    summary = run_virtual(setup, virtual, FilePoseSource(poses, virtual[2]), record=record)
    assert summary.hold_reasons.get("dead-man released") == 1
    held = held_goals(record, "HOLD", "dead-man released")
    assert len(held) > 100 and all(goals == held[0] for goals in held)
    assert summary.state_cycles["ENGAGED"] > 200  # re-engaged after the release


def test_a_left_rig_follows_a_still_operator(setup, virtual, tmp_path):
    from dataclasses import replace

    from armik.kinematics.frames import mirror_hand_frame, mirror_point

    left = replace(setup, teleop=replace(setup.teleop, side="left"))
    base = FIGURE8.pose_at(0.0)
    still = [
        type(base)(k / 100, mirror_point(base.position_m), mirror_hand_frame(base.R_body_hand))
        for k in range(500)
    ]
    record = tmp_path / "run.jsonl"
    summary = run_virtual(
        left,
        virtual,
        FilePoseSource(write_poses(tmp_path / "left.jsonl", still), virtual[2]),
        record=record,
    )
    assert summary.hold_reasons == {}
    assert summary.state_cycles["ENGAGED"] > 100 and summary.ik_refused == 0


def test_poses_sent_while_released_do_not_leak_into_the_start(setup, virtual, tmp_path):
    base = FIGURE8.pose_at(0.0)
    away = type(base)(0.0, base.position_m + np.array([0.0, 0.0, 0.25]), base.R_body_hand, False)
    poses = [type(base)(k / 100, away.position_m, away.R_body_hand, False) for k in range(100)]
    poses += [type(base)(1.0 + k / 100, base.position_m, base.R_body_hand) for k in range(300)]
    record = tmp_path / "run.jsonl"
    run_virtual(
        setup,
        virtual,
        FilePoseSource(write_poses(tmp_path / "p.jsonl", poses), virtual[2]),
        record=record,
    )
    _, cycles = read_recording(record)
    first = next(c for c in cycles if c["target"] is not None)
    np.testing.assert_allclose(first["target"]["position"], base.position_m, atol=1e-9)


def test_a_rate_slower_than_the_servo_watchdog_is_refused(setup, virtual):
    from dataclasses import replace

    from armik.errors import ConfigError

    slow = replace(setup.teleop, rate_hz=5.0)
    with pytest.raises(ConfigError, match="watchdog"):
        run_virtual(setup, virtual, MotionSource(FIGURE8, virtual[2]), teleop=slow)


def test_an_unreachable_first_pose_is_not_moved_to(setup, virtual, tmp_path):
    base = FIGURE8.pose_at(0.0)
    source = ScriptedSource(
        virtual[2], 2.0, 2.0, lambda t: type(base)(t, np.array([0.0, 1.0, 0.0]), base.R_body_hand)
    )
    record = tmp_path / "run.jsonl"
    summary = run_virtual(setup, virtual, source, record=record)
    assert set(summary.state_cycles) == {"IDLE"}
    _, cycles = read_recording(record)
    cycles = list(cycles)
    assert all(c["commanded_ticks"] == cycles[0]["commanded_ticks"] for c in cycles)
    assert "waiting" in cycles[-1]["reason"]


def test_a_session_connects_once_and_a_restart_after_hold_keeps_holding(
    setup, virtual, monkeypatch
):
    from dataclasses import replace

    from armik_hardware.bus import DynamixelBus

    chain, _, clock = virtual
    configured = []
    real_configure = DynamixelBus.configure
    monkeypatch.setattr(
        DynamixelBus, "configure", lambda bus: (configured.append(1), real_configure(bus))[1]
    )
    # The paper's method: a human stream's first pose takes the elbow to the prior's swivel,
    # a move of its own that this test's measure of "went on from where it was" would count.
    holding = replace(
        setup,
        rig=replace(setup.rig, torque=replace(setup.rig.torque, policy="hold")),
        teleop=replace(setup.teleop, method="optimization"),
    )
    first = run_virtual(holding, virtual, MotionSource(FIGURE8, clock, duration_s=3.0))
    assert first.final_state is LoopState.STOPPED and configured == [1]
    raised = {s.id: s.present_position_ticks for s in chain.servos}
    restart = clock()
    again = run_virtual(holding, virtual, MotionSource(FIGURE8, clock, duration_s=1.0))
    assert again.final_state is LoopState.STOPPED and configured == [1, 1]
    assert chain.torque_events(since_s=restart) == ()  # the arm never went limp
    assert all(s.torque_enabled for s in chain.servos)
    moved = max(abs(s.present_position_ticks - raised[s.id]) for s in chain.servos)
    assert moved < 300  # it went on from where it was held (the motion's own first second)


def test_a_tracker_printing_six_decimals_with_extra_fields_drives_the_arm(setup, virtual, tmp_path):
    # What trackers send: rounded matrices (orthonormal only to ~3e-6) and fields of their own.
    poses = motion_poses(4.0, hold_s=2.0)
    lines = []
    for k, pose in enumerate(poses):
        message = message_from_pose(pose)
        message["orientation"] = {"matrix": np.round(pose.R_body_hand, 6).tolist()}
        message.update(seq=k, frame_id="tracker_0")
        lines.append(json.dumps(message))
    path = tmp_path / "tracker.jsonl"
    path.write_text("\n".join(lines) + "\n")
    summary = run_virtual(setup, virtual, FilePoseSource(path, virtual[2]))
    assert summary.final_state is LoopState.STOPPED and summary.stop_reason == "end of input"
    assert summary.source_dropped == 0 and summary.source_unknown_fields == len(poses)
    assert summary.state_cycles.get("ENGAGED", 0) > 100


def test_an_elbow_hint_in_the_stream_moves_the_rigs_elbow_towards_it(setup, tmp_path):
    from dataclasses import replace

    from armik_hardware.mapping import rad_from_ticks

    from armik.kinematics import forward_kinematics

    # "hold": the arm stays where the stream left it, where the test reads it
    setup = replace(setup, rig=replace(setup.rig, torque=replace(setup.rig.torque, policy="hold")))

    def final_elbow(hint):
        clock = ManualClock()
        chain = chain_from_rig(setup.rig, clock=clock)
        poses = motion_poses(3.0, hold_s=3.0)  # the figure-eight's first pose, held
        lines = []
        for pose in poses:
            message = message_from_pose(pose)
            if hint is not None:
                message["elbow"] = hint
            lines.append(json.dumps(message))
        path = tmp_path / "hinted.jsonl"
        path.write_text("\n".join(lines) + "\n")
        run_session(setup, FilePoseSource(path, clock), port_handler=sim_port_handler(chain),
                    clock=clock, sleep=clock.advance)  # fmt: skip
        joints = {
            s.joint: rad_from_ticks(
                chain.servo(s.id).present_position_ticks, s.zero_ticks, s.direction, s.gear_ratio
            )
            for s in setup.rig.servos
        }
        from armik.kinematics import posture_from_joints

        return forward_kinematics(posture_from_joints(joints), setup.body.body).elbow

    hint = [0.30, 0.15, -0.10]  # out to the side
    plain, hinted = final_elbow(None), final_elbow(hint)
    assert np.linalg.norm(hinted - hint) < np.linalg.norm(plain - hint) - 0.05


def test_the_loop_can_follow_with_the_human_method(setup, virtual):
    from dataclasses import replace

    human = replace(setup.teleop, method="human")
    summary = run_virtual(
        setup, virtual, MotionSource(FIGURE8, virtual[2], duration_s=5.0), teleop=human
    )
    assert summary.final_state is LoopState.STOPPED and summary.ik_not_converged == 0
    assert summary.state_cycles.get("ENGAGED", 0) > 100


@pytest.mark.parametrize(
    ("key", "value", "says"),
    [
        ("rate_hz", 1e9, "at most 1000 Hz"),  # accepted before: 100 % missed deadlines
        ("max_joint_jump_rad", 1e9, "at most π"),  # accepted before: no jump ever refused
        ("align_min_s", -1.0, "≥ 0"),
        ("align_min_s", math.nan, "≥ 0"),
        ("stale_timeout_s", True, "positive number"),  # TOML true read as 1 s (a review)
        ("align_min_s", False, "≥ 0"),
        # each turned its guard off: never a hold on lost input, no speed limit, a 31-year move
        ("stale_timeout_s", 1e9, "at most 10 s"),
        ("max_hand_speed_m_s", 1e9, "at most 10 m/s"),
        ("max_hand_turn_rad_s", 61.0, "at most 60 rad/s"),
        ("align_speed_rad_s", 1e9, "at most 10 rad/s"),
        ("align_min_s", 1e9, "at most 60 s"),
    ],
)
def test_a_teleop_table_outside_what_a_loop_can_do_is_refused(key, value, says):
    with pytest.raises(ConfigError, match=f"\\[teleop\\] {key} = .*{says}"):
        TeleopConfig.from_table({key: value})


@pytest.mark.parametrize("order", ["right first", "left first"])
def test_a_stream_of_both_hands_still_feeds_a_one_arm_rig_every_pose(
    setup, virtual, tmp_path, order
):
    # Each instant carries a right- and a left-hand pose: before, the other hand's pose
    # superseded this arm's whenever it came last, and the arm stayed IDLE for the whole run.
    lines = []
    for pose in motion_poses(6.0, hold_s=2.5):
        message = message_from_pose(pose)
        right, left = {**message, "arm": "right"}, {**message, "arm": "left"}
        pair = [right, left] if order == "right first" else [left, right]
        lines += [json.dumps(m, default=list) for m in pair]
    path = tmp_path / "both.jsonl"
    path.write_text("\n".join(lines) + "\n")
    summary = run_virtual(setup, virtual, FilePoseSource(path, virtual[2]))
    assert summary.state_cycles.get("ENGAGED", 0) > 200
    assert summary.source_dropped >= 500  # the left hand's poses: dropped and counted


def test_the_summary_counts_the_poses_a_newer_one_superseded(setup, virtual, tmp_path):
    # A file at twice the loop's rate: every other pose is superseded by the next before the
    # cycle reads it. Before, that count was kept but not printed, so the input row did not add up.
    from armik.teleop.status import summary_table

    path = write_poses(tmp_path / "fast.jsonl", motion_poses(3.0, rate_hz=200.0, hold_s=1.0))
    summary = run_virtual(setup, virtual, FilePoseSource(path, virtual[2]))
    assert summary.source_superseded > 200
    row = [line for line in summary_table(summary).splitlines() if " poses, " in line]
    assert len(row) == 1 and f"{summary.source_superseded} superseded" in row[0]


def test_a_human_stream_keeps_the_elbow_its_first_pose_chose(setup, virtual, tmp_path):
    # The first pose is solved from the arm's posture at start, and the prior reads that
    # posture's swivel; the stream read the rest posture's (undefined: the prior's default), so
    # with the hand held still it pulled the elbow about 7° after engaging.
    from dataclasses import replace

    from armik.config import load_swivel_prior
    from armik.kinematics import forward_kinematics
    from armik.kinematics.posture import posture_from_joints
    from armik.kinematics.swivel_prior import swivel_out_of

    chain, _, clock = virtual
    bent = {"shoulder_flexion": 0.5, "shoulder_abduction": 0.5, "shoulder_rotation": 0.3,
            "elbow_flexion": 1.3}  # fmt: skip
    start = forward_kinematics(posture_from_joints(bent), setup.body.body)
    swivel = swivel_out_of(start.elbow, start.wrist)
    assert swivel is not None  # a start the prior reads, and not its default
    assert abs(swivel - load_swivel_prior().start_swivel_default_rad) > math.radians(10)
    for servo in chain.servos:
        spec = next(s for s in setup.rig.servos if s.id == servo.id)
        angle = bent.get(spec.joint, 0.0)
        servo.present_position_ticks = round(
            ticks_from_rad(angle, spec.zero_ticks, spec.direction, spec.gear_ratio)
        )
    still = FIGURE8.pose_at(0.0)
    poses = [type(still)(k / 100.0, still.position_m, still.R_body_hand) for k in range(500)]
    human = replace(setup, teleop=replace(setup.teleop, method="human"))
    record = tmp_path / "run.jsonl"
    summary = run_virtual(
        human, virtual, FilePoseSource(write_poses(tmp_path / "still.jsonl", poses), clock),
        record=record,
    )  # fmt: skip
    assert summary.final_state is LoopState.STOPPED and summary.state_cycles["ENGAGED"] > 200
    engaged = [c for c in read_recording(record)[1] if c["state"] == "ENGAGED"]
    first = engaged[0]["commanded_ticks"]
    moved = max(abs(c["commanded_ticks"][j] - first[j]) for c in engaged for j in first)
    assert moved <= 2, moved  # ticks: the hand is still, so is the arm


def test_a_lowering_that_fails_keeps_the_summary_and_says_why(setup, virtual, tmp_path, capsys):
    # Before, a joint lost while the arm was lowered to rest raised out of the session: the
    # summary table (and the demo's plot) of a run that went well was lost with it.
    from armik.teleop.command import _loop_exit_code
    from armik.teleop.status import summary_table

    chain, port, clock = virtual
    source = MotionSource(FIGURE8, clock, duration_s=3.0)
    lowering: list[float] = []

    def sleep(dt):
        if lowering and clock() > lowering[0] + 0.5:  # part-way through the move to rest
            chain.inject(6, "silent")
        clock.advance(dt)

    def notify(text):
        if "lowering the arm to rest" in text:
            lowering.append(clock())

    record = tmp_path / "run.jsonl"
    summary = run_session(
        setup, source, port_handler=port, clock=clock, sleep=sleep, record=record, notify=notify
    )  # fmt: skip
    assert lowering  # the lowering began (and the servo was lost during it)
    assert summary.final_state is LoopState.STOPPED and summary.fault is None
    assert summary.after_stop is not None and "wrist_flexion" in summary.after_stop
    assert "after the stop" in summary_table(summary)
    assert _loop_exit_code(summary) == 1
    assert capsys.readouterr().err.strip() == f"armik: {summary.after_stop}"
    end = read_recording(record)[1]
    list(end)
    assert end.end is not None and end.end["error"] == summary.after_stop


def test_a_first_pose_the_arm_cannot_take_is_not_solved_every_cycle(
    setup, virtual, tmp_path, monkeypatch
):
    # A cold solve of a pose no in-limit posture holds scans the swivel circle (milliseconds): an
    # arm waiting in IDLE on one solved it every cycle (2 ms of IK at 100 Hz in a user's trial).
    import armik.teleop.loop as loop_module

    solves = []
    real = loop_module.TeleopLoop._solve

    def counted(self, target, *args):
        solves.append(float(target.position_m[0]))
        return real(self, target, *args)

    monkeypatch.setattr(loop_module.TeleopLoop, "_solve", counted)
    far = FIGURE8.pose_at(0.0)
    out_of_reach = far.position_m * (1.0 / np.linalg.norm(far.position_m)) * 0.9  # 0.9 m away
    held = [type(far)(k / 100.0, out_of_reach, far.R_body_hand) for k in range(200)]
    moved = [  # then 1 cm a cycle: a new pose each time, each solved
        type(far)(2.0 + k / 100.0, out_of_reach + [0.01 * (k + 1), 0.0, 0.0], far.R_body_hand)
        for k in range(10)
    ]
    source = FilePoseSource(write_poses(tmp_path / "far.jsonl", held + moved), virtual[2])
    summary = run_virtual(setup, virtual, source)
    assert summary.state_cycles.get("IDLE", 0) >= 200  # it waited the whole time
    held_solves = sum(abs(x - out_of_reach[0]) < 1e-9 for x in solves)
    assert 7 <= held_solves <= 9  # 2 s held: tried again once every 0.25 s
    # Moving, it is tried as soon as the (filtered, so lagging) target is 5 mm from the last try.
    assert len(moved) - 3 <= len(solves) - held_solves <= len(moved)


def test_a_port_lost_mid_run_is_named_in_the_summary_once(setup, virtual, caplog):
    # Before, the summary read "stopped FAULT: servo fault" beside "bus OK: … none lost", and
    # the port's failure was said twice (the fault, then the torque policy's own failure).
    chain, port, clock = virtual
    sleeps: list[float] = []

    def unplugged(*args):
        raise OSError(5, "Input/output error")

    def sleep(dt):
        sleeps.append(dt)
        if len(sleeps) == 150:  # mid-run: the adapter is pulled out
            port.ser.write = port.ser.read = unplugged
        clock.advance(dt)

    source = MotionSource(FIGURE8, clock, duration_s=5.0)
    summary = run_session(setup, source, port_handler=port, clock=clock, sleep=sleep)
    assert summary.final_state is LoopState.FAULT and summary.stop_reason == "port lost"
    assert summary.fault is not None and "failed (Input/output error)" in summary.fault
    assert summary.bus.startswith("the port failed mid-run")
    assert "torque policy after the fault" not in caplog.text


def test_a_pose_queued_long_before_the_loop_read_it_is_not_moved_to(setup, virtual):
    # A review: datagrams sent before the loop started (numba compiling, the bus connecting) were
    # read as fresh, and the arm aligned to where the operator's hand had been 24 s earlier.
    from armik.teleop.source_base import SourceStats

    chain, port, clock = virtual
    pose = FIGURE8.pose_at(0.0)

    class QueuedThenSilent:
        exhausted = False

        def __init__(self):
            self.polls = 0

        def poll(self):
            self.polls += 1
            if self.polls >= 300:
                self.exhausted = True
            if self.polls == 1:  # arrived a second before the first poll
                return pose.derived(received_s=clock() - 1.0)
            return None

        def stats(self):
            return SourceStats(received=1)

        def close(self):
            pass

    summary = run_virtual(setup, virtual, QueuedThenSilent())
    assert set(summary.state_cycles) == {"IDLE"}  # never aligned, never engaged
    assert summary.source_dropped == 1


def test_an_elbow_hint_too_far_once_mapped_costs_the_hint_not_the_pose(setup, virtual, tmp_path):
    poses = motion_poses(4.0, hold_s=1.5)
    lines = []
    for pose in poses:
        message = message_from_pose(pose)
        message["elbow"] = [3.0, 0.0, 0.0]  # 3 m from the shoulder in the body frame
        lines.append(json.dumps(message, default=list))
    path = tmp_path / "far_elbow.jsonl"
    path.write_text("\n".join(lines) + "\n")
    summary = run_virtual(setup, virtual, FilePoseSource(path, virtual[2]))
    assert summary.state_cycles.get("ENGAGED", 0) > 100 and summary.source_dropped == 0
    assert summary.fault is None and summary.stop_reason == "end of input"


def test_a_hold_on_poses_that_come_but_cannot_be_used_says_which(setup, virtual, tmp_path):
    # A review: with only the other arm's poses arriving, the loop held on "stale input", as if
    # nothing came. The hold now says what did come.
    lines = []
    for k, pose in enumerate(motion_poses(4.0, hold_s=1.5)):
        message = message_from_pose(pose)
        if k >= 300:  # after 3 s, only the left hand's poses (a right-arm rig)
            message["arm"] = "left"
        lines.append(json.dumps(message, default=list))
    path = tmp_path / "other_arm.jsonl"
    path.write_text("\n".join(lines) + "\n")
    summary = run_virtual(setup, virtual, FilePoseSource(path, virtual[2]))
    assert summary.state_cycles.get("ENGAGED", 0) > 50
    assert summary.hold_reasons.get("stale input: only poses for the left arm came") == 1
    assert "stale input" not in summary.hold_reasons


def test_a_stale_hold_after_good_poses_is_not_blamed_on_older_malformed_ones(
    setup, virtual, tmp_path
):
    # A review: malformed messages first, then 2 s of good poses, then silence: the hold read
    # "stale input: only malformed messages came", and one silence counted as two holds.
    lines = ["{not json", "[1, 2, 3]", '{"t": 0.0, "position": "here"}']
    poses = motion_poses(4.0, hold_s=1.5)
    for pose in poses[:300] + poses[-1:]:  # 3 s of poses, 1 s of nothing, then one more
        lines.append(json.dumps(message_from_pose(pose), default=list))
    path = tmp_path / "malformed_first.jsonl"
    path.write_text("\n".join(lines) + "\n")
    summary = run_virtual(setup, virtual, FilePoseSource(path, virtual[2]))
    assert summary.source_dropped == 3 and summary.state_cycles.get("ENGAGED", 0) > 50
    assert summary.hold_reasons == {"stale input": 1}, summary.hold_reasons


def test_after_a_fault_the_summary_says_which_joints_were_kept_holding(setup, virtual):
    # A review: a shoulder's input-voltage error (it keeps holding) ended the run; the joints
    # after it were rightly kept holding at rest, but only a log line said so, the summary not.
    chain, port, clock = virtual
    sleeps: list[float] = []

    def sleep(dt):
        sleeps.append(dt)
        if len(sleeps) == 200:
            chain.inject(1, "voltage")
        clock.advance(dt)

    from armik.teleop.status import summary_table

    source = MotionSource(FIGURE8, clock, duration_s=5.0)
    summary = run_session(setup, source, port_handler=port, clock=clock, sleep=sleep)
    assert summary.final_state is LoopState.FAULT and "input voltage" in (summary.fault or "")
    assert summary.after_stop is not None and "kept holding at rest" in summary.after_stop
    assert "after the stop" in summary_table(summary)
    assert [s.id for s in chain.servos if not s.torque_enabled] == []
