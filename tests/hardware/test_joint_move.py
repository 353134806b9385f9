"""The synchronised minimum-jerk joint move (lowering to rest, aligning to the first pose)."""

from __future__ import annotations

import math

import pytest
from armik_hardware.joint_move import JointMove, min_jerk


def test_min_jerk_profile() -> None:
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == 0.5
    assert min_jerk(-1.0) == 0.0 and min_jerk(2.0) == 1.0
    h = 1e-5
    assert (min_jerk(h) - min_jerk(0.0)) / h == pytest.approx(0.0, abs=1e-6)
    assert (min_jerk(1.0) - min_jerk(1.0 - h)) / h == pytest.approx(0.0, abs=1e-6)


def sampled_speeds(move: JointMove, joint: str, dt: float = 1e-3) -> list[float]:
    steps = math.ceil(move.duration_s / dt)
    return [abs(move.at((k + 1) * dt)[joint] - move.at(k * dt)[joint]) / dt for k in range(steps)]


def test_no_joint_exceeds_its_peak_speed_and_the_slowest_sets_the_pace() -> None:
    move = JointMove.plan(
        {"a": 0.0, "b": 1.0, "c": 0.0},
        {"a": 1.5, "b": 0.0, "c": 0.1},
        {"a": 0.5, "b": 1.0, "c": 0.5},
    )
    assert move.duration_s == pytest.approx(1.875 * 1.5 / 0.5)
    assert max(sampled_speeds(move, "a")) == pytest.approx(0.5, rel=1e-3)  # the limiting joint
    assert max(sampled_speeds(move, "b")) < 1.0 * 0.7  # the others are slower than theirs
    assert max(sampled_speeds(move, "c")) < 0.5


def test_every_joint_keeps_the_same_share_of_its_way() -> None:
    move = JointMove.plan({"a": 0.0, "b": 2.0}, {"a": 1.0, "b": -1.0}, 1.0)
    for k in range(11):
        t = move.duration_s * k / 10
        at = move.at(t)
        assert (at["a"] - 0.0) / 1.0 == pytest.approx((at["b"] - 2.0) / -3.0, abs=1e-12)
    assert move.at(move.duration_s) == {"a": 1.0, "b": -1.0} and move.done(move.duration_s)


def test_a_minimum_duration_and_joints_without_a_start() -> None:
    move = JointMove.plan({"a": 0.0}, {"a": 0.01, "b": 0.3}, 1.0, min_duration_s=2.0)
    assert move.duration_s == 2.0
    assert move.at(0.0) == {"a": 0.0, "b": 0.3}  # no start: at its goal from the beginning
    assert JointMove.plan({}, {}, 1.0).duration_s == 0.0
