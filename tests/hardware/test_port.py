"""Opening a port for one program only, and the latency-timer notes (hardware/port.py).

The lock is exercised for real on pseudo-terminals; the latency notes with an injected platform.
"""

from __future__ import annotations

import logging
import os
import sys
import termios
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import serial
from armik_hardware.errors import PortOpenError
from armik_hardware.port import check_latency_timer, latency_advice, open_port

NOBODY = 65534

posix_only = pytest.mark.skipif(sys.platform == "win32", reason="needs a pseudo-terminal")


@dataclass
class Pty:
    master: int
    slave: int
    path: str


@pytest.fixture
def pty() -> Iterator[Pty]:
    master, slave = os.openpty()
    try:
        yield Pty(master, slave, os.ttyname(slave))
    finally:
        os.close(slave)
        os.close(master)


def in_use_message(path: str) -> str:
    return (
        f"'{path}' is in use by another program (another armik, a Dynamixel Wizard or a "
        f"ROS node); stop it first (find it: `fuser {path}`)"
    )


def as_nobody(task: Callable[[], str]) -> str:
    """Run ``task`` in a child process with uid/gid nobody; its result or error as text."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover -- the child
        try:
            os.close(read_end)
            os.setgid(NOBODY)
            os.setuid(NOBODY)
            out = task()
        except BaseException as err:  # noqa: BLE001 -- reported to the parent
            out = f"{type(err).__name__}: {err}"
        finally:
            os.write(write_end, out.encode())
            os._exit(0)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as pipe:
        out_bytes = pipe.read()
    os.waitpid(pid, 0)
    return out_bytes.decode()


# -- the lock --------------------------------------------------------------------------------


@posix_only
def test_a_second_open_is_refused_with_one_line_naming_the_port(pty: Pty) -> None:
    first = open_port(pty.path, 1_000_000)
    try:
        with pytest.raises(PortOpenError) as info:
            open_port(pty.path, 1_000_000)
        assert str(info.value) == in_use_message(pty.path)
        assert "\n" not in str(info.value)
        assert first.is_open
    finally:
        first.closePort()


@posix_only
def test_the_port_opens_again_once_the_first_holder_closes_it(pty: Pty) -> None:
    first = open_port(pty.path, 1_000_000)
    first.closePort()
    second = open_port(pty.path, 1_000_000)
    try:
        assert second.is_open
    finally:
        second.closePort()


@posix_only
def test_a_refused_open_leaves_the_holders_baud_rate_and_input_alone(pty: Pty) -> None:
    first = open_port(pty.path, 1_000_000)
    try:
        os.write(pty.master, b"\xff\xff\xfd")  # a reply on its way to the holder
        with pytest.raises(PortOpenError):
            open_port(pty.path, 57_600)
        assert termios.tcgetattr(pty.slave)[5] == termios.B1000000  # ospeed
        got = b""
        deadline = time.monotonic() + 1.0
        while len(got) < 3 and time.monotonic() < deadline:
            got += first.readPort(3 - len(got))
        assert got == b"\xff\xff\xfd"
    finally:
        first.closePort()


@posix_only
def test_pyserial_exclusive_is_refused_while_armik_holds_the_port(pty: Pty) -> None:
    first = open_port(pty.path, 1_000_000)
    try:
        with pytest.raises(serial.SerialException):
            serial.Serial(pty.path, exclusive=True)
    finally:
        first.closePort()
    serial.Serial(pty.path, exclusive=True).close()


@posix_only
def test_armik_is_refused_while_a_pyserial_exclusive_user_holds_the_port(pty: Pty) -> None:
    other = serial.Serial(pty.path, exclusive=True)
    try:
        with pytest.raises(PortOpenError, match="is in use by another program"):
            open_port(pty.path, 1_000_000)
    finally:
        other.close()


@pytest.mark.skipif(
    sys.platform != "linux" or os.geteuid() != 0,
    reason="root switches to nobody here; as a user the tests above already hit TIOCEXCL",
)
def test_unprivileged_opens_get_the_in_use_message_while_held_and_work_after(pty: Pty) -> None:
    os.chown(pty.path, NOBODY, NOBODY)  # so that only TIOCEXCL can refuse nobody

    def open_and_close() -> str:
        open_port(pty.path, 1_000_000).closePort()
        return "opened"

    def plain_open() -> str:  # as a program that takes no lock would
        os.close(os.open(pty.path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK))
        return "opened"

    first = open_port(pty.path, 1_000_000)
    try:
        assert as_nobody(open_and_close) == f"PortOpenError: {in_use_message(pty.path)}"
        assert as_nobody(plain_open).startswith("OSError: [Errno 16]")  # EBUSY: TIOCEXCL
    finally:
        first.closePort()
    assert as_nobody(open_and_close) == "opened"
    assert as_nobody(plain_open) == "opened"


# -- latency timer ---------------------------------------------------------------------------
# The Linux sysfs reading itself is tested in test_bus.py (test_latency_timer_warning).


def test_the_linux_warning_carries_the_linux_advice(tmp_path: Path, caplog) -> None:
    (tmp_path / "ttyUSB7").mkdir()
    (tmp_path / "ttyUSB7" / "latency_timer").write_text("16\n")
    with caplog.at_level(logging.INFO, logger="armik_hardware.port"):
        assert check_latency_timer("/dev/ttyUSB7", 1, tmp_path, platform="linux") == 16
    [record] = caplog.records
    assert record.levelno == logging.WARNING
    assert latency_advice("/dev/ttyUSB7", "linux") in record.getMessage()


@pytest.mark.parametrize(
    ("platform", "port", "words"),
    [
        ("darwin", "/dev/cu.usbserial-FT3M9A2B", ["on macOS", "IOSSDATALAT"]),
        ("darwin", "/dev/tty.usbserial-FT3M9A2B", ["on macOS", "IOSSDATALAT"]),
        ("win32", "COM3", ["on Windows", "USB Serial Port (COM3)"]),
        ("win32", "\\\\.\\com12", ["on Windows", "USB Serial Port (COM12)"]),
    ],
)
def test_macos_and_windows_say_once_how_to_set_the_timer(
    platform: str, port: str, words: list[str], tmp_path: Path, caplog
) -> None:
    with caplog.at_level(logging.INFO, logger="armik_hardware.port"):
        assert check_latency_timer(port, 1, tmp_path, platform=platform) is None
    [record] = caplog.records
    assert record.levelno == logging.WARNING
    message = record.getMessage()
    assert "cannot read the USB latency timer" in message
    assert latency_advice(port, platform) in message
    assert all(word in message for word in words)
    assert "\n" not in message


@pytest.mark.parametrize(
    ("platform", "port"),
    [
        ("darwin", "/dev/ttys003"),  # a pty
        ("darwin", "/dev/cu.usbmodem1101"),  # CDC-ACM (OpenRB-150): no latency timer
        ("win32", "/dev/pts/3"),
        ("win32", "sim://chain"),
        ("linux", "/dev/pts/3"),
    ],
)
def test_no_note_for_ports_without_a_usb_serial_timer(
    platform: str, port: str, tmp_path: Path, caplog
) -> None:
    with caplog.at_level(logging.DEBUG, logger="armik_hardware.port"):
        assert check_latency_timer(port, 1, tmp_path, platform=platform) is None
    assert caplog.records == []


def test_linux_advice_names_the_real_tty_behind_a_symlink(tmp_path: Path) -> None:
    link = tmp_path / "usb-FTDI_USB__-__Serial_Converter_FT3M9A2B-if00-port0"
    link.symlink_to("/dev/ttyUSB3")
    advice = latency_advice(str(link), "linux")
    assert "`echo 1 | sudo tee /sys/bus/usb-serial/devices/ttyUSB3/latency_timer`" in advice
    assert 'DRIVER=="ftdi_sio", ATTR{latency_timer}="1"' in advice
    assert "1 ms" in advice


def test_windows_advice_walks_the_device_manager_to_the_setting() -> None:
    assert latency_advice("COM7", "win32").endswith(
        "Device Manager > Ports (COM & LPT) > USB Serial Port (COM7) > Properties > "
        "Port Settings > Advanced > Latency Timer (msec) = 1"
    )


def test_macos_advice_names_the_driver_setting_and_the_ioctl() -> None:
    advice = latency_advice("/dev/cu.usbserial-FT3M9A2B", "darwin")
    assert "FTDI's VCP driver" in advice and "LatencyTimer" in advice
    assert "IOSSDATALAT" in advice
    assert "sysfs" not in advice and "Device Manager" not in advice


@pytest.mark.parametrize("platform", ["linux", "darwin", "win32", "freebsd14"])
def test_every_advice_is_one_line_about_the_latency_timer(platform: str) -> None:
    advice = latency_advice("/dev/ttyUSB0", platform)
    assert "latency timer" in advice and "\n" not in advice
