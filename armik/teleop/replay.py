"""Replaying a recording's hand poses into a rig (``armik replay``).

A recording keeps, for every cycle that received one, the raw pose exactly as it came in (the
pose-message format), with the sender's time stamp; replaying feeds those poses back through the
whole chain — mapping, filter, IK, clamps — at their original pace.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from armik.errors import InputError
from armik.teleop.recording import jsonable, read_recording, record_time
from armik.teleop.sources import Clock, FilePoseSource

if TYPE_CHECKING:
    from armik.teleop.pose import HandPose


#: The resolution of a recorded cycle's ``t`` (`TeleopLoop` writes it to 6 decimals), seconds.
RECORDED_T_RESOLUTION_S = 1e-6


class RecordingPoseSource(FilePoseSource):
    """The raw poses of a recording, replayed in real time at the session times they came.

    Each pose is due at its cycle's ``t`` (the session's own clock), not at the sender's ``t``
    it carries: a sender that restarted its clock mid-session (a second ``armik send-test``)
    replayed its second run as one burst. The pose itself, its ``t`` included, is fed as it came.

    Raises:
        InputError: The recording is unreadable, holds no poses, or a cycle with a pose has no
            time.
    """

    MAX_GAP_S = None  # the session's clock never jumps: its gaps are the session's own

    def __init__(self, recording: str | Path, clock: Clock, speed: float = 1.0) -> None:
        header, cycles = read_recording(recording)
        handle, name = tempfile.mkstemp(prefix="armik-replay-", suffix=".jsonl")
        self._cycle_t: list[float] = []
        first_cycle_t: float | None = None
        arms: set[str] = set()
        try:
            with os.fdopen(handle, "w", encoding="utf-8") as poses:
                for cycle in cycles:
                    if first_cycle_t is None:
                        first_cycle_t = _cycle_time(cycle, recording)
                    if isinstance(cycle.get("arm"), str):
                        arms.add(cycle["arm"])
                    raw = cycle.get("raw_pose")
                    if raw is not None:
                        self._cycle_t.append(_cycle_time(cycle, recording))
                        poses.write(json.dumps(jsonable(raw)) + "\n")
        except InputError:
            os.unlink(name)
            raise
        if not self._cycle_t:
            os.unlink(name)
            raise InputError(f"recording '{recording}' holds no poses to replay")
        self._temporary = Path(name)
        #: The arms the recording's records name (empty: a one-arm recording).
        self.recorded_arms = tuple(sorted(arms))
        #: The recording's header: its rig and the hash of its configuration.
        self.header = header
        super().__init__(self._temporary, clock, speed)
        # The replay's clock starts at its first poll, the first cycle's, not at the first pose;
        # a cycle's t is written to the microsecond, so each pose is due that much before it
        # (or one rounded up would come a cycle late).
        assert first_cycle_t is not None  # there are poses, so there are cycles
        self._t_first = first_cycle_t + RECORDED_T_RESOLUTION_S

    def _line_t(self, pose: HandPose) -> float:
        """The session time of the cycle the pose on the current line came in."""
        return self._cycle_t[self._line_number - 1]

    def close(self) -> None:
        """Close and remove the temporary pose file; idempotent."""
        super().close()
        self._temporary.unlink(missing_ok=True)


def _cycle_time(cycle: Mapping[str, object], recording: str | Path) -> float:
    """A recorded cycle's session time ``t`` (`record_time`).

    Raises:
        InputError: It is missing or not a finite number.
    """
    t = record_time(cycle)
    if t is None:
        given = cycle.get("t")
        raise InputError(
            f"recording '{recording}': a cycle with a pose has no time ('t': {given!r})"
        )
    return t
