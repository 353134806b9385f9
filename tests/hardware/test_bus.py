"""DynamixelBus against the simulator, through the real dynamixel-sdk (hardware/bus.py)."""

from __future__ import annotations

import logging
import math
import os
import signal
import time

import pytest
from armik_hardware.bus import DynamixelBus
from armik_hardware.errors import PortOpenError, ServoMismatchError
from armik_hardware.mapping import Clamp
from armik_hardware.port import check_latency_timer
from armik_hardware.rig import JOINT_NAMES, BusSpec, Rig, ServoSpec, TorquePolicy
from armik_hardware.scan import broadcast_scan, format_scan, scan_port
from armik_hardware.sim import ManualClock, PtyServer, make_chain, sim_port_handler
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

# Seven identical test joints: -1..+1 rad around 2048, 2 rad/s, so by hand:
#   limits: 2048 -/+ 1 rad * 4096/2pi = 2048 -/+ 651.9 -> [1397, 2699] (rounded inwards)
#   Velocity_Limit: 2 rad/s / (0.229 rpm = 0.0239808 rad/s) = 83.4 -> 84
#   Profile_Acceleration: 20 rad/s^2 / (214.577 rev/min^2 = 0.3745095 rad/s^2) = 53.4 -> 54
#   rate limit at dt 0.01 s: 2 rad/s * 0.01 s = 0.02 rad = 13.04 ticks
LO, HI = 1397, 2699
START = {i: 2000 + 10 * i for i in range(1, 8)}


def make_rig(policy="off", rest=(), **bus):
    servos = tuple(
        ServoSpec(j, i + 1, "xm430-w350", -1.0, 1.0, 2.0) for i, j in enumerate(JOINT_NAMES)
    )
    return Rig(
        servos=servos,
        bus=BusSpec(**bus),
        torque=TorquePolicy(policy, rest_rad=tuple(rest), rest_timeout_s=3.0),
    )


def full_rest(**angles_rad):
    """A rest angle for every joint: 0, or as given."""
    return [(j, angles_rad.get(j, 0.0)) for j in JOINT_NAMES]


def make_sim(initial=None):
    clock = ManualClock()
    init = {i: {"Present_Position": p} for i, p in START.items()}
    for i, regs in (initial or {}).items():
        init[i].update(regs)
    chain = make_chain(range(1, 8), clock=clock, initial=init)
    return chain, clock, sim_port_handler(chain)


def regs(chain, name):
    return [chain.servo(i).read(name) for i in range(1, 8)]


def test_connect_configures_and_verifies_every_servo():
    # Out of the box: factory return delay, reversed drive mode with torque-on-by-goal, offset.
    chain, clock, port = make_sim({4: {"Drive_Mode": 0b1001, "Homing_Offset": -200}})
    bus = DynamixelBus(make_rig(), port_handler=port, sleep=clock.advance)
    bus.connect()
    assert regs(chain, "Operating_Mode") == [3] * 7
    assert regs(chain, "Return_Delay_Time") == [0] * 7
    assert regs(chain, "Drive_Mode") == [0] * 7
    assert regs(chain, "Homing_Offset") == [0] * 7
    assert regs(chain, "Min_Position_Limit") == [LO] * 7
    assert regs(chain, "Max_Position_Limit") == [HI] * 7
    assert regs(chain, "Velocity_Limit") == [84] * 7
    assert regs(chain, "Profile_Velocity") == [84] * 7
    assert regs(chain, "Profile_Acceleration") == [54] * 7
    assert regs(chain, "Torque_Enable") == [0] * 7
    assert regs(chain, "Bus_Watchdog") == [0] * 7
    assert bus.mapper("elbow_flexion").limits_ticks == (LO, HI)


def test_connect_names_missing_and_wrong_servos():
    chain, clock, port = make_sim()
    servos = list(make_rig().servos)
    servos[2] = ServoSpec("shoulder_rotation", 3, "xm540-w270", -1.0, 1.0, 2.0)
    servos[6] = ServoSpec("wrist_abduction", 9, "xm430-w350", -1.0, 1.0, 2.0)
    bus = DynamixelBus(Rig(servos=tuple(servos)), port_handler=port)
    with pytest.raises(ServoMismatchError) as info:
        bus.connect()
    assert info.value.problems == [
        "ID 3 (shoulder_rotation): model number 1020, the rig says xm540-w270 (1120)",
        "ID 9 (wrist_abduction): no reply to ping (There is no status packet!)",
    ]
    assert "armik scan --port" in str(info.value)


def test_torque_on_without_a_jump():
    # A stale goal far from where the arm hangs: enabling torque must not drive there.
    chain, clock, port = make_sim({i: {"Goal_Position": 2600} for i in range(1, 8)})
    with DynamixelBus(make_rig(watchdog_timeout_s=0.1), port_handler=port) as bus:
        bus.torque_on()
        assert regs(chain, "Goal_Position") == [START[i] for i in range(1, 8)]
        assert regs(chain, "Torque_Enable") == [1] * 7
        assert regs(chain, "Bus_Watchdog") == [5] * 7
        clock.advance(0.5)
        assert regs(chain, "Present_Position") == [START[i] for i in range(1, 8)]


def test_torque_on_refuses_a_joint_outside_its_limits():
    chain, clock, port = make_sim({5: {"Present_Position": 3000}})
    with DynamixelBus(make_rig(), port_handler=port) as bus:
        with pytest.raises(ServoMismatchError, match=r"ID 5 \(forearm_pronation\) at 83\.7°"):
            bus.torque_on()
        assert regs(chain, "Torque_Enable") == [0] * 7


def test_sync_write_and_read_cycle():
    chain, clock, port = make_sim()
    with DynamixelBus(make_rig(), port_handler=port) as bus:
        bus.torque_on()
        goals = {j: 0.25 * (k % 3 - 1) for k, j in enumerate(JOINT_NAMES)}  # -0.25, 0, +0.25
        for _ in range(200):
            sent = bus.write_goals(goals, dt_s=0.01)
            clock.advance(0.01)
            state = bus.read_present()
        # 0.25 rad = 162.97 ticks from 2048
        want = {-0.25: 1885, 0.0: 2048, 0.25: 2211}
        assert regs(chain, "Goal_Position") == [want[goals[j]] for j in JOINT_NAMES]
        for j in JOINT_NAMES:
            assert sent[j].sent_ticks == want[goals[j]]
            assert sent[j].clamps == Clamp.NONE
            assert state.positions_rad[j] == pytest.approx(goals[j], abs=2 * math.pi / 4096)
        assert state.stale == ()
        health = bus.health()["elbow_flexion"]
        assert (health.timeouts, health.corrupt, health.retries) == (0, 0, 0)


def test_clamping_as_sent():
    chain, clock, port = make_sim()
    with DynamixelBus(make_rig(), port_handler=port) as bus:
        bus.torque_on()
        start = START[4]
        r = bus.write_goals({"elbow_flexion": 5.0}, dt_s=0.01)["elbow_flexion"]
        assert r.clamps == Clamp.JOINT_MAX | Clamp.RATE
        assert r.sent_ticks == start + 13  # 13.04 ticks per 10 ms
        assert chain.servo(4).read("Goal_Position") == start + 13
        for _ in range(100):
            r = bus.write_goals({"elbow_flexion": 5.0}, dt_s=0.01)["elbow_flexion"]
        assert (r.sent_ticks, r.clamps) == (HI, Clamp.JOINT_MAX)
        assert chain.servo(4).read("Goal_Position") == HI
        r = bus.write_goals({"elbow_flexion": math.nan}, dt_s=0.01)["elbow_flexion"]
        assert (r.sent_ticks, r.clamps) == (HI, Clamp.NON_FINITE)
        assert chain.servo(4).read("Goal_Position") == HI
        held = bus.write_goals({}, dt_s=0.01)["wrist_flexion"]
        assert held.sent_ticks == START[6]
        c = bus.mapper("elbow_flexion").counters
        assert (c.commands, c.rejected_non_finite) == (102, 1)


def test_write_goals_before_torque_on_and_unknown_joint():
    chain, clock, port = make_sim()
    with DynamixelBus(make_rig(), port_handler=port) as bus:
        with pytest.raises(Exception, match="torque_on"):
            bus.write_goals({"elbow_flexion": 0.1})
        bus.torque_on()
        with pytest.raises(ValueError, match="unknown joints"):
            bus.write_goals({"elbow": 0.1})


def test_exception_exit_applies_off_policy():
    chain, clock, port = make_sim()
    with (
        pytest.raises(RuntimeError, match="boom"),
        DynamixelBus(make_rig("off"), port_handler=port) as bus,
    ):
        bus.torque_on()
        assert regs(chain, "Torque_Enable") == [1] * 7
        raise RuntimeError("boom")
    assert regs(chain, "Torque_Enable") == [0] * 7


def test_exception_exit_applies_hold_policy():
    chain, clock, port = make_sim()
    with (
        pytest.raises(RuntimeError),
        DynamixelBus(make_rig("hold", watchdog_timeout_s=0.1), port_handler=port) as bus,
    ):
        bus.torque_on()
        bus.write_goals({"elbow_flexion": 0.05}, dt_s=1.0)
        raise RuntimeError("boom")
    assert regs(chain, "Torque_Enable") == [1] * 7
    assert regs(chain, "Bus_Watchdog") == [0] * 7  # or the servos would stop holding
    assert chain.servo(4).read("Goal_Position") == 2048 + 33  # 0.05 rad = 32.6 ticks


def test_exception_exit_moves_to_rest_then_off():
    chain, clock, port = make_sim()
    rest = [("elbow_flexion", 0.5), ("wrist_flexion", -0.5)]
    rig = make_rig("rest_then_off", rest)
    with (
        pytest.raises(RuntimeError),
        DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus,
    ):
        bus.torque_on()
        raise RuntimeError("boom")
    # lowered to rest, but kept holding: the shoulder joints without a rest angle hold where they
    # are, maybe raised, and an elbow released under a raised shoulder would drop the forearm
    assert regs(chain, "Torque_Enable") == [1] * 7
    # 0.5 rad = 325.95 ticks from 2048
    assert chain.servo(4).read("Goal_Position") == 2374
    assert chain.servo(6).read("Goal_Position") == 1722
    assert abs(chain.servo(4).read("Present_Position") - 2374) <= 23  # within 2 deg
    assert chain.servo(1).read("Goal_Position") == START[1]  # not in the rest posture: stays


def test_a_joint_without_a_rest_angle_keeps_its_whole_arm_holding():
    # It holds where it is, maybe away from rest, and the joints above it carry that: released
    # at rest they let the arm swing (before, only the joints after it were kept).
    chain, clock, port = make_sim()
    rig = make_rig("rest_then_off", full_rest()[:-1])  # none for wrist_abduction
    said = []
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance, notify=said.append) as bus:
        bus.torque_on()
    assert regs(chain, "Torque_Enable") == [1] * 7
    assert "wrist_abduction: no rest angle" in said[-1] and "elbow_flexion" in said[-1]
    rig = make_rig("rest_then_off", full_rest())  # the gripper-less arm, every rest angle
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
    assert regs(chain, "Torque_Enable") == [0] * 7


def test_a_notice_that_fails_never_stops_the_arm_being_lowered():
    # The command line's notice ("lowering the arm to rest") raised EIO on a terminal that had
    # closed (SIGHUP), which ended the exit path with the arm held mid-pose.
    def closed_terminal(text):
        raise OSError(5, "Input/output error")

    chain, clock, port = make_sim()
    rig = make_rig("rest_then_off", full_rest(elbow_flexion=0.5, wrist_flexion=-0.5))
    with (
        pytest.raises(RuntimeError),
        DynamixelBus(rig, port_handler=port, sleep=clock.advance, notify=closed_terminal) as bus,
    ):
        bus.torque_on()
        raise RuntimeError("boom")
    assert regs(chain, "Torque_Enable") == [0] * 7  # lowered, then off
    assert abs(chain.servo(4).read("Present_Position") - 2374) <= 23


def test_ctrl_c_between_request_and_reply_still_moves_to_rest():
    # A KeyboardInterrupt inside an SDK transaction leaves the port marked busy; the exit path
    # must still reach every servo (it used to fail with "Port is in use!" and skip the rest move).
    chain, clock, port = make_sim()
    rig = make_rig("rest_then_off", full_rest(elbow_flexion=0.5))
    with (
        pytest.raises(KeyboardInterrupt),
        DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus,
    ):
        bus.torque_on()
        port.is_using = True
        raise KeyboardInterrupt
    assert regs(chain, "Torque_Enable") == [0] * 7
    assert chain.servo(4).read("Goal_Position") == 2374
    assert abs(chain.servo(4).read("Present_Position") - 2374) <= 23


@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_a_stop_signal_runs_the_exit_path_and_restores_the_handler(stop):
    chain, clock, port = make_sim()
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGHUP)}
    with pytest.raises(SystemExit) as info, DynamixelBus(make_rig("off"), port_handler=port) as bus:
        bus.torque_on()
        os.kill(os.getpid(), stop)
        time.sleep(1.0)  # the handler raises before this returns
    assert info.value.code == 128 + stop
    assert info.value.signal_name == stop.name
    assert regs(chain, "Torque_Enable") == [0] * 7
    assert {s: signal.getsignal(s) for s in before} == before


def test_missing_port_says_what_to_do():
    rig = make_rig(port="/dev/ttyDOESNOTEXIST")
    with pytest.raises(PortOpenError, match=r"no such device.*armik scan"):
        DynamixelBus(rig).connect()


def test_latency_timer_warning(tmp_path, caplog):
    (tmp_path / "ttyUSB7").mkdir()
    (tmp_path / "ttyUSB7" / "latency_timer").write_text("16\n")
    with caplog.at_level(logging.WARNING):
        assert check_latency_timer("/dev/ttyUSB7", 1, sysfs_root=tmp_path) == 16
    assert "16 ms" in caplog.text and "latency_timer" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        assert check_latency_timer("/dev/pts/3", 1, sysfs_root=tmp_path) is None
    assert caplog.text == ""


def test_scan_lists_ids_models_and_firmware():
    chain, clock, port = make_sim()
    found = broadcast_scan(port)
    assert [r.id for r in found] == list(range(1, 8))
    assert {r.model_name for r in found} == {"xm430-w350"}
    assert {r.model_number for r in found} == {1020}
    assert found[0].firmware == chain.servo(1).firmware
    table = format_scan(found).splitlines()
    assert table[0].split() == ["ID", "model", "firmware", "protocol", "baud"]
    assert table[4].split()[:4] == ["4", "xm430-w350", str(chain.servo(4).firmware), "2.0"]
    assert format_scan([]).startswith("no servos answered")


def test_end_to_end_over_a_pty():
    chain = make_chain(range(1, 8), initial={i: {"Present_Position": p} for i, p in START.items()})
    with PtyServer(chain) as server:
        assert [r.id for r in scan_port(server.device_path, 1_000_000)] == list(range(1, 8))
        rig = make_rig("off", port=server.device_path)
        with DynamixelBus(rig) as bus:
            bus.torque_on()
            for _ in range(20):
                bus.write_goals({"elbow_flexion": 0.1}, dt_s=0.01)
                state = bus.read_present()
            assert state.stale == ()
            assert chain.servo(4).read("Goal_Position") == round(2048 + 0.1 * 4096 / (2 * math.pi))
        assert regs(chain, "Torque_Enable") == [0] * 7


goal_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(steps=st.lists(st.tuples(goal_values, goal_values), min_size=1, max_size=25))
def test_property_goals_on_the_servo_stay_within_limits_and_rate(steps):
    chain, clock, port = make_sim()
    with DynamixelBus(make_rig(), port_handler=port) as bus:
        bus.torque_on()
        last = {4: START[4], 6: START[6]}
        for elbow, wrist in steps:
            bus.write_goals({"elbow_flexion": elbow, "wrist_flexion": wrist}, dt_s=0.01)
            for sid in (4, 6):
                goal = chain.servo(sid).read("Goal_Position")
                assert LO <= goal <= HI
                assert abs(goal - last[sid]) <= 14  # ceil(13.04)
                last[sid] = goal


def test_interrupting_the_rest_move_leaves_the_arm_holding_where_it_got_to():
    chain, clock, port = make_sim()
    rig = make_rig("rest_then_off", [("elbow_flexion", 0.9)])
    calls = []

    def impatient_sleep(dt):
        calls.append(dt)
        if len(calls) == 40:
            raise KeyboardInterrupt  # a second Ctrl-C while the arm walks to rest
        clock.advance(dt)

    with (
        pytest.raises(KeyboardInterrupt),
        DynamixelBus(rig, port_handler=port, sleep=impatient_sleep) as bus,
    ):
        bus.torque_on()
        raise KeyboardInterrupt
    # a second Ctrl-C is no request to drop the arm half-way down: it stays held, watchdog off
    assert regs(chain, "Torque_Enable") == [1] * 7
    assert regs(chain, "Bus_Watchdog") == [0] * 7
    assert START[4] < chain.servo(4).read("Goal_Position") < 2048 + 586  # stopped on the way


def test_default_rig_configures_a_simulated_chain_of_its_models():
    from pathlib import Path

    from armik_hardware.rig_toml import load_rig
    from armik_hardware.sim import SimChain, SimServo

    rig = load_rig(Path(__file__).resolve().parents[2] / "config" / "rig.toml")
    clock = ManualClock()
    servos = [SimServo(s.id, s.model, clock=clock) for s in rig.servos]
    chain = SimChain(servos, clock)
    for spec in rig.servos:  # the arm hangs at joint zero
        chain.servo(spec.id).write("Present_Position", spec.zero_ticks)
    with DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance) as bus:
        bus.torque_on()
        state = bus.read_present()
        assert all(abs(a) < 1e-9 for a in state.positions_rad.values())
        elbow = chain.servo(4)
        # 142 deg from zero 1024: 1024 + 142/360 * 4096 = 2639.6 -> 2639 (rounded inwards)
        assert (elbow.read("Min_Position_Limit"), elbow.read("Max_Position_Limit")) == (1024, 2639)
        assert chain.servo(7).model_number == 1060  # xl430-w250 at the wrist
    # rest_then_off: the elbow walked to 0.2618 rad (1024 + 170.67 = 1194.67 -> 1195), then off
    assert chain.servo(4).read("Goal_Position") == 1195
    assert [s.read("Torque_Enable") for s in chain.servos] == [0] * 7


@pytest.mark.hardware
@pytest.mark.skipif(
    not os.environ.get("ARMIK_DXL_PORT"),
    reason="real chain: set ARMIK_DXL_PORT (and ARMIK_RIG for a rig file) to run",
)
def test_real_chain_scan_connect_and_read():
    # Opt-in, torque stays off: scans, checks IDs/models, configures (EEPROM!), reads once.
    from dataclasses import replace

    from armik_hardware.rig_toml import load_rig

    port = os.environ["ARMIK_DXL_PORT"]
    rig = load_rig(os.environ.get("ARMIK_RIG"))
    rig = rig.on_port(port)
    found = {r.id for r in scan_port(port, rig.bus.baud)}
    assert {s.id for s in rig.servos} <= found
    with DynamixelBus(replace(rig, torque=TorquePolicy("off"))) as bus:
        state = bus.read_present()
        assert state.stale == ()


def test_a_stop_signal_at_torque_on_is_said_in_words_not_as_a_class(caplog):
    # A review: SIGTERM right at torque-on printed "ERROR: leaving the bus on SignalExit".
    import logging
    import signal

    from armik_hardware.sigterm import SignalExit

    chain, clock, port = make_sim()
    rig = make_rig("rest_then_off", full_rest(elbow_flexion=0.5))
    with (
        caplog.at_level(logging.WARNING),
        pytest.raises(SignalExit),
        DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus,
    ):
        bus.torque_on()
        raise SignalExit(signal.SIGTERM)
    said = " ".join(r.getMessage() for r in caplog.records)
    assert "stopped by SIGTERM with torque on" in said and "SignalExit" not in said
    assert all(r.levelno < logging.ERROR for r in caplog.records)
    assert chain.servo(4).read("Torque_Enable") == 0  # the policy still ran: lowered, then off
