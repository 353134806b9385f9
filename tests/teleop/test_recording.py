from __future__ import annotations

import datetime as dt
import enum
import json
import logging
import math
from pathlib import Path

import numpy as np
import pytest

import armik
from armik.errors import InputError
from armik.teleop.pose import HandPose, pose_from_message
from armik.teleop.recording import (
    FORMAT_VERSION,
    RecordingError,
    RecordingWriter,
    config_hash,
    read_recording,
)

CONFIG = {"rate_hz": 100.0, "operator": {"scale": 1.0, "mirror": False}}
START = dt.datetime(2026, 12, 13, 4, 0, 0, tzinfo=dt.UTC)


class State(enum.Enum):
    ENGAGED = "engaged"


def cycle(i: int) -> dict[str, object]:
    return {
        "t_s": 0.01 * i,
        "state": State.ENGAGED,
        "raw": HandPose(0.01 * i, np.array([0.1, 0.2, 0.3]), np.eye(3)),
        "commanded_ticks": np.array([2048, 2050 + i], dtype=np.int32),
        "ik": {"converged": True, "iterations": np.int64(3), "error_mm": np.float64(0.5)},
        "present_ticks": None,
    }


def record(path: Path, n: int) -> None:
    with RecordingWriter(
        path, rig_name="default", rig_path="config/rig.toml", config=CONFIG, start_time=START
    ) as rec:
        for i in range(n):
            rec.write(cycle(i))
        assert rec.cycles == n


def test_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    record(path, 3)
    header, cycles = read_recording(path)
    assert header.version == FORMAT_VERSION
    assert header.armik_version == armik.__version__
    assert header.rig_name == "default" and header.rig_path == "config/rig.toml"
    assert header.config_sha256 == config_hash(CONFIG) and len(header.config_sha256) == 64
    assert header.start_time_utc == "2026-12-13T04:00:00+00:00"
    rows = list(cycles)
    assert len(rows) == 3 and not cycles.truncated
    assert rows[2]["commanded_ticks"] == [2048, 2052]
    assert rows[1]["state"] == "ENGAGED"
    assert rows[0]["ik"] == {"converged": True, "iterations": 3, "error_mm": 0.5}
    assert rows[0]["present_ticks"] is None
    raw = pose_from_message(rows[2]["raw"])  # raw poses replay as pose messages
    assert raw.t_s == pytest.approx(0.02)


def test_each_line_is_flushed_as_written(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    rec = RecordingWriter(path, rig_name="r", rig_path=None, config={}, start_time=START)
    rec.write(cycle(0))
    lines = path.read_text(encoding="utf-8").splitlines()  # read while still open
    assert len(lines) == 2 and json.loads(lines[1])["t_s"] == 0.0
    rec.close()


def test_config_hash_is_canonical() -> None:
    a = config_hash({"b": 1, "a": [1.0, 2.0]})
    assert a == config_hash({"a": np.array([1.0, 2.0]), "b": 1})
    assert a != config_hash({"b": 2, "a": [1.0, 2.0]})


@pytest.mark.parametrize(
    ("bad", "field"),
    [
        ({"x": math.nan}, "cycle.x"),
        ({"ik": {"err": np.float64("inf")}}, "cycle.ik.err"),
        ({"q": np.array([0.0, np.nan])}, "cycle.q[1]"),
        ({"s": {1, 2}}, "cycle.s"),
    ],
    ids=["nan", "inf-numpy", "nan-array", "set"],
)
def test_unrecordable_values_are_refused_and_nothing_written(
    tmp_path: Path, bad: dict[str, object], field: str
) -> None:
    path = tmp_path / "run.jsonl"
    with RecordingWriter(path, rig_name="r", rig_path=None, config={}) as rec:
        with pytest.raises(RecordingError, match=field.replace("[", r"\[").replace("]", r"\]")):
            rec.write(bad)
        assert rec.cycles == 0
    assert len(path.read_text(encoding="utf-8").splitlines()) == 1


def test_truncated_last_line_is_tolerated_and_reported(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "run.jsonl"
    record(path, 4)
    text = path.read_text(encoding="utf-8")
    path.write_text(text[: len(text) - 25], encoding="utf-8")  # crash mid-write of the last cycle
    caplog.set_level(logging.WARNING, logger="armik.teleop.recording")
    _, cycles = read_recording(path)
    rows = list(cycles)
    assert len(rows) == 3 and cycles.truncated
    assert any("truncated" in r.getMessage() for r in caplog.records)


def test_corrupt_middle_line_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    record(path, 3)
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    lines[2] = "{broken\n"
    path.write_text("".join(lines), encoding="utf-8")
    _, cycles = read_recording(path)
    with pytest.raises(RecordingError, match="line 3"):
        list(cycles)


def test_wrong_version_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    record(path, 1)
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    header = json.loads(lines[0])
    header["version"] = FORMAT_VERSION + 1
    path.write_text(json.dumps(header) + "\n" + "".join(lines[1:]), encoding="utf-8")
    with pytest.raises(RecordingError, match=f"version {FORMAT_VERSION + 1} is not supported"):
        read_recording(path)


@pytest.mark.parametrize(
    ("content", "words"),
    [("", "empty"), ('{"t": 0}\n', "not an armik recording"), ("nonsense\n", "not JSON")],
    ids=["empty", "pose-file", "garbage"],
)
def test_not_a_recording(tmp_path: Path, content: str, words: str) -> None:
    path = tmp_path / "x.jsonl"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(InputError, match=words):
        read_recording(path)


def test_a_recording_whose_reader_goes_away_is_lost_loudly(tmp_path):
    # A --record into a pipe whose reader closed: before, BrokenPipeError reached the command,
    # which took it for `armik ... | head` and exited 0 without a summary.
    import os

    from armik.errors import ArmikError, InputError
    from armik.teleop.recording import RecordingLost

    fifo = tmp_path / "run.jsonl"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    rec = RecordingWriter(fifo, rig_name="r", rig_path=None, config={})
    os.close(reader)
    with pytest.raises(RecordingLost, match="could not be written on") as info:
        rec.write({"t": 0.0})
    assert isinstance(info.value, ArmikError) and not isinstance(info.value, InputError)  # exit 1
    rec.close()  # and closing it after that is quiet


def test_the_end_line_says_how_the_session_ended_and_is_not_a_cycle(tmp_path: Path) -> None:
    from armik.teleop.states import LoopState, LoopSummary

    path = tmp_path / "run.jsonl"
    summary = LoopSummary(cycles=2, duration_s=0.02, final_state=LoopState.FAULT)
    summary.stop_reason, summary.fault = "servo fault", "ID 4 elbow_flexion: Overload"
    summary.hold_reasons = {"stale input": 1}
    summary.arms = {"left": LoopSummary(cycles=2, final_state=LoopState.HOLD)}
    rec = RecordingWriter(path, rig_name="r", rig_path=None, config={})
    rec.write(cycle(0))
    rec.write(cycle(1))
    rec.finish(summary, RuntimeError("port /dev/ttyUSB0 lost"))
    last = json.loads(path.read_text(encoding="utf-8").splitlines()[-1])
    assert set(last) == {"end"}
    _, cycles = read_recording(path)
    assert cycles.end is None  # not read yet
    assert len(list(cycles)) == 2 and cycles.cycles == 2
    end = cycles.end
    assert end is not None and end == last["end"]
    assert end["final_state"] == "FAULT" and end["stop_reason"] == "servo fault"
    assert end["fault"] == "ID 4 elbow_flexion: Overload" and end["cycles"] == 2
    assert end["duration_s"] == 0.02 and end["error"] == "port /dev/ttyUSB0 lost"
    assert end["arms"]["left"]["final_state"] == "HOLD"
    # Two arms: each arm's holds and clamps under "arms", none at the top (they read empty).
    assert "hold_reasons" not in end and "clamps" not in end
    assert end["arms"]["left"]["hold_reasons"] == {} and "clamps" in end["arms"]["left"]


def test_a_session_that_never_ran_its_loop_still_ends_its_recording(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    rec = RecordingWriter(path, rig_name="r", rig_path=None, config={})
    rec.finish(None, KeyboardInterrupt())  # no message: the exception's name
    _, cycles = read_recording(path)
    assert list(cycles) == []
    assert cycles.end == {
        "final_state": None, "stop_reason": None, "fault": None, "error": "KeyboardInterrupt"
    }  # fmt: skip


def test_a_version_1_recording_without_an_end_line_is_still_read(tmp_path: Path) -> None:
    path = tmp_path / "run.jsonl"
    record(path, 2)  # closed without finish: the file a crash leaves, in every version
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    header = json.loads(lines[0])
    header["version"] = 1
    path.write_text(json.dumps(header) + "\n" + "".join(lines[1:]), encoding="utf-8")
    found, cycles = read_recording(path)
    assert found.version == 1 and len(list(cycles)) == 2 and cycles.end is None


def test_finishing_a_lost_recording_is_quiet(tmp_path: Path) -> None:
    import os

    from armik.teleop.recording import RecordingLost

    fifo = tmp_path / "run.jsonl"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    rec = RecordingWriter(fifo, rig_name="r", rig_path=None, config={})
    os.close(reader)
    with pytest.raises(RecordingLost) as info:
        rec.write({"t": 0.0})
    rec.finish(None, info.value)  # the session's own error is the news, not a second one
    rec.finish(None, RuntimeError("later"))  # and a closed file is no error either


def test_an_end_line_naming_a_path_that_is_not_utf8_is_still_written(tmp_path: Path) -> None:
    # os.fsdecode of a non-UTF-8 file name keeps the byte as a lone surrogate: writing it as
    # UTF-8 raised UnicodeEncodeError out of the session's finally, over the session's error.
    path = tmp_path / "run.jsonl"
    rec = RecordingWriter(path, rig_name="r", rig_path=None, config={})
    port = b"/dev/tty\xff".decode(errors="surrogateescape")
    rec.finish(None, OSError(f"could not open port '{port}'"))
    _, cycles = read_recording(path)
    assert list(cycles) == [] and cycles.end is not None
    assert cycles.end["error"].startswith("could not open port '/dev/tty")


def test_a_one_arm_end_line_holds_its_holds_and_clamps() -> None:
    from armik.teleop.recording import session_end
    from armik.teleop.states import LoopSummary

    summary = LoopSummary(cycles=5, hold_reasons={"stale input": 2}, clamps={"elbow_flexion": 3})
    end = session_end(summary, None)["end"]
    assert end["hold_reasons"] == {"stale input": 2} and end["clamps"] == {"elbow_flexion": 3}
    assert "arms" not in end and end["error"] is None
