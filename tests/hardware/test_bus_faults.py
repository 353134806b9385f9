"""DynamixelBus fault handling against injected simulator faults (hardware/bus.py, servo_io.py)."""

from __future__ import annotations

import math
import time

import pytest
from armik_hardware.bus import DynamixelBus
from armik_hardware.errors import (
    BusError,
    CommError,
    PortLost,
    ServoFault,
    ServoHardwareError,
    ServoNotResponding,
    ServoWatchdogTripped,
)
from armik_hardware.health import ServoHealth, hardware_error_words, status_error_text
from armik_hardware.rig import JOINT_NAMES, BusSpec, Rig, ServoSpec, TorquePolicy
from armik_hardware.sim import ManualClock, make_chain, sim_port_handler
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS


def make_bus(policy="off", **bus):
    servos = tuple(
        ServoSpec(j, i + 1, "xm430-w350", -1.0, 1.0, 2.0) for i, j in enumerate(JOINT_NAMES)
    )
    rig = Rig(servos=servos, bus=BusSpec(**bus), torque=TorquePolicy(policy))
    clock = ManualClock()
    chain = make_chain(
        range(1, 8), clock=clock, initial={i: {"Present_Position": 2048} for i in range(1, 8)}
    )
    bus_ = DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance)
    return bus_, chain, clock


def bus_port(chain):
    return sim_port_handler(chain)


def cycle(bus, clock, dt=0.01):
    bus.write_goals({"elbow_flexion": 0.1}, dt_s=dt)
    clock.advance(dt)
    return bus.read_present()


@pytest.mark.parametrize(
    ("status", "words"),
    [
        (0x00, ()),
        (0x20, ("overload",)),
        (0x24, ("overheating", "overload")),
        (0x01, ("input voltage",)),
        (0x18, ("motor encoder", "electrical shock")),
        (0x80, ("bit 7",)),
    ],
    ids=["none", "overload", "overheat+overload", "voltage", "encoder+shock", "unknown"],
)
def test_hardware_error_words(status, words):
    assert hardware_error_words(status) == words


def test_status_error_text():
    assert status_error_text(0x00) == "ok"
    assert status_error_text(0x80) == "alert"
    assert status_error_text(0x86) == "data limit error, alert"


def test_silent_servo_raises_naming_it_within_a_bounded_time():
    bus, chain, clock = make_bus(rx_timeout_s=0.02, comm_fault_timeout_s=0.1, retries=1)
    with bus:
        bus.torque_on()
        cycle(bus, clock)
        chain.inject(4, "silent")
        t0, wall0 = clock(), time.perf_counter()
        state = cycle(bus, clock)
        # the chain stalls behind ID 4; per-servo reads rescue 5..7 and name the culprit
        assert state.stale == ("elbow_flexion",)
        with pytest.raises(ServoNotResponding) as info:
            for _ in range(20):
                cycle(bus, clock)
        err = info.value
        assert (err.servo_id, err.joint) == (4, "elbow_flexion")
        assert "servo ID 4 (elbow_flexion) not answering" in str(err)
        assert "There is no status packet" in str(err)
        # budget 0.1 s + one cycle's worst case: 3 timed-out reads of 20 ms + 10 ms period
        assert 0.1 <= clock() - t0 <= 0.1 + 0.1
        assert time.perf_counter() - wall0 < 2.0
        assert bus.health()["elbow_flexion"].timeouts >= 3
        assert bus.faulted.keys() == {"elbow_flexion"}
    assert chain.servo(1).read("Torque_Enable") == 0  # exit path still reached the others
    # and left the faulty servo alone: the policy ("off") was not even tried on it
    assert [e.servo_id for e in chain.torque_events() if not e.enabled] == [1, 2, 3, 5, 6, 7]


def test_overload_is_decoded_to_words():
    bus, chain, clock = make_bus()
    with bus:
        bus.torque_on()
        cycle(bus, clock)
        chain.inject(5, "overload")
        with pytest.raises(ServoHardwareError) as info:
            cycle(bus, clock)
        err = info.value
        assert (err.servo_id, err.joint, err.status, err.words) == (
            5,
            "forearm_pronation",
            0x20,
            ("overload",),
        )
        assert "hardware error 0x20: overload" in str(err)
        assert "reboot" in str(err)
        assert bus.health()["forearm_pronation"].alerts >= 1


@pytest.mark.parametrize(
    ("fault", "holds"),
    [("overload", False), ("voltage", True)],  # the factory Shutdown mask 0x34 leaves voltage out
)
def test_a_hardware_error_says_whether_the_servo_still_holds_as_the_servo_does(fault, holds):
    # A review: an input-voltage error read "the servo has shut its torque off ... power cycle",
    # while the servo kept holding the shoulder at 41°: following that advice drops the arm.
    bus, chain, clock = make_bus()
    with bus:
        bus.torque_on()
        cycle(bus, clock)
        chain.inject(2, fault)
        with pytest.raises(ServoHardwareError) as info:
            cycle(bus, clock)
        torque_on = chain.servo(2).read("Torque_Enable") == 1  # the simulator's own word
        assert torque_on is holds
        assert info.value.holding is holds
        message = str(info.value)
        assert ("still holds" in message and "support the arm" in message) is holds
        assert ("shut its torque off" in message) is not holds


def test_hardware_error_found_by_the_periodic_poll(monkeypatch):
    bus, chain, clock = make_bus(health_poll_s=0.05)
    with bus:
        bus.torque_on()
        # A firmware that latches register 70 without flagging the alert bit: only the periodic
        # poll of Hardware_Error_Status (one servo per cycle) can find it.
        servo = chain.servo(2)
        plain = servo.error_byte
        monkeypatch.setattr(servo, "error_byte", lambda code=0: plain(code) & 0x7F)
        chain.inject(2, "voltage")
        n = 0
        with pytest.raises(ServoHardwareError, match="input voltage") as info:
            for n in range(1, 30):  # noqa: B007 -- n is read after the loop
                cycle(bus, clock)
        assert info.value.servo_id == 2
        assert n <= 7  # every servo is polled within 7 cycles once due
        assert bus.health()["shoulder_abduction"].alerts == 0


def test_corrupt_reply_is_counted_and_retried():
    bus, chain, clock = make_bus(retries=1)
    with bus:
        bus.torque_on()
        cycle(bus, clock)
        chain.inject(3, "corrupt", count=1)
        state = cycle(bus, clock)
        assert state.stale == ()
        h = bus.health()["shoulder_rotation"]
        assert (h.corrupt, h.retries, h.timeouts) == (1, 1, 0)
        assert state.positions_rad["shoulder_rotation"] == pytest.approx(0.0, abs=1e-3)


def test_dropped_reply_is_rescued_by_a_per_servo_read_without_retries():
    bus, chain, clock = make_bus(retries=0)
    with bus:
        bus.torque_on()
        chain.inject(6, "drop", count=1)
        state = cycle(bus, clock)
        assert state.stale == ()
        h = bus.health()["wrist_flexion"]
        assert (h.timeouts, h.retries) == (1, 0)


def test_transient_silence_is_stale_not_a_fault():
    bus, chain, clock = make_bus(comm_fault_timeout_s=0.2)
    with bus:
        bus.torque_on()
        chain.inject(7, "silent")
        state = cycle(bus, clock)
        assert state.stale == ("wrist_abduction",)
        assert math.isfinite(state.positions_rad["wrist_abduction"])  # last good value
        chain.clear_faults(7)
        state = cycle(bus, clock)
        assert state.stale == ()


def test_garbage_before_a_reply_is_skipped():
    bus, chain, clock = make_bus()
    with bus:
        bus.torque_on()
        chain.inject(2, "garbage", count=1)
        state = cycle(bus, clock)
        assert state.stale == ()


def test_watchdog_trip_after_a_stalled_loop_is_reported():
    bus, chain, clock = make_bus(watchdog_timeout_s=0.1)
    with bus:
        bus.torque_on()
        cycle(bus, clock)
        clock.advance(0.3)  # the host stalls for 300 ms: every servo's watchdog trips
        with pytest.raises(ServoWatchdogTripped) as info:
            bus.write_goals({"elbow_flexion": 0.2})
        assert info.value.servo_ids == tuple(range(1, 8))
        assert "bus watchdog tripped on ID 1 (shoulder_flexion)" in str(info.value)
    # the exit path cleared the trips, then applied the policy ("off") to every servo
    assert [s.read("Bus_Watchdog") for s in chain.servos] == [0] * 7
    assert chain.servo(4).read("Torque_Enable") == 0


def test_a_gap_shorter_than_the_watchdog_is_fine():
    bus, chain, clock = make_bus(watchdog_timeout_s=0.2)
    with bus:
        bus.torque_on()
        cycle(bus, clock)
        clock.advance(0.12)
        sent = bus.write_goals({"elbow_flexion": 0.2})
        assert sent["elbow_flexion"].sent_ticks == chain.servo(4).read("Goal_Position")


def test_a_late_reply_is_not_read_as_the_next_answer():
    bus, chain, clock = make_bus(rx_timeout_s=0.01)
    with bus:
        bus.torque_on()
        for _ in range(30):
            cycle(bus, clock)
        chain.inject(3, "latency", count=1, latency_s=0.05)
        cycle(bus, clock)
        for _ in range(10):
            state = cycle(bus, clock)
        assert state.stale == ()
        assert state.positions_rad["elbow_flexion"] == pytest.approx(0.1, abs=2e-3)
        assert state.positions_rad["shoulder_rotation"] == pytest.approx(0.0, abs=2e-3)
        assert bus.health()["shoulder_rotation"].timeouts >= 1


def test_explicit_reboot_clears_a_shutdown_and_the_bus_can_resume():
    bus, chain, clock = make_bus()
    with bus:
        bus.torque_on()
        chain.inject(5, "overload")
        with pytest.raises(ServoHardwareError):
            cycle(bus, clock)
        assert bus.hardware_errors()["forearm_pronation"] == ("overload",)
        bus.reboot(5)  # only ever on request: nothing in the bus reboots by itself
        clock.advance(0.05)
        assert bus.faulted.keys() == {"forearm_pronation"}  # left alone from here on
        assert bus.torque_enabled  # the others are still held, and the exit path still acts
        state = cycle(bus, clock)
        assert state.stale == ()
    assert chain.servo(5).read("Hardware_Error_Status") == 0
    again = DynamixelBus(bus.rig, port_handler=bus_port(chain), sleep=clock.advance)
    with again:  # connecting again drives it
        again.torque_on()
        state = cycle(again, clock)
        assert state.stale == () and again.hardware_errors()["forearm_pronation"] == ()


@pytest.mark.parametrize("latency_s", [0.0105, 0.012, 0.015, 0.019, 0.0199])
@pytest.mark.parametrize("late_replies", [1, 2, 3])
@pytest.mark.parametrize("retries", [1, 2])
def test_a_reply_that_beats_only_the_retry_leaves_no_stale_answer(latency_s, late_replies, retries):
    # The first attempt times out, its late reply answers the retry, and the retry's own reply
    # (late too, when the servo stays slow) comes after it: it must not be taken for the answer
    # to the next read of the same size.
    bus, chain, clock = make_bus(rx_timeout_s=0.01, retries=retries)
    with bus:
        limits = bus._tables[3]
        low, high = limits["Min_Position_Limit"], limits["Max_Position_Limit"]
        want_low, want_high = bus.io.read(3, low)[0], bus.io.read(3, high)[0]
        assert want_low != want_high
        for _ in range(3):
            chain.inject(3, "latency", count=late_replies, latency_s=latency_s)
            assert bus.io.read(3, low)[0] == want_low
            assert bus.io.read(3, high)[0] == want_high
            assert bus.io.read(3, low)[0] == want_low
        assert bus.health()["shoulder_rotation"].timeouts >= 3


def test_a_port_that_vanishes_is_a_fault_naming_it_not_an_os_error(caplog):
    # An unplugged adapter (or a simulator that died) makes pyserial and termios raise OS errors
    # inside the SDK; they must end the session like a servo fault, exit path included.
    import termios

    bus, chain, clock = make_bus()
    with pytest.raises(PortLost) as info, bus:
        bus.torque_on()
        cycle(bus, clock)
        port = bus.io.port

        def gone(*args):
            raise termios.error(5, "Input/output error")

        def unplugged(*args):
            raise OSError(5, "Input/output error")

        port.ser.reset_input_buffer = gone
        port.ser.write = unplugged
        port.ser.read = unplugged
        cycle(bus, clock)
    assert isinstance(info.value, ServoFault)
    assert str(info.value).startswith("the port sim://chain failed (Input/output error)")
    assert "torque policy on exit failed: the port sim://chain failed" in caplog.text


def test_an_os_error_that_is_not_the_port_stays_what_it_is():
    # A bug (here: a missing file) must not be dressed up as an unplugged adapter.
    bus, chain, clock = make_bus()
    with pytest.raises(FileNotFoundError), bus:
        bus.torque_on()

        def broken(*args):
            raise FileNotFoundError(2, "No such file or directory", "/nonexistent/table")

        bus.io.port.ser.write = broken
        cycle(bus, clock)


def test_watchdogs_that_trip_while_torque_comes_on_are_reported_not_fed_goals():
    # A host that stalls right after arming the watchdogs (before the first goal): torque_on's
    # check of the watchdog finds the trips and says so, instead of streaming goals into them.
    bus, chain, clock = make_bus(rx_timeout_s=0.02, retries=1, watchdog_timeout_s=0.1)
    with bus:
        real_sync_write = bus.io.sync_write

        def stall_after_arming(reg, values):
            real_sync_write(reg, values)
            if reg.name == "Bus_Watchdog" and set(values.values()) == {5}:
                clock.advance(0.15)

        bus.io.sync_write = stall_after_arming
        with pytest.raises(ServoWatchdogTripped) as info:
            bus.torque_on()
        bus.io.sync_write = real_sync_write
        tripped = [s.id for s in chain.servos if s.watchdog_tripped]
        assert tripped == list(range(1, 8))
        assert info.value.servo_ids == tuple(tripped)


def test_torque_on_after_a_watchdog_trip_resumes_without_a_jump():
    # The recovery the trip's message names: torque_on() clears the watchdog before the goals,
    # which a tripped servo would refuse (Data Range Error, invisible to a sync write).
    bus, chain, clock = make_bus(watchdog_timeout_s=0.1)
    with bus:
        bus.torque_on()
        cycle(bus, clock)
        clock.advance(0.3)
        with pytest.raises(ServoWatchdogTripped, match="torque_on\\(\\) clears it to resume"):
            bus.write_goals({"elbow_flexion": 0.2})
        held = chain.servo(4).present_position_ticks
        bus.torque_on()
        assert not any(s.watchdog_tripped for s in chain.servos)
        assert chain.servo(4).read("Goal_Position") == held  # goal = present: no jump
        for _ in range(30):
            cycle(bus, clock)
        assert chain.servo(4).present_position_ticks > held + 20  # follows goals again


def test_a_slow_health_poll_is_warned_about(caplog):
    import logging

    bus, chain, clock = make_bus(health_poll_s=1.0)
    with caplog.at_level(logging.WARNING), bus:
        pass
    assert "health_poll_s = 1 s" in caplog.text and "limp" in caplog.text
    quiet, _, _ = make_bus(health_poll_s=0.1)
    caplog.clear()
    with caplog.at_level(logging.WARNING), quiet:
        pass
    assert "health_poll_s" not in caplog.text


def test_a_servo_whose_latest_reply_was_good_is_not_silent_however_long_ago():
    # A host too busy to poll (the loop not scheduled for 0.3 s after a good reply) is not a
    # servo that stopped answering; a failure after the good reply is, timed from that reply.
    health = ServoHealth(4, "elbow_flexion", now_s=0.0)
    health.record(COMM_SUCCESS, 0, now_s=1.0)
    assert health.silent_s(1.3) == 0.0
    health.record(COMM_RX_TIMEOUT, 0, now_s=1.3)
    assert health.silent_s(1.35) == pytest.approx(0.35)
    health.record(COMM_SUCCESS, 0, now_s=1.4)
    assert health.silent_s(2.0) == 0.0


@pytest.mark.parametrize(("fault", "still_holds"), [("silent", True), ("overload", False)])
def test_a_servo_lost_while_lowering_is_reported_and_left_as_the_fault_left_it(fault, still_holds):
    # Seen from the simulator: the elbow is lowered and let go at rest; the wrist servo faults
    # half-way down and armik sends it nothing more. Silent, it keeps its torque and last goal;
    # overloaded, it shut its torque off itself: the message claimed "torque on" for both.
    servos = tuple(
        ServoSpec(j, i + 1, "xm430-w350", -1.0, 1.0, 2.0) for i, j in enumerate(JOINT_NAMES)
    )
    rest = tuple(
        (j, {"elbow_flexion": 0.5, "wrist_flexion": -0.5}.get(j, 0.0)) for j in JOINT_NAMES
    )
    rig = Rig(
        servos=servos,
        bus=BusSpec(rx_timeout_s=0.02, comm_fault_timeout_s=0.1, retries=1),
        torque=TorquePolicy("rest_then_off", rest_rad=rest, rest_timeout_s=3.0),
    )
    clock = ManualClock()
    chain = make_chain(
        range(1, 8), clock=clock, initial={i: {"Present_Position": 2048} for i in range(1, 8)}
    )
    sleeps = []

    def sleep(dt):
        sleeps.append(dt)
        if len(sleeps) == 30:  # part-way through the move to rest
            chain.inject(6, fault)
        clock.advance(dt)

    with (
        pytest.raises(BusError, match=r"wrist_flexion faulted while moving to rest") as info,
        DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=sleep) as bus,
    ):
        bus.torque_on()
        cycle(bus, clock)
    said = str(info.value)
    assert "torque on" not in said.split("kept holding")[0] and "support it" in said
    # at rest, let go only under a limp wrist: above one that may hold it bent, kept holding
    assert (chain.servo(4).read("Torque_Enable") == 1) is still_holds
    assert abs(chain.servo(4).read("Present_Position") - 2374) <= 23
    assert (chain.servo(6).read("Torque_Enable") == 1) is still_holds  # never sent torque off
    assert 1722 < chain.servo(6).read("Present_Position") < 2048  # stopped on the way
    # what hangs from a wrist that may still hold it bent is kept holding; under a limp one, not
    assert (chain.servo(7).read("Torque_Enable") == 1) is still_holds
    assert ("elbow_flexion, forearm_pronation, wrist_abduction kept holding" in said) is still_holds


def test_every_servo_silent_is_the_bus_named_by_its_port_not_one_servo():
    # Before, a simulator killed mid-run (or a bus without power) was reported as "servo ID 11
    # not answering": the first of the silent servos, not the port they all hang on.
    bus, chain, clock = make_bus(rx_timeout_s=0.02, comm_fault_timeout_s=0.1, retries=1)
    with pytest.raises(PortLost, match="no servo on it has answered for"), bus:
        bus.torque_on()
        cycle(bus, clock)
        for servo_id in range(1, 8):
            chain.inject(servo_id, "silent")
        for _ in range(40):
            cycle(bus, clock)


def test_a_torque_off_that_fails_still_names_the_joints_kept_holding():
    # Two arms on one bus. The left shoulder's abduction servo faulted and may still hold (an
    # input-voltage error keeps torque on): its arm stays holding at rest. The right arm's
    # shoulder goes silent just before its torque off: the error said only "torque off failed",
    # and the joints left holding were named nowhere.
    from armik_hardware.torque_policy import move_to_rest, release_at_rest

    arms = (("right", 1), ("left", 11))
    servos = tuple(
        ServoSpec(f"{arm}.{j}", first + i, "xm430-w350", -1.0, 1.0, 2.0)
        for arm, first in arms
        for i, j in enumerate(JOINT_NAMES)
    )
    rest = TorquePolicy("rest_then_off", rest_rad=tuple((s.joint, 0.0) for s in servos))
    rig = Rig(servos=servos, bus=BusSpec(rx_timeout_s=0.02, retries=1), torque=rest)
    clock = ManualClock()
    ids = [s.id for s in servos]
    chain = make_chain(ids, clock=clock, initial={i: {"Present_Position": 2048} for i in ids})
    bus = DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance)
    bus.connect()
    bus.torque_on()
    bus.mark_faulted([rig.servo_by_id(12)], "input voltage error", limp=False)
    outcome = move_to_rest(bus)
    assert outcome.arrived
    chain.inject(1, "silent")
    with pytest.raises(CommError, match="torque off failed") as info:
        release_at_rest(bus, outcome)
    said = str(info.value)
    assert "left.elbow_flexion" in said.split("kept holding at rest")[0]
    assert "left.shoulder_abduction in the same arm may still hold" in said
    assert [chain.servo(i).read("Torque_Enable") for i in (11, *range(13, 18))] == [1] * 6
    assert [chain.servo(i).read("Torque_Enable") for i in range(2, 8)] == [0] * 6


def test_a_failed_read_keeps_the_servo_and_the_sdks_result_on_the_error():
    # STYLE §4: CommError carries the SDK's result code and text as attributes, not only words.
    bus, chain, clock = make_bus(rx_timeout_s=0.02, retries=1)
    with bus:
        chain.inject(4, "silent")
        spec = next(s for s in bus.rig.servos if s.id == 4)
        with pytest.raises(CommError) as info:
            bus.io.read(4, bus._reg(spec, "Present_Position"))
        err = info.value
        assert (err.servo_id, err.result_code) == (4, COMM_RX_TIMEOUT)
        assert err.result_text == "There is no status packet!"
        assert str(err).startswith("servo ID 4: reading Present_Position failed 2 times")
