"""The status line's bus words and the missed-deadline warning."""

from __future__ import annotations

import logging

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
