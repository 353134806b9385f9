"""The teleop session loads the compiled IK loop before the servos' watchdog starts."""

from __future__ import annotations

import time

from armik.teleop import session


def test_a_slow_first_compile_is_announced_on_stderr(body, limits, monkeypatch, capfd):
    calls = []
    monkeypatch.setattr(session, "warm_up", lambda b, lim: (calls.append(b), time.sleep(0.3)))
    session.prepare_solver(body, limits, notice_after_s=0.05)
    assert calls == [body]
    err = capfd.readouterr().err
    assert err.count("compiling the IK loop") == 1


def test_a_quick_warm_up_prints_nothing(body, limits, capfd):
    session.prepare_solver(body, limits, notice_after_s=5.0)  # the real one: cached by now
    time.sleep(0.05)
    assert capfd.readouterr().err == ""
