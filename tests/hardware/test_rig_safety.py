"""A real arm has gravity: the bus never lets a healthy, loaded joint go limp away from rest.

Every scenario runs the shipped rig through the real dynamixel-sdk against the simulator (with
gravity: a limp joint falls to where the arm hangs) and asks the *servos* what happened: which
of them received Torque_Enable = 0, why, and where each one stood at that moment
(`SimChain.torque_events`). Most run on the mocked serial port in virtual time; the last ones
over a pseudo-terminal in real time, as a USB adapter would be driven.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace

import pytest
from armik_hardware.bus import DynamixelBus
from armik_hardware.errors import (
    BusError,
    PortOpenError,
    ServoHardwareError,
    ServoMismatchError,
    ServoTorqueLost,
    ServoWatchdogTripped,
)
from armik_hardware.mapping import ticks_from_rad
from armik_hardware.port import open_port
from armik_hardware.rig import Rig
from armik_hardware.rig_toml import load_rig
from armik_hardware.sim import ManualClock, sim_port_handler
from armik_hardware.sim.pty_server import PtyServer
from armik_hardware.sim.rig_chain import chain_from_rig

CYCLE_S = 0.01
#: Raised well away from rest: shoulder 80° forward, elbow 35° past its rest bend, wrist flexed.
RAISED = {
    "shoulder_flexion": 1.40,
    "shoulder_abduction": 0.30,
    "elbow_flexion": 0.2618 + 0.61,
    "wrist_flexion": 0.30,
}
AT_REST_TICKS = 35  # 3° on a direct drive: "at rest" when a torque-off reaches the servo


def shipped_rig(policy: str, **torque: float) -> Rig:
    rig = load_rig()
    return replace(rig, torque=replace(rig.torque, policy=policy, **torque))


def virtual_rig(rig: Rig, usb_latency_s: float = 0.0):
    clock = ManualClock()
    chain = chain_from_rig(rig, clock=clock, gravity=True)
    return chain, clock, sim_port_handler(chain, usb_latency_s=usb_latency_s)


def expected_ticks(rig: Rig, angles: dict[str, float]) -> dict[int, float]:
    """Servo ticks of joint angles, from the rig's numbers (not through the bus's mapper)."""
    return {
        s.id: ticks_from_rad(angles.get(s.joint, 0.0), s.zero_ticks, s.direction, s.gear_ratio)
        for s in rig.servos
    }


def run_cycles(bus: DynamixelBus, clock, goals: dict[str, float], seconds: float) -> None:
    for _ in range(round(seconds / CYCLE_S)):
        bus.write_goals(goals)
        bus.read_present()
        clock.advance(CYCLE_S / 2)


def raise_arm(bus: DynamixelBus, clock, chain, rig: Rig) -> None:
    bus.torque_on()
    run_cycles(bus, clock, RAISED, 2.5)
    want = expected_ticks(rig, RAISED)
    for spec in rig.servos:
        if spec.joint in RAISED:
            assert abs(chain.servo(spec.id).present_position_ticks - want[spec.id]) < 20


def host_drops(chain, since_s: float) -> list:
    """Torque-offs the host wrote that changed something."""
    return [
        e
        for e in chain.torque_events(since_s=since_s)
        if not e.enabled and not e.redundant and e.cause == "write"
    ]


def assert_every_host_drop_at_rest(chain, rig: Rig, since_s: float, ids: set[int]) -> None:
    rest = expected_ticks(rig, rig.torque.rest)
    drops = host_drops(chain, since_s)
    assert {e.servo_id for e in drops} == ids, drops
    for event in drops:
        assert abs(event.present_ticks - rest[event.servo_id]) <= AT_REST_TICKS, event


def holding(chain) -> list[int]:
    return [s.id for s in chain.servos if s.torque_enabled]


# -- restart after hold ----------------------------------------------------------------------


def hold_raised(rig: Rig):
    chain, clock, port = virtual_rig(rig)
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        raise_arm(bus, clock, chain, rig)
    assert holding(chain) == list(range(1, 8))
    return chain, clock, port


def test_a_restart_after_hold_keeps_the_arm_holding():
    rig = shipped_rig("hold")
    chain, clock, port = hold_raised(rig)
    clock.advance(1.0)  # the next run starts a second later
    t_restart = clock()
    before = {s.id: s.present_position_ticks for s in chain.servos}
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        run_cycles(bus, clock, {}, 0.5)  # joints left out hold their goal
    assert chain.torque_events(since_s=t_restart) == ()  # not a single torque change
    assert holding(chain) == list(range(1, 8))
    for servo in chain.servos:
        assert abs(servo.present_position_ticks - before[servo.id]) <= 2
        assert servo.read("Bus_Watchdog") == 0  # ended with hold again: holds indefinitely


def with_narrower_elbow(rig: Rig) -> Rig:
    """The rig with the elbow's upper limit moved: its Max_Position_Limit (EEPROM) must change."""
    elbow = rig.servo("elbow_flexion")
    narrower = replace(elbow, max_rad=elbow.max_rad - 0.2)
    return replace(rig, servos=tuple(narrower if s is elbow else s for s in rig.servos))


def test_a_restart_that_needs_an_eeprom_change_refuses_and_keeps_holding():
    chain, clock, port = hold_raised(shipped_rig("hold"))
    t_restart = clock()
    edited = with_narrower_elbow(shipped_rig("hold"))
    bus = DynamixelBus(edited, port_handler=port, sleep=clock.advance)
    with pytest.raises(ServoMismatchError) as info, bus:
        pass
    message = str(info.value)
    assert "\n" not in message
    assert "ID 4 (elbow_flexion): Max_Position_Limit" in message
    assert "--lower-to-configure" in message
    assert chain.torque_events(since_s=t_restart) == ()
    assert holding(chain) == list(range(1, 8))


def test_lower_to_configure_lowers_the_arm_under_control_first():
    chain, clock, port = hold_raised(shipped_rig("hold"))
    t_restart = clock()
    edited = with_narrower_elbow(shipped_rig("rest_then_off"))
    narrower = edited.servo("elbow_flexion")
    bus = DynamixelBus(edited, port_handler=port, sleep=clock.advance, lower_to_configure=True)
    with bus:
        assert_every_host_drop_at_rest(chain, edited, t_restart, set(range(1, 8)))
        want = round(ticks_from_rad(narrower.max_rad, 1024, 1, 1.0) - 0.5)
        assert abs(chain.servo(4).read("Max_Position_Limit") - want) <= 1
        bus.torque_on()
        run_cycles(bus, clock, {"elbow_flexion": 0.5}, 0.5)


# -- a fault on one servo mid-run ------------------------------------------------------------


class MoveRecorder:
    """The bus's ``sleep``: samples every servo's position on the simulator's side."""

    def __init__(self, chain, clock) -> None:
        self.chain, self.clock = chain, clock
        self.samples: list[tuple[float, dict[int, int]]] = []

    def __call__(self, dt_s: float) -> None:
        self.samples.append(
            (self.clock(), {s.id: s.present_position_ticks for s in self.chain.servos})
        )
        self.clock.advance(dt_s)


def assert_lowered_gently_and_together(samples, rig: Rig, ids: set[int]) -> None:
    assert len(samples) > 50
    ticks_per_rad = 4096 / (2 * math.pi)
    peak = rig.torque.rest_speed_rad_s
    for (t0, a), (t1, b) in zip(samples, samples[1:], strict=False):
        for i in ids:
            assert abs(b[i] - a[i]) / ticks_per_rad / (t1 - t0) <= peak * 1.25 + 0.05
    first, last = samples[0][1], samples[-1][1]
    moving = [i for i in ids if abs(last[i] - first[i]) > 0.2 * ticks_per_rad]
    assert len(moving) >= 3
    for _, at in samples:
        progress = [(at[i] - first[i]) / (last[i] - first[i]) for i in moving]
        assert max(progress) - min(progress) <= 0.15  # one profile: nobody swings ahead


@pytest.mark.parametrize("policy", ["rest_then_off", "hold", "off"])
def test_an_overload_on_one_servo_never_drops_the_healthy_joints(policy):
    rig = shipped_rig(policy)
    chain, clock, port = virtual_rig(rig)
    recorder = MoveRecorder(chain, clock)
    with DynamixelBus(rig, port_handler=port, sleep=recorder) as bus:
        raise_arm(bus, clock, chain, rig)
        t_fault = clock()
        raised = {s.id: s.present_position_ticks for s in chain.servos}
        chain.inject(6, "overload")  # the wrist flexion servo latches an overload
        with pytest.raises(ServoHardwareError, match=r"servo ID 6 \(wrist_flexion\)"):
            run_cycles(bus, clock, RAISED, 0.2)
        assert bus.faulted.keys() == {"wrist_flexion"}
    healthy = set(range(1, 8)) - {6}
    events = chain.torque_events(since_s=t_fault)
    assert [(e.servo_id, e.cause) for e in events if e.servo_id == 6] == [(6, "shutdown")]
    if policy == "rest_then_off":
        assert_every_host_drop_at_rest(chain, rig, t_fault, healthy)
        assert_lowered_gently_and_together(recorder.samples, rig, healthy)
    elif policy == "hold":
        assert host_drops(chain, t_fault) == []
        assert holding(chain) == sorted(healthy)
        for i in healthy:
            assert abs(chain.servo(i).present_position_ticks - raised[i]) <= 3
            assert chain.servo(i).read("Bus_Watchdog") == 0
    else:  # "off": the user asked for a limp arm; still, the faulty servo is not touched
        assert {e.servo_id for e in host_drops(chain, t_fault)} == healthy


def test_a_servo_that_reboots_mid_run_is_a_fault_within_200_ms():
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        raise_arm(bus, clock, chain, rig)
        t_reboot = clock()
        chain.power_cycle(4)  # a brown-out: the elbow servo restarts, torque off, RAM reset
        with pytest.raises(ServoTorqueLost, match=r"servo ID 4 \(elbow_flexion\) lost torque"):
            run_cycles(bus, clock, RAISED, 1.0)
        assert clock() - t_reboot <= 0.2
    elbow_events = [e for e in chain.torque_events(since_s=t_reboot) if e.servo_id == 4]
    assert [e.cause for e in elbow_events] == ["reboot"]  # the host never wrote to it
    assert_every_host_drop_at_rest(chain, rig, t_reboot, set(range(1, 8)) - {4})


def test_a_watchdog_trip_after_a_host_stall_is_cleared_then_the_arm_lowered():
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        raise_arm(bus, clock, chain, rig)
        t_stall = clock()
        clock.advance(0.3)  # the host stalls for 300 ms: every watchdog trips, the arm holds
        assert all(s.watchdog_tripped for s in chain.servos)
        with pytest.raises(ServoWatchdogTripped):
            bus.write_goals(RAISED)
    assert not any(s.watchdog_tripped for s in chain.servos)
    assert_every_host_drop_at_rest(chain, rig, t_stall, set(range(1, 8)))


# -- start-up on a slow adapter --------------------------------------------------------------


@pytest.mark.parametrize("latency_s", [0.016, 0.030])
def test_start_up_on_a_slow_usb_adapter_beats_the_watchdog(latency_s, caplog):
    # 16 ms per reply is an FTDI adapter at its Linux default; 30 ms is beyond the rig's 20 ms
    # reply timeout, which is then derived from the measured round trip.
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig, usb_latency_s=latency_s)
    with caplog.at_level(logging.WARNING), DynamixelBus(rig, port_handler=port) as bus:
        t_on = clock()
        bus.torque_on()
        bus.write_goals({})
        assert not any(s.watchdog_tripped for s in chain.servos)
        for _ in range(40):
            bus.write_goals({"elbow_flexion": 0.5})
            state = bus.read_present()
            assert state.stale == ()
        assert not any(s.watchdog_tripped for s in chain.servos)
        assert host_drops(chain, t_on) == []
        assert bus.io.rx_timeout_ms > latency_s * 1e3
    assert "replies take" in caplog.text and "latency" in caplog.text


# -- over a pseudo-terminal, in real time ------------------------------------------------------


def test_over_a_pty_a_restart_after_hold_then_an_overload():
    base = shipped_rig("hold", rest_speed_rad_s=2.0)
    chain = chain_from_rig(base, clock=time.monotonic, gravity=True)
    with PtyServer(chain, wire_timing=True) as server:
        # generous fault budgets: a shared test machine may pause a process that long
        rig = replace(
            base.on_port(server.device_path),
            bus=replace(
                base.bus, comm_fault_timeout_s=1.0, watchdog_timeout_s=0.5, port=server.device_path
            ),  # fmt: skip
        )
        with DynamixelBus(rig) as bus:
            bus.torque_on()
            for _ in range(150):
                bus.write_goals(RAISED)
                bus.read_present()
                time.sleep(CYCLE_S)
        t_restart = chain.clock()
        assert holding(chain) == list(range(1, 8))
        rig = replace(rig, torque=replace(rig.torque, policy="rest_then_off"))
        with DynamixelBus(rig) as bus:
            with pytest.raises(PortOpenError, match="in use by another program"):
                open_port(server.device_path, rig.bus.baud)  # a second program: locked out
            assert chain.torque_events(since_s=t_restart) == ()
            bus.torque_on()
            chain.inject(7, "overload")
            with pytest.raises(ServoHardwareError):
                for _ in range(50):
                    bus.write_goals(RAISED)
                    bus.read_present()
                    time.sleep(CYCLE_S)
    assert [e.cause for e in chain.torque_events(since_s=t_restart) if e.servo_id == 7] == [
        "shutdown"
    ]
    assert_every_host_drop_at_rest(chain, rig, t_restart, set(range(1, 7)))


# -- the exit path's corner cases (a reviewer's findings) ------------------------------------


def test_a_joint_whose_reply_is_lost_as_the_exit_begins_is_still_lowered_first():
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        raise_arm(bus, clock, chain, rig)
        t_exit = clock()
        chain.inject(4, "drop", count=3)  # the elbow's next replies are lost
    rest = expected_ticks(rig, rig.torque.rest)
    drops = host_drops(chain, t_exit)
    assert all(abs(e.present_ticks - rest[e.servo_id]) <= AT_REST_TICKS for e in drops), drops
    dropped = {e.servo_id for e in drops}
    assert dropped >= {1, 2, 3, 5, 6, 7}
    assert 4 in dropped or chain.servo(4).torque_enabled  # lowered, or (unverified) left holding


def test_a_joint_without_a_rest_angle_is_left_holding():
    rig = shipped_rig("rest_then_off")
    rest = tuple((j, a) for j, a in rig.torque.rest_rad if j != "shoulder_flexion")
    rig = replace(rig, torque=replace(rig.torque, rest_rad=rest))
    chain, clock, port = virtual_rig(rig)
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        raise_arm(bus, clock, chain, rig)
        t_exit = clock()
    assert chain.servo(1).torque_enabled  # 80° up: not dropped
    # and nothing that hangs from it: the elbow at its rest angle under a raised shoulder
    # carries the forearm (a review: they were lowered, then let go)
    assert host_drops(chain, t_exit) == [] and holding(chain) == list(range(1, 8))


def test_under_a_shoulder_that_faulted_but_holds_the_arm_stays_holding(caplog):
    # A review: an input-voltage error (which X servos do not shut down for) on the shoulder,
    # 80° up: the exit path lowered the joints after it to rest and let them go under it.
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    with (
        pytest.raises(ServoHardwareError, match="still holds"),
        DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus,
    ):
        raise_arm(bus, clock, chain, rig)
        t_fault = clock()
        chain.inject(1, "voltage")
        for _ in range(50):  # the next reading raises the fault
            bus.write_goals({})
            bus.read_present()
            clock.advance(rig.bus.cycle_s)
    assert host_drops(chain, t_fault) == [] and holding(chain) == list(range(1, 8))
    assert (
        "shoulder_abduction, shoulder_rotation, elbow_flexion, forearm_pronation, wrist_flexion, "
        "wrist_abduction kept holding at rest (torque on), since shoulder_flexion in the same "
        "arm may still hold it away from rest" in caplog.text
    )


def test_above_an_elbow_that_went_silent_bent_the_shoulders_stay_holding_at_rest(caplog):
    # A review: the elbow went silent 90° bent (it keeps holding its last goal, if powered).
    # The exit path lowered the shoulders to rest and let them go: with the forearm held out in
    # front of the shoulder, a limp shoulder lets the arm swing.
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    bent = {**RAISED, "elbow_flexion": math.radians(90.0)}
    with (
        pytest.raises(BusError, match="elbow_flexion"),
        DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus,
    ):
        bus.torque_on()
        run_cycles(bus, clock, bent, 2.5)
        t_fault = clock()
        chain.inject(4, "silent")
        for _ in range(50):  # the next readings make it a fault
            bus.write_goals({})
            bus.read_present()
            clock.advance(rig.bus.cycle_s)
    assert host_drops(chain, t_fault) == []
    assert holding(chain) == list(range(1, 8))  # the silent elbow too: nothing was sent to it
    rest = expected_ticks(rig, rig.torque.rest)
    assert abs(chain.servo(1).present_position_ticks - rest[1]) <= AT_REST_TICKS  # lowered
    assert "shoulder_flexion, shoulder_abduction, shoulder_rotation" in caplog.text


def test_hold_says_so_when_a_servo_rebooted_since_the_last_health_poll():
    # A review: the elbow browned out (limp, its arm fell) 30 ms before Ctrl-C, between two
    # health polls; `hold` read nothing more, and the run ended "bus OK", exit 0.
    rig = shipped_rig("hold")
    chain, clock, port = virtual_rig(rig)
    bus = DynamixelBus(rig, port_handler=port, sleep=clock.advance)
    with pytest.raises(BusError, match=r"elbow_flexion faulted as the session ended"), bus:
        raise_arm(bus, clock, chain, rig)
        chain.power_cycle(4)
    assert holding(chain) == [1, 2, 3, 5, 6, 7]  # the others keep holding


def test_a_brown_out_of_every_servo_is_said_as_every_joint_limp(caplog):
    # A review: the whole supply dipped and every servo rebooted (limp). The exit path then said
    # the move to rest failed and "the arm is left holding", naming one joint as limp.
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    with (
        pytest.raises(ServoTorqueLost),
        DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus,
    ):
        raise_arm(bus, clock, chain, rig)
        chain.power_cycle()
        run_cycles(bus, clock, RAISED, 0.5)
    assert holding(chain) == []
    exit_error = [
        r.getMessage() for r in caplog.records if "torque policy on exit" in r.getMessage()
    ]
    assert len(exit_error) == 1 and "left holding" not in exit_error[0], exit_error
    for joint in rig.joints[1:]:  # the first was the session's fault
        assert f"({joint}) lost torque" in exit_error[0]


def test_an_arm_that_cannot_reach_rest_is_left_holding_where_it_stopped():
    rig = shipped_rig("rest_then_off", rest_timeout_s=0.5)
    chain, clock, port = virtual_rig(rig)
    pinned = {"at": None}

    def blocked_sleep(dt_s: float) -> None:  # something stops the shoulder half-way down
        shoulder = chain.servo(1)
        if pinned["at"] is None and abs(shoulder.present_position_ticks - 1536) < 500:
            pinned["at"] = shoulder.present_position_ticks
        if pinned["at"] is not None:
            shoulder.present_position_ticks = pinned["at"]
        clock.advance(dt_s)

    bus = DynamixelBus(rig, port_handler=port, sleep=blocked_sleep)
    with pytest.raises(BusError, match="left holding where it stopped"), bus:
        raise_arm(bus, clock, chain, rig)
        t_exit = clock()
    assert host_drops(chain, t_exit) == []
    assert holding(chain) == list(range(1, 8))
    shoulder = chain.servo(1)
    assert abs(shoulder.read("Goal_Position") - shoulder.present_position_ticks) <= 3  # no push


def test_lower_to_configure_refuses_when_rest_lies_outside_the_old_limits():
    old = shipped_rig("hold")
    old = replace(old, torque=replace(old.torque, rest_rad=tuple(
        (j, 0.5 if j == "elbow_flexion" else a) for j, a in old.torque.rest_rad
    )))  # fmt: skip
    elbow = old.servo("elbow_flexion")
    stiff = replace(elbow, min_rad=0.5)  # the old rig could not bend below 0.5 rad
    old = replace(old, servos=tuple(stiff if s is elbow else s for s in old.servos))
    chain, clock, port = hold_raised(old)
    t_restart = clock()
    new = shipped_rig("rest_then_off", rest_timeout_s=0.5)  # elbow rest 0.26 rad < 0.5
    bus = DynamixelBus(new, port_handler=port, sleep=clock.advance, lower_to_configure=True)
    with pytest.raises(BusError, match="could not lower the arm"), bus:
        pass
    assert host_drops(chain, t_restart) == []
    assert holding(chain) == list(range(1, 8))


def test_ctrl_c_while_lowering_to_configure_leaves_the_arm_holding(caplog):
    chain, clock, port = hold_raised(shipped_rig("hold"))
    t_restart = clock()
    calls = []

    def impatient(dt_s: float) -> None:
        calls.append(dt_s)
        if len(calls) == 50:
            raise KeyboardInterrupt
        clock.advance(dt_s)

    edited = with_narrower_elbow(shipped_rig("rest_then_off"))
    bus = DynamixelBus(edited, port_handler=port, sleep=impatient, lower_to_configure=True)
    with pytest.raises(KeyboardInterrupt), bus:
        pass
    assert len(calls) == 50  # the lowering was not started again by the exit path
    assert host_drops(chain, t_restart) == []
    assert holding(chain) == list(range(1, 8))
    assert [s.read("Bus_Watchdog") for s in chain.servos] == [0] * 7
    # A user's trial: a SIGTERM there said nothing at all; the operator must know it holds.
    said = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"]
    assert said == [
        "stopped by Ctrl-C while lowering the arm to configure it: it is left holding where it "
        "stopped (torque on); support it and turn torque off, then connect again"
    ]


@pytest.mark.parametrize(("fault", "limp"), [("reboot", True), ("voltage", False)])
def test_a_fault_while_lowering_to_configure_stops_start_up_naming_it(fault, limp):
    # A review: the fault list was cleared after the lowering, so a rebooted elbow was forgotten
    # and the session drove the arm on; a shoulder still holding had the joints under it let go.
    chain, clock, port = hold_raised(shipped_rig("hold"))
    t_restart = clock()
    failing = {1: 4, 0: 1}[limp]  # the elbow reboots; the shoulder keeps holding on its error
    calls = []

    def sleep(dt_s: float) -> None:
        calls.append(dt_s)
        if len(calls) == 60:  # part-way down
            chain.power_cycle(failing) if fault == "reboot" else chain.inject(failing, fault)
        clock.advance(dt_s)

    edited = with_narrower_elbow(shipped_rig("rest_then_off"))
    bus = DynamixelBus(edited, port_handler=port, sleep=sleep, lower_to_configure=True)
    started = []
    with (
        pytest.raises(BusError, match="faulted while lowering the arm to configure it") as info,
        bus,
    ):
        started.append(True)
    assert not started
    name = edited.servo_by_id(failing).joint
    assert str(info.value).startswith(name)
    drops = {e.servo_id for e in host_drops(chain, t_restart)}
    if limp:  # nothing hangs from a limp elbow that a joint at rest could not hold: all let go
        assert drops == {1, 2, 3, 5, 6, 7} and holding(chain) == []
    else:  # under a shoulder still up, nothing is let go
        assert drops == set() and holding(chain) == list(range(1, 8))


def test_rebooting_one_servo_on_request_leaves_the_others_under_the_policy():
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        raise_arm(bus, clock, chain, rig)
        chain.inject(6, "overload")
        with pytest.raises(ServoHardwareError):
            run_cycles(bus, clock, RAISED, 0.2)
        bus.reboot(6)
        t_reboot = clock()
    assert_every_host_drop_at_rest(chain, rig, t_reboot, set(range(1, 8)) - {6})


@pytest.mark.parametrize("phase_s", [0.0, 0.013, 0.031, 0.047, 0.062, 0.078, 0.094])
def test_a_reboot_is_found_within_200_ms_whenever_it_happens(phase_s):
    rig = shipped_rig("hold")
    chain, clock, port = virtual_rig(rig)
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance) as bus:
        bus.torque_on()
        run_cycles(bus, clock, {}, 0.5)
        run_cycles(bus, clock, {}, phase_s)
        t_reboot = clock()
        chain.power_cycle(3)
        with pytest.raises(ServoTorqueLost):
            run_cycles(bus, clock, {}, 1.0)
        assert clock() - t_reboot <= 0.2


@pytest.mark.parametrize("stall_s", [0.1, 1.0])
def test_a_bus_that_stalls_as_the_exit_begins_is_waited_for_then_the_arm_lowered(stall_s):
    # A review: the simulator stopped for 1.2 s just as Ctrl-C came. Each servo's watchdog
    # write failed twice, every servo was given up as unreachable, the move to rest found no
    # joint to move and called that success: exit 0, the arm holding 37° up, no word of it.
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    stalled = {"until": math.inf}

    def sleep(dt_s: float) -> None:  # the bus answers again once the stall is over
        clock.advance(dt_s)
        if clock() >= stalled["until"]:
            chain.clear_faults()

    with DynamixelBus(rig, port_handler=port, sleep=sleep) as bus:
        raise_arm(bus, clock, chain, rig)
        t_exit = clock()
        stalled["until"] = t_exit + stall_s
        for servo_id in range(1, 8):
            chain.inject(servo_id, "silent")
    assert_every_host_drop_at_rest(chain, rig, t_exit, set(range(1, 8)))
    assert holding(chain) == []


def test_a_bus_that_never_answers_at_exit_is_an_error_naming_the_joints_left_holding():
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    bus = DynamixelBus(rig, port_handler=port, sleep=clock.advance)
    with pytest.raises(BusError, match="did not answer at exit") as info, bus:
        raise_arm(bus, clock, chain, rig)
        t_exit = clock()
        for servo_id in range(1, 8):
            chain.inject(servo_id, "silent")
    assert "shoulder_flexion" in str(info.value) and "support" in str(info.value)
    assert host_drops(chain, t_exit) == [] and holding(chain) == list(range(1, 8))


def test_the_exit_paths_asking_again_is_bounded_in_wall_time(monkeypatch):
    # A review: on a dead bus each pass asks every servo with the rig's retries and reply
    # timeout; six passes took 5.5 s for two arms, and could take minutes with the largest
    # timeouts a rig file allows. Here each pass "takes" a second of wall time.
    import itertools

    import armik_hardware.torque_policy as policy

    ticks = itertools.count()
    monkeypatch.setattr(policy.time, "monotonic", lambda: float(next(ticks)))
    rig = shipped_rig("rest_then_off")
    chain, clock, port = virtual_rig(rig)
    bus = DynamixelBus(rig, port_handler=port, sleep=clock.advance)
    passes = []
    with pytest.raises(BusError, match="did not answer at exit"), bus:
        raise_arm(bus, clock, chain, rig)
        real = bus.disable_watchdog
        monkeypatch.setattr(bus, "disable_watchdog", lambda s=None: passes.append(1) or real(s))
        for servo_id in range(1, 8):
            chain.inject(servo_id, "silent")
    assert len(passes) == 1 + int(policy.EXIT_PATIENCE_S) < policy.EXIT_PASSES
    assert holding(chain) == list(range(1, 8))


@pytest.mark.parametrize(("policy", "holding_after"), [("off", [4]), ("hold", list(range(1, 8)))])
def test_every_policy_says_which_servos_did_not_answer_at_exit(policy, holding_after):
    # Reviews: with policy off, a servo that never answered at exit was left holding and the run
    # ended well, with one warning (the user had asked for a limp arm); hold ended "bus OK",
    # exit 0, though a servo that stopped answering may have lost power and hang limp.
    rig = shipped_rig(policy)
    chain, clock, port = virtual_rig(rig)
    bus = DynamixelBus(rig, port_handler=port, sleep=clock.advance)
    with pytest.raises(BusError, match="elbow_flexion did not answer at exit"), bus:
        raise_arm(bus, clock, chain, rig)
        chain.inject(4, "silent")
    assert holding(chain) == holding_after  # off: the others went limp, as asked
