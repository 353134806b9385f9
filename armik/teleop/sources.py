"""Pose sources: where operator hand poses come from (UDP, ZeroMQ, a file, a built-in motion).

Every source is non-blocking: ``poll()`` returns the newest pose that arrived (or became due)
since the previous call, or ``None``; the loop's watchdog decides what "no pose" means. A
malformed message is dropped and counted; the first drop is logged as a warning naming the
problem, later ones only at debug level (one bad sender must not flood the log), and ``close()``
logs the total.

Specs for ``source_from_spec`` (the ``--source`` option): ``udp://HOST:PORT``, ``zmq://HOST:PORT``
(a ZeroMQ publisher, ``armik.teleop.zmq_source``), ``webxr`` or ``webxr://HOST:PORT`` (serve the
WebXR page, ``armik.teleop.webxr_source``), ``motion:NAME`` (see
``armik.teleop.motions.MOTIONS``), or a path to a ``.jsonl`` file.
"""

from __future__ import annotations

import logging
import socket
import struct
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import urlsplit

from armik.errors import InputError
from armik.kinematics.body import ArmBody
from armik.teleop.motions import DEFAULT_BODY, MOTIONS, Motion
from armik.teleop.ordering import TIME_WINDOW_S
from armik.teleop.pose import HandPose
from armik.teleop.source_base import (
    DEFAULT_MAX_DATAGRAM_BYTES as DEFAULT_MAX_DATAGRAM_BYTES,
)
from armik.teleop.source_base import MAX_DATAGRAMS_PER_POLL as MAX_DATAGRAMS_PER_POLL
from armik.teleop.source_base import Clock as Clock
from armik.teleop.source_base import PoseSource as PoseSource
from armik.teleop.source_base import SourceStats as SourceStats
from armik.teleop.source_base import _CountingSource, bind_hint

if TYPE_CHECKING:
    from armik.teleop.webxr_source import TlsFiles

logger = logging.getLogger(__name__)

DEFAULT_UDP_PORT = 9870


#: SO_TIMESTAMP (Linux: 29): the kernel stamps each datagram as it arrives (a struct timeval);
#: Python names no constant for it.
_SO_TIMESTAMP = getattr(socket, "SO_TIMESTAMP", 29 if sys.platform.startswith("linux") else None)
_TIMEVAL = struct.Struct("@ll")


def udp_family(host: str) -> socket.AddressFamily:
    """The socket family of a host: IPv6 for an address with colons (``::1``), else IPv4."""
    return socket.AF_INET6 if ":" in host else socket.AF_INET


def udp_spec(host: str, port: int) -> str:
    """``udp://HOST:PORT``, an IPv6 host in brackets (``udp://[::1]:9870``)."""
    return f"udp://[{host}]:{port}" if ":" in host else f"udp://{host}:{port}"


def _ask_for_arrival_stamps(sock: socket.socket) -> bool:
    """Ask the kernel to stamp arrivals; False where it cannot (then the poll time is used)."""
    if _SO_TIMESTAMP is None or not hasattr(sock, "recvmsg"):
        return False
    try:
        sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMP, 1)
    except OSError:
        return False
    return True


class UdpPoseSource(_CountingSource):
    """Pose messages as UDP datagrams (one JSON message each), newest wins.

    Args:
        host: Address to bind. Loopback by default; binding anything else is logged as a
            warning, since anyone who can reach the port can move the arm.
        port: UDP port; 0 picks a free one (see ``address``).
        max_datagram_bytes: Larger datagrams are dropped unparsed.

    Raises:
        InputError: The address cannot be bound (in use, or not an address of this host).
    """

    splits_arms = True  # keeps the newest pose of each arm when asked (per_arm)

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = DEFAULT_UDP_PORT,
        max_datagram_bytes: int = DEFAULT_MAX_DATAGRAM_BYTES,
        clock: Clock = time.monotonic,
    ) -> None:
        self.max_datagram_bytes = max_datagram_bytes
        self._clock = clock
        super().__init__(udp_spec(host, port))
        self._sock = socket.socket(udp_family(host), socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as err:
            self._sock.close()
            raise InputError(
                f"cannot listen on {udp_spec(host, port)}: {err.strerror}{bind_hint(err)}"
            ) from err
        self._sock.setblocking(False)
        self._stamped = _ask_for_arrival_stamps(self._sock)
        if not host.startswith("127.") and host not in ("localhost", "::1"):
            logger.warning("listening for poses on non-loopback address %s", host)
        self.name = udp_spec(*self.address)
        #: Port 0 asked the system for one: only ``address`` says which (a sender must be told).
        self.port_picked = port == 0

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port)."""
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    @property
    def exhausted(self) -> bool:
        """Always False: a UDP stream has no end."""
        return False

    def poll(self) -> HandPose | None:
        """Drain the pending datagrams (up to a bound); return the newest valid pose.

        Only the newest datagrams are parsed: older ones behind a valid pose are counted as
        superseded unread, so a burst costs one parse, not one per datagram.
        """
        held = self._take_held()
        if held is not None:
            return held
        datagrams: list[tuple[bytes, float]] = []
        while len(datagrams) < MAX_DATAGRAMS_PER_POLL:
            try:
                datagrams.append(self._receive())
            except (BlockingIOError, InterruptedError):
                break
            except OSError as err:  # e.g. ICMP errors surfacing on Windows
                logger.debug("%s: recv failed: %s", self.name, err)
                break
        self._received += len(datagrams)
        return self._newest_valid(datagrams, bytes, self.max_datagram_bytes, "datagram")

    def _receive(self) -> tuple[bytes, float]:
        """One datagram and when it arrived, on the loop's clock (the kernel's stamp if any)."""
        if not self._stamped:
            return self._sock.recv(self.max_datagram_bytes + 1), self._clock()
        data, ancillary, _, _ = self._sock.recvmsg(
            self.max_datagram_bytes + 1, socket.CMSG_SPACE(_TIMEVAL.size)
        )
        now = self._clock()
        for level, kind, payload in ancillary:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMP:
                seconds, micros = _TIMEVAL.unpack(payload[: _TIMEVAL.size])
                waited = time.time() - (seconds + micros * 1e-6)  # wall clock: the kernel's
                return data, now - max(0.0, waited)
        return data, now

    def close(self) -> None:
        """Close the socket; idempotent."""
        if self._sock.fileno() != -1:
            self._sock.close()
            self._log_summary()


class FilePoseSource(_CountingSource):
    """Replay a JSON Lines file of pose messages in real time, by their ``t`` field.

    A line is due when ``(t − t_first) / speed`` seconds have passed on ``clock`` since the first
    ``poll`` (``t_first`` is the first valid line's ``t``). Blank lines are skipped; malformed
    lines are dropped, counted and logged once. A ``t`` that goes back plays with the line
    before; by a second or more (`TIME_WINDOW_S`: a sender that restarted its clock) the lines
    after it play on from there, and a gap longer than `MAX_GAP_S` (a clock
    that jumped) plays as that long; each is said once (a second run of a sender
    recorded in one file came as one burst, and a ``t`` of 1e9 stalled the replay for good).

    Args:
        path: The ``.jsonl`` file.
        clock: Time source (inject a fake one in tests).
        speed: Replay speed factor (2.0 = twice as fast), > 0.

    Raises:
        InputError: The file cannot be opened, or ``speed`` is not positive.
    """

    splits_arms = True  # keeps the newest pose of each arm when asked (per_arm)
    #: A longer gap between two lines' ``t`` is played as this long, seconds (None: as it is).
    MAX_GAP_S: float | None = 10.0

    def __init__(self, path: str | Path, clock: Clock, speed: float = 1.0) -> None:
        if not speed > 0.0:
            raise InputError(f"replay speed {speed!r}: must be > 0")
        self.path = Path(path)
        self._clock, self._speed = clock, speed
        try:
            self._file = self.path.open(encoding="utf-8", errors="replace")
        except OSError as err:
            raise InputError(f"pose file '{self.path}': {err.strerror}") from err
        super().__init__(f"pose file '{self.path}'")
        self._line_number = 0
        self._pending: HandPose | None = None
        self._eof = False
        self._start_s: float | None = None
        self._t_first: float | None = None
        self._pending_at = 0.0  # the pending line's time on the replay's own timeline
        self._last_at: float | None = None
        self._t_offset = 0.0  # what the jumps taken out so far add to a line's time
        self._jumps_said: set[str] = set()
        self._last_t_of_arm: dict[str | None, float] = {}  # each hand's last line's t

    @property
    def exhausted(self) -> bool:
        """True once every line has been read and delivered."""
        return self._eof and self._pending is None

    def _line_t(self, pose: HandPose) -> float:
        """The time a line is scheduled by (its ``t``; a recording's replay takes its cycle's)."""
        return pose.t_s

    def _timeline(self, pose: HandPose) -> float:
        """The line's time on the replay's timeline: its time with the jumps taken out."""
        t = self._line_t(pose)
        if self._last_t_of_arm.get(pose.arm) == t:  # both hands may share a t; one hand may not
            self._say_jump("still", f"t = {t:g} s again: lines of one t play together, and only "
                           "the last is followed (give each line its own t)")  # fmt: skip
        self._last_t_of_arm[pose.arm] = t
        at = t + self._t_offset
        if self._last_at is not None:
            gap = at - self._last_at
            if gap < 0.0:  # due with the line before; a restarted clock moves the timeline
                if -gap >= TIME_WINDOW_S:  # a reordered line (two hands' interleaved) does not
                    restarted = "(a sender that restarted its clock?): played on from there"
                    self._say_jump("back", f"t goes back {-gap:.3g} s {restarted}")
                    self._t_offset -= gap
                at = self._last_at
            elif self.MAX_GAP_S is not None and gap > self.MAX_GAP_S:
                self._say_jump("ahead", f"t jumps {gap:.3g} s ahead: played {self.MAX_GAP_S:g} "
                               "s after the line before")  # fmt: skip
                self._t_offset -= gap - self.MAX_GAP_S
                at = self._last_at + self.MAX_GAP_S
        self._last_at = at
        return at

    def _say_jump(self, kind: str, what: str) -> None:
        level = logging.DEBUG if kind in self._jumps_said else logging.WARNING
        self._jumps_said.add(kind)
        logger.log(level, "%s line %d: %s", self.name, self._line_number, what)

    def _read_next(self) -> HandPose | None:
        """The next valid pose in the file, or ``None`` at end of file."""
        while not self._eof:
            line = self._file.readline()
            if not line:
                self._eof = True
                if self._received == 0:
                    logger.warning("%s holds no pose (no line to follow)", self.name)
                break
            self._line_number += 1
            if not line.strip():
                continue
            self._received += 1
            try:
                return self._parse(line)
            except InputError as err:
                self._drop(f"line {self._line_number}", err)
        return None

    def poll(self) -> HandPose | None:
        """The newest pose that has become due since the last call, or ``None``.

        With ``per_arm``: the newest of each arm, one per call (`keep_newest_per_arm`).
        """
        held = self._take_held()
        if held is not None:
            return held
        now = self._clock()
        if self._start_s is None:
            self._start_s = now
        elapsed = (now - self._start_s) * self._speed
        newest: dict[str | None, HandPose] = {}
        while True:
            if self._pending is None:
                self._pending = self._read_next()
                if self._pending is None:
                    break
                self._pending_at = self._timeline(self._pending)
            if self._t_first is None:
                self._t_first = self._pending_at
            if self._pending_at - self._t_first > elapsed:
                break
            arm = self._pending.arm if self.per_arm else None
            if arm in newest:
                self._superseded += 1
                del newest[arm]  # re-inserted last: the order stays that of arrival
            due_s = self._start_s + (self._pending_at - self._t_first) / self._speed
            newest[arm], self._pending = self._pending.derived(received_s=due_s), None
        return self._keep_others(list(newest.values())[::-1])

    def close(self) -> None:
        """Close the file; idempotent."""
        if not self._file.closed:
            self._file.close()
            self._log_summary()


class MotionSource(_CountingSource):
    """A built-in motion sampled on ``clock``; every poll yields a fresh pose.

    Args:
        motion: The motion (``MOTIONS[name]``).
        clock: Time source.
        body: Arm the motion is sized for.
        duration_s: Run length; default one ``motion.duration_s``. A periodic motion repeats,
            another holds its last pose until the end.
    """

    def __init__(
        self,
        motion: Motion,
        clock: Clock,
        body: ArmBody = DEFAULT_BODY,
        duration_s: float | None = None,
    ) -> None:
        self.motion, self.body = motion, body
        self.duration_s = motion.duration_s if duration_s is None else duration_s
        # Evaluate once now: a motion may prepare itself on first use (solving its grasps), and
        # that must not happen inside the control loop, where the servos' watchdog is running.
        motion.pose_at(0.0, body)
        super().__init__(f"motion:{motion.name}")
        self._clock = clock
        self._start_s: float | None = None
        self._elapsed_s = 0.0

    @property
    def exhausted(self) -> bool:
        """True once ``duration_s`` has passed since the first poll."""
        return self._start_s is not None and self._elapsed_s > self.duration_s

    def poll(self) -> HandPose | None:
        """The motion's pose now (``t_s`` from the first poll), or ``None`` once exhausted."""
        now = self._clock()
        if self._start_s is None:
            self._start_s = now
        self._elapsed_s = now - self._start_s
        if self.exhausted:
            return None
        self._received += 1
        return self.motion.pose_at(self._elapsed_s, self.body).derived(received_s=now)


def source_from_spec(
    spec: str, clock: Clock | None = None, tls: TlsFiles | None = None, arm: str | None = None
) -> PoseSource:
    """Open the pose source named by a ``--source`` spec (module docstring).

    ``arm`` is the arm the source is bound to (``left=SPEC``), or None: a webcam then reads the
    operator's arm of that side (its right one unbound); the other sources say in each message.

    ``zmq://HOST:PORT`` connects a ``ZmqPoseSource`` to a publisher there (HOST defaults to
    127.0.0.1; needs the optional pyzmq). ``webxr`` serves the WebXR page on 127.0.0.1:8765,
    ``webxr://HOST:PORT`` elsewhere (needs the optional websockets); ``tls`` serves it over HTTPS.

    Raises:
        InputError: The spec is malformed, names an unknown motion, or the file or port cannot
            be opened. The message lists the accepted forms.
    """
    forms = (
        "expected udp://HOST:PORT, zmq://HOST:PORT, webxr[://HOST:PORT], mediapipe[:CAMERA|FILE], "
        "motion:NAME or a .jsonl file"
    )
    clock = clock if clock is not None else time.monotonic
    if tls is not None and spec != "webxr" and not spec.startswith("webxr://"):
        raise InputError(f"source '{spec}': --cert/--key are for the webxr source only")
    if spec == "webxr":
        from armik.teleop.webxr_source import WebXrPoseSource

        return WebXrPoseSource(tls=tls, clock=clock)
    if spec.startswith("motion:"):
        name = spec.removeprefix("motion:")
        if name not in MOTIONS:
            raise InputError(
                f"source '{spec}': unknown motion {name!r} (choose from {', '.join(MOTIONS)})"
            )
        return MotionSource(MOTIONS[name], clock)
    if spec == "mediapipe" or spec.startswith("mediapipe:"):  # a webcam: armik.teleop.webcam_source
        from armik.teleop.webcam_source import source_from_mediapipe_spec

        return source_from_mediapipe_spec(spec, clock, "left" if arm == "left" else "right")
    if "://" in spec:
        parts = urlsplit(spec)
        if parts.scheme not in ("udp", "zmq", "webxr"):
            raise InputError(f"source '{spec}': unsupported scheme {parts.scheme!r}; {forms}")
        try:
            port = parts.port
        except ValueError as err:
            raise InputError(f"source '{spec}': port must be 0–65535; {forms}") from err
        if parts.scheme == "zmq":  # connects to a publisher: the host defaults to loopback
            if not port or parts.path not in ("", "/"):
                raise InputError(f"source '{spec}': needs a port 1–65535; {forms}")
            from armik.teleop.zmq_source import ZmqPoseSource

            host = parts.hostname or "127.0.0.1"
            try:  # ZeroMQ connects in the background: an unknown host would wait for ever
                socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
            except OSError as err:
                raise InputError(f"source '{spec}': cannot find host {host!r} ({err})") from err
            host = f"[{host}]" if ":" in host else host
            return ZmqPoseSource(f"tcp://{host}:{port}", clock=clock)
        if not parts.hostname or port is None or parts.path not in ("", "/"):
            raise InputError(f"source '{spec}': needs a host and a port; {forms}")
        if parts.scheme == "webxr":
            from armik.teleop.webxr_source import WebXrPoseSource

            return WebXrPoseSource(parts.hostname, port, tls=tls, clock=clock)
        return UdpPoseSource(parts.hostname, port, clock=clock)
    path = Path(spec)
    if path.is_dir():
        raise InputError(f"source '{spec}': a folder, not a pose file; {forms}")
    if not path.is_file():
        what = "not a regular file" if path.exists() else "no such file"  # /dev/null is there
        raise InputError(f"source '{spec}': {what}; {forms}")
    return FilePoseSource(path, clock)
