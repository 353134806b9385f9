"""Telemetry: current, temperature and voltage read slowly, warnings tripped from the simulator.

In-process (virtual time) except one end-to-end check through the real SDK over a pty.
Expected values are worked out by hand from the simulator's documented constants
(`armik_hardware.sim.thermal.ElectricalParams`) and the eManual's register units.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from pathlib import Path

import pytest
from armik_hardware.bus import DynamixelBus
from armik_hardware.control_table import model_table
from armik_hardware.health import ServoHealth
from armik_hardware.rig import JOINT_NAMES, BusSpec, Rig, ServoSpec
from armik_hardware.rig_toml import load_rig
from armik_hardware.servo_io import ServoIO
from armik_hardware.sim import ManualClock, PtyServer, make_chain, sim_port_handler
from armik_hardware.sim.rig_chain import chain_from_rig
from armik_hardware.telemetry import TelemetryPoller

START = 2048
AX_RIG = Path(__file__).resolve().parents[2] / "config" / "rig-ax12.toml"


def make_rig(model="xm430-w350", n=7, **bus):
    servos = tuple(
        ServoSpec(j, i + 1, model, -1.0, 1.0, 2.0) for i, j in enumerate(JOINT_NAMES[:n])
    )
    return Rig(servos=servos, bus=BusSpec(watchdog_timeout_s=0.0, **bus))


def make_sim(model="xm430-w350", n=7):
    clock = ManualClock()
    init = {i: {"Present_Position": START} for i in range(1, n + 1)}
    chain = make_chain(range(1, n + 1), model, clock=clock, initial=init)
    return chain, clock, sim_port_handler(chain)


def run(bus, clock, seconds, step_s=0.01):
    state = None
    for _ in range(round(seconds / step_s)):
        bus.write_goals({}, dt_s=0.01)
        clock.advance(step_s)
        state = bus.read_present()
    return state


def warnings_logged(caplog):
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]


def test_current_from_gravity_temperature_and_voltage_are_read_at_4_hz():
    chain, clock, port = make_sim()
    # Joint 4 held a quarter turn (1024 ticks) above where it would hang: the simulator's
    # gravity term is 0.6 A * sin(90°) + 0.05 A idle = 0.65 A = 241.6 units of 2.69 mA -> 242.
    with DynamixelBus(make_rig(), port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        chain.servo(4).hang_ticks = START - 1024  # once held: limp, it would fall there
        reads_before, t0 = bus._telemetry.reads, clock()
        state = run(bus, clock, 2.0, step_s=0.02)
        reads, elapsed = bus._telemetry.reads - reads_before, clock() - t0
    # Two groups (current; voltage + temperature), each every 0.25 s (4 Hz), not every cycle.
    per_group_hz = reads / 2 / elapsed
    assert 3.5 <= per_group_hz <= 4.0 + 1.0 / elapsed and reads <= 100 / 5
    elbow = state.telemetry.joints["elbow_flexion"]
    assert elbow.current_a == pytest.approx(242 * 0.00269)
    assert elbow.voltage_v == pytest.approx(12.0)  # the XM430's nominal supply
    # 0.65² A² * 5 Ω * 6 K/W = 12.7 K in the steady state, 0.13 K of it after 2.4 s: still 30 °C.
    assert elbow.temperature_c == 30.0
    assert state.telemetry.joints["wrist_flexion"].current_a == pytest.approx(0.05, abs=0.003)
    assert state.telemetry.status_text() == "30°C 12.0 V 0.65 A"
    assert bus.telemetry.ranges["elbow_flexion"].min_v == 9.5  # the XM430's Min_Voltage_Limit 95
    assert bus.telemetry.ranges["elbow_flexion"].max_v == 16.0


def test_a_sustained_load_heats_a_servo_past_70_c_and_warns_once_per_episode(caplog):
    caplog.set_level(logging.INFO, logger="armik_hardware.telemetry")
    chain, clock, port = make_sim()
    with DynamixelBus(make_rig(), port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        # 1.2 A + 0.05 A: steady state 30 + 1.25² * 30 = 76.9 °C; 70 °C after 240 s * ln(46.9/6.9).
        chain.servo(3).electrical.extra_load_a = 1.2
        state = run(bus, clock, 600.0, step_s=10.0)
        # T(t) = 76.9 - 46.9 * exp(-t / 240 s): 73.0 °C at 600 s, 73.3 at 620 s (bus time added)
        (warning,) = state.telemetry.warnings
        assert warning in ("shoulder_rotation 73 °C", "shoulder_rotation 74 °C")
        assert f"WARN {warning}" in state.telemetry.status_text()
        assert chain.servo(3).read("Torque_Enable") == 1  # below its 80 °C Temperature_Limit
        hot = [m for m in warnings_logged(caplog) if "shoulder_rotation" in m]
        assert len(hot) == 1 and "servo: 70 °C, at or above 70 °C" in hot[0]  # at its onset
        chain.servo(3).electrical.extra_load_a = 0.0  # cools back towards 30 °C
        state = run(bus, clock, 600.0, step_s=10.0)
        assert state.telemetry.warnings == ()
        chain.servo(3).electrical.extra_load_a = 1.2  # a second episode
        run(bus, clock, 600.0, step_s=10.0)
    assert len([m for m in warnings_logged(caplog) if "shoulder_rotation" in m]) == 2
    rows = dict(bus.telemetry.summary_rows())
    assert rows["telemetry warnings"] == "2 (shoulder_rotation temperature ×2)"
    assert "shoulder_rotation 7" in rows["max temperature (°C)"]
    assert "shoulder_rotation 1.25" in rows["peak current (A)"]


def test_a_servo_past_its_temperature_limit_latches_overheating_after_the_warning():
    from armik_hardware.errors import ServoHardwareError

    chain, clock, port = make_sim()
    with DynamixelBus(make_rig(), port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        chain.servo(2).electrical.extra_load_a = 2.0  # steady 30 + 2.05² * 30 = 156 °C
        with pytest.raises(ServoHardwareError, match="ID 2 .*overheating"):
            run(bus, clock, 600.0, step_s=10.0)
        assert bus.telemetry.warning_counts() == {"temperature": 1}
    assert chain.servo(2).read("Torque_Enable") == 0  # the servo's own shutdown, at 80 °C


def test_a_supply_outside_the_servos_range_warns_and_clears():
    chain, clock, port = make_sim()
    with DynamixelBus(make_rig(), port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        for servo in chain.servos:
            servo.electrical.supply_v = 9.0  # below the XM430's 9.5 V
        state = run(bus, clock, 0.5, step_s=0.05)
        assert (
            len(state.telemetry.warnings) == 7 and "elbow_flexion 9.0 V" in state.telemetry.warnings
        )
        for servo in chain.servos:
            servo.electrical.supply_v = 9.6  # back inside, but not by the 0.2 V margin: still on
        assert len(run(bus, clock, 0.5, step_s=0.05).telemetry.warnings) == 7
        for servo in chain.servos:
            servo.electrical.supply_v = 16.5  # the same episode, now too high
        assert "wrist_abduction 16.5 V" in run(bus, clock, 0.5, step_s=0.05).telemetry.warnings
        for servo in chain.servos:
            servo.electrical.supply_v = 12.0
        assert run(bus, clock, 0.5, step_s=0.05).telemetry.warnings == ()
    assert bus.telemetry.warning_counts() == {"voltage": 7}
    assert dict(bus.telemetry.summary_rows())["input voltage (V)"] == "min 9.0  max 16.5"


def test_a_model_without_current_sensing_reports_load_and_says_n_a():
    chain, clock, port = make_sim("xl430-w250", n=2)
    with DynamixelBus(make_rig("xl430-w250", n=2), port_handler=port) as bus:
        bus.torque_on()
        chain.servo(1).hang_ticks = START + 1024  # 0.65 A the other way: -1000 * 0.65 / 1.5
        state = run(bus, clock, 0.5)
    t = state.telemetry.joints["shoulder_flexion"]
    assert t.current_a is None and t.load_pct == pytest.approx(-43.3)
    assert state.telemetry.status_text().endswith("A n/a load 43%")
    assert t.voltage_v == pytest.approx(11.0)  # register default of the XL430's table (110)
    assert dict(bus.telemetry.summary_rows())["peak load (%, no current sensing)"].startswith(
        "shoulder_flexion 43"
    )


def test_an_mx64_on_2_0_firmware_reports_current_in_its_own_unit():
    chain, clock, port = make_sim("mx-64", n=2)
    with DynamixelBus(make_rig("mx-64", n=2), port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        chain.servo(1).hang_ticks = START - 1024  # 0.6 A * sin(90°) + 0.05 A idle = 0.65 A
        state = run(bus, clock, 1.0)
        # 0.65 A in units of about 3.36 mA (MX-64(2.0) eManual, Goal Current(102)): 193.5 -> 193
        assert chain.servo(1).read("Present_Current") == 193
    t = state.telemetry.joints["shoulder_flexion"]
    assert t.current_a == pytest.approx(193 * 0.00336) and t.load_pct is None
    assert state.telemetry.status_text() == "30°C 12.0 V 0.65 A"


def test_protocol1_ax_servos_report_load_voltage_temperature_and_no_current():
    # The poller alone, through ServoIO (AX firmware has no Bulk Read: servo by servo).
    clock = ManualClock()
    chain = make_chain([1, 2], "ax-12a", clock=clock, protocol=1.0)
    rig = Rig(
        servos=tuple(
            ServoSpec(j, i + 1, "ax-12a", -0.5, 0.5, 2.0, zero_ticks=512)
            for i, j in enumerate(JOINT_NAMES[:2])
        ),
        bus=BusSpec(protocol=1.0, watchdog_timeout_s=0.0),
    )
    health = {i: ServoHealth(i, f"j{i}", 0.0) for i in (1, 2)}
    io = ServoIO(sim_port_handler(chain), health, 1, 0.02, protocol=1.0, bulk_read=False)
    tables = {s.id: model_table(s.model) for s in rig.servos}
    poller = TelemetryPoller(rig, io, tables, now=clock)
    poller.read_voltage_ranges(rig.servos)
    chain.servo(2).electrical.supply_v = 5.0  # below the AX-12A's Min_Voltage_Limit 60 (6.0 V)
    for _ in range(4):
        clock.advance(0.2)
        snap = poller.poll(rig.servos)
    assert poller.monitor.ranges["shoulder_abduction"].min_v == pytest.approx(6.0)
    t = snap.joints["shoulder_abduction"]
    assert t.current_a is None and t.voltage_v == pytest.approx(5.0) and t.temperature_c == 30.0
    assert snap.warnings == ("shoulder_abduction 5.0 V",)
    assert snap.joints["shoulder_flexion"].load_pct == pytest.approx(0.0)  # torque off


def telemetry_blocks(bus):
    return sorted(
        (g.block.address, g.block.size, tuple(q for q, _ in g.fields))
        for g in bus._telemetry._groups
    )


def test_an_x_series_rig_reads_current_then_voltage_and_temperature_as_before():
    """X series: Present_Current 126 (2 B), Present_Input_Voltage..Temperature 144 (3 B)."""
    chain, clock, port = make_sim(n=2)
    with DynamixelBus(make_rig(n=2), port_handler=port) as bus:
        assert telemetry_blocks(bus) == [
            (126, 2, ("current",)),
            (144, 3, ("voltage", "temperature")),
        ]
        assert [chain.servo(i).read("Operating_Mode") for i in (1, 2)] == [3, 3]


def test_an_xl320_reports_its_sign_magnitude_load_voltage_and_temperature():
    """XL-320 (Protocol 2.0, its own table): Present_Load 41 (2 B), Voltage 45, Temperature 46."""
    clock = ManualClock()
    init = {i: {"Present_Position": 512} for i in (1, 2)}
    chain = make_chain([1, 2], "xl320", clock=clock, initial=init)
    servos = tuple(
        ServoSpec(j, i + 1, "xl320", -0.5, 0.5, 2.0, zero_ticks=512)
        for i, j in enumerate(JOINT_NAMES[:2])
    )
    rig = Rig(servos=servos, bus=BusSpec(watchdog_timeout_s=0.0))
    with DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance) as bus:
        assert telemetry_blocks(bus) == [(41, 2, ("load",)), (45, 2, ("voltage", "temperature"))]
        bus.torque_on()
        # Held 1024 / 300° * 90° = 307 ticks below where it hangs: 0.6 A + 0.05 A idle pushing
        # clockwise (ticks down): 1000 * 0.65 / 1.5 = 433 units of 0.1 %, bit 10 set -> -43.3 %.
        chain.servo(1).hang_ticks = 512 + 307
        chain.servo(2).electrical.supply_v = 7.2
        state = run(bus, clock, 0.6)
    t = state.telemetry.joints["shoulder_flexion"]
    assert t.current_a is None and t.load_pct == pytest.approx(-43.3, abs=0.2)
    assert state.telemetry.joints["shoulder_abduction"].voltage_v == pytest.approx(7.2)
    assert t.temperature_c == 30.0
    assert state.telemetry.status_text() == "30°C 7.2 V A n/a load 43%"
    assert bus.telemetry.ranges["shoulder_flexion"].min_v == pytest.approx(6.0)  # its 60


def test_an_ax_rig_over_a_pty_reports_load_voltage_and_temperature_through_the_sdk():
    """The shipped AX-12A rig on Protocol 1.0, the real dynamixel-sdk over a pty."""
    base = load_rig(AX_RIG)
    base = dataclasses.replace(base, torque=dataclasses.replace(base.torque, policy="hold"))
    chain = chain_from_rig(base, clock=time.monotonic, gravity=True)
    elbow = base.servo("elbow_flexion")
    elbow_servo = chain.servo(elbow.id)
    chain.servo(base.servo("wrist_flexion").id).electrical.supply_v = 6.2  # AX limits 6.0-14 V
    with PtyServer(chain) as server:
        rig = dataclasses.replace(
            base.on_port(server.device_path),
            bus=dataclasses.replace(base.bus, comm_fault_timeout_s=1.0, port=server.device_path),
        )  # a generous fault budget: a shared test machine may pause a process that long
        with DynamixelBus(rig) as bus:
            assert telemetry_blocks(bus) == [
                (40, 2, ("load",)),
                (42, 2, ("voltage", "temperature")),
            ]
            bus.torque_on()
            deadline = time.monotonic() + 2.5
            while time.monotonic() < deadline:
                bus.write_goals({"elbow_flexion": 1.2})
                state = bus.read_present()
                time.sleep(0.01)
            present = elbow_servo.read("Present_Position")
            hang = elbow_servo.hang_ticks
    # The simulator's gravity term (sim.thermal): 0.6 A * sin(away) + 0.05 A, 1000 = 1.5 A, in
    # the direction that holds the joint away from where it hangs.
    away_rad = (present - hang) * 2 * math.pi / 1228.8
    amps = 0.6 * math.sin(away_rad) + math.copysign(0.05, away_rad)
    expected_pct = round(1000 * abs(amps) / 1.5) / 10 * math.copysign(1, amps)
    t = state.telemetry.joints["elbow_flexion"]
    assert abs(away_rad) > 0.5 and t.current_a is None
    assert t.load_pct == pytest.approx(expected_pct, abs=1.0)
    assert t.temperature_c == 30.0 and t.voltage_v == pytest.approx(12.0)
    assert state.telemetry.joints["wrist_flexion"].voltage_v == pytest.approx(6.2)
    assert "A n/a load" in state.telemetry.status_text()
    rows = dict(bus.telemetry.summary_rows())
    assert "elbow_flexion" in rows["peak load (%, no current sensing)"]


def test_an_ax_below_its_minimum_voltage_is_refused_naming_the_supply():
    # A real AX sets its Input Voltage Error bit in every reply while the supply lies outside
    # Min/Max_Voltage_Limit (eManual); the simulator did not, so `armik check` said "ready" at
    # 5.5 V (a review). Now the simulated AX flags it, and the bus refuses naming the supply.
    from armik_hardware.errors import ServoMismatchError
    from armik_hardware.sim import sim_port_handler

    rig = load_rig(AX_RIG)
    chain = chain_from_rig(rig)
    wrist = chain.servo(rig.servo("wrist_flexion").id)
    assert wrist.hardware_error_bits == 0
    wrist.electrical.supply_v = 5.5
    assert wrist.hardware_error_bits == 0x01  # Protocol 1.0 bit 0: Input Voltage Error
    with (
        pytest.raises(ServoMismatchError, match="supply lies outside .* ID 6 \\(wrist_flexion\\)"),
        DynamixelBus(rig, port_handler=sim_port_handler(chain)),
    ):
        pass
    wrist.electrical.supply_v = 12.0
    assert wrist.hardware_error_bits == 0  # live, not latched


def test_end_to_end_over_a_pty_the_real_sdk_sees_a_low_supply():
    chain = make_chain(range(1, 4), initial={i: {"Present_Position": START} for i in (1, 2, 3)})
    for servo in chain.servos:
        servo.electrical.supply_v = 8.4
    with PtyServer(chain) as server:
        rig = make_rig(n=3, port=server.device_path)
        with DynamixelBus(rig) as bus:
            bus.torque_on()
            deadline = time.monotonic() + 0.6
            while time.monotonic() < deadline:
                bus.write_goals({})
                state = bus.read_present()
                time.sleep(0.01)
    assert state.telemetry.joints["shoulder_rotation"].voltage_v == pytest.approx(8.4)
    assert state.telemetry.warnings == tuple(f"{j} 8.4 V" for j in JOINT_NAMES[:3])
    assert bus.telemetry.warning_counts() == {"voltage": 3}


def test_armik_sim_sets_the_supply_and_the_air_temperature():
    from armik.bringup.bus_commands import sim_chain
    from armik.cli import build_parser
    from armik.errors import UsageError

    args = build_parser().parse_args(
        ["sim", "--ids", "1-2", "--voltage", "7.5", "--ambient-c", "45"]
    )
    servo = sim_chain(args).servo(2)
    assert servo.read("Present_Input_Voltage") == 75 and servo.read("Present_Temperature") == 45
    with pytest.raises(UsageError, match="--voltage nan: must be above 0"):
        sim_chain(build_parser().parse_args(["sim", "--voltage", "nan"]))
