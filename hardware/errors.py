"""Exceptions raised by the servo layer.

Each message names the servo (ID and joint where known), what happened and what to do next; the
values stay on the exception as attributes.
"""

from __future__ import annotations


class BusError(Exception):
    """Base of every error the servo layer raises on purpose."""


class UnknownModelError(BusError):
    """A servo model is not in the control tables that dynamixel-sdk ships."""


class PortOpenError(BusError):
    """The serial port could not be opened (missing, busy, or no permission)."""


class CommError(BusError):
    """A transaction failed at the protocol level (timeout, CRC, no status packet)."""


class ServoFault(BusError):
    """A servo reported a hardware error or stopped answering."""
