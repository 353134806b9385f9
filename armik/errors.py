"""Exceptions raised by armik.

Messages say what went wrong, where, the valid range and the next step. The solver never raises
for a target it cannot reach (it answers with ``converged=False`` and the closest in-limit
posture), and the teleop loop never raises for a per-cycle condition (stale input, a released
dead-man, a posture it will not follow): it holds and says why in its status. What is left to
raise is bad input and bad configuration; the servo layer's faults are in
``armik_hardware.errors``, with the servo IDs and decoded words on the exception.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager

EXIT_OK, EXIT_RUNTIME, EXIT_USAGE = 0, 1, 2
"""The exit codes of every ``armik`` command: success, a runtime failure, bad usage or input."""


class ArmikError(Exception):
    """Base of every error armik raises on purpose."""


class UsageError(ArmikError):
    """Bad command-line usage: a flag's value or combination (exit 2, one line)."""


class ConfigError(ArmikError):
    """A config file or value is missing, malformed or out of range.

    The message names the file and the key for a person; the attributes name them for code
    (an editor that marks the line, a set-up tool that offers the fix).

    Attributes:
        path: The file the value came from, when it came from one (else None).
        key: The table or key at fault, dotted as the file nests it
            (``"limits.wrist_ellipse.a_deg"``, ``"teleop.rate_hz"``), when one is (else None).
    """

    def __init__(self, message: str, *, path: str | None = None, key: str | None = None) -> None:
        super().__init__(message)
        self.path, self.key = path, key

    @classmethod
    def of_key(cls, key: str, problem: str) -> ConfigError:
        """The error about one key, said ``[table] name<problem>`` and naming ``key`` for code.

        ``key`` is dotted (``"teleop.rate_hz"``); ``problem`` follows the name as written
        (``" = -5: must be a positive number"``).
        """
        table, _, name = key.rpartition(".")
        return cls(f"[{table}] {name}{problem}", key=key)


class InputError(ArmikError):
    """A user-supplied input (a JSON line, a pose message, a CLI value) is malformed.

    Attributes:
        field: The field at fault, a dotted path such as ``"orientation.quat_wxyz[2]"`` or
            ``"start.elbow"``, when one is (else None).
        source: Where the input was read from (a file name, ``"-"`` for standard input), when
            known (else None).
        line: The line of ``source`` it was on, counting from 1, when it was read by lines.
    """

    def __init__(
        self,
        message: str,
        *,
        field: str | None = None,
        source: str | None = None,
        line: int | None = None,
    ) -> None:
        super().__init__(message)
        self.field, self.source, self.line = field, source, line


def check_known_keys(
    table: str, given: Iterable[str], valid: Sequence[str], where: str | None = None
) -> None:
    """Refuse a key of ``[table]`` (dotted: ``"filter.position"``) that is not in ``valid``.

    A typo must be an error, not a silent default. ``where`` begins the message (default
    ``[table]``; a config file's tables say their file too); ``table`` is ``""`` for a file's
    top level.

    Raises:
        ConfigError: The first unknown key, in sorted order, naming ``table.key``.
    """
    unknown = sorted(set(given) - set(valid))
    if unknown:
        name = unknown[0]
        where = where or f"[{table}]"
        raise ConfigError(
            f"{where}: unknown key {name!r} (valid keys: {', '.join(valid)})",
            key=f"{table}.{name}" if table else name,
        )


@contextmanager
def field_named(field: str) -> Iterator[None]:
    """Within it, an ``InputError`` that names no field is given ``field``, the part being read.

    For the checks deep below a field (a position too far, a start no arm can take) that do not
    know which field of the input they were given.
    """
    try:
        yield
    except InputError as err:
        if err.field is None:
            err.field = field
        raise


class CalibrationError(ArmikError):
    """A rig calibration step failed or disagrees with the rig description."""
