"""The teleop session loads the compiled IK loop before the servos' watchdog starts."""

from __future__ import annotations

import time

import pytest
from armik_hardware.errors import BusError

from armik.teleop import session
from armik.teleop.session import load_setup, run_session
from armik.teleop.sources import FilePoseSource


def test_a_slow_first_compile_is_announced_on_stderr(body, limits, monkeypatch, capfd):
    calls = []
    monkeypatch.setattr(session, "warm_up", lambda b, lim: (calls.append(b), time.sleep(0.3)))
    session.prepare_solver(body, limits, notice_after_s=0.05)
    assert calls == [body]
    assert capfd.readouterr().err.count("compiling the IK loop") == 1


def test_a_quick_warm_up_prints_nothing(body, limits, monkeypatch, capfd):
    monkeypatch.setattr(session, "warm_up", lambda b, lim: None)
    session.prepare_solver(body, limits, notice_after_s=0.2)
    time.sleep(0.3)  # past the notice time: a timer that was not cancelled would print now
    assert capfd.readouterr().err == ""


class _Bus:
    """Stands in for DynamixelBus: records when the session reaches the servos."""

    events: list[str]

    def __init__(self, *args, **kwargs):
        pass

    def __enter__(self):
        self.events.append("bus opened")
        raise BusError("stop here")

    def __exit__(self, *exc):
        return False


def test_the_session_warms_up_before_opening_the_bus_and_closes_on_interrupt(monkeypatch, tmp_path):
    events: list[str] = []
    _Bus.events = events
    monkeypatch.setattr(session, "DynamixelBus", _Bus)
    monkeypatch.setattr(session, "warm_up", lambda b, lim: events.append("warm up"))
    poses = tmp_path / "poses.jsonl"
    poses.write_text("")
    source = FilePoseSource(poses, time.monotonic)
    with pytest.raises(BusError):
        run_session(load_setup(), source, record=tmp_path / "rec.jsonl")
    assert events == ["warm up", "bus opened"]

    def interrupted(b, lim):
        raise KeyboardInterrupt

    monkeypatch.setattr(session, "warm_up", interrupted)
    source = FilePoseSource(poses, time.monotonic)
    closed = []
    monkeypatch.setattr(source, "close", lambda: closed.append(True))
    with pytest.raises(KeyboardInterrupt):
        run_session(load_setup(), source, record=tmp_path / "rec2.jsonl")
    assert closed == [True]  # the source is closed even when the warm-up is interrupted
