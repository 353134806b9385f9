"""A servo's control-table memory: bytes laid out from the model table, typed access by name."""

from __future__ import annotations

from collections.abc import Iterator

from armik_hardware.control_table import ModelTable
from armik_hardware.protocol import ErrorCode
from armik_hardware.sim.registers import SimRegister, sim_registers

__all__ = ["Memory", "decode_value"]


def decode_value(raw: bytes | bytearray, *, signed: bool) -> int:
    """Register value from its little-endian bytes."""
    return int.from_bytes(raw, "little", signed=signed)


class Memory:
    """Control-table bytes of one servo.

    Attributes:
        table: The SDK control table the layout comes from.
        registers: Register by name (with simulator metadata), in address order.
    """

    def __init__(self, table: ModelTable) -> None:
        self.table = table
        self.registers: dict[str, SimRegister] = sim_registers(table)
        size = max(r.address + r.size for r in self.registers.values())
        self._bytes = bytearray(size)
        # name -> (address, size, signed): the hot path of every register access.
        self._loc = {r.name: (r.address, r.size, r.spec.signed) for r in self.registers.values()}
        self._owner: list[SimRegister | None] = [None] * size
        for reg in self.registers.values():
            for addr in range(reg.address, reg.address + reg.size):
                if self._owner[addr] is None:
                    self._owner[addr] = reg
        self.load_defaults()

    @property
    def size(self) -> int:
        """Number of bytes in the control table."""
        return len(self._bytes)

    def load_defaults(self, *, eeprom: bool = True, ram: bool = True) -> None:
        """Write every register's factory default (EEPROM area, RAM area or both)."""
        for reg in self.registers.values():
            if (reg.eeprom and eeprom) or (not reg.eeprom and ram):
                self.set(reg.name, reg.spec.default)

    def has(self, name: str) -> bool:
        """True if the model has the register."""
        return name in self._loc

    def get(self, name: str) -> int:
        """Decoded value of a register (no access check).

        Raises:
            KeyError: The model has no such register.
        """
        address, size, signed = self._loc[name]
        return int.from_bytes(self._bytes[address : address + size], "little", signed=signed)

    def get_or(self, name: str, default: int) -> int:
        """Decoded value, or `default` if the model lacks the register."""
        loc = self._loc.get(name)
        if loc is None:
            return default
        address, size, signed = loc
        return int.from_bytes(self._bytes[address : address + size], "little", signed=signed)

    def set(self, name: str, value: int) -> None:
        """Store a register value (no access or range check; wraps to the register's size).

        Raises:
            KeyError: The model has no such register.
        """
        address, size, _ = self._loc[name]
        mask = (1 << (8 * size)) - 1
        self._bytes[address : address + size] = (int(value) & mask).to_bytes(size, "little")

    def set_if(self, name: str, value: int) -> None:
        """Store a register value if the model has the register."""
        if name in self._loc:
            self.set(name, value)

    def raw(self, address: int, length: int) -> bytes:
        """Bytes of an address range (must lie inside the table)."""
        return bytes(self._bytes[address : address + length])

    def poke(self, address: int, data: bytes | bytearray) -> None:
        """Overwrite raw bytes (no checks)."""
        self._bytes[address : address + len(data)] = data

    def owner(self, address: int) -> SimRegister | None:
        """The register a byte belongs to, or None for a gap in the table."""
        return self._owner[address] if 0 <= address < len(self._owner) else None

    def covered(self, address: int, length: int) -> tuple[ErrorCode, list[SimRegister]]:
        """Registers a write of `length` bytes at `address` would touch.

        Returns:
            ``(ErrorCode.NONE, registers)`` if the range is made of whole registers;
            ``ACCESS`` if it touches a gap or runs past the table; ``DATA_LENGTH`` if it cuts a
            register in two.
        """
        if length <= 0:
            return ErrorCode.DATA_LENGTH, []
        if address < 0 or address + length > len(self._bytes):
            return ErrorCode.ACCESS, []
        regs: list[SimRegister] = []
        for addr in range(address, address + length):
            reg = self._owner[addr]
            if reg is None:
                return ErrorCode.ACCESS, []
            if not regs or regs[-1] is not reg:
                regs.append(reg)
        first, last = regs[0], regs[-1]
        if first.address < address or last.address + last.size > address + length:
            return ErrorCode.DATA_LENGTH, regs
        return ErrorCode.NONE, regs

    def __iter__(self) -> Iterator[SimRegister]:
        return iter(self.registers.values())
