"""Joint <-> tick mapping, clamping and rate limiting (hardware/mapping.py)."""

from __future__ import annotations

import math

import pytest
from armik_hardware.mapping import (
    Clamp,
    JointMapper,
    fold_ticks,
    rad_from_ticks,
    signed32,
    ticks_from_rad,
)
from armik_hardware.rig import ServoSpec
from hypothesis import given, settings
from hypothesis import strategies as st

# elbow-like joint: 0..90 deg, zero at 1024, 1 rad/s => 4096 / 2pi = 651.9 ticks/s
ELBOW = ServoSpec("elbow_flexion", 4, "xm430-w350", 0.0, math.pi / 2, 1.0, zero_ticks=1024)
# mirrored, geared joint: -45..+45 deg, zero 2048, direction -1, gear 2 => 1304 ticks/rad
WRIST = ServoSpec(
    "wrist_flexion",
    6,
    "xm430-w350",
    -math.pi / 4,
    math.pi / 4,
    2.0,
    zero_ticks=2048,
    direction=-1,
    gear_ratio=2.0,
)


@pytest.mark.parametrize(
    ("angle", "zero", "direction", "gear", "ticks"),
    [
        (0.0, 2048, 1, 1.0, 2048),
        (math.pi / 2, 2048, 1, 1.0, 3072),
        (-math.pi / 2, 2048, 1, 1.0, 1024),
        (math.pi / 2, 2560, -1, 1.0, 1536),
        (math.pi / 4, 2048, 1, 2.0, 3072),
        (math.pi / 4, 2048, -1, 2.0, 1024),
        (math.radians(142.0), 1024, 1, 1.0, 1024 + 142.0 / 360.0 * 4096),
    ],
    ids=["zero", "+90", "-90", "reversed", "geared", "geared-reversed", "elbow-142"],
)
def test_ticks_from_rad_hand_values(angle, zero, direction, gear, ticks):
    assert ticks_from_rad(angle, zero, direction, gear) == pytest.approx(ticks)
    assert rad_from_ticks(ticks, zero, direction, gear) == pytest.approx(angle)


def test_signed_and_folded_present_positions():
    assert signed32(0xFFFF_FFFF) == -1
    assert signed32(0xFFFD_FFFF) == -131073
    assert signed32(4095) == 4095
    assert fold_ticks(-1) == 4095
    assert fold_ticks(4096 + 5) == 5
    m = JointMapper(ELBOW)
    # a multi-turn reading (torque off, arm turned once by hand) reads the same angle
    assert m.rad_from_present(2048) == pytest.approx(math.pi / 2)
    assert m.rad_from_present(2048 + 4096) == pytest.approx(math.pi / 2)
    assert m.rad_from_present((2048 - 4096) & 0xFFFF_FFFF) == pytest.approx(math.pi / 2)


def test_velocity_reading_hand_value():
    m = JointMapper(WRIST)
    # 100 units * 0.229 rpm = 22.9 rpm of the servo = 2.398 rad/s; gear 2 and reversed
    assert m.rad_s_from_velocity(100) == pytest.approx(-22.9 * 2 * math.pi / 60 / 2)


def test_joint_limits_in_ticks_round_inwards():
    assert JointMapper(ELBOW).joint_limits_ticks == (1024, 2048)
    assert JointMapper(WRIST).joint_limits_ticks == (1024, 3072)


def test_clamps_to_joint_limits_and_reports_it():
    m = JointMapper(ELBOW)
    m.seed(2040)
    r = m.command(math.pi, dt_s=1.0)  # 1 s at 1 rad/s allows 652 ticks
    assert r.sent_ticks == 2048
    assert r.clamps == Clamp.JOINT_MAX
    assert r.sent_rad == pytest.approx(math.pi / 2)
    r = m.command(-1.0, dt_s=10.0)
    assert (r.sent_ticks, r.clamps) == (1024, Clamp.JOINT_MIN)
    assert m.counters.limit_clamped == 2


def test_a_command_at_a_limit_between_two_ticks_is_no_clamp():
    # A review: a gripper commanded to exactly its closed angle, 240° = 2730.67 ticks, sent
    # 2730 (the limit rounded inwards) and counted a clamp every cycle it was held closed.
    spec = ServoSpec("elbow_flexion", 4, "xm430-w350", 0.0, math.radians(100.0), 9.0, 1024)
    m = JointMapper(spec)
    exact_hi = 1024 + 100.0 / 360.0 * 4096  # 2161.78 ticks
    assert m.joint_limits_ticks == (1024, 2161)
    m.seed(2100)
    r = m.command(math.radians(100.0), dt_s=1.0)  # exactly the limit
    assert (r.sent_ticks, r.clamps) == (2161, Clamp.NONE)
    assert exact_hi - 2161 > 0.5  # the case: well between two ticks
    r = m.command(math.radians(100.2), dt_s=1.0)  # beyond it: a clamp
    assert (r.sent_ticks, r.clamps) == (2161, Clamp.JOINT_MAX)
    assert m.counters.limit_clamped == 1


def test_servo_limit_tighter_than_joint_limit():
    m = JointMapper(ELBOW)
    m.set_servo_limits(1100, 2000)
    assert m.limits_ticks == (1100, 2000)
    m.seed(1500)
    r = m.command(math.pi / 2, dt_s=10.0)
    assert (r.sent_ticks, r.clamps) == (2000, Clamp.SERVO_MAX)
    with pytest.raises(RuntimeError, match="before seeding"):
        m.set_servo_limits(0, 4095)
    with pytest.raises(ValueError, match="do not overlap"):
        JointMapper(ELBOW).set_servo_limits(3000, 4000)


def test_rate_limit_hand_value():
    m = JointMapper(ELBOW)
    m.seed(1024)
    # 1 rad/s * 0.01 s = 0.01 rad = 6.519 ticks per cycle
    r = m.command(math.pi / 2, dt_s=0.01)
    assert r.clamps == Clamp.RATE
    assert r.sent_ticks == 1031  # round(1024 + 6.519)
    for _ in range(99):
        r = m.command(math.pi / 2, dt_s=0.01)
    assert r.sent_ticks == round(1024 + 100 * 6.5190)  # exact accumulation: 1 rad in 1 s
    assert m.counters.rate_clamped == 100


def test_slow_joint_still_moves_at_high_rate():
    m = JointMapper(ELBOW)
    m.seed(1200)
    for _ in range(1000):  # 1 kHz loop: 0.65 ticks per cycle
        m.command(math.pi / 2, dt_s=0.001)
    assert m.last_sent_ticks == 1200 + 652  # 1 s at 1 rad/s


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_non_finite_commands_are_rejected_and_hold(bad):
    m = JointMapper(ELBOW)
    m.seed(1500)
    m.command(0.8, dt_s=1.0)
    held = m.last_sent_ticks
    r = m.command(bad, dt_s=0.01)
    assert r.clamps == Clamp.NON_FINITE
    assert r.sent_ticks == held
    assert m.counters.rejected_non_finite == 1
    assert m.counters.commands == 2


def test_unseeded_mapper_and_bad_dt_raise():
    m = JointMapper(ELBOW)
    with pytest.raises(RuntimeError, match="seed the mapper"):
        m.command(0.1, dt_s=0.01)
    m.seed(1500)
    with pytest.raises(ValueError, match="dt_s"):
        m.command(0.1, dt_s=math.nan)


def test_seed_outside_limits_is_clamped():
    m = JointMapper(ELBOW)
    assert m.seed(900) == 1024
    assert m.is_within_limits(1020, margin_ticks=5)
    assert not m.is_within_limits(1000, margin_ticks=5)


commands = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-4.0, max_value=4.0),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0]),
)


@settings(max_examples=300, deadline=None)
@given(
    spec=st.sampled_from([ELBOW, WRIST]),
    seed_ticks=st.integers(min_value=0, max_value=4095),
    servo_lo=st.integers(min_value=0, max_value=1500),
    servo_hi=st.integers(min_value=2000, max_value=4095),
    steps=st.lists(st.tuples(commands, st.floats(min_value=0.0, max_value=0.2)), max_size=60),
)
def test_property_sent_ticks_within_limits_and_rate(spec, seed_ticks, servo_lo, servo_hi, steps):
    m = JointMapper(spec)
    m.set_servo_limits(servo_lo, servo_hi)
    lo = max(servo_lo, 1024)  # both joints' limits in ticks start at 1024 (hand-computed)
    hi = min(servo_hi, 2048 if spec is ELBOW else 3072)
    last = m.seed(seed_ticks)
    assert lo <= last <= hi
    ticks_per_rad_s = spec.gear_ratio * 4096 / (2 * math.pi) * spec.max_speed_rad_s
    for angle, dt in steps:
        r = m.command(angle, dt_s=dt)
        assert lo <= r.sent_ticks <= hi
        assert abs(r.sent_ticks - last) <= math.ceil(ticks_per_rad_s * dt + 1e-9)
        if not math.isfinite(angle):
            assert r.sent_ticks == last and r.clamps == Clamp.NON_FINITE
        last = r.sent_ticks


@settings(max_examples=200, deadline=None)
@given(angle=st.floats(min_value=-math.pi / 4, max_value=math.pi / 4))
def test_property_round_trip(angle):
    m = JointMapper(WRIST)
    assert m.rad_from_ticks(m.ticks_from_rad(angle)) == pytest.approx(angle, abs=1e-12)
    ticks = round(m.ticks_from_rad(angle))
    # one tick is 2pi / (4096 * gear) rad: the quantisation bound of a sent command
    assert abs(m.rad_from_present(ticks) - angle) <= math.pi / 4096 / 2.0 + 1e-12
