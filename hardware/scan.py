"""Listing the servos on a bus: the function behind ``armik scan --port PORT [--baud B]``.

A broadcast Ping makes every servo answer with its model number and firmware version. The SDK
waits a fixed window for all replies (about 0.8 s at 1 Mbps), so a scan always takes that long.
"""

from __future__ import annotations

from dataclasses import dataclass

from armik_hardware.control_table import model_names
from armik_hardware.errors import CommError
from armik_hardware.port import open_port
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, PacketHandler, PortHandler

__all__ = ["ScanResult", "broadcast_scan", "scan_port", "format_scan"]


@dataclass(frozen=True, slots=True)
class ScanResult:
    """One servo found on the bus.

    Attributes:
        id: Bus ID.
        model_number: Model_Number register value (e.g. 1020).
        model_name: The SDK's model name (e.g. ``"xm430-w350"``), or ``"unknown(<n>)"``.
        firmware: Firmware_Version.
    """

    id: int
    model_number: int
    model_name: str
    firmware: int


def _model_name(number: int) -> str:
    name = model_names().get(number)
    return name.replace("_", "-") if name else f"unknown({number})"


def broadcast_scan(port: PortHandler) -> list[ScanResult]:
    """Broadcast-ping an open port and list every servo that answered, by ID.

    Args:
        port: An open `dynamixel_sdk.PortHandler`.

    Returns:
        The servos found, sorted by ID (empty if none answered).

    Raises:
        CommError: Replies arrived but were garbled, or the port failed.
    """
    found, result = PacketHandler(2.0).broadcastPing(port)
    port.is_using = False
    if result not in (COMM_SUCCESS, COMM_RX_TIMEOUT):
        text = PacketHandler(2.0).getTxRxResult(result)
        raise CommError(f"scan of '{port.getPortName()}' failed: {text}")
    return [
        ScanResult(int(i), int(model), _model_name(int(model)), int(firmware))
        for i, (model, firmware) in sorted(found.items())
    ]


def scan_port(port: str, baud: int = 1_000_000) -> list[ScanResult]:
    """Open a port, list its servos, close it.

    Args:
        port: Device path, e.g. ``"/dev/ttyUSB0"``.
        baud: Baud rate the servos use.

    Returns:
        The servos found, sorted by ID.

    Raises:
        PortOpenError: The port could not be opened (the message says what to do next).
        CommError: The scan failed at the protocol level.
    """
    handler = open_port(port, baud)
    try:
        return broadcast_scan(handler)
    finally:
        handler.closePort()


def format_scan(results: list[ScanResult]) -> str:
    """A plain-text table of scan results (ID, model, firmware), one servo per line.

    Returns:
        The table, or a one-line note if nothing answered.
    """
    if not results:
        return "no servos answered (check power, baud rate and wiring)"
    lines = [f"{'ID':>3}  {'model':<14}  {'firmware':>8}"]
    lines += [f"{r.id:>3}  {r.model_name:<14}  {r.firmware:>8}" for r in results]
    return "\n".join(lines)
