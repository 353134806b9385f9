"""The status line's bus words and the missed-deadline warning."""

from __future__ import annotations

import logging

import pytest
from armik_hardware.health import ServoHealthSnapshot

from armik.teleop.bus_watch import BusWatch, DeadlineWatch


def snapshot(timeouts=0, corrupt=0, status=0):
    return ServoHealthSnapshot(4, "elbow_flexion", 10, timeouts, corrupt, 0, 0, 0, 0, status, 0.0)


def test_a_lost_reply_is_named_then_forgotten():
    watch = BusWatch(window_s=2.0)
    assert watch.update(0.0, {"elbow_flexion": snapshot()}) == "bus OK"
    assert watch.update(0.5, {"elbow_flexion": snapshot(timeouts=2)}) == (
        "bus: ID 4 elbow_flexion 2 timeouts"
    )
    assert watch.update(1.5, {"elbow_flexion": snapshot(timeouts=2)}).startswith("bus: ID 4")
    assert watch.update(2.6, {"elbow_flexion": snapshot(timeouts=2)}) == "bus OK"  # not sticky
    assert "overload" in watch.update(3.0, {"elbow_flexion": snapshot(timeouts=2, status=0x20)})


def test_a_busy_machine_is_warned_about_once_per_window(caplog):
    watch = DeadlineWatch(window_s=5.0, threshold=0.01)
    with caplog.at_level(logging.WARNING):
        for k in range(1001):  # 10 s at 100 Hz, 3 % late
            watch.cycle(k * 0.01, missed=k % 33 == 0)
    assert watch.warnings == 2 and "missed" in caplog.text
    calm = DeadlineWatch()
    for k in range(1000):
        calm.cycle(k * 0.01, missed=k % 200 == 0)  # 0.5 %: no warning
    assert calm.warnings == 0


def test_pace_sleeps_to_the_deadline_or_starts_afresh_after_a_late_cycle():
    now, slept = [0.0], []
    watch = DeadlineWatch()

    def sleep(dt):
        slept.append(dt)
        now[0] += dt

    now[0] = 0.004  # the cycle's work took 4 ms of a 10 ms period
    assert watch.pace(lambda: now[0], sleep, 0.010, 0.010) == (0.020, False)
    assert slept == [pytest.approx(0.006)] and now[0] == pytest.approx(0.010)
    now[0] = 0.035  # 15 ms late: no sleep, the next deadline a period from now, not 0.030
    assert watch.pace(lambda: now[0], sleep, 0.020, 0.010) == (pytest.approx(0.045), True)
    assert len(slept) == 1


def test_the_summary_row_totals_the_session_per_servo():
    from armik.teleop.bus_watch import bus_totals

    assert bus_totals({"elbow_flexion": snapshot()}) == "OK: 10 replies, none lost or garbled"
    row = bus_totals({"elbow_flexion": snapshot(timeouts=2, corrupt=1)})
    assert row == "ID 4 elbow_flexion: 2 timeouts, 1 corrupt (of 10 replies)"


def test_a_session_with_garbled_replies_names_the_servo_in_the_summary(tmp_path):
    from armik_hardware.sim import ManualClock, sim_port_handler
    from armik_hardware.sim.rig_chain import chain_from_rig

    from armik.teleop.motions import MOTIONS
    from armik.teleop.session import load_setup, run_session
    from armik.teleop.sources import MotionSource
    from armik.teleop.status import summary_table

    setup = load_setup()
    clock = ManualClock()
    chain = chain_from_rig(setup.rig, clock=clock)

    class GarbleOnce(MotionSource):
        """The figure-eight; at its 20th pose, ID 5 garbles its next three replies."""

        polls = 0

        def poll(self):
            self.polls += 1
            if self.polls == 20:
                chain.inject(5, "corrupt", count=3)
            return super().poll()

    source = GarbleOnce(MOTIONS["figure8"], clock, duration_s=0.5)
    summary = run_session(setup, source, port_handler=sim_port_handler(chain), clock=clock,
                          sleep=clock.advance)  # fmt: skip
    row = [line for line in summary_table(summary).splitlines() if line.startswith("bus ")]
    assert len(row) == 1 and "ID 5 " in row[0] and "3 corrupt" in row[0], summary.bus


def test_a_status_printer_writes_to_the_stderr_of_now_not_of_import(monkeypatch):
    # Its default stream was sys.stderr as bound when the module was imported: run in-process
    # after that stream was swapped and closed (pytest's capture), it failed with "I/O operation
    # on closed file" and the teleop command reported an internal error.
    import io
    import sys

    from armik.teleop.states import LoopState, LoopStatus
    from armik.teleop.status import StatusPrinter

    now = io.StringIO()
    monkeypatch.setattr(sys, "stderr", now)
    printer = StatusPrinter()
    printer(LoopStatus(LoopState.ENGAGED, "following", 100.0, 1.0, (), True, 10))
    printer.finish()
    assert "ENGAGED" in now.getvalue()


def test_the_status_printer_falls_silent_on_a_terminal_that_closed():
    # After SIGHUP every write to the gone terminal fails with EIO: the loop and its exit path
    # (lowering the arm) must go on; before, the notice raised and the arm was left mid-pose.
    import io

    from armik.teleop.states import LoopState, LoopStatus
    from armik.teleop.status import StatusPrinter

    class GoneTerminal(io.StringIO):
        writes = 0

        def write(self, text):
            GoneTerminal.writes += 1
            raise OSError(5, "Input/output error")

    printer = StatusPrinter(GoneTerminal())
    printer(LoopStatus(LoopState.ENGAGED, "following", 100.0, 1.0, (), True, 10))
    printer.note("lowering the arm to rest (5.3 s), then torque off")  # no raise
    printer.finish()
    assert GoneTerminal.writes == 1  # then silent: nothing more is tried
