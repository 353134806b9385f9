"""The ZeroMQ pose source against a real PUB socket on loopback (skipped without pyzmq)."""

from __future__ import annotations

import json
import sys
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

zmq = pytest.importorskip("zmq")

from armik_hardware.sim import ManualClock, sim_port_handler  # noqa: E402
from armik_hardware.sim.rig_chain import chain_from_rig  # noqa: E402

from armik.errors import InputError  # noqa: E402
from armik.teleop.motions import MOTIONS  # noqa: E402
from armik.teleop.pose import HandPose, message_from_pose  # noqa: E402
from armik.teleop.session import load_setup, run_session  # noqa: E402
from armik.teleop.sources import source_from_spec  # noqa: E402
from armik.teleop.zmq_source import ZmqPoseSource  # noqa: E402

from .conftest import FakeClock  # noqa: E402


def msg(t: float, x: float = 0.0) -> bytes:
    body = {"t": t, "position": [x, 0.2, -0.1], "orientation": {"quat_wxyz": [1, 0, 0, 0]}}
    return json.dumps(body).encode()


@pytest.fixture
def publisher() -> Iterator[tuple[zmq.Socket, int]]:
    """A PUB socket bound to an OS-assigned loopback port."""
    context = zmq.Context()
    pub = context.socket(zmq.PUB)
    pub.setsockopt(zmq.LINGER, 0)
    pub.bind("tcp://127.0.0.1:*")
    port = int(pub.getsockopt_string(zmq.LAST_ENDPOINT).rsplit(":", 1)[1])
    yield pub, port
    pub.close(linger=0)
    context.term()


def joined(pub: zmq.Socket, source: ZmqPoseSource, timeout_s: float = 2.0) -> None:
    """Publish until the subscriber hears one (ZeroMQ's slow joiner), then drain what is left."""
    deadline = time.monotonic() + timeout_s
    while source.poll() is None:
        assert time.monotonic() < deadline, "the subscriber never joined"
        pub.send(msg(-1.0))
        time.sleep(0.002)
    time.sleep(0.02)
    source.poll()


def poll_until(source: ZmqPoseSource, received: int, timeout_s: float = 1.0) -> list[HandPose]:
    """Poll (bounded) until `received` messages in all were read; returns the poses seen."""
    poses: list[HandPose] = []
    deadline = time.monotonic() + timeout_s
    while source.stats().received < received and time.monotonic() < deadline:
        pose = source.poll()
        if pose is not None:
            poses.append(pose)
        time.sleep(0.001)
    return poses


@pytest.fixture
def subscribed(
    publisher: tuple[zmq.Socket, int], clock: FakeClock
) -> Iterator[tuple[zmq.Socket, ZmqPoseSource]]:
    pub, port = publisher
    source = source_from_spec(f"zmq://127.0.0.1:{port}", clock)
    assert isinstance(source, ZmqPoseSource)
    joined(pub, source)
    yield pub, source
    source.close()


def test_newest_wins_and_the_rest_are_superseded(
    subscribed: tuple[zmq.Socket, ZmqPoseSource], clock: FakeClock
) -> None:
    pub, source = subscribed
    assert source.poll() is None and not source.exhausted
    before = source.stats()
    clock.advance(0.05)
    for i in range(5):
        pub.send(msg(float(i), x=0.01 * i))
    time.sleep(0.05)  # all five queued before the first poll
    poses = poll_until(source, before.received + 5)
    assert poses and poses[-1].t_s == 4.0
    np.testing.assert_allclose(poses[-1].position_m, [0.04, 0.2, -0.1])
    assert poses[-1].received_s == clock.t  # the loop's clock at receipt
    after = source.stats()
    assert after.received - before.received == 5 and after.dropped == before.dropped
    assert after.superseded - before.superseded == 5 - len(poses) > 0


def test_a_queue_longer_than_a_poll_reads_gives_its_newest_stamped_with_the_gaps_start(
    subscribed: tuple[zmq.Socket, ZmqPoseSource], clock: FakeClock
) -> None:
    # A review: a poll read the oldest 256 queued messages, each stamped with the poll's time;
    # a loop that started late (the IK compiling) followed poses 16 s old, as if just arrived.
    pub, source = subscribed
    source.poll()
    gap_start = clock.t
    before = source.stats()
    for i in range(600):
        pub.send(msg(float(i)))
    time.sleep(0.2)  # all queued while the loop does not read
    clock.advance(1.5)
    poses = poll_until(source, before.received + 600)
    assert [p.t_s for p in poses][:1] == [599.0]  # the newest, from the first poll on
    assert poses[0].received_s == gap_start  # queued somewhere in the gap: the loop drops it
    assert source.stats().superseded - before.superseded == 599


def test_malformed_messages_are_dropped_and_counted(
    subscribed: tuple[zmq.Socket, ZmqPoseSource],
) -> None:
    pub, source = subscribed
    before = source.stats()
    pub.send(b"not json")
    assert poll_until(source, before.received + 1) == []
    pub.send_multipart([b"a", b"b", msg(1.0)])
    pub.send(b"x" * 5000)
    assert poll_until(source, before.received + 3) == []
    assert source.stats().dropped - before.dropped == 3
    pub.send(msg(2.0))
    pub.send(b'{"t": 3}')  # a newer bad one does not hide the valid one
    poses = poll_until(source, before.received + 5)
    assert [p.t_s for p in poses] == [2.0]
    assert source.stats().dropped - before.dropped == 4


def test_a_topic_frame_before_the_message_is_read_past(
    subscribed: tuple[zmq.Socket, ZmqPoseSource],
) -> None:
    pub, source = subscribed
    before = source.stats()
    pub.send_multipart([b"hand_pose", msg(7.0)])  # how PUB/SUB bridges tag their messages
    poses = poll_until(source, before.received + 1)
    assert [p.t_s for p in poses] == [7.0] and source.stats().dropped == before.dropped


def test_close_is_idempotent(publisher: tuple[zmq.Socket, int]) -> None:
    source = ZmqPoseSource(f"tcp://127.0.0.1:{publisher[1]}")
    source.close()
    source.close()
    assert source.poll() is None


def test_missing_pyzmq_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "zmq", None)  # `import zmq` now raises ImportError
    with pytest.raises(InputError) as caught:
        source_from_spec("zmq://:5556")
    assert str(caught.value) == (
        "source 'zmq://127.0.0.1:5556': needs pyzmq: pip install 'armik[zmq]'"
    )


@pytest.mark.parametrize("spec", ["zmq://127.0.0.1", "zmq://127.0.0.1:0", "zmq://h:1/x"])
def test_bad_zmq_specs_are_refused(spec: str) -> None:
    with pytest.raises(InputError, match="zmq://HOST:PORT"):
        source_from_spec(spec)


def test_the_rig_follows_a_zmq_publisher(publisher: tuple[zmq.Socket, int]) -> None:
    """As tests/teleop/test_loop.py::test_from_udp_on_loopback, from a ZeroMQ publisher."""
    pub, port = publisher
    setup = load_setup()
    clock = ManualClock()
    port_handler = sim_port_handler(chain_from_rig(setup.rig, clock=clock))
    source = source_from_spec(f"zmq://127.0.0.1:{port}", clock)
    stop = threading.Event()
    message = json.dumps(message_from_pose(MOTIONS["figure8"].pose_at(0.0)), default=list)

    def sender() -> None:  # the PUB socket is used by this thread only, from here on
        start = time.monotonic()
        while not stop.is_set() and time.monotonic() - start < 20:
            pub.send_string(message)
            time.sleep(0.005)

    thread = threading.Thread(target=sender, daemon=True)
    thread.start()
    try:

        def sleep(seconds: float) -> None:  # virtual time for the bus, a little real time
            clock.advance(seconds)
            time.sleep(seconds / 10)

        summary = run_session(setup, source, port_handler=port_handler, clock=clock, sleep=sleep,
                              duration_s=3.0)  # fmt: skip
    finally:
        stop.set()
        thread.join(timeout=5)
        source.close()
    assert summary.source_received > 10
    assert summary.state_cycles.get("ENGAGED", 0) > 10


def test_a_slow_loops_steady_pace_is_no_stall(
    subscribed: tuple[zmq.Socket, ZmqPoseSource], clock: FakeClock
) -> None:
    # A review of the stall stamp: a loop at 3 Hz (rates that low are accepted) had every pose
    # stamped with the poll before and dropped as late, for good.
    pub, source = subscribed
    source.poll()
    for k in range(4):  # one poll a period, as the loop makes them
        clock.advance(1 / 3)
        pub.send(msg(float(k)))
        time.sleep(0.1)
        pose = source.poll()
        if k >= 1:  # once the loop's pace is known, a gap of one period is no stall
            assert pose is not None and pose.received_s == clock.t
