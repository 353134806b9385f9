"""A HOLD stops the arm where it was last commanded, not where the IK's last answer was.

Seen from what the bus sent: after the dead-man switch is released, every commanded tick stays
where the last ENGAGED cycle left it (every HOLD takes the same path, `TeleopLoop._hold`).
"""

from __future__ import annotations

import json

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
