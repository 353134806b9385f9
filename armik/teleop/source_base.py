"""What every pose source shares: the protocol the loop reads, counters, the drop policy.

A source parses each message with `_CountingSource._parse` (strict JSON, the message schema,
fields armik does not read counted and named once) and drops a malformed one with
`_CountingSource._drop` (counted; logged as a warning the first time, at debug level after), so
the loop's input numbers mean the same for every kind of source.

A two-arm rig reads one stream for both arms: with ``per_arm`` set (`keep_newest_per_arm`),
the UDP, ZeroMQ and file sources keep the newest pose *of each arm* (by the message's ``arm``),
and ``poll`` hands the second one out on the next call, so a sender writing both hands in a burst
never has one superseded by the other.
"""

from __future__ import annotations

import errno
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Protocol, Self, TypeVar

from armik.errors import InputError
from armik.teleop.pose import (
    HandPose,
    load_json,
    misspelt_field,
    pose_from_message,
    unknown_fields,
)

__all__ = [
    "DEFAULT_MAX_DATAGRAM_BYTES",
    "MAX_DATAGRAMS_PER_POLL",
    "Clock",
    "SourceStats",
    "PoseSource",
    "keep_newest_per_arm",
]

logger = logging.getLogger("armik.teleop.sources")

_Item = TypeVar("_Item")

#: A pose message with a matrix is ~250 bytes; anything far larger is not one of ours.
DEFAULT_MAX_DATAGRAM_BYTES = 4096
#: Datagrams read per ``poll``, so a flooding sender cannot stall the loop.
MAX_DATAGRAMS_PER_POLL = 256
#: Messages parsed per ``poll``, newest first: parsing is what costs (a 4 KB message of numbers
#: takes about 0.2 ms), and 256 malformed ones had taken 50–100 ms, the bus watchdog's budget.
MAX_PARSES_PER_POLL = 16


class Clock(Protocol):
    """A monotonic time source: calling it gives seconds (``time.monotonic`` is one).

    The same shape as ``armik_hardware.sim.clock.ManualClock``, so one injected clock can drive the
    sources, the loop and the simulated bus, and tests never sleep.
    """

    def __call__(self) -> float:
        """Seconds since an arbitrary fixed origin; never decreases."""
        ...


@dataclass(frozen=True, slots=True)
class SourceStats:
    """Counters of a pose source.

    Attributes:
        received: Messages read (valid or not).
        dropped: Messages rejected as malformed (also too large, NaN, bad fields).
        superseded: Messages skipped because a newer valid one arrived before the next poll
            (UDP skips them unparsed).
        unknown_fields: Valid messages that carried fields armik does not read (ignored).
    """

    received: int = 0
    dropped: int = 0
    superseded: int = 0
    unknown_fields: int = 0


class PoseSource(Protocol):
    """Anything that yields operator hand poses without blocking."""

    def poll(self) -> HandPose | None:
        """The newest pose since the last call, or ``None`` if none arrived."""
        ...

    @property
    def exhausted(self) -> bool:
        """True when no pose will ever come again (end of file or motion)."""
        ...

    def stats(self) -> SourceStats:
        """A snapshot of the counters."""
        ...

    def close(self) -> None:
        """Release the socket or file; idempotent."""
        ...


class _CountingSource:
    """Counters, the log-once drop policy and the context manager shared by the sources.

    Attributes:
        drop_kind: What this source's dropped messages are, in words (the closing line, and
            the loop's stale-input hold: "stale input: only malformed messages came").
    """

    drop_kind = "malformed messages"

    def __init__(self, name: str) -> None:
        self.name = name
        self._received = self._dropped = self._superseded = self._unknown = 0
        self._said: set[str] = set()  # the kinds of drop already logged at warning level
        self.per_arm = False  # keep the newest pose of each arm (module docstring)
        self._held: list[HandPose] = []  # the other arms' newest, for the next polls

    def _take_held(self) -> HandPose | None:
        """A pose kept back for another arm by the last poll (``per_arm``), or None."""
        return self._held.pop() if self._held else None

    def _keep_others(self, newest: list[HandPose]) -> HandPose | None:
        """Return the first of the arms' newest poses; keep the rest for the next polls."""
        if not newest:
            return None
        self._held = newest[:0:-1]
        return newest[0]

    def _parse(self, text: str | bytes) -> HandPose:
        """One message as a pose; fields armik does not read are counted and named once.

        Raises:
            InputError: The message is malformed (the caller drops it).
        """
        obj = load_json(text)
        pose = pose_from_message(obj)
        ignored = unknown_fields(obj)
        if ignored:
            self._unknown += 1
            if self._unknown == 1:
                logger.warning(
                    "%s: ignoring fields armik does not read: %s (further ones are counted)",
                    self.name,
                    ", ".join(_with_near_miss(key) for key in ignored),
                )
        return pose

    def _newest_valid(
        self,
        received: Sequence[tuple[_Item, float]],
        payload: Callable[[_Item], bytes],
        max_bytes: int,
        what: str,
    ) -> HandPose | None:
        """The newest received message that parses, stamped with its arrival; newest wins.

        Only the newest messages are parsed: the older ones behind a valid pose are counted as
        superseded unread, so a burst costs one parse, not one per message; a bad one is dropped
        and the one before it tried.

        Args:
            received: (message, arrival on the loop's clock) in arrival order.
            payload: The message's JSON bytes; raises ``InputError`` for a malformed envelope.
            max_bytes: A larger payload is dropped unparsed.
            what: The message's name in the drop log (``"datagram"``, ``"message"``).
        """
        if self.per_arm:
            return self._newest_of_each_arm(received, payload, max_bytes, what)
        oldest = max(0, len(received) - MAX_PARSES_PER_POLL)
        for i in range(len(received) - 1, oldest - 1, -1):
            item, arrived_s = received[i]
            pose = self._parsed(item, payload, max_bytes, what)
            if pose is None:
                continue
            self._superseded += i
            return pose.derived(received_s=arrived_s)
        self._skipped_unread(oldest, what)
        return None

    def _skipped_unread(self, count: int, what: str) -> None:
        """Count ``count`` messages behind the `MAX_PARSES_PER_POLL` newest, left unparsed."""
        if count <= 0:
            return
        self._dropped += count
        if "unread" not in self._said:
            self._said.add("unread")
            logger.warning(
                "%s: %d %ss dropped unread behind the %d newest in one cycle (a flood?); "
                "further ones are counted",
                self.name, count, what, MAX_PARSES_PER_POLL,
            )  # fmt: skip

    def _parsed(
        self, item: _Item, payload: Callable[[_Item], bytes], max_bytes: int, what: str
    ) -> HandPose | None:
        """One received item as a pose, or None after logging and counting why it was dropped."""
        try:
            data = payload(item)
            if len(data) > max_bytes:
                raise InputError(f"{what} larger than {max_bytes} bytes")
            return self._parse(data)
        except InputError as err:
            self._drop(what, err)
            return None

    def _newest_of_each_arm(
        self,
        received: Sequence[tuple[_Item, float]],
        payload: Callable[[_Item], bytes],
        max_bytes: int,
        what: str,
    ) -> HandPose | None:
        """`_newest_valid` per arm: parse newest first until two arms are found (or all read)."""
        newest: dict[str | None, HandPose] = {}
        i = len(received) - 1
        oldest = max(0, len(received) - MAX_PARSES_PER_POLL)
        while i >= oldest and len(newest) < 2:
            item, arrived_s = received[i]
            i -= 1
            pose = self._parsed(item, payload, max_bytes, what)
            if pose is None:
                continue
            if pose.arm in newest:
                self._superseded += 1
            else:
                newest[pose.arm] = pose.derived(received_s=arrived_s)
        if len(newest) == 2 or i < 0:
            self._superseded += i + 1  # older poses of arms already found
        else:  # one arm found, or none: the other's pose may lie unread behind the cap
            self._skipped_unread(i + 1, what)
        return self._keep_others(list(newest.values()))

    def _drop(self, where: str, err: Exception) -> None:
        self._dropped += 1
        first = "malformed" not in self._said  # unread drops are counted too, said apart
        self._said.add("malformed")
        logger.log(
            logging.WARNING if first else logging.DEBUG,
            "%s: dropped %s: %s%s",
            self.name,
            where,
            err,
            " (further drops are counted, logged at debug level)" if first else "",
        )

    def _log_summary(self) -> None:
        if self._dropped:
            # The loop drops more (another arm's poses, late ones): its summary counts them all.
            logger.warning(
                "%s: dropped %d of %d messages (%s)",
                self.name,
                self._dropped,
                self._received,
                self.drop_kind,
            )

    def stats(self) -> SourceStats:
        """A snapshot of the counters."""
        return SourceStats(self._received, self._dropped, self._superseded, self._unknown)

    def close(self) -> None:
        """Release resources; idempotent."""

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def keep_newest_per_arm(source: PoseSource) -> bool:
    """Make a source keep the newest pose of each arm (module docstring); False if it cannot.

    A source that cannot (a motion, a webcam, the WebXR page) still feeds one arm, or both arms
    with whichever pose is newest: bind one source to each arm instead.
    """
    if not isinstance(source, _CountingSource) or not getattr(source, "splits_arms", False):
        return False
    source.per_arm = True
    return True


def bind_hint(err: OSError) -> str:
    """What to do when a listener cannot bind: another port if it is taken, else the host."""
    if err.errno in (errno.EADDRINUSE, errno.EACCES):
        return "; pick another port"
    return "; check the host: a name or address of this machine, e.g. 127.0.0.1"


def _with_near_miss(key: str) -> str:
    """An ignored key, with the key it may misspell (``"gripper_raw (not 'gripper'?)"``)."""
    meant = misspelt_field(key)
    return key if meant is None else f"{key} (not {meant!r}?)"
