"""An in-process `serial.Serial` stand-in backed by a `SimChain`, and a PortHandler over it.

dynamixel-sdk's `PortHandler` uses only ``in_waiting``, ``read(n)`` (non-blocking: it opens the
port with ``timeout=0``), ``write``, ``reset_input_buffer`` and ``close`` of its ``ser`` object,
and measures timeouts with ``getCurrentTime`` (milliseconds). `sim_port_handler` returns a real
`PortHandler` subclass whose ``ser`` is a `MockSerial` and whose clock is the chain's, so the
unmodified PacketHandler and Group* classes run against the simulator.

With a `ManualClock`, a read that finds nothing ready advances the clock by ``poll_step_s`` (or
less, to the next reply's arrival), so an SDK timeout of 34 ms or a broadcast ping's 0.8 s costs
no wall time. With ``wire_timing`` a reply arrives after the request's bytes, the Return Delay
Time and its own bytes at 10 bits per byte. ``usb_latency_s`` imitates a USB adapter's latency
timer (an FTDI's 16 ms Linux default): every reply reaches the host that much later than it left
the wire, while the wire itself is free again as soon as the bytes are through.
"""

from __future__ import annotations

from collections import deque

from armik_hardware.sim.clock import ManualClock
from armik_hardware.sim.engine import SimChain
from dynamixel_sdk import PortHandler

__all__ = ["MockSerial", "SimPortHandler", "sim_port_handler"]


class MockSerial:
    """Serial-port double: writes go to the chain, replies come back after their wire time.

    Args:
        chain: The simulated bus.
        baudrate: Bits per second for wire timing.
        wire_timing: Delay replies by bytes × 10 / baud + Return Delay Time.
        poll_step_s: Virtual time a fruitless read costs when nothing is pending.
        port: Name reported as ``port``.
        usb_latency_s: Delay between a reply leaving the wire and the host seeing it.
    """

    def __init__(
        self,
        chain: SimChain,
        *,
        baudrate: int = 1_000_000,
        wire_timing: bool = True,
        poll_step_s: float = 1e-4,
        port: str = "sim://chain",
        usb_latency_s: float = 0.0,
    ) -> None:
        self.chain = chain
        self.baudrate = baudrate
        self.wire_timing = wire_timing
        self.usb_latency_s = usb_latency_s
        self.poll_step_s = poll_step_s
        self.port = port
        self.timeout: float | None = 0
        self.is_open = True
        self._parser = chain.new_parser()
        self._ready = bytearray()
        self._pending: deque[tuple[float, bytes]] = deque()
        self._bus_free_at = 0.0
        self.bytes_written = 0

    def _byte_time(self, n: int) -> float:
        return n * 10.0 / self.baudrate if self.wire_timing else 0.0

    def _collect(self) -> None:
        now = self.chain.clock()
        while self._pending and self._pending[0][0] <= now:
            self._ready += self._pending.popleft()[1]

    def _wait_a_little(self, *, only_if_pending: bool) -> None:
        # Under a ManualClock, polling is what makes time pass. Small steps, so the SDK's
        # timeout check sees every instant a real poll would.
        clock = self.chain.clock
        if not isinstance(clock, ManualClock) or (only_if_pending and not self._pending):
            return
        step_to = clock() + self.poll_step_s
        if self._pending:
            step_to = min(step_to, self._pending[0][0])
        clock.advance_to(step_to)
        self._collect()

    @property
    def in_waiting(self) -> int:
        """Bytes that have arrived and not been read (polling it lets a reply in flight land)."""
        self._collect()
        if not self._ready:
            self._wait_a_little(only_if_pending=True)
        return len(self._ready)

    def read(self, size: int = 1) -> bytes:
        """Up to `size` arrived bytes, never blocking (advances a `ManualClock` when short)."""
        self._collect()
        if len(self._ready) < size:
            self._wait_a_little(only_if_pending=False)
        out = bytes(self._ready[:size])
        del self._ready[:size]
        return out

    def write(self, data: bytes | bytearray | list[int]) -> int:
        """Send request bytes to the chain and schedule its replies; returns the byte count."""
        raw = bytes(data)
        self.bytes_written += len(raw)
        clock = self.chain.clock
        t = max(clock(), self._bus_free_at) + self._byte_time(len(raw))
        if isinstance(clock, ManualClock):
            # Sending takes wire time; without this a burst of writes on a clock that nobody
            # advances would pile up an ever-growing backlog in front of the next reply.
            clock.advance_to(t)
        for reply in self.chain.respond_bytes(raw, self._parser, line_baud=self.baudrate):
            t += reply.delay_s if self.wire_timing else reply.injected_s
            t += self._byte_time(len(reply.data))
            self._pending.append((t + self.usb_latency_s, reply.data))
        self._bus_free_at = t
        if not self.wire_timing and not self.usb_latency_s:
            self._collect()
        return len(raw)

    def reset_input_buffer(self) -> None:
        """Discard bytes already arrived (later replies still arrive, as on a real port)."""
        self._collect()
        self._ready.clear()

    def reset_output_buffer(self) -> None:
        """Nothing is buffered on the way out."""

    def flush(self) -> None:
        """Writes are immediate."""

    def close(self) -> None:
        """Mark closed."""
        self.is_open = False

    def open(self) -> None:
        """Mark open."""
        self.is_open = True


class SimPortHandler(PortHandler):  # type: ignore[misc]  # the SDK ships no type hints
    """A dynamixel-sdk `PortHandler` whose serial port is a `MockSerial` on a chain.

    Args:
        chain: The simulated bus.
        wire_timing: Passed to `MockSerial`.
        usb_latency_s: Passed to `MockSerial`.
    """

    is_open: bool
    baudrate: int
    tx_time_per_byte: float

    def __init__(
        self, chain: SimChain, *, wire_timing: bool = True, usb_latency_s: float = 0.0
    ) -> None:
        super().__init__("sim://chain")
        self.chain = chain
        self.wire_timing = wire_timing
        self.usb_latency_s = usb_latency_s

    def setupPort(self, cflag_baud: int) -> bool:  # noqa: N802 (SDK method name)
        """Attach a fresh `MockSerial` instead of opening a device."""
        if self.is_open:
            self.closePort()
        self.ser = MockSerial(
            self.chain,
            baudrate=self.baudrate,
            wire_timing=self.wire_timing,
            usb_latency_s=self.usb_latency_s,
        )
        self.is_open = True
        self.ser.reset_input_buffer()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        return True

    def getCurrentTime(self) -> float:  # noqa: N802 (SDK method name)
        """The chain's clock in milliseconds (the SDK's unit)."""
        return float(self.chain.clock()) * 1000.0


def sim_port_handler(
    chain: SimChain,
    *,
    baudrate: int = 1_000_000,
    wire_timing: bool = True,
    usb_latency_s: float = 0.0,
) -> PortHandler:
    """An open dynamixel-sdk `PortHandler` talking to `chain` in-process.

    Args:
        chain: The simulated bus.
        baudrate: Baud rate to open with (must be in the SDK's list).
        wire_timing: Model the reply's wire time (free under a `ManualClock`).
        usb_latency_s: A USB adapter's latency timer, seconds (e.g. 0.016).

    Returns:
        The port, already open.

    Raises:
        ValueError: The SDK rejects the baud rate.
    """
    port = SimPortHandler(chain, wire_timing=wire_timing, usb_latency_s=usb_latency_s)
    port.baudrate = baudrate
    if not port.openPort():
        raise ValueError(f"dynamixel-sdk does not accept baud rate {baudrate}")
    return port
