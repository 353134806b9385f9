from __future__ import annotations

import json
import logging
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from armik.errors import InputError
from armik.teleop.motions import MOTIONS
from armik.teleop.pose import HandPose
from armik.teleop.sources import (
    FilePoseSource,
    MotionSource,
    UdpPoseSource,
    source_from_spec,
)

from .conftest import FakeClock, some

LOOPBACK = "127.0.0.1"
Udp = tuple[UdpPoseSource, socket.socket]


def msg(t: float, x: float = 0.0, **extra: object) -> str:
    body = {"t": t, "position": [x, 0.2, -0.1], "orientation": {"quat_wxyz": [1, 0, 0, 0]}}
    body.update(extra)
    return json.dumps(body)


@pytest.fixture
def udp() -> Iterator[tuple[UdpPoseSource, socket.socket]]:
    source = UdpPoseSource(LOOPBACK, 0)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    yield source, sender
    sender.close()
    source.close()


def poll_until(source: UdpPoseSource, want_received: int, timeout_s: float = 1.0) -> list[HandPose]:
    """Poll (bounded) until `want_received` datagrams were read; returns the poses seen."""
    poses: list[HandPose] = []
    deadline = time.monotonic() + timeout_s
    while source.stats().received < want_received and time.monotonic() < deadline:
        pose = source.poll()
        if pose is not None:
            poses.append(pose)
        else:
            time.sleep(0.001)
    pose = source.poll()
    if pose is not None:
        poses.append(pose)
    return poses


def test_udp_binds_loopback_on_an_ephemeral_port(udp: Udp) -> None:
    source, _ = udp
    host, port = source.address
    assert host == LOOPBACK and port > 0
    assert source.poll() is None  # non-blocking, nothing there
    assert not source.exhausted


def test_udp_listens_and_sends_on_ipv6_loopback_too(clock: FakeClock) -> None:
    # A review: udp://[::1]:PORT failed ("Address family ... not supported", exit 2) while zmq
    # and webxr took IPv6; send-test could not reach it either.
    from armik.teleop.send_test import send_motion, udp_address

    source = source_from_spec("udp://[::1]:0", clock)
    try:
        assert source.name.startswith("udp://[::1]:")
        report = send_motion(MOTIONS["figure8"], udp_address(source.name), seconds=0.05)
        assert report.sent > 0 and report.refused == 0
        assert poll_until(source, 1) != []
    finally:
        source.close()


def test_udp_receives_and_keeps_only_the_newest(udp: Udp) -> None:
    source, sender = udp
    for i in range(5):
        sender.sendto(msg(float(i), x=0.01 * i).encode(), source.address)
    time.sleep(0.01)
    poses = poll_until(source, 5)
    assert poses[-1].t_s == 4.0
    np.testing.assert_allclose(poses[-1].position_m, [0.04, 0.2, -0.1])
    stats = source.stats()
    assert stats.received == 5 and stats.dropped == 0
    assert stats.superseded == 5 - len(poses)


def test_udp_drops_bad_and_oversized_messages_and_logs_once(
    udp: Udp, caplog: pytest.LogCaptureFixture
) -> None:
    source, sender = udp
    bad = [b"not json", msg(1.0).replace("1.0", "NaN").encode(), b'{"t": 1}', b"x" * 5000]
    caplog.set_level(logging.WARNING, logger="armik.teleop.sources")
    for data in bad:
        sender.sendto(data, source.address)
    assert poll_until(source, 4) == []
    assert source.stats().dropped == 4
    sender.sendto(msg(2.0).encode(), source.address)
    poses = poll_until(source, 5)
    assert [p.t_s for p in poses] == [2.0]
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1
    assert "dropped" in warnings[0].getMessage()
    source.close()
    assert "dropped 4 of 5" in caplog.records[-1].getMessage()


def test_udp_newest_valid_wins_over_a_newer_bad_one(udp: Udp) -> None:
    source, sender = udp
    sender.sendto(msg(1.0).encode(), source.address)
    sender.sendto(msg(2.0).encode(), source.address)
    sender.sendto(b"garbage", source.address)
    time.sleep(0.01)
    poses = poll_until(source, 3)
    assert poses[-1].t_s == 2.0
    assert source.stats().dropped == 1


def test_udp_parses_few_malformed_datagrams_a_poll_however_many_came(
    udp: Udp, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    # A user's trial: 256 malformed 4 KB datagrams a poll took 50-100 ms to parse, the bus
    # watchdog's whole budget; the loop faulted.
    from armik.teleop import source_base

    source, sender = udp
    parsed: list[int] = []
    real = type(source)._parse
    monkeypatch.setattr(
        type(source), "_parse", lambda self, data: parsed.append(1) or real(self, data)
    )
    caplog.set_level(logging.WARNING, logger="armik.teleop.sources")
    sender.sendto(msg(1.0).encode(), source.address)  # a valid pose behind the flood
    for _ in range(60):  # small: the kernel's buffer must hold them all
        sender.sendto(b"[" + b"1.5," * 100 + b"1.5]", source.address)
    time.sleep(0.05)
    assert source.poll() is None  # the valid pose lies behind the newest 16, all malformed
    assert len(parsed) == source_base.MAX_PARSES_PER_POLL
    assert source.stats().received == 61 and source.stats().dropped == 61
    said = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("45 datagrams dropped unread behind the 16 newest" in m for m in said), said
    sender.sendto(msg(2.0).encode(), source.address)
    assert [p.t_s for p in poll_until(source, 1)] == [2.0]


def test_a_malformed_datagram_after_unread_ones_is_still_said(
    udp: Udp, caplog: pytest.LogCaptureFixture
) -> None:
    # The first malformed message is said at warning level; it had been kept quiet once unread
    # drops (a burst of one hand's poses behind the parse cap) had counted first.
    from armik.teleop.source_base import keep_newest_per_arm

    source, sender = udp
    keep_newest_per_arm(source)
    caplog.set_level(logging.WARNING, logger="armik.teleop.sources")
    for k in range(30):
        sender.sendto(msg(k / 100.0, arm="right").encode(), source.address)
    time.sleep(0.05)
    assert source.poll() is not None and source.stats().dropped == 14  # 30 - 16 parsed
    sender.sendto(b"not json", source.address)
    time.sleep(0.02)
    assert source.poll() is None
    said = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("dropped unread behind the 16 newest" in m for m in said), said
    assert any("dropped datagram: message: not valid JSON" in m for m in said), said


def test_udp_port_in_use_is_an_input_error(udp: Udp) -> None:
    source, _ = udp
    with pytest.raises(InputError, match="cannot listen"):
        UdpPoseSource(LOOPBACK, source.address[1])


def write_lines(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_file_replays_in_real_time_with_a_fake_clock(tmp_path: Path, clock: FakeClock) -> None:
    path = write_lines(tmp_path / "poses.jsonl", [msg(10.0), msg(10.1), msg(10.2), msg(10.5)])
    source = FilePoseSource(path, clock)
    assert some(source.poll()).t_s == 10.0  # the first line is due at once
    assert source.poll() is None
    clock.advance(0.05)
    assert source.poll() is None
    clock.advance(0.06)  # 0.11 s: line 2 due
    assert some(source.poll()).t_s == 10.1
    clock.advance(0.3)  # 0.41 s: line 3 due, line 4 not yet
    assert some(source.poll()).t_s == 10.2
    assert not source.exhausted
    clock.advance(0.1)
    assert some(source.poll()).t_s == 10.5
    assert source.exhausted
    assert source.poll() is None
    assert source.stats().received == 4
    source.close()


def test_file_skips_to_the_newest_due_line(tmp_path: Path, clock: FakeClock) -> None:
    path = write_lines(tmp_path / "p.jsonl", [msg(0.01 * i) for i in range(10)])
    with FilePoseSource(path, clock) as source:
        source.poll()
        clock.advance(0.055)
        assert some(source.poll()).t_s == pytest.approx(0.05)
        assert source.stats().superseded == 4


def test_file_plays_a_clock_that_went_back_or_jumped_on_without_a_burst_or_a_stall(
    tmp_path: Path, clock: FakeClock, caplog: pytest.LogCaptureFixture
) -> None:
    # A review: a sender restarted (t back to 0) came as one burst, and a t of 1e9 stalled the
    # replay for good, the session holding on stale input.
    times = [5.0, 5.1, 0.0, 0.1, 1e9, 1e9 + 0.1]
    source = FilePoseSource(write_lines(tmp_path / "p.jsonl", [msg(t) for t in times]), clock)
    due, start = [], clock.t
    for _ in range(3000):  # 30 s in 10 ms steps
        pose = source.poll()
        if pose is not None:
            due.append((pose.t_s, round(clock.t - start, 2)))
        clock.advance(0.01)
    assert [t for t, _ in due] == [5.0, 0.0, 0.1, 1e9, 1e9 + 0.1]
    assert [at for _, at in due] == pytest.approx([0.0, 0.1, 0.2, 10.2, 10.3], abs=0.011)
    assert source.exhausted and source.stats().superseded == 1  # 5.1 and 0.0, due together
    said = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert any("line 3: t goes back 5.1 s" in m for m in said)
    assert any("line 5: t jumps 1e+09 s ahead: played 10 s after" in m for m in said)


def test_file_whose_t_does_not_advance_says_so_once(
    tmp_path: Path, clock: FakeClock, caplog: pytest.LogCaptureFixture
) -> None:
    # A user's trial: 300 lines all at t = 0 played in one cycle, the last line followed, with
    # nothing said but "299 superseded". Two hands sharing a t are not that.
    caplog.set_level(logging.WARNING, logger="armik.teleop.sources")
    both = [msg(k / 100.0, arm=arm) for k in range(5) for arm in ("left", "right")]
    source = FilePoseSource(write_lines(tmp_path / "both.jsonl", both), clock)
    while not source.exhausted:
        source.poll()
        clock.advance(0.01)
    assert [r for r in caplog.records if r.levelname == "WARNING"] == []
    source = FilePoseSource(write_lines(tmp_path / "p.jsonl", [msg(0.0)] * 300), clock)
    source.poll()
    assert source.exhausted and source.stats().superseded == 299
    said = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert len(said) == 1 and "line 2: t = 0 s again" in said[0], said
    assert "give each line its own t" in said[0]


def test_file_lines_a_little_out_of_order_play_with_the_line_before_not_later(
    tmp_path: Path, clock: FakeClock
) -> None:
    # A review of the jump handling: two hands' lines interleaved with the left 4 ms behind each
    # added up their steps back, and a 10 s file played in 14 s.
    times = [t for k in range(500) for t in (k / 50.0, k / 50.0 - 0.004)]
    source = FilePoseSource(write_lines(tmp_path / "p.jsonl", [msg(t) for t in times]), clock)
    start = clock.t
    while not source.exhausted:
        source.poll()
        clock.advance(0.01)
    assert clock.t - start == pytest.approx(10.0, abs=0.05)


def test_file_speed_factor(tmp_path: Path, clock: FakeClock) -> None:
    path = write_lines(tmp_path / "p.jsonl", [msg(0.0), msg(1.0)])
    source = FilePoseSource(path, clock, speed=2.0)
    source.poll()
    clock.advance(0.51)
    assert some(source.poll()).t_s == 1.0


def test_file_bad_lines_are_dropped_counted_logged_once(
    tmp_path: Path, clock: FakeClock, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING, logger="armik.teleop.sources")
    path = write_lines(
        tmp_path / "p.jsonl",
        ["garbage", msg(0.0), "", msg(0.1, enabled="no"), '{"t": NaN}', msg(0.2),
         '{"t": 0.3, "seq": ' + "9" * 4301 + "}"],  # past Python's int limit: was a crash
    )  # fmt: skip
    source = FilePoseSource(path, clock)
    assert some(source.poll()).t_s == 0.0  # the replay clock starts at the first poll
    clock.advance(1.0)
    assert some(source.poll()).t_s == 0.2
    assert source.exhausted
    stats = source.stats()
    assert stats.received == 6 and stats.dropped == 4
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "line 1" in warnings[0]


def test_file_missing_is_an_input_error(tmp_path: Path, clock: FakeClock) -> None:
    with pytest.raises(InputError, match="nope.jsonl"):
        FilePoseSource(tmp_path / "nope.jsonl", clock)


def test_motion_source_samples_on_the_clock(clock: FakeClock) -> None:
    motion = MOTIONS["steering_wheel"]
    source = MotionSource(motion, clock)
    first = some(source.poll())
    assert first.t_s == 0.0
    clock.advance(2.0)
    pose = some(source.poll())
    np.testing.assert_allclose(pose.position_m, motion.pose_at(2.0).position_m)
    clock.advance(motion.duration_s)
    assert source.poll() is None and source.exhausted
    assert source.stats().received == 2


def test_spec_udp(clock: FakeClock) -> None:
    source = source_from_spec("udp://127.0.0.1:0", clock)
    try:
        assert isinstance(source, UdpPoseSource)
        assert source.address[0] == LOOPBACK
    finally:
        source.close()


def test_spec_motion_and_file(tmp_path: Path, clock: FakeClock) -> None:
    assert isinstance(source_from_spec("motion:figure8", clock), MotionSource)
    path = write_lines(tmp_path / "p.jsonl", [msg(0.0)])
    source = source_from_spec(str(path), clock)
    assert isinstance(source, FilePoseSource)
    source.close()


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("motion:spiral", "unknown motion 'spiral'"),
        ("tcp://127.0.0.1:9870", "unsupported scheme 'tcp'"),
        ("udp://127.0.0.1", "needs a host and a port"),
        ("udp://127.0.0.1:99999", "port"),
        ("udp://:9870", "needs a host"),
        ("missing.jsonl", "no such file"),
    ],
    ids=["motion", "scheme", "no-port", "bad-port", "no-host", "no-file"],
)
def test_bad_specs(spec: str, words: str, clock: FakeClock) -> None:
    with pytest.raises(InputError) as info:
        source_from_spec(spec, clock)
    assert words in str(info.value)
    assert "udp://HOST:PORT" in str(info.value) or "choose from" in str(info.value)


def test_a_datagram_is_stamped_when_it_arrived_not_when_it_was_read():
    import socket
    import time

    from armik.teleop.sources import UdpPoseSource

    source = UdpPoseSource("127.0.0.1", 0)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        message = {
            "t": 1.0,
            "position": [0.05, 0.35, -0.15],
            "orientation": {"quat_wxyz": [1, 0, 0, 0]},
        }
        # Linux turns arrival stamps on a moment after the first socket asks (a deferred
        # switch); until then a datagram is stamped when it is read. On a busy host that moment
        # can follow the first datagram, so one goes first, as a tracker's stream does.
        sender.sendto(json.dumps(message).encode(), source.address)
        time.sleep(0.2)
        assert source.poll() is not None
        sender.sendto(json.dumps(message).encode(), source.address)
        time.sleep(0.08)  # the loop was busy: the datagram waited in the socket
        polled = time.monotonic()
        pose = source.poll()
        assert pose is not None and pose.received_s is not None
        assert polled - pose.received_s >= 0.07  # its wait is not hidden from the latency
        assert pose.received_s <= polled
    finally:
        sender.close()
        source.close()


def test_input_ages_are_measured_above_the_quickest_and_intervals_kept():
    from armik.teleop.stats import CycleStats

    stats = CycleStats()
    # sender stamps 0, 10, 20 ms; arrivals with an unknown clock offset of 100 s and delays 2/5/2 ms
    for sent, delay in ((0.0, 0.002), (0.010, 0.005), (0.020, 0.002)):
        stats.add_arrival(100.0 + sent + delay, sent)
    assert stats.ages == pytest.approx([0.0, 0.003, 0.0])
    assert stats.intervals == pytest.approx([0.013, 0.007])


def test_a_first_pose_that_came_late_reads_its_delay_as_its_age():
    from armik.teleop.stats import CycleStats

    stats = CycleStats()
    # the first pose waited 50 ms (a sender's queue at connect), the next two 2 ms
    for sent, delay in ((0.0, 0.050), (0.010, 0.002), (0.020, 0.002)):
        stats.add_arrival(7.0 + sent + delay, sent)
    assert stats.ages == pytest.approx([0.048, 0.0, 0.0])
    other = CycleStats()  # a second arm's input, on another clock
    for sent, delay in ((500.0, 0.001), (500.01, 0.004)):
        other.add_arrival(sent + delay - 30.0, sent)
    stats.merge_ages(other)
    assert stats.ages == pytest.approx([0.048, 0.0, 0.0, 0.0, 0.003])


def test_a_sender_clock_that_jumps_starts_its_ages_afresh():
    # A user's trial: poses stamped t = 1 mixed with epoch-time ones read a p99 age of 1.8e12 ms.
    from armik.teleop.stats import CycleStats

    stats = CycleStats()
    # (sent, arrived): 10 ms apart; delays 2, 4 ms, then on the epoch clock 3, 2 ms
    for sent, arrived in ((1.0, 50.002), (1.01, 50.014), (1.8e9, 50.023), (1.8e9 + 0.01, 50.032)):
        stats.add_arrival(arrived, sent)
    assert stats.ages == pytest.approx([0.0, 0.002, 0.001, 0.0], abs=1e-6)


def test_a_folder_given_as_a_pose_file_is_named_a_folder(tmp_path):
    with pytest.raises(InputError, match="a folder, not a pose file"):
        source_from_spec(str(tmp_path), FakeClock())


def test_a_host_that_does_not_resolve_is_not_told_to_pick_another_port():
    with pytest.raises(InputError, match="check the host") as info:
        UdpPoseSource("no.such.host.invalid", 9999, clock=FakeClock())
    assert "another port" not in str(info.value)


def test_an_empty_pose_file_says_it_holds_no_pose(tmp_path, caplog):
    path = tmp_path / "empty.jsonl"
    path.write_text("\n")
    source = FilePoseSource(path, FakeClock())
    with caplog.at_level(logging.WARNING):
        assert source.poll() is None
    assert source.exhausted and "holds no pose" in caplog.text
