"""Pose messages from a ZeroMQ publisher (an optional extra: ``pip install 'armik[zmq]'``).

The same JSON message schema as UDP and ``.jsonl`` files, one message per ZeroMQ frame, for
ROS 2 bridges and other programs that already speak ZeroMQ. armik connects a SUB socket to the
publisher's ``tcp://HOST:PORT`` and subscribes to everything; the publisher binds. pyzmq is
imported only when a source is opened, so ``armik`` imports without it.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from typing import TYPE_CHECKING

from armik.errors import InputError
from armik.teleop.source_base import (
    DEFAULT_MAX_DATAGRAM_BYTES,
    MAX_DATAGRAMS_PER_POLL,
    Clock,
    _CountingSource,
)

if TYPE_CHECKING:
    import zmq

    from armik.teleop.pose import HandPose

logger = logging.getLogger(__name__)

DEFAULT_ZMQ_PORT = 5556
#: Messages ZeroMQ queues for a loop that fell behind; newer ones beyond it are discarded unseen.
RECEIVE_HIGH_WATER_MARK = 1000
#: A gap between polls up to this long (or twice the loop's usual gap, for a slow loop) stamps
#: what came in it with the poll's time; after a longer one (the loop starting, a stall) nothing
#: says when within the gap a message came, so it is stamped with the gap's start, and the loop
#: drops it as having arrived too long ago.
MAX_UNSTAMPED_GAP_S = 0.1


class ZmqPoseSource(_CountingSource):
    """Pose messages from a ZeroMQ PUB socket (one JSON message per frame), newest wins.

    Args:
        endpoint: The publisher's ``tcp://HOST:PORT``. ZeroMQ connects in the background and
            reconnects by itself, so a publisher that starts later, or restarts, is picked up.
        max_message_bytes: Larger messages are dropped unparsed.
        clock: The loop's clock; a pose's ``received_s`` is its reading when ``poll`` took the
            message (ZeroMQ gives no arrival stamp), or the previous poll's after a gap longer
            than `MAX_UNSTAMPED_GAP_S` (see there).

    Raises:
        InputError: pyzmq is not installed, or the endpoint is malformed.
    """

    splits_arms = True  # keeps the newest pose of each arm when asked (per_arm)

    def __init__(
        self,
        endpoint: str,
        max_message_bytes: int = DEFAULT_MAX_DATAGRAM_BYTES,
        clock: Clock = time.monotonic,
    ) -> None:
        super().__init__("zmq://" + endpoint.removeprefix("tcp://"))
        self.endpoint = endpoint
        self.max_message_bytes = max_message_bytes
        self._clock = clock
        try:
            import zmq
        except ImportError as err:
            raise InputError(
                f"source '{self.name}': needs pyzmq: pip install 'armik[zmq]'"
            ) from err
        self._zmq = zmq
        self._context = zmq.Context()
        self._socket: zmq.Socket[bytes] = self._context.socket(zmq.SUB)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.setsockopt(zmq.RCVHWM, RECEIVE_HIGH_WATER_MARK)
        self._socket.setsockopt(zmq.IPV6, 1)  # so tcp://[::1]:PORT works too
        self._socket.setsockopt(zmq.SUBSCRIBE, b"")
        self._closed = False
        self._last_poll_s = clock()  # messages come from the connect on
        self._gaps: deque[float] = deque(maxlen=5)  # the last gaps between polls (a loop's pace)
        self._polled = False  # the connect to the first poll is no gap of the loop's
        try:
            self._socket.connect(endpoint)
        except zmq.ZMQError as err:
            self.close()
            raise InputError(f"source '{self.name}': cannot connect: {err}") from err

    @property
    def exhausted(self) -> bool:
        """Always False: a publisher may always send again."""
        return False

    def poll(self) -> HandPose | None:
        """Drain the queued messages; return the newest valid pose.

        As for UDP, only the newest messages are parsed: older ones behind a valid pose are
        counted as superseded unread. The whole queue is drained (reading the oldest
        256 of a queue of 1000 a poll kept a loop that started late seconds behind its
        publisher), and after a long gap its messages are stamped with the gap's start, so the
        loop never follows a pose that may have been queued since then.
        """
        if self._closed:
            return None
        held = self._take_held()
        if held is not None:
            return held
        now = self._clock()
        since, self._last_poll_s = self._last_poll_s, now
        usual = sorted(self._gaps)[len(self._gaps) // 2] if self._gaps else 0.0
        stalled = now - since > max(MAX_UNSTAMPED_GAP_S, 2.0 * usual)  # a 3 Hz loop
        if self._polled and now - since >= 1e-3:  # polls in one cycle say nothing of its pace
            self._gaps.append(now - since)
        self._polled = True
        messages: deque[list[bytes]] = deque(maxlen=MAX_DATAGRAMS_PER_POLL)
        count = 0
        while count < RECEIVE_HIGH_WATER_MARK + MAX_DATAGRAMS_PER_POLL:  # a flood ends the poll
            try:
                messages.append(self._socket.recv_multipart(self._zmq.NOBLOCK))
            except self._zmq.Again:
                break
            count += 1
        if not messages:
            return None
        self._received += count
        self._superseded += count - len(messages)
        stamp = since if stalled else now
        received = [(frames, stamp) for frames in messages]
        return self._newest_valid(received, _json_frame, self.max_message_bytes, "message")

    def close(self) -> None:
        """Close the socket and its context; idempotent."""
        if self._closed:
            return
        self._closed = True
        self._socket.close(linger=0)
        self._context.term()
        self._log_summary()


def _json_frame(frames: list[bytes]) -> bytes:
    """The message's JSON: its one frame, or the last of [topic, JSON] as PUB/SUB bridges send.

    Raises:
        InputError: Three or more frames.
    """
    if len(frames) > 2:
        raise InputError(f"{len(frames)} frames; send the JSON message, or [topic, it]")
    return frames[-1]
