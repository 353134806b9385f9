"""Opening the serial port, and the Linux USB latency-timer check.

An FTDI adapter (U2D2, USB2Dynamixel) holds received bytes until its buffer fills or its latency
timer expires; the Linux default of 16 ms costs up to 16 ms per reply and caps a 7-servo loop at
about 50 Hz whatever the baud rate (DynamixelSDK #330, dynamixel.md §4.2). The timer is visible
in sysfs for ``ftdi_sio`` devices only; CDC-ACM boards and pseudo-terminals have none.
"""

from __future__ import annotations

import errno
import logging
import os
from pathlib import Path

from dynamixel_sdk import PortHandler

from hardware.errors import PortOpenError

__all__ = ["SYSFS_USB_SERIAL", "open_port", "read_latency_timer_ms", "check_latency_timer"]

logger = logging.getLogger(__name__)

SYSFS_USB_SERIAL = Path("/sys/bus/usb-serial/devices")
"""Where Linux exposes ``<tty>/latency_timer`` for USB-serial adapters."""


def open_port(port: str, baud: int) -> PortHandler:
    """Open a serial port through dynamixel-sdk and set its baud rate.

    Args:
        port: Device path, e.g. ``"/dev/ttyUSB0"``.
        baud: Baud rate (the SDK accepts its own list only, up to 4 Mbps).

    Returns:
        The open `dynamixel_sdk.PortHandler`.

    Raises:
        PortOpenError: The port is missing, not permitted, busy, or the baud rate is refused;
            the message says what to do next.
    """
    handler = PortHandler(port)
    handler.baudrate = baud
    try:
        ok = handler.openPort()
    except OSError as err:  # serial.SerialException is an OSError
        raise PortOpenError(_open_failure(port, err)) from err
    if not ok:
        raise PortOpenError(
            f"could not open '{port}' at {baud} baud: dynamixel-sdk refuses that baud rate; "
            "use 57600, 115200, 1000000, 2000000, 3000000 or 4000000"
        )
    return handler


def _open_failure(port: str, err: OSError) -> str:
    code = err.errno
    text = str(err)
    if code == errno.ENOENT or "No such file" in text or not os.path.exists(port):
        return (
            f"could not open '{port}': no such device; is the adapter plugged in? "
            "list candidates with `ls /dev/serial/by-id/`, then `armik scan --port PORT`"
        )
    if code == errno.EACCES or "Permission denied" in text:
        return (
            f"could not open '{port}': permission denied; add yourself to the port's group "
            "(`sudo usermod -aG dialout $USER`, then log in again)"
        )
    if code == errno.EBUSY or "busy" in text.lower():
        return f"could not open '{port}': busy; another program holds it (find it: `fuser {port}`)"
    return f"could not open '{port}': {text}"


def read_latency_timer_ms(port: str, sysfs_root: Path = SYSFS_USB_SERIAL) -> int | None:
    """The USB latency timer of a port in ms, or None if it has none (pty, CDC-ACM, not Linux).

    Args:
        port: Device path; symlinks such as ``/dev/serial/by-id/...`` are followed.
        sysfs_root: The sysfs folder holding ``<tty>/latency_timer`` (a parameter for tests).
    """
    tty = os.path.basename(os.path.realpath(port))
    try:
        return int((sysfs_root / tty / "latency_timer").read_text().strip())
    except (OSError, ValueError):
        return None


def check_latency_timer(port: str, max_ms: int, sysfs_root: Path = SYSFS_USB_SERIAL) -> int | None:
    """Warn (log) with the fix if the port's USB latency timer is above ``max_ms``.

    Ports without a latency timer are skipped quietly.

    Returns:
        The timer in ms, or None if the port has none.
    """
    timer = read_latency_timer_ms(port, sysfs_root)
    if timer is not None and timer > max_ms:
        tty = os.path.basename(os.path.realpath(port))
        logger.warning(
            "USB latency timer of %s is %d ms (> %d ms): every reply can wait that long. Fix: "
            "`echo 1 | sudo tee %s/%s/latency_timer`, or for good a udev rule "
            'ACTION=="add", SUBSYSTEM=="usb-serial", DRIVER=="ftdi_sio", ATTR{latency_timer}="1"',
            port,
            timer,
            max_ms,
            sysfs_root,
            tty,
        )
    return timer
