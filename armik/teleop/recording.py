"""JSON Lines recordings of a teleoperation run: one header line, then one line per cycle.

Header (line 1)::

    {"format": "armik-recording", "version": 2, "armik_version": "0.1.0",
     "rig": {"name": "default", "path": "config/rig.toml"}, "config_sha256": "…",
     "start_time_utc": "2026-12-13T04:00:00+00:00"}

``config_sha256`` is the SHA-256 of the canonical JSON of the run's config (sorted keys, no
spaces, UTF-8), so two recordings made with the same settings carry the same hash.

Each cycle line is whatever dict the loop passes (raw pose, mapped target, IK summary, commanded
and present ticks, timings, state). The last line says how the session ended (version 2)::

    {"end": {"final_state": "STOPPED", "stop_reason": "end of input", "fault": null,
             "error": null, "cycles": 1500, "duration_s": 15.0, "deadline_misses": 2, …}}

``error`` is the one-line message of what went wrong outside the loop (a port that would not
open, a servo lost while the arm was lowered after it), ``fault`` a fault the loop saw (a servo,
or the port, lost mid-run); a two-arm session has each arm's holds, IK counts and clamps under
``arms`` instead of at the top. A session that crashed, or whose disk filled, has no end line:
the reader's ``end`` stays None. Version-1 recordings (no end line) are read as well.

Numpy arrays and scalars become lists and numbers, a ``HandPose`` becomes a pose message (so raw
input can be replayed), an ``Enum`` its name. NaN and
infinity are refused (JSON has neither): record ``None`` for "no value".

Every line is flushed as soon as it is written, so a crash loses at most the cycle being written;
the reader tolerates (and reports) a truncated last line. Lines are not fsync'ed: that protects
against power loss, not crashes, and costs milliseconds per cycle.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as dt
import hashlib
import json
import logging
import math
from collections.abc import Mapping
from enum import Enum
from pathlib import Path
from types import TracebackType
from typing import Any, TextIO

import numpy as np

import armik
from armik.errors import ArmikError, InputError
from armik.teleop.pose import HandPose, message_from_pose
from armik.teleop.states import LoopSummary

logger = logging.getLogger(__name__)

FORMAT_NAME = "armik-recording"
FORMAT_VERSION = 2
#: The versions this armik reads: 1 is 2 without the end line.
READABLE_VERSIONS = (1, 2)


class RecordingError(InputError):
    """A recording cannot be written (unserialisable value) or read (bad header, corrupt line)."""


class RecordingLost(ArmikError):
    """The recording's file stopped taking lines mid-session (disk full, a closed pipe)."""


def jsonable(value: object, where: str = "cycle") -> Any:
    """Convert ``value`` to plain JSON types, refusing NaN and unknown types.

    Raises:
        RecordingError: A non-finite number or an unsupported type; ``where`` names the field.
    """
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise RecordingError(f"{where} = {value}: NaN/infinity cannot be recorded; use None")
        return value
    if isinstance(value, np.generic):
        return jsonable(value.item(), where)
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist(), where)
    if isinstance(value, HandPose):
        return message_from_pose(value)
    if isinstance(value, Enum):
        return value.name
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(key): jsonable(item, f"{where}.{key}") for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(item, f"{where}[{i}]") for i, item in enumerate(value)]
    raise RecordingError(f"{where}: cannot record a {type(value).__name__}")


def config_hash(config: Mapping[str, object]) -> str:
    """SHA-256 (hex) of the canonical JSON of ``config``.

    Raises:
        RecordingError: The config holds a value that ``jsonable`` refuses.
    """
    canonical = json.dumps(
        jsonable(config, "config"), sort_keys=True, separators=(",", ":"), ensure_ascii=False
    )
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def record_time(record: Mapping[str, object]) -> float | None:
    """A cycle record's session time ``t``, or None where it is missing or no finite number.

    What a replay schedules a pose by and a view puts a record on its timeline at; a record
    edited by hand may lack it.
    """
    t = record.get("t")
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
        return None
    return float(t)


def session_config(
    raw: Mapping[str, object], rate_hz: float, rig_rate_hz: float
) -> dict[str, object]:
    """The configuration a session records and a replay compares.

    The rig file's tables, and the control rate when ``--rate`` set one other than the rig's
    (``rig_rate_hz``). The rate decides how a pose stream is filtered and speed-limited per
    cycle, so a replay at another rate makes other commands: its hash must differ, as a changed
    rig file's does.
    """
    if rate_hz == rig_rate_hz:
        return dict(raw)  # what a session without --rate hashed before: old recordings match
    return {**raw, "command_line": {"rate_hz": rate_hz}}


@dataclasses.dataclass(frozen=True, slots=True)
class RecordingHeader:
    """The first line of a recording.

    Attributes:
        version: Format version (``FORMAT_VERSION`` when written by this armik).
        armik_version: ``armik.__version__`` of the writer.
        rig_name: Name of the rig.
        rig_path: Path of the rig file, or ``None`` for a built-in rig.
        config_sha256: Hash of the canonical config (``config_hash``).
        start_time_utc: ISO 8601 start time, UTC.
    """

    version: int
    armik_version: str
    rig_name: str
    rig_path: str | None
    config_sha256: str
    start_time_utc: str

    def to_json(self) -> dict[str, Any]:
        """The header line as a dict."""
        return {
            "format": FORMAT_NAME,
            "version": self.version,
            "armik_version": self.armik_version,
            "rig": {"name": self.rig_name, "path": self.rig_path},
            "config_sha256": self.config_sha256,
            "start_time_utc": self.start_time_utc,
        }


def recorded_rig_path(rig_path: str, recording: str | Path) -> str | None:
    """A recording's rig file: as recorded, or beside the recording (moved there with it).

    Sessions record the rig's absolute path; a recording copied to another machine with its rig
    file next to it finds the file by its name. None when it is nowhere: its ticks mean angles
    only on that rig, so the caller says so.
    """
    recorded = Path(rig_path)
    beside = Path(recording).parent
    for candidate in (recorded, beside / recorded, beside / recorded.name):
        if candidate.is_file():
            return str(candidate)
    return None


class RecordingWriter:
    """Write a recording; use as a context manager (``with RecordingWriter(...) as rec:``).

    Args:
        path: Output file (created or truncated).
        rig_name: Name of the rig.
        rig_path: Path of the rig file, or ``None``.
        config: The run's full config, hashed into the header.
        start_time: Start time (default: now, UTC).

    Raises:
        RecordingError: The file cannot be opened or the config cannot be hashed.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        rig_name: str,
        rig_path: str | Path | None,
        config: Mapping[str, object],
        start_time: dt.datetime | None = None,
    ) -> None:
        start = start_time if start_time is not None else dt.datetime.now(dt.UTC)
        self.header = RecordingHeader(
            version=FORMAT_VERSION,
            armik_version=armik.__version__,
            rig_name=rig_name,
            rig_path=None if rig_path is None else str(rig_path),
            config_sha256=config_hash(config),
            start_time_utc=start.astimezone(dt.UTC).isoformat(),
        )
        self.path = Path(path)
        try:
            # A name that is not valid UTF-8 (a port, a file) must not stop a line being written.
            self._file = self.path.open("w", encoding="utf-8", errors="backslashreplace")
        except OSError as err:
            raise RecordingError(f"cannot write recording '{self.path}': {err.strerror}") from err
        self.cycles = 0
        self._write_line(self.header.to_json())

    def _write_line(self, obj: Any) -> None:
        line = json.dumps(obj, allow_nan=False, ensure_ascii=False) + "\n"
        try:
            self._file.write(line)
            self._file.flush()
        except OSError as err:  # a full disk, a pipe whose reader went away
            raise RecordingLost(
                f"the recording '{self.path}' could not be written on ({err.strerror}): "
                "stopping, as a session that was asked to record"
            ) from err

    def write(self, cycle: Mapping[str, object]) -> None:
        """Append one cycle and flush it.

        Raises:
            RecordingError: A value is NaN/infinite or of an unsupported type (nothing is written).
        """
        self._write_line(jsonable(cycle))
        self.cycles += 1

    def finish(self, summary: LoopSummary | None, error: BaseException | None = None) -> None:
        """Write the end line (``session_end``) and close; never raises.

        The session's own outcome matters more than its last line: a file that can no longer be
        written (the error may be exactly that) is logged and closed.
        """
        try:
            if not isinstance(error, RecordingLost) and not self._file.closed:
                self._write_line(jsonable(session_end(summary, error), "end"))
        except Exception as err:  # noqa: BLE001 - the session's own error must reach the user
            logger.error("recording '%s': no end line: %s", self.path, err)
        finally:
            self.close()

    def close(self) -> None:
        """Close the file; idempotent (a file that can no longer be written is closed too)."""
        if not self._file.closed:
            with contextlib.suppress(OSError):  # its last write failed (RecordingLost said so)
                self._file.close()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _ending(summary: LoopSummary) -> dict[str, Any]:
    """How a run (a session, or one of its arms) stopped."""
    return {
        "final_state": summary.final_state.value,
        "stop_reason": summary.stop_reason,
        "fault": summary.fault,
        "cycles": summary.cycles,
    }


def _arm_counts(summary: LoopSummary) -> dict[str, Any]:
    """What one arm's loop counted: holds, refused IK, clamps."""
    return {
        "hold_reasons": dict(summary.hold_reasons),
        "ik_not_converged": summary.ik_not_converged,
        "ik_refused": summary.ik_refused,
        "clamps": dict(summary.clamps),
    }


def tell_observer_end(
    observer: object, summary: LoopSummary | None, error: BaseException | None
) -> None:
    """Hand a cycle observer that has a ``log_end`` (a live view) the session's end line.

    Its cycles end with the last one the loop ran, which still reads ENGAGED or HOLD: without
    this a live view's timeline never said the session stopped, or why, where `armik view` of
    the recording does. Never raises: a view must not change how a session ends.
    """
    log_end = getattr(observer, "log_end", None)
    if log_end is None:
        return
    try:
        end = jsonable(session_end(summary, error), "end")["end"]
        log_end(end, summary.duration_s if summary is not None else 0.0)
    except Exception as err:  # noqa: BLE001 - the session's outcome matters more
        logger.warning("the view was not told how the session ended: %s", err)


def session_end(summary: LoopSummary | None, error: BaseException | None) -> dict[str, Any]:
    """The end line: how the session stopped, from its summary and what escaped it.

    ``summary`` is None when the session stopped before its loop returned (then ``error`` says
    why); ``error`` is None when nothing escaped the loop. A two-arm session's counts are each
    arm's, under ``arms`` (its own would read empty).
    """
    end: dict[str, Any] = {"final_state": None, "stop_reason": None, "fault": None}
    if summary is not None:
        end |= _ending(summary)
        if not summary.arms:
            end |= _arm_counts(summary)
        end |= {
            "duration_s": round(summary.duration_s, 6),
            "deadline_misses": summary.deadline_misses,
            "bus": summary.bus,
        }
        if summary.arms:
            end["arms"] = {a: _ending(s) | _arm_counts(s) for a, s in summary.arms.items()}
    end["error"] = None if error is None else (str(error) or type(error).__name__)
    return {"end": end}


def _header_from_json(obj: object, where: str) -> RecordingHeader:
    if not isinstance(obj, dict) or obj.get("format") != FORMAT_NAME:
        raise RecordingError(
            f"{where}: not an armik recording (line 1 has no format '{FORMAT_NAME}')"
        )
    version = obj.get("version")
    if version not in READABLE_VERSIONS or isinstance(version, bool):
        raise RecordingError(
            f"{where}: recording format version {version!r} is not supported "
            f"(this armik {armik.__version__} reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))})"
        )
    rig = obj.get("rig")
    try:
        if not isinstance(rig, dict):
            raise TypeError("rig")
        return RecordingHeader(
            version=int(version),
            armik_version=str(obj["armik_version"]),
            rig_name=str(rig["name"]),
            rig_path=None if rig.get("path") is None else str(rig["path"]),
            config_sha256=str(obj["config_sha256"]),
            start_time_utc=str(obj["start_time_utc"]),
        )
    except (KeyError, TypeError) as err:
        raise RecordingError(f"{where}: header misses field {err}") from err


class CycleReader:
    """Iterator over the cycle dicts of a recording (after the header).

    Attributes:
        truncated: Set once iteration reaches a last line that is cut off (a crash while writing);
            that line is skipped and a warning logged.
        cycles: Number of cycles yielded so far.
        end: The end line's dict (``session_end``) once iteration reached it; None before, and
            for a recording without one (version 1, a crash).
    """

    def __init__(self, path: Path, file: TextIO, first_line_number: int) -> None:
        self.path = path
        self.truncated = False
        self.cycles = 0
        self.end: dict[str, Any] | None = None
        self._file = file
        self._line_number = first_line_number

    def close(self) -> None:
        """Close the file early; iteration then stops."""
        self._file.close()

    def __iter__(self) -> CycleReader:
        return self

    def __next__(self) -> dict[str, Any]:
        if self._file.closed:
            raise StopIteration
        for line in self._file:
            self._line_number += 1
            if not line.strip():
                continue
            try:
                cycle = json.loads(line)
            except json.JSONDecodeError as err:
                if not line.endswith("\n"):  # only the last line can lack its newline
                    self.truncated = True
                    logger.warning(
                        "recording '%s': last line %d is truncated (%d bytes), ignored",
                        self.path,
                        self._line_number,
                        len(line),
                    )
                    break
                self._file.close()
                raise RecordingError(
                    f"recording '{self.path}' line {self._line_number}: corrupt ({err.msg})"
                ) from err
            if not isinstance(cycle, dict):
                self._file.close()
                raise RecordingError(
                    f"recording '{self.path}' line {self._line_number}: not a JSON object"
                )
            if set(cycle) == {"end"} and isinstance(cycle["end"], dict):
                self.end = cycle["end"]  # the last line: nothing after it is a cycle
                break
            self.cycles += 1
            return cycle
        self._file.close()
        raise StopIteration


def read_recording(path: str | Path) -> tuple[RecordingHeader, CycleReader]:
    """Open a recording: parse and check its header, return it with an iterator of cycles.

    The iterator reads lazily and owns the open file; it closes it at the end (or on ``close()``).

    Raises:
        RecordingError: The file cannot be read, is empty, is not an armik recording, or has an
            unsupported format version; later, while iterating, a corrupt line other than the last.
    """
    path = Path(path)
    try:
        file = path.open(encoding="utf-8", errors="replace")
    except OSError as err:
        raise RecordingError(f"cannot read recording '{path}': {err.strerror}") from err
    try:
        first = file.readline()
        if not first.strip():
            raise RecordingError(f"recording '{path}': empty file, no header")
        try:
            header_obj = json.loads(first)
        except json.JSONDecodeError as err:
            raise RecordingError(
                f"recording '{path}': header line is not JSON ({err.msg})"
            ) from err
        header = _header_from_json(header_obj, f"recording '{path}'")
    except RecordingError:
        file.close()
        raise
    return header, CycleReader(path, file, 1)
