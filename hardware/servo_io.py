"""Register transactions on dynamixel-sdk, with per-servo error bytes, retries and counters.

Built on the SDK's `PacketHandler` at the level below its convenience calls, for two reasons
(docs/dynamixel.md, 'SDK pitfalls'):

* `GroupSyncRead` hides each servo's error byte (so the alert bit of a shut-down servo is never
  seen) and returns no partial data. Here the Sync Read instruction is sent with ``syncReadTx``
  and every reply is collected with ``rxPacket``, keeping its error byte.
* The SDK's reply timeout has a ~34 ms floor (it assumes a 16 ms USB latency timer). Here each
  transaction is sent first and the timeout is then set from the rig (``rx_timeout_s``).

All times come from the port handler's clock (`PortHandler.getCurrentTime`), the same clock the
SDK times out on, so a simulator with a virtual clock stays consistent.
"""

from __future__ import annotations

import errno
import functools
import logging
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import ParamSpec, TypeVar

import serial
from armik_hardware.control_table import Register
from armik_hardware.eeprom_backup import EepromGuard
from armik_hardware.errors import DEVICE_ERRORS, CommError, PortLost
from armik_hardware.health import ServoHealth
from armik_hardware.protocol1 import ALARM_BITS, p2_error_from_p1
from dynamixel_sdk import COMM_SUCCESS, GroupSyncWrite, PacketHandler, PortHandler

__all__ = ["SyncReadResult", "ServoIO"]

logger = logging.getLogger(__name__)

#: errno values that mean the device itself is gone or broken (not, say, a missing file).
_DEVICE_ERRNOS = frozenset({errno.EIO, errno.ENXIO, errno.ENODEV, errno.EBADF, errno.EPIPE})


def _is_port_failure(err: BaseException) -> bool:
    """True for an error of the serial device; other OSErrors are bugs and must stay visible."""
    if isinstance(err, serial.SerialException) or not isinstance(err, OSError):
        return True  # pyserial's own, or termios.error
    return err.errno in _DEVICE_ERRNOS


_T = TypeVar("_T")
_P = ParamSpec("_P")


def _os_words(err: BaseException) -> str:
    """The OS's words ("Input/output error") for an OSError or a strerror-less termios.error."""
    strerror = getattr(err, "strerror", None)
    if strerror:
        return str(strerror)
    if len(err.args) == 2 and isinstance(err.args[1], str):
        return err.args[1]
    return str(err)


def _port_failure_is_a_fault(method: Callable[_P, _T]) -> Callable[_P, _T]:
    """Turn an OS error from the port (adapter unplugged, simulator gone) into `PortLost`.

    A transaction then ends like any other bus fault (the loop reports it, the exit path still
    tries the torque policy) instead of escaping as an internal error.
    """

    @functools.wraps(method)
    def guarded(*args: _P.args, **kwargs: _P.kwargs) -> _T:
        try:
            return method(*args, **kwargs)
        except DEVICE_ERRORS as err:
            if not _is_port_failure(err):
                raise
            io = args[0]
            assert isinstance(io, ServoIO)
            logger.debug("port failure in %s", method.__name__, exc_info=True)
            raise PortLost(str(io.port.getPortName()), _os_words(err)) from err

    return guarded


def _le(value: int, size: int) -> list[int]:
    """Little-endian bytes of a register value (negative values in two's complement)."""
    return list((value & ((1 << (8 * size)) - 1)).to_bytes(size, "little"))


@dataclass(slots=True)
class SyncReadResult:
    """The replies to one Sync Read.

    Attributes:
        data: Reply data by servo ID (little-endian bytes), for the servos that answered.
        errors: Status error byte by servo ID, for the servos that answered.
        failed: Servo ID -> SDK result code, for the first servo that did not answer properly
            (later servos in the list are not read: a missing reply stalls the chain).
    """

    data: dict[int, bytes] = field(default_factory=dict)
    errors: dict[int, int] = field(default_factory=dict)
    failed: dict[int, int] = field(default_factory=dict)


class ServoIO:
    """One thread's access to a bus: reads, writes, sync read/write, ping.

    Args:
        port: An open `dynamixel_sdk.PortHandler`.
        health: Counters by servo ID; transactions with unknown IDs are not counted.
        retries: Extra attempts for single reads and writes.
        rx_timeout_s: Wait for one status packet, seconds.
        protocol: ``2.0`` or ``1.0``. Protocol 1.0 has no Sync Read: `sync_read` sends a Bulk
            Read of the same block from every servo (one reply each, in order, like a Sync Read)
            or, with ``bulk_read=False`` (AX series), reads each servo on its own. Its error
            bits are translated to the Protocol 2.0 form (`p2_error_from_p1`) so the rest of
            the bus layer reads one kind of error byte.
        bulk_read: Protocol 1.0 only: every servo on the bus understands Bulk Read (MX, X).
    """

    def __init__(
        self,
        port: PortHandler,
        health: Mapping[int, ServoHealth],
        retries: int,
        rx_timeout_s: float,
        *,
        protocol: float = 2.0,
        bulk_read: bool = True,
    ) -> None:
        self.port = port
        self.protocol = protocol
        self.bulk_read = bulk_read
        self.ph = PacketHandler(protocol)
        self.eeprom_guard: EepromGuard | None = None
        """Backs a servo up before its first EEPROM write and logs each one (None: nothing)."""
        self.health = health
        self.retries = retries
        self.rx_timeout_ms = rx_timeout_s * 1e3
        self._alarms: dict[int, int] = {}

    def alarm_bits(self, servo_id: int) -> int:
        """Protocol 1.0: the alarm bits (voltage, overheating, overload) of a servo's last status.

        They sit where Hardware_Error_Status has the same conditions (bits 0, 2, 5), so
        `armik_hardware.health.hardware_error_words` reads them; AX/MX 1.0 firmware has no such
        register. 0 in Protocol 2.0 and for a servo not heard from.
        """
        return self._alarms.get(servo_id, 0)

    def release_port(self) -> None:
        """Make the port usable again after a transaction was interrupted half-way.

        An exception between request and reply (Ctrl-C, SIGTERM) leaves the SDK's port marked
        busy, and every later instruction would fail with "Port is in use!"; the exit path,
        which must still reach every servo, calls this first. Bytes of the broken reply are
        dropped with it.
        """
        self.port.is_using = False
        try:
            self.port.clearPort()
        except DEVICE_ERRORS as err:  # a lost port: the next transaction says so, as PortLost
            logger.debug("could not clear the port: %s", err)

    def now_s(self) -> float:
        """The bus clock, seconds: the port's own clock if it has one (a simulator), else monotonic.

        The stock `PortHandler` clock is ``time.time`` (wall time, which can jump); fault budgets
        are kept on ``time.monotonic`` instead.
        """
        if type(self.port).getCurrentTime is PortHandler.getCurrentTime:
            return time.monotonic()
        return float(self.port.getCurrentTime()) / 1e3

    def result_text(self, result: int) -> str:
        """The SDK's words for a result code, without its ``[TxRxResult]`` prefix."""
        return str(self.ph.getTxRxResult(result)).removeprefix("[TxRxResult] ")

    def _record(self, servo_id: int, result: int, error: int) -> None:
        h = self.health.get(servo_id)
        if h is not None:
            h.record(result, error, self.now_s())

    def _wire_ms(self, n_bytes: int) -> float:
        return float(getattr(self.port, "tx_time_per_byte", 0.0)) * n_bytes

    def status_bytes(self, n_params: int) -> int:
        """Bytes of a status packet carrying ``n_params`` data bytes in this protocol."""
        return (6 if self.protocol == 1.0 else 11) + n_params

    def _receive(self, servo_id: int, n_params: int) -> tuple[bytes, int, int]:
        """Wait for one servo's status packet with exactly ``n_params`` data bytes.

        Unlike the SDK's ``readRx`` this also skips a same-ID packet of the wrong length (a late
        reply to an earlier instruction), which would otherwise be read as data.

        Returns:
            (data, SDK result code, status error byte).
        """
        if self.protocol == 1.0:
            return self._receive_p1(servo_id, n_params)
        while True:
            packet, result = self.ph.rxPacket(self.port, False)
            if result != COMM_SUCCESS:
                return b"", int(result), 0
            length = packet[5] | (packet[6] << 8)
            if packet[4] == servo_id and length == n_params + 4:
                return bytes(packet[9 : 9 + n_params]), COMM_SUCCESS, int(packet[8])
            logger.debug("skipped a stray status packet from ID %d", packet[4])

    def _receive_p1(self, servo_id: int, n_params: int) -> tuple[bytes, int, int]:
        # Protocol 1.0 status packet: FF FF ID LEN ERR DATA… CHK, LEN = n_params + 2.
        while True:
            packet, result = self.ph.rxPacket(self.port)
            if result != COMM_SUCCESS:
                return b"", int(result), 0
            if packet[2] == servo_id and packet[3] == n_params + 2:
                self._alarms[servo_id] = int(packet[4]) & ALARM_BITS
                error = p2_error_from_p1(int(packet[4]))
                return bytes(packet[5 : 5 + n_params]), COMM_SUCCESS, error
            logger.debug("skipped a stray status packet from ID %d", packet[2])

    # -- single transactions -----------------------------------------------------------------

    def _discard_late_replies(self, owed: int, first_sent_s: float, reply_bytes: int) -> None:
        """After a retry succeeded, wait out the replies the earlier attempts may still send.

        A reply later than the timeout can answer the retry, and the retry's own reply then
        arrives after it. Protocol 2.0 status packets carry no sequence number, so a same-sized
        read sent next would take that packet for its answer (a Max limit read as the Min). The
        answer just taken came at most as late as the time since the first attempt was sent; a
        servo (or host) slow for a while is as slow with the replies still owed, so each gets
        that long again plus a timeout. This costs time only after a timed-out attempt of a
        servo that does answer: about two timeouts more for a reply lost outright.
        """
        late_ms = (self.now_s() - first_sent_s) * 1e3
        for _ in range(owed):
            self.port.setPacketTimeoutMillis(
                late_ms + self.rx_timeout_ms + self._wire_ms(reply_bytes)
            )
            packet, result = (
                self.ph.rxPacket(self.port)
                if self.protocol == 1.0
                else self.ph.rxPacket(self.port, False)
            )
            if result != COMM_SUCCESS:
                break
            logger.debug(
                "discarded a late status packet from ID %d",
                packet[2 if self.protocol == 1.0 else 4],
            )
        self.port.is_using = False

    @_port_failure_is_a_fault
    def try_read(self, servo_id: int, reg: Register) -> tuple[int | None, int, int]:
        """One read of a register, no retry.

        Returns:
            (unsigned value or None, SDK result code, status error byte).
        """
        result = int(self.ph.readTx(self.port, servo_id, reg.address, reg.size))
        error = 0
        data = b""
        if result == COMM_SUCCESS:
            self.port.setPacketTimeoutMillis(
                self.rx_timeout_ms + self._wire_ms(self.status_bytes(reg.size))
            )
            data, result, error = self._receive(servo_id, reg.size)
        self._record(servo_id, result, error)
        if result != COMM_SUCCESS:
            return None, result, error
        return int.from_bytes(data, "little"), COMM_SUCCESS, error

    @_port_failure_is_a_fault
    def read(self, servo_id: int, reg: Register) -> tuple[int, int]:
        """Read a register, retrying.

        Returns:
            (unsigned value, status error byte); the value is valid even if the alert bit is set.

        Raises:
            CommError: No good reply after ``1 + retries`` attempts.
        """
        result = COMM_SUCCESS
        first_sent_s = self.now_s()
        for attempt in range(1 + self.retries):
            value, result, error = self.try_read(servo_id, reg)
            if value is not None:
                if attempt:
                    self._discard_late_replies(attempt, first_sent_s, self.status_bytes(reg.size))
                return value, error
        text = self.result_text(result)
        raise CommError(
            f"servo ID {servo_id}: reading {reg.name} failed {1 + self.retries} times ({text})",
            servo_id=servo_id, result_code=int(result), result_text=text,
        )  # fmt: skip

    @_port_failure_is_a_fault
    def write(self, servo_id: int, reg: Register, value: int) -> int:
        """Write a register and wait for the servo's status, retrying.

        Args:
            servo_id: Bus ID.
            reg: The register.
            value: Value (negative values are sent in two's complement).

        Returns:
            The status error byte (0 = accepted).

        Raises:
            CommError: No good reply after ``1 + retries`` attempts.
        """
        if reg.eeprom and self.eeprom_guard is not None:
            self.eeprom_guard.before_write(self, servo_id, reg, value)
        payload = _le(value, reg.size)
        result = COMM_SUCCESS
        first_sent_s = self.now_s()
        for attempt in range(1 + self.retries):
            result = int(self.ph.writeTxOnly(self.port, servo_id, reg.address, reg.size, payload))
            error = 0
            if result == COMM_SUCCESS:
                self.port.setPacketTimeoutMillis(
                    self.rx_timeout_ms + self._wire_ms(self.status_bytes(0))
                )
                _, result, error = self._receive(servo_id, 0)
            self._record(servo_id, result, error)
            if result == COMM_SUCCESS:
                if attempt:
                    self._discard_late_replies(attempt, first_sent_s, self.status_bytes(0))
                return int(error)
        text = self.result_text(result)
        raise CommError(
            f"servo ID {servo_id}: writing {reg.name} = {value} failed {1 + self.retries} times "
            f"({text})",
            servo_id=servo_id, result_code=int(result), result_text=text,
        )  # fmt: skip

    @_port_failure_is_a_fault
    def write_no_reply(self, servo_id: int, reg: Register, value: int) -> None:
        """Write a register that may not be acknowledged (e.g. Status_Return_Level).

        A reply, if one comes within the timeout, is consumed so that it cannot be mistaken for
        the answer to the next instruction.
        """
        if reg.eeprom and self.eeprom_guard is not None:
            self.eeprom_guard.before_write(self, servo_id, reg, value)
        payload = _le(value, reg.size)
        if self.ph.writeTxOnly(self.port, servo_id, reg.address, reg.size, payload) == COMM_SUCCESS:
            self.port.setPacketTimeoutMillis(
                self.rx_timeout_ms + self._wire_ms(self.status_bytes(0))
            )
            self._receive(servo_id, 0)
        self.port.is_using = False

    @_port_failure_is_a_fault
    def ping(self, servo_id: int) -> tuple[int | None, int]:
        """Ping one servo.

        Returns:
            (model number or None, SDK result code).
        """
        model, result, error = self.ph.ping(self.port, servo_id)
        self._record(servo_id, int(result), int(error))
        return (int(model) if result == COMM_SUCCESS else None), int(result)

    # -- group transactions ------------------------------------------------------------------

    @_port_failure_is_a_fault
    def sync_write(self, reg: Register, values: Mapping[int, int]) -> None:
        """One Sync Write of a register to several servos (no replies).

        Raises:
            CommError: The instruction could not be sent (port busy or TX failure).
        """
        group = GroupSyncWrite(self.port, self.ph, reg.address, reg.size)
        for servo_id, value in values.items():
            group.addParam(servo_id, _le(value, reg.size))
        result = int(group.txPacket())
        if result != COMM_SUCCESS:
            text = self.result_text(result)
            raise CommError(
                f"sync write of {reg.name} failed: {text}",
                result_code=int(result), result_text=text,
            )  # fmt: skip

    @_port_failure_is_a_fault
    def sync_read(self, ids: Iterable[int], address: int, length: int) -> SyncReadResult:
        """One Sync Read, keeping every reply's error byte.

        Args:
            ids: Servo IDs, in the order they should reply.
            address: First register address.
            length: Bytes per servo.

        Returns:
            The replies; `SyncReadResult.failed` names the first servo that did not answer.
        """
        id_list = list(ids)
        out = SyncReadResult()
        if self.protocol == 1.0 and not self.bulk_read:
            return self._read_each(id_list, address, length)
        if self.protocol == 1.0:
            param = [byte for i in id_list for byte in (length, i, address)]
            result = int(self.ph.bulkReadTx(self.port, param, len(param)))
        else:
            result = int(
                self.ph.syncReadTx(self.port, address, length, id_list, len(id_list), False)
            )
        if result != COMM_SUCCESS:
            out.failed[id_list[0]] = result
            return out
        self.port.setPacketTimeoutMillis(
            self.rx_timeout_ms + self._wire_ms(len(id_list) * self.status_bytes(length))
        )
        for servo_id in id_list:
            data, result, error = self._receive(servo_id, length)
            self._record(servo_id, result, error)
            if result != COMM_SUCCESS:
                out.failed[servo_id] = result
                break
            out.data[servo_id] = data
            out.errors[servo_id] = error
        # rxPacket leaves the port free only after a reply or a timeout; make sure it is free.
        self.port.is_using = False
        return out

    def _read_each(self, id_list: list[int], address: int, length: int) -> SyncReadResult:
        # Protocol 1.0 without Bulk Read: one Read per servo; a silent one stalls nobody.
        out = SyncReadResult()
        block = Register("block", address, length)
        for servo_id in id_list:
            value, result, error = self.try_read(servo_id, block)
            if value is None:
                out.failed.setdefault(servo_id, result)
                continue
            out.data[servo_id] = value.to_bytes(length, "little")
            out.errors[servo_id] = error
        return out

    def read_block(self, ids: list[int], block: Register, retries: int) -> SyncReadResult:
        """A Sync Read with retries, then per-servo reads for whoever is still missing.

        A dead servo stalls every servo listed after it (DynamixelSDK #364), so after
        ``retries`` repeated sync reads each missing servo is read on its own: that names the
        culprit (its counters grow) and rescues the servos behind it.

        Returns:
            Replies for every servo that answered one way or the other.
        """
        res = self.sync_read(ids, block.address, block.size)
        for _ in range(retries):
            if not res.failed:
                break
            h = self.health.get(next(iter(res.failed)))
            if h is not None:
                h.retries += 1
            res = self.sync_read(ids, block.address, block.size)
        for servo_id in ids:
            if servo_id not in res.data:
                value, _, error = self.try_read(servo_id, block)
                if value is not None:
                    res.data[servo_id] = value.to_bytes(block.size, "little")
                    res.errors[servo_id] = error
        return res
