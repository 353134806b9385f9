"""Exceptions raised by armik.

Messages say what went wrong, where, the valid range and the next step. The solver never raises
for a target it cannot reach (it answers with ``converged=False`` and the closest in-limit
posture), and the teleop loop never raises for a per-cycle condition (stale input, a released
dead-man, a posture it will not follow): it holds and says why in its status. What is left to
raise is bad input and bad configuration; the servo layer's faults are in
``armik_hardware.errors``, with the servo IDs and decoded words on the exception.
"""

from __future__ import annotations

EXIT_OK, EXIT_RUNTIME, EXIT_USAGE = 0, 1, 2
"""The exit codes of every ``armik`` command: success, a runtime failure, bad usage or input."""


class ArmikError(Exception):
    """Base of every error armik raises on purpose."""


class UsageError(ArmikError):
    """Bad command-line usage: a flag's value or combination (exit 2, one line)."""


class ConfigError(ArmikError):
    """A config file or value is missing, malformed or out of range."""


class InputError(ArmikError):
    """A user-supplied input (a JSON line, a pose message, a CLI value) is malformed."""


class CalibrationError(ArmikError):
    """A rig calibration step failed or disagrees with the rig description."""
