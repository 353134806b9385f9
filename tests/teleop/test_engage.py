"""Relative engagement from the first engagement ([operator] engage), on the loop and the sim."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from armik_hardware.mapping import rad_from_ticks
from armik_hardware.sim import ManualClock, sim_port_handler
from armik_hardware.sim.rig_chain import chain_from_rig

from armik.errors import ConfigError
from armik.kinematics import forward_kinematics, posture_from_joints
from armik.teleop.motions import MOTIONS
from armik.teleop.operator_map import OperatorMap
from armik.teleop.pose import message_from_pose
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import FilePoseSource

RISE_M = 0.08


@pytest.fixture
def setup():
    setup = load_setup()
    # "hold": the arm stays where the stream left it, where the test reads it
    return replace(setup, rig=replace(setup.rig, torque=replace(setup.rig.torque, policy="hold")))


def wrist_of(setup, chain):
    joints = {
        s.joint: rad_from_ticks(
            chain.servo(s.id).present_position_ticks, s.zero_ticks, s.direction, s.gear_ratio
        )
        for s in setup.rig.servos
    }
    return forward_kinematics(posture_from_joints(joints), setup.body.body).wrist


def run(setup, tmp_path, engage, seconds=4.0):
    """The operator holds still for 1 s, raises the hand 8 cm over 1 s, holds 2 s; the rig's
    mapping is 1 m off, so an absolute first engage could never reach the target."""
    base = MOTIONS["figure8"].pose_at(0.0)
    lines = []
    for k in range(int(seconds * 100)):
        t = k / 100
        rise = RISE_M * min(1.0, max(0.0, t - 1.0))
        pose = replace(base, t_s=t, position_m=base.position_m + [0.0, 0.0, rise])
        lines.append(json.dumps(message_from_pose(pose)))
    path = tmp_path / "operator.jsonl"
    path.write_text("\n".join(lines) + "\n")
    mapped = replace(setup, operator_map=OperatorMap(offset_m=np.array([1.0, 0.0, 0.0]),
                                                     engage=engage))  # fmt: skip
    clock = ManualClock()
    chain = chain_from_rig(setup.rig, clock=clock)
    start = wrist_of(setup, chain)
    summary = run_session(mapped, FilePoseSource(path, clock), port_handler=sim_port_handler(chain),
                          clock=clock, sleep=clock.advance)  # fmt: skip
    return summary, start, wrist_of(setup, chain)


def test_relative_engagement_moves_the_hand_from_where_the_arm_is(setup, tmp_path):
    summary, start, end = run(setup, tmp_path, "relative")
    assert summary.state_cycles.get("ENGAGED", 0) > 100 and summary.ik_not_converged == 0
    # The operator rose 8 cm: so did the rig's wrist, from where it stood, whatever the offset.
    assert np.linalg.norm(end - (start + [0.0, 0.0, RISE_M])) < 0.005


def test_absolute_engagement_with_the_same_offset_waits(setup, tmp_path):
    summary, start, end = run(setup, tmp_path, "absolute", seconds=1.5)
    assert set(summary.state_cycles) == {"IDLE"}
    assert np.linalg.norm(end - start) < 0.002


def test_the_engage_mode_is_read_and_checked():
    assert OperatorMap.from_table({"engage": "relative"}).engage == "relative"
    assert OperatorMap.from_table({}).engage == "absolute"
    with pytest.raises(ConfigError, match="absolute or relative"):
        OperatorMap.from_table({"engage": "relativ"})
    with pytest.raises(ConfigError, match="absolute or relative"):
        OperatorMap.from_table({"engage": True})
