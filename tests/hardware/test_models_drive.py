"""AX-12A and MX-28 on 1.0 firmware driven by `DynamixelBus`, in their own units (in-process sim).

Expected values are typed from the eManual, not taken from the code: AX-12A positions are 1024
ticks over 300 degrees and 0.111 rpm per Moving_Speed unit; MX-28 4096 ticks per turn.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from armik_hardware.bus import DynamixelBus
from armik_hardware.errors import BusError, ServoHardwareError, ServoMismatchError
from armik_hardware.register_map import register_map
from armik_hardware.rig import JOINT_NAMES, BusSpec, Rig, ServoSpec, TorquePolicy
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim import ManualClock, sim_port_handler
from armik_hardware.sim.rig_chain import chain_from_rig

AX_RIG = Path(__file__).resolve().parents[2] / "config" / "rig-ax12.toml"
AX_TICKS_PER_RAD = 1024 / math.radians(300.0)
AX_RPM_PER_UNIT = 0.111


def ax_angle(ticks: int, spec: ServoSpec) -> float:
    return (ticks - spec.zero_ticks) / (AX_TICKS_PER_RAD * spec.direction * spec.gear_ratio)


def run(bus: DynamixelBus, clock: ManualClock, cycles: int, goals: dict | None = None) -> None:
    """``cycles`` 10 ms cycles of the loop's own: goals written, the clock on, present read."""
    for _ in range(cycles):
        bus.write_goals(goals or {}, dt_s=0.01)
        clock.advance(0.01)
        bus.read_present()


@pytest.fixture
def ax_rig() -> Rig:
    return load_rig(AX_RIG)


def test_register_maps_are_data_with_each_models_units():
    ax, mx, x = register_map("ax-12a"), register_map("mx-28-p1"), register_map("xm430-w350")
    assert (ax.name("min_position"), ax.name("velocity_limit")) == (
        "CW_Angle_Limit",
        "Moving_Speed",
    )
    assert not ax.has("watchdog") and not ax.has("homing_offset") and not ax.has("mode")
    assert (ax.ticks_per_rev, ax.position_max, ax.bulk_read) == (pytest.approx(1228.8), 1023, False)
    assert (mx.ticks_per_rev, mx.position_max, mx.bulk_read) == (4096, 4095, True)
    assert x.name("min_position") == "Min_Position_Limit" and x.has("watchdog")
    # Present_Speed is sign-magnitude: bit 10 set = clockwise; 100 units of 0.111 rpm.
    rpm = 100 * AX_RPM_PER_UNIT * 2 * math.pi / 60
    assert ax.velocity_rad_s(100) == pytest.approx(rpm)
    assert ax.velocity_rad_s(0x400 | 100) == pytest.approx(-rpm)
    assert x.velocity_rad_s(0xFFFF_FFFF) == pytest.approx(-0.229 * 2 * math.pi / 60)


def test_an_ax_rig_is_configured_moves_and_reads_in_ax_units(ax_rig):
    rig = dataclasses.replace(
        ax_rig, bus=dataclasses.replace(ax_rig.bus, read_velocity=True),
        torque=dataclasses.replace(ax_rig.torque, policy="hold"),
    )  # fmt: skip
    clock = ManualClock()
    chain = chain_from_rig(rig, clock=clock)
    elbow = rig.servo("elbow_flexion")  # zero 270, 0 .. 2.4784 rad, 2.5 rad/s
    with DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance) as bus:
        servo = chain.servo(elbow.id)
        assert servo.read("CW_Angle_Limit") == 270
        assert servo.read("CCW_Angle_Limit") == math.floor(270 + 2.4784 * AX_TICKS_PER_RAD)
        assert servo.read("Moving_Speed") == math.ceil(2.5 * 60 / (2 * math.pi) / AX_RPM_PER_UNIT)
        assert servo.read("Return_Delay_Time") == 0
        bus.torque_on()
        assert all(chain.servo(s.id).read("Torque_Enable") == 1 for s in rig.servos)
        goals = {j: 0.3 for j in JOINT_NAMES}
        moving = None
        for k in range(150):
            bus.write_goals(goals, dt_s=0.01)
            clock.advance(0.01)
            state = bus.read_present()
            if k == 10:
                moving = state.velocities_rad_s["shoulder_abduction"]
        for spec in rig.servos:
            ticks = chain.servo(spec.id).read("Present_Position")
            assert ax_angle(ticks, spec) == pytest.approx(0.3, abs=1.0 / AX_TICKS_PER_RAD)
            assert state.positions_rad[spec.joint] == pytest.approx(0.3, abs=1 / AX_TICKS_PER_RAD)
        # shoulder_abduction has direction -1: its servo turns clockwise (sign bit) as it rises.
        assert moving is not None and moving > 0.1
        assert state.stale == ()


def test_an_ax_servo_found_holding_is_never_dropped(ax_rig):
    clock = ManualClock()
    chain = chain_from_rig(ax_rig, clock=clock, joint_angles_rad={"elbow_flexion": 0.8})
    elbow = chain.servo(ax_rig.servo("elbow_flexion").id)
    elbow.write("Torque_Enable", 1)  # a previous run ended with "hold": its EEPROM is factory
    elbow.clear_torque_events()
    with pytest.raises(ServoMismatchError, match="hold the arm with torque on"):
        DynamixelBus(ax_rig, port_handler=sim_port_handler(chain), sleep=clock.advance).connect()
    assert elbow.read("Torque_Enable") == 1 and elbow.torque_events == ()
    assert elbow.read("CW_Angle_Limit") == 0  # EEPROM untouched (AX would even allow it)


def test_an_ax_rig_restarted_after_hold_keeps_holding_without_a_torque_change(ax_rig):
    """A holding AX servo whose EEPROM matches is taken over in place (it has no watchdog)."""
    rig = dataclasses.replace(ax_rig, torque=dataclasses.replace(ax_rig.torque, policy="hold"))
    clock = ManualClock()
    chain = chain_from_rig(rig, clock=clock, gravity=True)
    port = sim_port_handler(chain)
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        run(bus, clock, 100, {"elbow_flexion": 1.0})
    elbow = chain.servo(rig.servo("elbow_flexion").id)
    raised = elbow.read("Present_Position")
    assert ax_angle(raised, rig.servo("elbow_flexion")) == pytest.approx(1.0, abs=0.01)
    clock.advance(1.0)
    t_restart = clock()
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        run(bus, clock, 20)
    assert chain.torque_events(since_s=t_restart) == ()  # never dropped, never re-enabled
    assert all(s.torque_enabled for s in chain.servos)
    assert abs(elbow.read("Present_Position") - raised) <= 1


def test_an_ax_servo_silent_at_a_hold_exit_is_named_not_said_holding(ax_rig):
    # A review: AX servos have no bus watchdog, so the exit path's "watchdog off" pass, which
    # also learns who still answers, asked none of them: an elbow gone silent just before the
    # end (maybe unpowered, so maybe limp) ended "servos keep holding", exit 0. X servos said it.
    rig = dataclasses.replace(ax_rig, torque=dataclasses.replace(ax_rig.torque, policy="hold"))
    clock = ManualClock()
    chain = chain_from_rig(rig, clock=clock, gravity=True)
    bus = DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance)
    with pytest.raises(BusError, match=r"elbow_flexion did not answer at exit"), bus:
        bus.torque_on()
        run(bus, clock, 50)
        chain.inject(rig.servo("elbow_flexion").id, "silent")
    assert all(s.torque_enabled for s in chain.servos)  # and nothing was let go


def test_an_ax_overload_names_the_servo_and_the_others_go_to_rest(ax_rig):
    clock = ManualClock()
    chain = chain_from_rig(ax_rig, clock=clock, gravity=True)
    bus = DynamixelBus(ax_rig, port_handler=sim_port_handler(chain), sleep=clock.advance)
    with pytest.raises(ServoHardwareError, match=r"ID 4 .*overload"), bus:
        bus.torque_on()
        for k in range(100):
            bus.write_goals({"shoulder_flexion": 0.5, "elbow_flexion": 1.0}, dt_s=0.01)
            clock.advance(0.01)
            if k == 60:
                chain.inject(4, "overload")  # Shutdown (bit 5 by default) takes its torque
            bus.read_present()
    assert chain.servo(4).torque_events[-1].cause == "shutdown"
    rest = ax_rig.torque.rest
    for spec in ax_rig.servos:
        if spec.id == 4:
            continue
        off = chain.servo(spec.id).torque_events[-1]
        assert (off.enabled, off.cause) == (False, "write")
        # rest_then_off: torque went off only once the joint stood at rest (within 1 degree)
        assert ax_angle(off.present_ticks, spec) == pytest.approx(
            rest.get(spec.joint, 0.0), abs=math.radians(1.0)
        )


def test_an_mx_rig_on_1_0_firmware_reads_with_bulk_read():
    servos = tuple(
        ServoSpec(j, i + 1, "mx-28-p1", -1.0, 1.0, 2.0) for i, j in enumerate(JOINT_NAMES[:3])
    )
    rig = Rig(servos, BusSpec(protocol=1.0, watchdog_timeout_s=0.0), TorquePolicy("off"))
    clock = ManualClock()
    chain = chain_from_rig(rig, clock=clock)
    with DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance) as bus:
        assert bus.io.bulk_read
        bus.torque_on()
        for _ in range(100):
            bus.write_goals({j: -0.3 for j in JOINT_NAMES[:3]}, dt_s=0.01)
            clock.advance(0.01)
            bus.read_present()
        ticks = chain.servo(2).read("Present_Position")
        assert ticks == pytest.approx(2048 - 0.3 * 4096 / (2 * math.pi), abs=1)
        assert chain.servo(2).read("CW_Angle_Limit") == math.ceil(2048 - 4096 / (2 * math.pi))


def test_ax_firmware_ignores_bulk_read_so_the_bus_reads_servo_by_servo(ax_rig):
    from armik_hardware.servo_io import ServoIO

    chain = chain_from_rig(ax_rig, clock=ManualClock())
    port = sim_port_handler(chain)
    present = register_map("ax-12a").table["Present_Position"]
    ids = [s.id for s in ax_rig.servos]
    bulk = ServoIO(port, {}, 0, 0.005, protocol=1.0, bulk_read=True)
    assert bulk.sync_read(ids, present.address, present.size).data == {}
    each = ServoIO(port, {}, 0, 0.005, protocol=1.0, bulk_read=False)
    got = each.sync_read(ids, present.address, present.size).data
    assert {i: int.from_bytes(d, "little") for i, d in got.items()} == {
        s.id: chain.servo(s.id).read("Present_Position") for s in ax_rig.servos
    }


def test_over_a_pty_an_ax_session_lowers_the_arm_before_torque_off():
    import time

    from armik_hardware.sim import PtyServer

    base = load_rig(AX_RIG)
    base = dataclasses.replace(base, torque=dataclasses.replace(base.torque, rest_speed_rad_s=2.0))
    chain = chain_from_rig(base, clock=time.monotonic, gravity=True)
    with PtyServer(chain, wire_timing=True) as server:
        rig = dataclasses.replace(
            base.on_port(server.device_path),
            bus=dataclasses.replace(base.bus, comm_fault_timeout_s=1.0, port=server.device_path),
        )  # a generous fault budget: a shared test machine may pause a process that long
        t0 = chain.clock()
        with DynamixelBus(rig) as bus:
            bus.torque_on()
            for _ in range(25):
                bus.write_goals({"shoulder_flexion": 0.4, "elbow_flexion": 0.8})
                bus.read_present()
                time.sleep(0.01)
            raised = chain.servo(rig.servo("elbow_flexion").id).read("Present_Position")
    assert ax_angle(raised, rig.servo("elbow_flexion")) > 0.4  # it rose from 0.26 rad
    rest = rig.torque.rest
    for spec in rig.servos:
        events = [e for e in chain.servo(spec.id).torque_events if e.t_s >= t0]
        assert [e.enabled for e in events] == [True, False]
        at = ax_angle(events[-1].present_ticks, spec)
        assert at == pytest.approx(rest.get(spec.joint, 0.0), abs=math.radians(1.5))


def test_mx_multi_turn_on_1_0_firmware_through_the_sdk():
    from armik_hardware.protocol1 import ErrorBit
    from armik_hardware.sim import make_chain
    from dynamixel_sdk import COMM_SUCCESS, PacketHandler

    clock = ManualClock()
    chain = make_chain([1], "mx-28-p1", clock=clock, protocol=1.0)
    port, ph = sim_port_handler(chain), PacketHandler(1.0)
    assert ph.write2ByteTxRx(port, 1, 30, (-5000) & 0xFFFF)[1] & ErrorBit.ANGLE_LIMIT  # joint mode
    # eManual MX-28: both angle limits 4095 = multi-turn, goals -28 672 .. 28 672 (7 turns)
    assert ph.write2ByteTxRx(port, 1, 6, 4095) == (COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 1, 8, 4095) == (COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 24, 1) == (COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 1, 30, (-5000) & 0xFFFF) == (COMM_SUCCESS, 0)
    clock.advance(10.0)
    raw, _, _ = ph.read2ByteTxRx(port, 1, 36)
    assert raw - 0x10000 == -5000  # more than a turn below zero, two's complement
    assert ph.write2ByteTxRx(port, 1, 30, 30000)[1] & ErrorBit.RANGE  # beyond 7 turns
    # Present = real / Resolution_Divider + Multi_Turn_Offset (the same shaft, read anew)
    assert ph.write1ByteTxRx(port, 1, 24, 0) == (COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 22, 2) == (COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 1, 20, 1024) == (COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 1, 36)[0] == -5000 // 2 + 1024 + 0x10000


def test_an_ax_gripper_is_placed_in_ax_ticks():
    from armik_hardware.errors import RigError
    from armik_hardware.gripper_toml import gripper_from_table

    table = {"id": 8, "model": "ax-12a", "open_deg": 150.0, "closed_deg": 200.0,
             "max_speed_deg_s": 90.0}  # fmt: skip
    spec = gripper_from_table(table, "<t>")
    assert spec.zero_ticks == round(150 * 1024 / 300)  # eManual: 0..1023 over 0..300 degrees
    with pytest.raises(RigError, match=r"gripper.closed_deg: 310.0° outside \[0°, 299.71°\]"):
        gripper_from_table({**table, "closed_deg": 310.0}, "<t>")


def test_an_ax_rig_that_matches_writes_no_eeprom_on_connect(ax_rig):
    # Status_Return_Level is EEPROM on AX / MX 1.0: a review found it written blind at every
    # connect (7 EEPROM writes and backups a session). Now only a servo that needs it gets one.
    import json
    import os

    rig = dataclasses.replace(ax_rig, torque=dataclasses.replace(ax_rig.torque, policy="off"))
    clock = ManualClock()
    chain = chain_from_rig(rig, clock=clock)
    port = sim_port_handler(chain)
    log = Path(os.environ["XDG_STATE_HOME"]) / "armik" / "eeprom" / "eeprom-writes.jsonl"

    def level_writes() -> list[int]:
        lines = log.read_text().splitlines() if log.exists() else []
        return [
            json.loads(line)["id"]
            for line in lines
            if json.loads(line)["register"] == "Status_Return_Level"
        ]

    for _ in range(2):
        with DynamixelBus(rig, port_handler=port, sleep=clock.advance):
            pass
    before = level_writes()
    assert before == []
    chain.servo(3).write("Status_Return_Level", 1)  # set so by another tool: no write replies
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance):
        pass
    assert chain.servo(3).read("Status_Return_Level") == 2
    assert level_writes() == [3]


def test_a_mirrored_joint_outside_its_limits_is_named_with_its_limits_in_order(ax_rig):
    # A review: "ID 2 (shoulder_abduction) at 150.0° is outside its limits [89.9°, -64.7°]":
    # a direction -1 joint's tick limits map to angles the other way round.
    import re

    clock = ManualClock()
    chain = chain_from_rig(ax_rig, clock=clock)
    chain.servo(2).write("Present_Position", 0)  # 512 ticks off its zero: +150° mirrored
    port = sim_port_handler(chain)
    with (
        DynamixelBus(ax_rig, port_handler=port, sleep=clock.advance) as bus,
        pytest.raises(ServoMismatchError, match="ID 2 ") as err,
    ):
        bus.torque_on()
    found = re.search(r"limits \[(-?[\d.]+)°, (-?[\d.]+)°\]", str(err.value))
    assert found is not None, str(err.value)
    low, high = (float(x) for x in found.groups())
    assert low == pytest.approx(-64.7, abs=0.2) and high == pytest.approx(89.9, abs=0.2)
