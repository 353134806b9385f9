"""A HOLD stops the arm where it was last commanded, not where the IK's last answer was.

Seen from what the bus sent: after the dead-man switch is released, every commanded tick stays
where the last ENGAGED cycle left it (every HOLD takes the same path, `TeleopLoop._hold`).
"""

from __future__ import annotations

import json

import numpy as np
from armik_hardware.sim import ManualClock, sim_port_handler
from armik_hardware.sim.rig_chain import chain_from_rig

from armik.teleop.recording import read_recording
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import FilePoseSource

HAND = {"quat_wxyz": [0.448, 0.547, 0.448, 0.547]}


def poses_file(path):
    """4.5 s still, 0.25 s at a target 0.42 m away (the joints' speed limit lags), then release."""
    lines = []
    for k in range(475):
        t = k / 100.0
        far = t >= 4.5
        position = [0.35, 0.05, -0.15] if far else [0.05, 0.35, -0.15]
        lines.append({"t": t, "position": position, "orientation": HAND, "enabled": True})
    for k in range(475, 575):
        position = [0.35, 0.05, -0.15]
        lines.append({"t": k / 100.0, "position": position, "orientation": HAND, "enabled": False})
    path.write_text("".join(json.dumps(line) + "\n" for line in lines))
    return path


def run(tmp_path, poses, seconds):
    setup = load_setup()
    clock = ManualClock()
    chain = chain_from_rig(setup.rig, clock=clock)
    record = tmp_path / "run.jsonl"
    run_session(setup, FilePoseSource(poses, clock), port_handler=sim_port_handler(chain),
                clock=clock, sleep=clock.advance, record=record, duration_s=seconds)  # fmt: skip
    return list(read_recording(record)[1])


def moved_after_first_hold(cycles, reason):
    first = next(k for k, c in enumerate(cycles) if c["state"] == "HOLD" and reason in c["reason"])
    before = cycles[first - 1]["commanded_ticks"]
    assert cycles[first - 1]["state"] == "ENGAGED"
    holding = [c for c in cycles[first:] if c["state"] == "HOLD"]
    assert len(holding) > 20
    return max(abs(c["commanded_ticks"][j] - before[j]) for c in holding for j in before)


def test_releasing_the_dead_man_stops_the_arm_at_once(tmp_path):
    # A review: the shoulder went on 19-20° after the release, catching up with the last answer.
    cycles = run(tmp_path, poses_file(tmp_path / "poses.jsonl"), 6.0)
    assert moved_after_first_hold(cycles, "dead-man released") <= 1


def poses_in_phases(path, phases):
    """A pose file of (seconds, position, enabled) phases, one pose each 10 ms (none: silence)."""
    lines, k = [], 0
    for seconds, position, enabled in phases:
        for _ in range(round(seconds * 100)):
            if position is not None:
                lines.append({"t": k / 100.0, "position": list(position), "orientation": HAND,
                              "enabled": enabled})  # fmt: skip
            k += 1
    path.write_text("".join(json.dumps(line) + "\n" for line in lines))
    return path


def commanded_wrist(cycle):
    """The wrist the commanded ticks put the arm's hand at (the rig's own tick mapping)."""
    from armik_hardware.mapping import rad_from_ticks

    from armik.kinematics import forward_kinematics, posture_from_joints

    setup = load_setup()
    servos = {s.joint: s for s in setup.rig.servos}
    joints = {
        j: rad_from_ticks(t, servos[j].zero_ticks, servos[j].direction, servos[j].gear_ratio)
        for j, t in cycle["commanded_ticks"].items()
        if j in servos and j != "gripper"
    }
    return forward_kinematics(posture_from_joints(joints), setup.body.body).wrist


def test_releasing_the_dead_man_during_the_start_up_move_stops_it_and_engaging_resumes_it(
    tmp_path,
):
    # A review: the move to the first pose ignored the switch (and stale input) and went on for
    # 2.4 s, 76° of joint travel, before the arm held.
    far = (0.05, 0.45, -0.05)
    poses = poses_in_phases(tmp_path / "p.jsonl", [(0.1, far, True), (2.0, far, False),
                                                    (5.0, far, True)])  # fmt: skip
    cycles = run(tmp_path, poses, 7.0)
    states = [c["state"] for c in cycles]
    first_hold = states.index("HOLD")
    assert (
        states[first_hold - 1] == "ALIGNING" and "dead-man released" in cycles[first_hold]["reason"]
    )
    stopped = cycles[first_hold - 1]["commanded_ticks"]
    held = [c for c in cycles[first_hold:] if c["state"] == "HOLD"]
    assert len(held) > 150  # the 2 s released
    assert max(abs(c["commanded_ticks"][j] - stopped[j]) for c in held for j in stopped) <= 1
    after = states[first_hold + len(held) :]
    assert after[0] == "ALIGNING" and after[-1] == "ENGAGED"  # engaged again: the move goes on
    assert np.linalg.norm(commanded_wrist(cycles[-1]) - np.array(far)) < 0.01


def test_engaging_again_with_the_hand_still_leaves_the_arm_where_it_stopped(tmp_path):
    # A review: after a fast move and a release the clutch held its own last target, which the
    # arm (speed-limited) had not reached; engaging again, hand still, drove it 17 cm on.
    near, high = (0.05, 0.35, -0.15), (0.05, 0.35, 0.10)
    rise = [(0.01, (0.05, 0.35, -0.15 + 0.025 * k), True) for k in range(1, 11)]
    poses = poses_in_phases(tmp_path / "p.jsonl", [(4.5, near, True), *rise,
                                                    (1.0, high, False), (2.0, high, True)])  # fmt: skip
    cycles = run(tmp_path, poses, 8.0)
    released = next(k for k, c in enumerate(cycles) if "dead-man released" in c["reason"])
    stopped = commanded_wrist(cycles[released])
    engaged = [c for c in cycles[released:] if c["state"] == "ENGAGED"]
    assert len(engaged) > 150
    assert max(np.linalg.norm(commanded_wrist(c) - stopped) for c in engaged) < 0.005


FAR, UNREACHABLE, OTHER = (0.05, 0.45, -0.05), (0.05, 0.16, -0.05), (0.30, 0.20, -0.20)


def test_a_stopped_start_up_move_resumed_at_a_refused_pose_waits_and_aligns(tmp_path):
    # A review of the fix above: re-engaging at a pose the rig cannot take was refused for one
    # cycle, then the loop streamed towards it and the next one (1.5 m/s at the wrist) instead
    # of waiting and aligning.
    poses = poses_in_phases(tmp_path / "p.jsonl", [(0.1, FAR, True), (1.0, FAR, False),
                                                    (1.0, UNREACHABLE, True), (5.0, OTHER, True)])  # fmt: skip
    cycles = run(tmp_path, poses, 7.0)
    states = [c["state"] for c in cycles]
    held = states.index("HOLD")
    after = [s for s in states[held:] if s != "HOLD"]
    assert after[0] == "ALIGNING" and after[-1] == "ENGAGED", sorted(set(after))
    aligned = states.index("ALIGNING", held)
    assert "ENGAGED" not in states[held:aligned]
    assert np.linalg.norm(commanded_wrist(cycles[-1]) - np.array(OTHER)) < 0.01


def test_a_release_after_stale_input_in_the_start_up_move_is_a_release(tmp_path):
    # A review: stale input stopped the move first; the release that followed was never seen
    # as one (the reason stayed "stale input"), so the next engagement went on to the old pose,
    # 0.35 m from the hand, instead of planning the move to where the hand is.
    poses = poses_in_phases(tmp_path / "p.jsonl", [(0.3, FAR, True), (0.5, None, True),
                                                    (1.0, OTHER, False), (3.0, OTHER, True)])  # fmt: skip
    cycles = run(tmp_path, poses, 5.0)
    reasons = {c["reason"] for c in cycles if c["state"] == "HOLD"}
    assert "dead-man released" in reasons and any(r.startswith("stale input") for r in reasons)
    assert np.linalg.norm(commanded_wrist(cycles[-1]) - np.array(OTHER)) < 0.01
