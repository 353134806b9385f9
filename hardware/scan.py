"""Listing the servos on a bus: the function behind ``armik scan``.

Protocol 2.0 has a broadcast Ping: every servo answers with its model number and firmware, in ID
order, and the SDK waits a fixed window for all of them. Protocol 1.0 has none (the replies would
collide), so each ID 0–252 is asked for its model number on its own, with a short timeout
(a few milliseconds, not the SDK's 34 ms floor), which keeps one baud rate under about 1.5 s.

Without a baud rate or a protocol, `scan_all` tries every standard rate (factory 57 600 first;
9600 only when asked for) and both protocols, and reports where each servo answered: servos
straight out of the box, or left at another rate by another tool, are found either way. A full
sweep takes about 10 s; ``--baud`` and ``--protocol`` cut it to about one second.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from armik_hardware.baud import SCAN_BAUDS
from armik_hardware.control_table import Register, model_names, model_table
from armik_hardware.errors import CommError, UnknownModelError
from armik_hardware.port import open_port
from armik_hardware.servo_io import ServoIO
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, PacketHandler, PortHandler

__all__ = [
    "ScanResult",
    "PROTOCOLS",
    "broadcast_scan",
    "scan_ids",
    "scan_open_port",
    "scan_port",
    "scan_all",
    "scan_handler",
    "format_scan",
]

logger = logging.getLogger(__name__)

PROTOCOLS = (2.0, 1.0)
"""Protocols a full scan tries, in this order."""

_MODEL_NUMBER = Register("Model_Number", 0, 2)
_ALL_IDS = range(0, 253)
_P1_TIMEOUT_S = 0.003  # plus twice the reply's wire time; a late reply still counts


@dataclass(frozen=True, slots=True)
class ScanResult:
    """One servo found on the bus.

    Attributes:
        id: Bus ID.
        model_number: Model_Number register value (e.g. 1020).
        model_name: The model name (e.g. ``"xm430-w350"``), or ``"unknown(<n>)"``.
        firmware: Firmware_Version; None when the servo did not answer its read (retried).
        protocol: Protocol it answered in (2.0 or 1.0).
        baud: Bit rate it answered at (0 if not known).
    """

    id: int
    model_number: int
    model_name: str
    firmware: int | None
    protocol: float = 2.0
    baud: int = 0


def _model_name(number: int) -> str:
    name = model_names().get(number)
    return name.replace("_", "-") if name else f"unknown({number})"


def broadcast_scan(port: PortHandler, baud: int = 0) -> list[ScanResult]:
    """Broadcast-ping an open port (Protocol 2.0) and list every servo that answered, by ID.

    Args:
        port: An open `dynamixel_sdk.PortHandler`.
        baud: The port's rate, recorded in the results.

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
        ScanResult(int(i), int(model), _model_name(int(model)), int(firmware), 2.0, baud)
        for i, (model, firmware) in sorted(found.items())
    ]


def _firmware(io: ServoIO, servo_id: int, model_number: int) -> int | None:
    try:
        reg = model_table(model_number)["Firmware_Version"]
    except (UnknownModelError, KeyError):
        return None
    try:  # with the bus's retries: a busy host can miss one reply, never print firmware 0
        return io.read(servo_id, reg)[0]
    except CommError:
        return None


def _p1_ping_sweep(port: PortHandler, ids: Iterable[int], timeout_ms: float) -> set[int]:
    # One Protocol 1.0 Ping per ID, a short wait each; a reply that arrives late (while the
    # next ID is being asked) still counts for the ID it came from.
    ph = PacketHandler(1.0)
    present: set[int] = set()
    for servo_id in ids:
        packet = [0xFF, 0xFF, servo_id, 2, 0x01, 0]
        if ph.txPacket(port, packet) != COMM_SUCCESS:
            port.is_using = False
            continue
        port.setPacketTimeoutMillis(timeout_ms)
        while True:
            reply, result = ph.rxPacket(port)
            if result != COMM_SUCCESS:
                break
            present.add(int(reply[2]))
            if reply[2] == servo_id:
                break
        port.is_using = False
    return present


def scan_ids(
    port: PortHandler, ids: Iterable[int] = _ALL_IDS, *, baud: int = 0
) -> list[ScanResult]:
    """Ping each ID in Protocol 1.0 (which has no broadcast Ping), then read what answered.

    Args:
        port: An open `dynamixel_sdk.PortHandler`.
        ids: IDs to try.
        baud: The port's rate (recorded, and it sets the wait per ID).

    Returns:
        The servos that answered, sorted by ID.
    """
    wire_ms = 60e3 / baud if baud else 0.0  # a 6-byte status packet at 10 bits per byte
    present = _p1_ping_sweep(port, ids, _P1_TIMEOUT_S * 1e3 + 2 * wire_ms)
    io = ServoIO(port, {}, 2, 0.02, protocol=1.0)
    found = []
    for servo_id in sorted(present):
        number, result, _ = io.try_read(servo_id, _MODEL_NUMBER)
        if number is None:
            logger.warning(
                "ID %d answered a ping but not a read of its model number (%s): left out; "
                "scan again",
                servo_id,
                io.result_text(result),
            )
            continue
        firmware = _firmware(io, servo_id, number)
        found.append(ScanResult(servo_id, number, _model_name(number), firmware, 1.0, baud))
    port.is_using = False
    return found


def scan_open_port(port: PortHandler, protocol: float, baud: int = 0) -> list[ScanResult]:
    """List the servos on an open port in one protocol.

    Raises:
        CommError: A Protocol 2.0 scan failed at the protocol level.
    """
    if protocol == 1.0:
        return scan_ids(port, baud=baud)
    return broadcast_scan(port, baud)


def scan_port(port: str, baud: int = 1_000_000, protocol: float = 2.0) -> list[ScanResult]:
    """Open a port, list its servos at one baud rate in one protocol, close it.

    Args:
        port: Device path, e.g. ``"/dev/ttyUSB0"``.
        baud: Baud rate the servos use.
        protocol: 2.0 (broadcast Ping) or 1.0 (one ID at a time).

    Returns:
        The servos found, sorted by ID.

    Raises:
        PortOpenError: The port could not be opened (the message says what to do next).
        CommError: The scan failed at the protocol level.
    """
    handler = open_port(port, baud)
    try:
        return scan_open_port(handler, protocol, baud)
    finally:
        handler.closePort()


def scan_all(
    port: str,
    bauds: Sequence[int] = SCAN_BAUDS,
    protocols: Sequence[float] = PROTOCOLS,
) -> list[ScanResult]:
    """Try every baud rate and protocol given; list each servo where it answered.

    The port stays open throughout (only its rate changes), so no other program can take it
    half-way. A rate the adapter refuses is skipped with a log line.

    Raises:
        PortOpenError: The port could not be opened.
    """
    handler = open_port(port, bauds[0])
    try:
        return scan_handler(handler, bauds, protocols)
    finally:
        handler.closePort()


def scan_handler(
    handler: PortHandler,
    bauds: Sequence[int] = SCAN_BAUDS,
    protocols: Sequence[float] = PROTOCOLS,
) -> list[ScanResult]:
    """`scan_all` on an open port; it is left at the last rate tried.

    Returns:
        Every servo found, sorted by ID, then protocol and baud.
    """
    results: list[ScanResult] = []
    for baud in bauds:
        if not handler.setBaudRate(baud):
            logger.warning("'%s' refuses %d baud; skipped", handler.getPortName(), baud)
            continue
        for protocol in protocols:
            try:
                results += scan_open_port(handler, protocol, baud)
            except CommError as err:  # garbled replies at this rate: a clash, or noise
                logger.warning("%d baud, Protocol %.1f: %s", baud, protocol, err)
    return sorted(results, key=lambda r: (r.id, r.protocol, r.baud))


def format_scan(results: list[ScanResult]) -> str:
    """A plain-text table of scan results (ID, model, firmware, protocol, baud), one per line.

    Returns:
        The table, or a one-line note if nothing answered.
    """
    if not results:
        return "no servos answered (check power, baud rate and wiring)"
    lines = [f"{'ID':>3}  {'model':<14}  {'firmware':>8}  {'protocol':>8}  {'baud':>8}"]
    lines += [
        f"{r.id:>3}  {r.model_name:<14}  {'?' if r.firmware is None else r.firmware:>8}  "
        f"{r.protocol:>8.1f}  {r.baud:>8}"
        for r in results
    ]
    return "\n".join(lines)
