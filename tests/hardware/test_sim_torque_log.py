"""The simulator's torque log (who lost torque, when, where) and its opt-in gravity.

The SDK talks over a `sim_port_handler` without wire timing, so a request costs no virtual time
and every event happens at a clock reading the test chose.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim import (
    TORQUE_CAUSES,
    ManualClock,
    SimChain,
    SimServo,
    TorqueEvent,
    make_chain,
    sim_port_handler,
)
from armik_hardware.sim.rig_chain import chain_from_rig
from dynamixel_sdk import COMM_SUCCESS, GroupBulkWrite, GroupSyncWrite, PacketHandler, PortHandler

TORQUE_ENABLE = 64
GOAL_POSITION = 116
PRESENT_POSITION = 132
PRESENT_VELOCITY = 128
SHUTDOWN = 63
DRIVE_MODE = 10
DATA_RANGE_ERROR = 4
ACCESS_ERROR = 7
# Factory Velocity_Limit 200 × 0.229 rev/min, in ticks/s: the speed of an unprofiled move.
VELOCITY_LIMIT_TICKS_S = 200 * 0.229 / 60 * 4096
DEFAULT_RIG = Path(__file__).resolve().parents[2] / "config" / "rig.toml"


@pytest.fixture
def port(chain: SimChain) -> PortHandler:
    return sim_port_handler(chain, wire_timing=False)


def le(value: int, size: int) -> list[int]:
    return list((value & ((1 << (8 * size)) - 1)).to_bytes(size, "little"))


def torque(port: PortHandler, ph: PacketHandler, dxl_id: int, on: bool) -> None:
    assert ph.write1ByteTxRx(port, dxl_id, TORQUE_ENABLE, int(on)) == (COMM_SUCCESS, 0)


def goal(port: PortHandler, ph: PacketHandler, dxl_id: int, ticks: int) -> None:
    assert ph.write4ByteTxRx(port, dxl_id, GOAL_POSITION, ticks) == (COMM_SUCCESS, 0)


def present(port: PortHandler, ph: PacketHandler, dxl_id: int) -> int:
    value, comm, error = ph.read4ByteTxRx(port, dxl_id, PRESENT_POSITION)
    assert (comm, error & 0x7F) == (COMM_SUCCESS, 0)  # the alert bit may be set
    return int(value)


def sync_torque(port: PortHandler, ph: PacketHandler, values: dict[int, int]) -> None:
    group = GroupSyncWrite(port, ph, TORQUE_ENABLE, 1)
    for dxl_id, value in values.items():
        assert group.addParam(dxl_id, [value])
    assert group.txPacket() == COMM_SUCCESS


# ----------------------------------------------------------------- what gets logged
def test_sdk_torque_write_logs_where_the_moving_shaft_was(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    torque(port, ph, 3, True)
    goal(port, ph, 3, 3000)
    clock.advance(0.5)
    torque(port, ph, 3, False)
    assert clock() == 0.5  # the SDK calls took no virtual time
    on, off = chain.servo(3).torque_events
    assert on == TorqueEvent(0.0, 3, True, "write", present_ticks=0, goal_ticks=0)
    assert (off.t_s, off.servo_id, off.enabled, off.cause) == (0.5, 3, False, "write")
    assert off.goal_ticks == 3000 and not off.redundant
    # Half a second at the velocity limit: ~1563 ticks, far from the goal.
    assert abs(off.present_ticks - 0.5 * VELOCITY_LIMIT_TICKS_S) <= 3
    clock.advance(2.0)
    assert present(port, ph, 3) == off.present_ticks  # limp, no gravity: it stays there
    assert chain.torque_offs() == (off,)


def test_position_at_rest_on_the_goal_is_exact(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    torque(port, ph, 2, True)
    goal(port, ph, 2, 1234)
    clock.advance(3.0)
    torque(port, ph, 2, False)
    assert chain.torque_offs() == (TorqueEvent(3.0, 2, False, "write", 1234, 1234),)


def test_sync_write_logs_each_servo_in_time_order(ph: PacketHandler, clock: ManualClock) -> None:
    initial = {i: {"Present_Position": 100 * i} for i in range(1, 8)}
    chain = make_chain(range(1, 8), clock=clock, initial=initial)
    port = sim_port_handler(chain, wire_timing=False)
    sync_torque(port, ph, {i: 1 for i in range(1, 8)})
    assert [(e.servo_id, e.enabled, e.t_s) for e in chain.torque_events()] == [
        (i, True, 0.0) for i in range(1, 8)
    ]
    chain.clear_torque_events()
    assert chain.torque_events() == ()
    clock.advance(1.0)
    sync_torque(port, ph, {6: 0, 2: 0, 4: 0})
    clock.advance(1.0)
    sync_torque(port, ph, {1: 0})
    offs = chain.torque_offs()
    # Same instant: the order the packet listed them; then the later one.
    assert [(e.servo_id, e.t_s, e.present_ticks) for e in offs] == [
        (6, 1.0, 600),
        (2, 1.0, 200),
        (4, 1.0, 400),
        (1, 2.0, 100),
    ]
    assert {e.cause for e in offs} == {"write"}
    assert [e.servo_id for e in chain.torque_events(since_s=1.5)] == [1]
    assert [e.servo_id for e in chain.torque_offs(since_s=2.0)] == [1]
    assert chain.servo(3).torque_enabled and chain.servo(3).torque_events == ()


def test_bulk_write_and_reg_write_action_are_host_writes(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    bulk = GroupBulkWrite(port, ph)
    assert bulk.addParam(5, TORQUE_ENABLE, 1, [1])
    assert bulk.txPacket() == COMM_SUCCESS
    assert ph.regWriteTxRx(port, 5, TORQUE_ENABLE, 1, [0]) == (COMM_SUCCESS, 0)
    clock.advance(0.25)
    assert chain.torque_offs() == ()  # registered, not executed
    assert ph.action(port, 5) == COMM_SUCCESS
    assert [(e.enabled, e.cause, e.t_s) for e in chain.servo(5).torque_events] == [
        (True, "write", 0.0),
        (False, "write", 0.25),
    ]


def test_overload_shutdown_is_logged_once(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    torque(port, ph, 5, True)
    goal(port, ph, 5, 2000)
    clock.advance(2.0)
    chain.inject(5, "overload")
    chain.inject(5, "overheat")  # already limp: no second drop
    expected = TorqueEvent(2.0, 5, False, "shutdown", present_ticks=2000, goal_ticks=2000)
    assert chain.torque_offs() == (expected,)
    # Torque on is accepted but has no effect while the error is latched: nothing changes.
    assert ph.write1ByteTxRx(port, 5, TORQUE_ENABLE, 1) == (COMM_SUCCESS, 0x80)
    assert not chain.servo(5).torque_enabled
    assert len(chain.servo(5).torque_events) == 2


def test_hardware_error_outside_the_shutdown_mask_keeps_torque(
    port: PortHandler, ph: PacketHandler, chain: SimChain
) -> None:
    torque(port, ph, 1, True)
    chain.inject(1, "voltage")  # bit 0 is not in the factory Shutdown mask (52)
    assert chain.servo(1).torque_enabled and chain.torque_offs() == ()


def test_reboot_power_cycle_and_factory_reset_drop_torque(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    for i in (1, 2, 4):
        torque(port, ph, i, True)
    goal(port, ph, 1, 700)
    chain.clear_torque_events()
    clock.advance(1.0)
    assert ph.reboot(port, 1) == (COMM_SUCCESS, 0)
    clock.advance(1.0)
    chain.power_cycle()  # 3, 5, 6, 7 were limp already
    clock.advance(1.0)
    torque(port, ph, 4, True)
    goal(port, ph, 4, 3000)
    clock.advance(0.25)
    assert ph.factoryReset(port, 4, 0x02) == (COMM_SUCCESS, 0)
    offs = chain.torque_offs()
    assert [(e.servo_id, e.t_s, e.cause) for e in offs] == [
        (1, 1.0, "reboot"),
        (2, 2.0, "reboot"),
        (4, 2.0, "reboot"),
        (4, 3.25, "reboot"),
    ]
    assert (offs[0].present_ticks, offs[0].goal_ticks) == (700, 700)
    # Caught mid-move by the reset: a quarter second at the velocity limit.
    assert abs(offs[3].present_ticks - 0.25 * VELOCITY_LIMIT_TICKS_S) <= 3
    assert not any(s.torque_enabled for s in chain.servos)
    chain.power_cycle()
    assert len(chain.torque_events()) == len(offs) + 1  # + the torque on before the reset


def test_direct_factory_reset_logs_the_position_at_that_moment(clock: ManualClock) -> None:
    servo = SimServo(9, clock=clock)
    servo.write("Torque_Enable", 1)
    servo.write("Goal_Position", 3000)
    clock.advance(0.25)  # no traffic: only the reset itself brings the servo up to date
    servo.factory_reset()
    off = servo.torque_events[-1]
    assert (off.t_s, off.servo_id, off.enabled, off.cause) == (0.25, 9, False, "reboot")
    assert abs(off.present_ticks - 0.25 * VELOCITY_LIMIT_TICKS_S) <= 3
    assert servo.id == 1  # factory ID: the event names the servo as it was


def test_redundant_torque_off_is_flagged_not_a_drop(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    chain.servo(6).write("Present_Position", 900)
    clock.advance(0.5)
    torque(port, ph, 6, False)
    sync_torque(port, ph, {6: 0, 7: 1})
    assert chain.torque_offs() == ()
    assert chain.torque_events() == (
        TorqueEvent(0.5, 6, False, "write", present_ticks=900, goal_ticks=0, redundant=True),
        TorqueEvent(0.5, 6, False, "write", present_ticks=900, goal_ticks=0, redundant=True),
        TorqueEvent(0.5, 7, True, "write", 0, 0),
    )
    chain.clear_torque_events()
    torque(port, ph, 7, True)  # already on: not an event
    chain.servo(6).write("Torque_Enable", 0)  # backdoor, already off: not an event
    assert chain.torque_events() == ()


def test_refused_and_unheard_writes_are_not_logged(
    port: PortHandler, ph: PacketHandler, chain: SimChain
) -> None:
    torque(port, ph, 1, True)
    torque(port, ph, 3, True)
    chain.clear_torque_events()
    assert ph.write1ByteTxRx(port, 1, TORQUE_ENABLE, 2) == (COMM_SUCCESS, DATA_RANGE_ERROR)
    # Shutdown (EEPROM) + Torque_Enable = 0 in one write: EEPROM is locked, nothing is stored.
    assert ph.write2ByteTxRx(port, 1, SHUTDOWN, 52) == (COMM_SUCCESS, ACCESS_ERROR)
    chain.inject(3, "silent")
    sync_torque(port, ph, {3: 0})
    assert chain.torque_events() == ()
    assert chain.servo(1).torque_enabled and chain.servo(3).torque_enabled


def test_backdoor_and_goal_update_causes(
    port: PortHandler, ph: PacketHandler, chain: SimChain
) -> None:
    chain.servo(2).write("Torque_Enable", 1)
    chain.servo(4).write("Drive_Mode", 0x08)  # torque on by goal update
    goal(port, ph, 4, 50)
    assert [(e.servo_id, e.enabled, e.cause) for e in chain.torque_events()] == [
        (2, True, "backdoor"),
        (4, True, "goal_update"),
    ]
    assert chain.servo(4).torque_events[0].goal_ticks == 50
    assert set(TORQUE_CAUSES) == {"write", "shutdown", "reboot", "goal_update", "backdoor"}


# ----------------------------------------------------------------- gravity
def test_default_fall_speed_is_three_rad_per_second(clock: ManualClock) -> None:
    servo = SimServo(1, clock=clock)
    assert servo.hang_ticks is None
    assert servo.fall_speed_ticks_s == pytest.approx(3.0 * 4096 / (2 * math.pi))
    with pytest.raises(ValueError, match="positive"):
        servo.fall_speed_ticks_s = 0.0


def test_limp_shaft_falls_to_hang_at_the_set_speed(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    servo = chain.servo(1)
    servo.hang_ticks, servo.fall_speed_ticks_s = 1000, 1000.0
    assert present(port, ph, 1) == 0 and clock() == 0.0
    torque(port, ph, 1, True)
    goal(port, ph, 1, 3000)
    clock.advance(2.0)
    assert present(port, ph, 1) == 3000
    clock.advance(1.0)
    assert present(port, ph, 1) == 3000  # torque on: it holds
    torque(port, ph, 1, False)
    assert chain.torque_offs()[0].present_ticks == 3000
    clock.advance(0.5)
    assert present(port, ph, 1) == 2500
    velocity, _, _ = ph.read4ByteTxRx(port, 1, PRESENT_VELOCITY)
    # -1000 ticks/s in 0.229 rev/min units, as two's complement.
    assert velocity == (-round(1000 * 60 / (0.229 * 4096))) & 0xFFFFFFFF
    assert servo.read("Moving") == 1
    clock.advance(1.25)
    assert present(port, ph, 1) == 1250
    clock.advance(10.0)
    assert present(port, ph, 1) == 1000
    assert servo.read("Present_Velocity") == 0 and servo.read("Moving") == 0


def test_shutdown_drops_the_arm_up_or_down(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    servo = chain.servo(2)
    servo.hang_ticks = 3000  # hangs above where it stands
    torque(port, ph, 2, True)
    goal(port, ph, 2, 500)
    clock.advance(1.0)
    chain.inject(2, "overload")
    clock.advance(0.5)
    expected = 500 + 0.5 * 3.0 * 4096 / (2 * math.pi)
    assert abs(present(port, ph, 2) - expected) <= 1
    clock.advance(5.0)
    assert present(port, ph, 2) == 3000


def test_hang_is_a_present_position_reading(clock: ManualClock) -> None:
    # Reverse direction and a homing offset: hang_ticks is what Present_Position reads.
    chain = make_chain(
        [1],
        clock=clock,
        initial={1: {"Drive_Mode": 1, "Homing_Offset": 100, "Present_Position": 1500}},
    )
    servo = chain.servo(1)
    servo.hang_ticks, servo.fall_speed_ticks_s = 500, 400.0
    clock.advance(1.0)
    assert servo.read("Present_Position") == 1100
    clock.advance(5.0)
    assert servo.read("Present_Position") == 500


def test_without_hang_a_limp_shaft_stays_put(
    port: PortHandler, ph: PacketHandler, chain: SimChain, clock: ManualClock
) -> None:
    chain.servo(7).write("Present_Position", 2500)
    clock.advance(10.0)
    assert present(port, ph, 7) == 2500


def test_changing_hang_does_not_rewrite_the_past(clock: ManualClock) -> None:
    servo = SimServo(1, clock=clock, hang_ticks=None, fall_speed_ticks_s=100.0)
    servo.write("Present_Position", 2000)
    clock.advance(1.0)
    servo.hang_ticks = 0  # the second that passed had no gravity
    assert servo.present_position_ticks == 2000
    clock.advance(1.0)
    assert servo.present_position_ticks == 1900


# ----------------------------------------------------------------- rig chain
REST_TICKS = {  # config/rig.toml: zero_ticks, and the elbow at 0.2618 rad = 170.67 ticks
    1: 1536,
    2: 2560,
    3: 2048,
    4: 1195,
    5: 2048,
    6: 2048,
    7: 2048,
}


def test_chain_from_rig_gravity_hangs_at_the_rest_posture(clock: ManualClock) -> None:
    rig = load_rig(DEFAULT_RIG)
    assert {s.id: s.hang_ticks for s in chain_from_rig(rig, clock=clock).servos} == dict.fromkeys(
        REST_TICKS
    )
    chain = chain_from_rig(
        rig,
        clock=clock,
        joint_angles_rad={"elbow_flexion": 1.0, "shoulder_flexion": 0.5},
        gravity=True,
    )
    assert {s.id: s.hang_ticks for s in chain.servos} == REST_TICKS
    # Powered up bent (1024 + 651.9 ticks), limp: the elbow falls to rest.
    assert chain.servo(4).read("Present_Position") == 1676
    clock.advance(0.1)
    assert chain.servo(4).read("Present_Position") == round(1676 - 0.1 * 3.0 * 4096 / (2 * math.pi))
    clock.advance(1.0)
    assert {s.id: s.read("Present_Position") for s in chain.servos} == REST_TICKS


def test_chain_from_rig_gravity_joints_without_rest_hang_at_zero(clock: ManualClock) -> None:
    rig = load_rig(DEFAULT_RIG)
    rig = replace(rig, torque=replace(rig.torque, rest_rad=(("elbow_flexion", 0.2618),)))
    chain = chain_from_rig(rig, clock=clock, gravity=True)
    assert {s.id: s.hang_ticks for s in chain.servos} == REST_TICKS
    rig = replace(rig, torque=replace(rig.torque, rest_rad=()))
    chain = chain_from_rig(rig, clock=clock, gravity=True)
    assert chain.servo(4).hang_ticks == 1024
