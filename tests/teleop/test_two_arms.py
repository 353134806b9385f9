"""Two arms in one process: the rig file, routing poses to an arm, and a fault on one arm."""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from armik_hardware.errors import RigError
from armik_hardware.mapping import rad_from_ticks, ticks_from_rad
from armik_hardware.rig_toml import load_bus_rigs, load_rig
from armik_hardware.sim import ManualClock, PtyServer, sim_port_handler
from armik_hardware.sim.rig_chain import chain_from_rig

from armik.cli import main
from armik.config import load_body, shipped_config_path
from armik.errors import ConfigError
from armik.kinematics.frames import mirror_point
from armik.kinematics.posture import forward_kinematics, posture_from_joints
from armik.teleop.arm_routing import ArmRouter, Binding
from armik.teleop.loop import LoopState
from armik.teleop.motions import MOTIONS
from armik.teleop.pose import message_from_pose, pose_from_message
from armik.teleop.recording import read_recording
from armik.teleop.replay import RecordingPoseSource
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import FilePoseSource, UdpPoseSource
from armik.teleop.two_hands import MirroredSource

TWO_ARMS = shipped_config_path("two_arms.toml")
LEFT_WRIST_FLEXION_ID = 16
#: The test's copy: a brisk start-up move and a brisk lowering to rest (test time).
EDITS = (
    ("align_speed_rad_s = 1.0", "align_speed_rad_s = 2.5"),
    ("align_min_s = 1.0", "align_min_s = 0.4"),
    ("rest_speed_rad_s = 0.5 ", "rest_speed_rad_s = 2.0 "),
    ("comm_fault_timeout_s = 0.1 ", "comm_fault_timeout_s = 1.0 "),  # a busy host's pauses
    ("watchdog_timeout_s = 0.1 ", "watchdog_timeout_s = 0.5 "),  # ... which the servos outlast
    ("rx_timeout_s = 0.02 ", "rx_timeout_s = 0.05 "),
    ("retries = 1 ", "retries = 3 "),
)


def brisk_copy(tmp_path, extra_edits=()):
    text = TWO_ARMS.read_text()
    for old, new in (*EDITS, *extra_edits):
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / "two_arms.toml"
    path.write_text(text)
    return path


def two_hand_poses(tmp_path, seconds: float, name: str = "poses.jsonl"):
    """Both hands each 10 ms: the right figure-8, the left its mirror; grippers close at 0.6 s."""
    motion = MOTIONS["figure8"]
    lines = []
    for k in range(int(seconds * 100)):
        t = k / 100
        pose = motion.pose_at(max(0.0, t - 0.5))  # both hands wait while the arms align
        right = message_from_pose(pose)
        right.update(t=t, arm="right", gripper=1.0 if t > 0.6 else 0.0)
        left = dict(right, arm="left", gripper=1.0 if t > 0.7 else 0.0)
        left["position"] = mirror_point(np.array(right["position"])).tolist()
        mirrored = MirroredSource(_Once(pose)).poll()
        left["orientation"] = {"matrix": mirrored.R_body_hand.tolist()}
        lines += [json.dumps(right), json.dumps(left)]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


class _Once:
    def __init__(self, pose):
        self.pose = pose

    def poll(self):
        return self.pose


def two_bus_rig(tmp_path, seconds: float):
    """The brisk two-arm rig with each arm on an adapter of its own, simulated in virtual time.

    Returns:
        (setup, both hands' poses, clock, the chains in arm order, port → handler).
    """
    own_port = ('[arm.left]\n# port = "/dev/ttyUSB1"', '[arm.left]\nport = "/dev/ttyUSB1"')
    setup = load_setup(brisk_copy(tmp_path, [own_port]))
    clock = ManualClock()
    chains = [chain_from_rig(rig, clock=clock, gravity=True) for rig in setup.buses]
    handlers = {r.bus.port: sim_port_handler(c) for r, c in zip(setup.buses, chains, strict=True)}
    return setup, two_hand_poses(tmp_path, seconds), clock, chains, handlers


def joint_angles(arm_rig, ticks) -> dict[str, float]:
    return {
        s.joint: rad_from_ticks(ticks[s.joint], s.zero_ticks, s.direction, s.gear_ratio)
        for s in arm_rig.arm_servos
    }


def wrist(arm_rig, ticks) -> np.ndarray:
    posture = posture_from_joints(joint_angles(arm_rig, ticks))
    return forward_kinematics(posture, load_body().body).wrist


def host_drops(chain, since_s: float):
    return [
        e
        for e in chain.torque_events(since_s=since_s)
        if not e.enabled and not e.redundant and e.cause == "write"
    ]


def assert_lowered_and_off_but_the_faulty_servo(chain, rig, since_s):
    """From the simulator's side: every healthy servo of a bus went off at its rest."""
    rest = rig.torque.rest
    drops = host_drops(chain, since_s)
    healthy = {s.id for s in rig.servos} - {LEFT_WRIST_FLEXION_ID}
    assert {e.servo_id for e in drops} == healthy, drops
    for event in drops:
        spec = rig.servo_by_id(event.servo_id)
        want = ticks_from_rad(rest[spec.joint], spec.zero_ticks, spec.direction, spec.gear_ratio)
        assert abs(event.present_ticks - want) <= 35, (spec.joint, event)


# -- the rig file ----------------------------------------------------------------------------


def test_the_shipped_two_arm_rig_is_one_bus_of_both_arms():
    (rig,) = load_bus_rigs(TWO_ARMS)
    assert rig.arms == ("left", "right") and len(rig.servos) == 16
    assert rig.servo("left.gripper").id == 18 and rig.servo("right.elbow_flexion").id == 4
    left = rig.arm("left")
    assert left.joints[-1] == "gripper" and left.torque.rest["elbow_flexion"] == 0.2618
    assert load_rig(TWO_ARMS).servos == rig.servos  # what `armik sim --rig` serves
    setup = load_setup(TWO_ARMS)
    assert [(a.arm, a.teleop.side, a.operator_map.mirror) for a in setup.arms] == [
        ("left", "left", False),
        ("right", "right", False),
    ]
    assert load_setup(shipped_config_path("rig.toml")).arms == ()  # one arm: unchanged


def test_init_rig_two_arms_writes_a_copy_of_the_two_arm_rig(tmp_path):
    assert main(["init-rig", "--two-arms", str(tmp_path / "my_arms.toml")]) == 0
    text = (tmp_path / "my_arms.toml").read_text()
    assert text.startswith("# my_arms.toml: your rig") and text.endswith(TWO_ARMS.read_text())
    assert [a.arm for a in load_setup(tmp_path / "my_arms.toml").arms] == ["left", "right"]


def test_each_arm_may_have_its_own_port(tmp_path):
    text = TWO_ARMS.read_text().replace(
        '[arm.left]\n# port = "/dev/ttyUSB1"', '[arm.left]\nport = "/dev/ttyUSB1"'
    )
    assert 'port = "/dev/ttyUSB1"' in text
    path = tmp_path / "two_buses.toml"
    path.write_text(text)
    left, right = load_bus_rigs(path)
    assert (left.bus.port, left.arms, right.bus.port, right.arms) == (
        "/dev/ttyUSB1", ("left",), "/dev/ttyUSB0", ("right",),
    )  # fmt: skip
    with pytest.raises(RigError, match="two buses"):
        load_rig(path)
    with pytest.raises(ConfigError, match="two buses"):
        load_setup(path, port="/tmp/x")


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("[arm.left]\n", "[arm.middle]\n", "arm.middle: unknown arm"),
        (
            "[arm.left.servo.elbow_flexion]\nid = 14",
            "[arm.left.servo.elbow_flexion]\nid = 4",
            "duplicate IDs: left.elbow_flexion=4, right.elbow_flexion=4",
        ),
        ("[arm.left]\n", "[arm.left]\nports = 1\n", "arm.left.ports: unknown key"),
        (
            "[arm.left.operator]",
            "[arm.left.teleop]\nrate_hz = 50.0\n[arm.left.operator]",
            r"\[arm.left.teleop\] rate_hz",
        ),
        (
            "[arm.left.gripper]\nid = 18",
            "[arm.left.gripper]\nid = 18\nopen = 1",
            "arm.left.gripper.open: unknown key",
        ),
    ],
    ids=["unknown-arm", "shared-id", "unknown-key", "per-arm-rate", "gripper-key"],
)
def test_a_bad_two_arm_file_names_the_key(tmp_path, old, new, message):
    text = TWO_ARMS.read_text()
    assert text.count(old) == 1
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises((RigError, ConfigError), match=message):
        load_setup(path)


# -- routing ---------------------------------------------------------------------------------


def _message(arm=None, t=0.0, x=0.3):
    message = message_from_pose(MOTIONS["figure8"].pose_at(0.0))
    message.update(t=t, position=[x, 0.0, -0.3])
    if arm is not None:
        message["arm"] = arm
    return json.dumps(message).encode()


def test_one_udp_stream_feeds_both_arms_and_rejects_unknown_arms(caplog, tmp_path):
    source = UdpPoseSource("127.0.0.1", 0)
    router = ArmRouter([Binding(source)], ["left", "right"])
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
        for datagram in (_message("left", x=0.1), _message("right", x=0.2),
                         _message(None, x=0.25), _message("left", x=0.15),
                         _message("middle"), b'{"arm": 1}'):  # fmt: skip
            sender.sendto(datagram, source.address)
        time.sleep(0.05)
        router.route()
    left, right = router.take("left"), router.take("right")
    # newest of each arm; a message without "arm" goes to the right arm of a two-arm rig
    assert (left.arm, left.position_m[0], right.arm, right.position_m[0]) == (
        "left", 0.15, "right", 0.25,
    )  # fmt: skip
    assert router.take("left") is None
    assert router.stats().dropped == 2 and "arm" in caplog.text  # "middle" and 1: malformed
    lines = tmp_path / "left.jsonl"
    lines.write_bytes(_message("left") + b"\n")
    one_arm = ArmRouter([Binding(FilePoseSource(lines, ManualClock()))], ["right"])
    one_arm.route()
    assert one_arm.take("right") is None and one_arm.rejected == {
        "a pose for the left arm: this rig's arms are right": 1
    }
    source.close()


def test_a_bound_source_feeds_its_arm_and_refuses_the_other_arms_poses():
    clock = ManualClock()

    class Fixed:
        exhausted = False

        def __init__(self, *messages):
            self.poses = [pose_from_message(json.loads(m)) for m in messages]

        def poll(self):
            return self.poses.pop(0) if self.poses else None

        def stats(self):
            from armik.teleop.source_base import SourceStats

            return SourceStats()

        def close(self):
            pass

    router = ArmRouter(
        [Binding(Fixed(_message(None, x=0.1)), "left"), Binding(Fixed(_message("left")), "right")],
        ["left", "right"],
    )
    router.route()
    assert router.take("left").arm == "left" and router.take("right") is None
    assert sum(router.rejected.values()) == 1
    with pytest.raises(ValueError, match="bound to the left arm"):
        ArmRouter([Binding(Fixed(), "left")], ["right"])
    del clock


# -- both arms through the real SDK, in virtual time -----------------------------------------


def test_a_fault_on_the_left_arms_bus_takes_both_arms_to_rest_in_virtual_time(tmp_path):
    """Each arm on a bus (adapter) of its own, one pose stream for both, through the real SDK."""
    setup, poses, clock, chains, handlers = two_bus_rig(tmp_path, 3.0)
    left_chain, right_chain = chains  # the buses come in arm order: left, right
    fault_at = [None]

    def sleep(dt):
        grippers = (right_chain.servo(8), left_chain.servo(18))
        closed = all(g.present_position_ticks > 2048 + 500 for g in grippers)
        if fault_at[0] is None and closed:  # both arms follow, both grippers have closed
            fault_at[0] = clock()
            left_chain.inject(LEFT_WRIST_FLEXION_ID, "overload")
        clock.advance(dt)

    summary = run_session(
        setup, FilePoseSource(poses, clock), port_handler=handlers, clock=clock, sleep=sleep,
        record=tmp_path / "run.jsonl",
    )  # fmt: skip
    assert summary.final_state is LoopState.FAULT and "left.wrist_flexion" in summary.fault
    assert {arm: part.final_state for arm, part in summary.arms.items()} == {
        "left": LoopState.FAULT, "right": LoopState.FAULT,
    }  # fmt: skip
    temperatures = " ".join(v for k, v in summary.telemetry if k.startswith("max temperature"))
    assert "left.elbow_flexion" in temperatures and "right.elbow_flexion" in temperatures
    keys = [k for k, _ in summary.telemetry]  # each bus's rows say whose they are (a review)
    assert len(keys) == len(set(keys)) and "input voltage (V), left arm's bus" in keys, keys
    reader = read_recording(tmp_path / "run.jsonl")[1]
    cycles = list(reader)
    engaged = {arm: [c for c in cycles if c.get("arm") == arm and c["state"] == "ENGAGED"]
               for arm in ("left", "right")}  # fmt: skip
    assert all(len(e) > 30 for e in engaged.values())
    assert reader.end is not None and "left.wrist_flexion" in reader.end["fault"]
    assert {arm: e["final_state"] for arm, e in reader.end["arms"].items()} == {
        "left": "FAULT", "right": "FAULT",
    }  # fmt: skip
    for arm in ("left", "right"):
        grip = [c["present_ticks"]["gripper"] for c in engaged[arm]]
        assert max(grip) - min(grip) > 300  # the simulated gripper closed

    # A mirror-symmetric motion of both hands on a mirror-built rig: the same joint angles.
    def joints(arm, ticks):
        arm_rig = next(r for r in setup.buses if arm in r.arms).arm(arm)
        return np.array(list(joint_angles(arm_rig, ticks).values()))

    right_at = {c["t"]: c for c in engaged["right"]}
    pairs = [(c, right_at[c["t"]]) for c in engaged["left"] if c["t"] in right_at]
    assert len(pairs) > 30
    differences = [
        np.abs(joints("left", a["commanded_ticks"]) - joints("right", b["commanded_ticks"])).max()
        for a, b in pairs
    ]
    assert float(np.median(differences)) < math.radians(1.0), differences
    for chain, rig in zip(chains, setup.buses, strict=True):  # the healthy bus too
        assert_lowered_and_off_but_the_faulty_servo(chain, rig, fault_at[0])
    faulty = [e for e in left_chain.torque_events(since_s=fault_at[0]) if e.servo_id == 16]
    assert [e.cause for e in faulty] == ["shutdown"]  # the servo's own shutdown, not the host's
    # A replay of the recording routes each arm's raw poses to that arm again.
    replay_clock = ManualClock()
    router = ArmRouter(
        [Binding(RecordingPoseSource(tmp_path / "run.jsonl", replay_clock))], ["left", "right"]
    )
    replayed = {"left": [], "right": []}
    for _ in range(400):
        router.route()
        for arm, poses_of_arm in replayed.items():
            pose = router.take(arm)
            if pose is not None:
                poses_of_arm.append((pose.t_s, pose.gripper))
        replay_clock.advance(0.01)
    for arm, values in replayed.items():
        recorded = [
            (c["raw_pose"]["t"], c["raw_pose"]["gripper"])
            for c in cycles
            if c.get("arm") == arm and c["raw_pose"]
        ]
        assert set(values) <= set(recorded) and len(values) >= 0.9 * len(recorded), arm
        assert {g for _, g in values} == {0.0, 1.0}  # the gripper values come back too
    router.close()


def test_armik_sim_serves_both_arms_and_the_demo_mirrors_the_left_hand():
    from armik.bringup.bus_commands import sim_chain
    from armik.cli import build_parser
    from armik.teleop.command import _demo_sources
    from armik.teleop.sources import MotionSource

    chain = sim_chain(build_parser().parse_args(["sim", "--rig", str(TWO_ARMS)]))
    assert sorted(s.id for s in chain.servos) == [*range(1, 9), *range(11, 19)]
    clock = ManualClock()
    motion = MOTIONS["figure8"]
    _, (right, left) = _demo_sources(TWO_ARMS, MotionSource(motion, clock), motion, 5.0, True)
    assert (right.arm, left.arm) == ("right", "left")
    clock.advance(1.0)
    a, b = right.source.poll(), left.source.poll()
    assert np.allclose(mirror_point(a.position_m), b.position_m) and b.arm == "left"
    one_arm = shipped_config_path("rig.toml")
    assert _demo_sources(one_arm, right.source, motion, 5.0, False) == (right.source, [])


def test_armik_sim_serves_one_bus_of_a_two_bus_rig_per_arm(tmp_path, capsys):
    from armik.bringup.bus_commands import sim_chain
    from armik.cli import build_parser, main

    path = tmp_path / "two_buses.toml"
    path.write_text(
        TWO_ARMS.read_text().replace(
            '[arm.left]\n# port = "/dev/ttyUSB1"', '[arm.left]\nport = "/dev/ttyUSB1"'
        )
    )
    parse = build_parser().parse_args
    left = sim_chain(parse(["sim", "--rig", str(path), "--arm", "left"]))
    right = sim_chain(parse(["sim", "--rig", str(path), "--arm", "right"]))
    assert sorted(s.id for s in left.servos) == list(range(11, 19))
    assert sorted(s.id for s in right.servos) == list(range(1, 9))
    # One bus with both arms: --arm still names it, the whole chain of 16 servos.
    both = sim_chain(parse(["sim", "--rig", str(TWO_ARMS), "--arm", "left"]))
    assert len(both.servos) == 16
    assert main(["sim", "--rig", str(path)]) == 2
    err = capsys.readouterr().err
    assert "--arm left" in err and "/dev/ttyUSB1" in err and "Traceback" not in err
    assert main(["sim", "--rig", str(shipped_config_path("rig.toml")), "--arm", "left"]) == 2
    assert "has no left arm" in capsys.readouterr().err
    assert main(["sim", "--arm", "left", "--ids", "1-2"]) == 2  # without --rig: was ignored
    assert "--arm picks a bus of a two-arm rig" in capsys.readouterr().err


# -- over a pseudo-terminal: armik teleop as a user runs it ----------------------------------


def test_two_arms_follow_a_stream_then_a_fault_leaves_both_holding_over_a_pty(tmp_path, capsys):
    """`armik teleop --rig two_arms.toml` (the CLI, in this process) through the real SDK on a
    pty served in real time, with wire timing; the simulator judges.

    The policy is ``hold`` here (lowering both arms to rest in real time costs seconds; the
    virtual-time test above checks ``rest_then_off``): every healthy servo of both arms must
    keep holding where it stood at the fault, its watchdog off, and no torque-off from the host.
    """
    path = brisk_copy(tmp_path, [('policy = "rest_then_off"', 'policy = "hold"')])
    rig = load_rig(path)
    poses = two_hand_poses(tmp_path, 6.0)
    chain = chain_from_rig(rig, clock=time.monotonic, gravity=True)
    with PtyServer(chain, wire_timing=True) as server:
        injected = threading.Event()
        fault_at, at_fault = [0.0], {}

        def inject_once_following() -> None:  # the fault, once the right arm follows
            deadline = time.monotonic() + 40
            while time.monotonic() < deadline and not injected.is_set():
                grippers = [chain.servo(i).present_position_ticks for i in (8, 18)]
                if min(grippers) > 2731 - 30:  # both grippers have closed: the arms follow
                    fault_at[0] = chain.clock()
                    chain.inject(LEFT_WRIST_FLEXION_ID, "overload")
                    at_fault.update({s.id: s.present_position_ticks for s in chain.servos})
                    injected.set()
                time.sleep(0.01)

        watcher = threading.Thread(target=inject_once_following, daemon=True)
        watcher.start()
        code = main(["teleop", "--rig", str(path), "--port", server.device_path,
                     "--source", str(poses), "--record", str(tmp_path / "run.jsonl")])  # fmt: skip
        out, err = capsys.readouterr()
        injected.set()
        watcher.join(5)
    assert code == 1, err  # a servo fault: exit 1 naming the servo
    assert "ID 16" in err and "left.wrist_flexion" in err and "Traceback" not in err
    assert "left arm" in out and "right arm" in out  # the summary shows both
    cycles = list(read_recording(tmp_path / "run.jsonl")[1])
    by_arm = {arm: [c for c in cycles if c.get("arm") == arm] for arm in ("left", "right")}
    targets = {}
    for arm, arm_cycles in by_arm.items():
        engaged = [c for c in arm_cycles if c["state"] == "ENGAGED" and c["raw_pose"]]
        assert len(engaged) > 15, (arm, out)
        # Where the servos stand puts the wrist on the arm's target (its own frame: a left arm's
        # is the mirror image, so its right-arm-sense FK is mirrored back).
        arm_rig, last = rig.arm(arm), engaged[-10:]
        at = [wrist(arm_rig, c["present_ticks"]) for c in last]
        at = [mirror_point(p) if arm == "left" else p for p in at]
        errors = [
            np.linalg.norm(p - c["target"]["position"]) for p, c in zip(at, last, strict=True)
        ]
        assert float(np.median(errors)) < 0.03, (arm, errors)
        targets[arm] = [c["target"]["position"] for c in engaged]
    # The left hand's poses are the right's mirror, in the body's axes, and so are the targets:
    # the left arm takes them as they are (its solver mirrors them itself).
    n = min(len(targets["left"]), len(targets["right"]))
    mirrored = [mirror_point(np.array(p)) for p in targets["right"][:n]]
    assert np.allclose(targets["left"][:n], mirrored, atol=0.02)
    assert host_drops(chain, fault_at[0]) == []  # nobody dropped: both arms hold
    healthy = [s for s in chain.servos if s.id != LEFT_WRIST_FLEXION_ID]
    assert all(s.torque_enabled and s.read("Bus_Watchdog") == 0 for s in healthy)
    for servo in healthy:  # where they stood at the fault (the loop stopped at once)
        assert abs(servo.present_position_ticks - at_fault[servo.id]) <= 40, servo.id
    assert [e.cause for e in chain.torque_events(since_s=fault_at[0]) if e.servo_id == 16] == [
        "shutdown"
    ]


def test_a_one_arm_rig_drops_poses_for_the_other_arm(tmp_path):
    """A right one-arm rig: poses saying "arm": "left" are counted drops, never a motion."""
    pose = MOTIONS["figure8"].pose_at(0.0)
    lines = [
        json.dumps({**message_from_pose(pose), "t": k / 100, "arm": "left"}) for k in range(30)
    ]
    path = tmp_path / "left.jsonl"
    path.write_text("\n".join(lines) + "\n")
    setup = load_setup(shipped_config_path("rig.toml"))
    clock = ManualClock()
    chain = chain_from_rig(setup.rig, clock=clock)
    summary = run_session(
        setup, FilePoseSource(path, clock), port_handler=sim_port_handler(chain), clock=clock,
        sleep=clock.advance,
    )  # fmt: skip
    assert summary.state_cycles == {"IDLE": summary.cycles} and summary.source_dropped == 30


def test_send_test_two_arms_feeds_both_arms_of_one_udp_stream():
    from armik.teleop.send_test import send_motion

    source = UdpPoseSource("127.0.0.1", 0)
    router = ArmRouter([Binding(source)], ["left", "right"])
    clock = ManualClock()
    report = send_motion(MOTIONS["figure8"], source.address, 0.05, 100.0, clock=clock,
                         sleep=clock.advance, two_arms=True)  # fmt: skip
    time.sleep(0.05)
    router.route()
    left, right = router.take("left"), router.take("right")
    assert report.sent == 5 and source.stats().received == 10  # both hands, back to back
    assert np.allclose(left.position_m, mirror_point(right.position_m)) and left.seq == right.seq
    source.close()


@pytest.mark.parametrize("last", ["left", "right"])
def test_a_stream_of_both_hands_bound_to_one_arm_still_feeds_it(tmp_path, last):
    # Before, a bound source kept the newest pose of any arm: when the other hand's came last,
    # this arm's was superseded (the left arm got 0 poses from a both-hands file).
    first = "right" if last == "left" else "left"
    lines = tmp_path / "both.jsonl"
    lines.write_bytes(_message(first, x=0.1) + b"\n" + _message(last, x=0.2) + b"\n")
    router = ArmRouter([Binding(FilePoseSource(lines, ManualClock()), "left")], ["left", "right"])
    router.route()
    left = router.take("left")
    assert left is not None and left.position_m[0] == (0.1 if first == "left" else 0.2)
    assert router.take("right") is None and sum(router.rejected.values()) == 1


def test_a_two_arm_hold_on_stale_webcam_input_says_what_came():
    # Each arm's loop polls its router feed, which counted no drops and named no kind: the hold
    # read a bare "stale input" where the one-arm rig says what came.
    from armik.teleop.sources import source_from_spec

    recording = Path(__file__).parent.parent / "data" / "webcam_landmarks.jsonl"
    setup = load_setup(shipped_config_path("two_arms.toml"))
    clock = ManualClock()
    chains = [chain_from_rig(rig, clock=clock) for rig in setup.buses]
    handlers = {r.bus.port: sim_port_handler(c) for r, c in zip(setup.buses, chains, strict=True)}
    summary = run_session(
        setup, source_from_spec(f"mediapipe:{recording}", clock), port_handler=handlers,
        clock=clock, sleep=clock.advance, duration_s=3.5,
    )  # fmt: skip
    right = summary.arms["right"]
    assert right.state_cycles.get("ENGAGED", 0) > 0  # the recording's one arm drove the right
    assert "stale input: only frames with no usable arm came" in right.hold_reasons, right
    assert "stale input" not in right.hold_reasons


def _two_buses_stopped(tmp_path, stops):
    """A two-adapter rig in virtual time, stop signals sent by (phase, signal): phase 0 is the
    run, 1 and 2 the lowering of the first and second bus. Returns (outcome, chains, t_stop)."""
    import os
    import signal as signals

    setup, poses, clock, chains, handlers = two_bus_rig(tmp_path, 4.0)
    state = {"lowering": 0, "since": 0.0, "sent": 0, "t_stop": None}

    def notify(text):
        if text.startswith("lowering"):
            state["lowering"] += 1
            state["since"] = clock()

    def sleep(dt):
        clock.advance(dt)
        if state["sent"] >= len(stops):
            return
        phase, stop = stops[state["sent"]]
        due = clock() >= 2.0 if phase == 0 else (
            state["lowering"] == phase and clock() - state["since"] > 0.3
        )  # fmt: skip
        if due:
            state["sent"] += 1
            state["t_stop"] = state["t_stop"] or clock()
            os.kill(os.getpid(), getattr(signals, stop))

    try:
        outcome = run_session(
            setup, FilePoseSource(poses, clock), port_handler=handlers, clock=clock,
            sleep=sleep, notify=notify,
        )  # fmt: skip
    except BaseException as err:  # noqa: BLE001 -- what the run ended with is the result
        outcome = err
    return outcome, chains, state["t_stop"]


def test_two_buses_finish_lowering_through_repeated_sigterms(tmp_path):
    # A review: each bus's signal guard put the other's raising handler back when it closed,
    # so a third SIGTERM (a supervisor repeating itself) cut the second arm's lowering short.
    outcome, chains, t_stop = _two_buses_stopped(
        tmp_path, [(0, "SIGTERM"), (1, "SIGTERM"), (2, "SIGTERM")]
    )
    assert not isinstance(outcome, BaseException), outcome
    for chain in chains:  # both arms lowered, then let go: every servo at rest, torque off
        assert [s.id for s in chain.servos if s.torque_enabled] == []
        assert len(host_drops(chain, t_stop)) == len(chain.servos)


def test_a_second_ctrl_c_while_one_bus_lowers_leaves_both_arms_holding(tmp_path):
    # A review: the second Ctrl-C stopped one arm's lowering, then the other bus started its
    # own 1.3 s move to rest after the operator had said stop twice, and let that arm go.
    outcome, chains, t_stop = _two_buses_stopped(tmp_path, [(0, "SIGINT"), (1, "SIGINT")])
    assert isinstance(outcome, SystemExit) and outcome.code == 130, outcome
    for chain in chains:
        assert host_drops(chain, t_stop) == []
        assert [s.id for s in chain.servos if not s.torque_enabled] == []


def test_the_lowering_notice_names_the_arm_it_lowers():
    # A review: with the whole left arm silent, "lowering both arms" while only the right moved.
    from armik_hardware.bus import DynamixelBus
    from armik_hardware.errors import BusError

    rig = load_rig(TWO_ARMS)
    clock = ManualClock()
    chain = chain_from_rig(rig, clock=clock)
    said: list[str] = []
    bus = DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance,
                       notify=said.append)  # fmt: skip
    with pytest.raises(BusError), bus:
        bus.torque_on()
        for servo_id in range(11, 19):
            chain.inject(servo_id, "silent")
        for _ in range(100):  # until the silence is a fault
            bus.write_goals({})
            bus.read_present()
            clock.advance(rig.bus.cycle_s)
    lowering = [text for text in said if text.startswith("lowering")]
    assert len(lowering) == 1 and lowering[0].startswith("lowering the right arm to rest")


def test_a_third_ctrl_c_while_the_other_bus_is_left_holding_still_restores_the_guard(
    tmp_path, monkeypatch
):
    # A review: leaving the second bus holding ran outside the exit path's try/finally, so a
    # stop landing in it skipped that bus's signal-guard restore (and its port's closing): the
    # process kept a raising SIGTERM handler after every bus had closed.
    import signal as signals

    from armik_hardware.bus import DynamixelBus

    before = signals.getsignal(signals.SIGTERM)

    def interrupted(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(DynamixelBus, "_leave_holding", interrupted)
    outcome, _, _ = _two_buses_stopped(tmp_path, [(0, "SIGINT"), (1, "SIGINT")])
    assert isinstance(outcome, BaseException)
    assert signals.getsignal(signals.SIGTERM) is before


def test_both_buses_failing_their_torque_policy_are_both_in_the_summary(tmp_path):
    # Each arm's shoulder gets an input-voltage error, which X servos hold torque through: each
    # bus keeps what hangs from it holding at rest and says so. The second bus to close saw the
    # first one's error as its exit's cause, and its own went to the log only.
    setup, poses, clock, chains, handlers = two_bus_rig(tmp_path, 3.0)
    shoulders = [next(s.id for s in r.servos if s.joint.endswith("shoulder_abduction"))
                 for r in setup.buses]  # fmt: skip
    injected = [False]

    def sleep(dt):
        if not injected[0] and clock() > 2.0:
            injected[0] = True
            for chain, shoulder in zip(chains, shoulders, strict=True):
                chain.inject(shoulder, "voltage")
        clock.advance(dt)

    summary = run_session(
        setup, FilePoseSource(poses, clock), port_handler=handlers, clock=clock, sleep=sleep,
    )  # fmt: skip
    assert summary.final_state is LoopState.FAULT
    after = summary.after_stop or ""
    assert "left arm: " in after and "right arm: " in after, after
    assert "left.elbow_flexion" in after and "right.elbow_flexion" in after, after
    for chain, shoulder in zip(chains, shoulders, strict=True):  # held: nothing was let fall
        assert [s.id for s in chain.servos if s.id > shoulder and not s.torque_enabled] == []
