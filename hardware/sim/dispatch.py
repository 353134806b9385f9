"""Per-instruction behaviour of the simulated bus (the rules are listed in `engine`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from armik_hardware.protocol import BROADCAST_ID, ErrorCode, Frame, Instruction
from armik_hardware.sim.device import SimServo

if TYPE_CHECKING:
    from armik_hardware.sim.engine import Reply, SimChain

__all__ = ["dispatch"]

_CLEAR_MAGIC = bytes([0x01, 0x44, 0x58, 0x4C, 0x22])
_SRL_READ = 1
_SRL_ALL = 2


def _word(data: bytes, at: int) -> int:
    return data[at] | (data[at + 1] << 8)


def addressed(chain: SimChain, frame: Frame) -> list[SimServo]:
    """The servos an instruction reaches: every live one for broadcast, else those with its ID."""
    if frame.packet_id == BROADCAST_ID:  # each servo on its own: an unplugged twin hears nothing
        return [
            s for s in chain.servos if chain.hears(s) and not chain.faults.active(s.id, "silent")
        ]
    if chain.live(frame.packet_id) is None:
        return []
    # Several after an ID clash (all out of the box at ID 1, say): every one that hears it.
    return [s for s in chain.servos if s.id == frame.packet_id and chain.hears(s)]


def _answer(
    chain: SimChain,
    servo: SimServo,
    code: int,
    srl: int,
    data: bytes = b"",
    as_id: int | None = None,
) -> list[Reply]:
    # Unicast reply subject to Status Return Level (Ping is always answered, not via here).
    if servo.status_return_level < srl:
        return []
    return chain.reply(servo, code, data, as_id=as_id)


def _ping(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    by_id: dict[int, list[Reply]] = {}
    for servo in addressed(chain, frame):
        servo.note_traffic(now)
        model = servo.model_number
        data = bytes([model & 0xFF, model >> 8, servo.firmware])
        by_id.setdefault(servo.id, []).extend(chain.reply(servo, ErrorCode.NONE, data))
    if frame.packet_id != BROADCAST_ID:
        return [r for group in by_id.values() for r in group]  # `dispatch` collides a clash
    # A broadcast ping's replies come in slots by ID: two servos sharing one answer in the same
    # slot and collide, as a unicast ping's do (a scan saw one clean ID 1).
    return [
        r for group in by_id.values() for r in (chain.collide(group) if len(group) > 1 else group)
    ]


def _read(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    if frame.packet_id == BROADCAST_ID:
        return []
    replies: list[Reply] = []
    for servo in addressed(chain, frame):
        servo.note_traffic(now)
        if len(frame.params) != 4:
            replies += _answer(chain, servo, ErrorCode.DATA_LENGTH, _SRL_READ)
            continue
        code, data = servo.read_bytes(_word(frame.params, 0), _word(frame.params, 2))
        replies += _answer(chain, servo, code, _SRL_READ, data)
    return replies


def _simple(
    action: Callable[[SimServo, bytes], int],
) -> Callable[[SimChain, Frame, float], list[Reply]]:
    # Write-type instruction: execute on every target; reply only when unicast and SRL = 2.
    def handler(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
        replies: list[Reply] = []
        for servo in addressed(chain, frame):
            servo.note_traffic(now)
            old_id = servo.id  # assumption: a write to ID is answered from the old ID
            code = action(servo, frame.params)
            if frame.packet_id != BROADCAST_ID:
                replies += _answer(chain, servo, code, _SRL_ALL, as_id=old_id)
        return replies

    return handler


def _write(servo: SimServo, params: bytes) -> int:
    if len(params) < 3:
        return ErrorCode.DATA_LENGTH
    return servo.write_bytes(_word(params, 0), params[2:])


def _reg_write(servo: SimServo, params: bytes) -> int:
    if len(params) < 3:
        return ErrorCode.DATA_LENGTH
    return servo.reg_write(_word(params, 0), params[2:])


def _clear(servo: SimServo, params: bytes) -> int:
    if params != _CLEAR_MAGIC:
        return ErrorCode.DATA_RANGE
    return servo.clear_multi_turn()


def _after_reply(
    act: Callable[[SimServo, bytes], None], *, broadcast_ok: Callable[[bytes], bool]
) -> Callable[[SimChain, Frame, float], list[Reply]]:
    # Reboot / Factory Reset: the status packet leaves before the servo acts.
    def handler(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
        if frame.packet_id == BROADCAST_ID and not broadcast_ok(frame.params):
            return []
        replies: list[Reply] = []
        for servo in addressed(chain, frame):
            servo.note_traffic(now)
            if frame.packet_id != BROADCAST_ID:
                replies += _answer(chain, servo, ErrorCode.NONE, _SRL_ALL)
            act(servo, frame.params)
        return replies

    return handler


def _factory_reset(servo: SimServo, params: bytes) -> None:
    servo.factory_reset(params[0] if params else 0xFF)


def _read_list(
    chain: SimChain, frame: Frame, now: float, items: list[tuple[int, int, int]], fast: bool
) -> list[Reply]:
    # Sync/Bulk Read, plain or fast. items: (id, address, length) in the listed order.
    answered: list[tuple[SimServo, int, bytes]] = []
    replies: list[Reply] = []
    for dxl_id, _, _ in items:
        servo = chain.live(dxl_id)
        if servo is not None:
            servo.note_traffic(now)
    for dxl_id, address, length in items:
        servo = chain.live(dxl_id)
        if servo is None or servo.status_return_level < _SRL_READ:
            if chain.stall_policy == "stall":
                break
            continue
        code, data = servo.read_bytes(address, length)
        data = data if code == ErrorCode.NONE else bytes(length)
        if fast and answered and chain.faults.take(dxl_id, "drop") is not None:
            break  # its block is lost: the combined packet ends early
        if fast:
            answered.append((servo, code, data))
        else:
            replies += chain.reply(servo, code, data)
    if fast:
        announced = 1 + sum(length + 4 for _, _, length in items)
        return chain.fast_reply(answered, announced)
    return replies


def _sync_read(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    p = frame.params
    if frame.packet_id != BROADCAST_ID or len(p) < 5:
        return []
    address, length = _word(p, 0), _word(p, 2)
    items = [(dxl_id, address, length) for dxl_id in p[4:]]
    return _read_list(chain, frame, now, items, frame.instruction == Instruction.FAST_SYNC_READ)


def _bulk_read(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    p = frame.params
    if frame.packet_id != BROADCAST_ID or len(p) % 5:
        return []
    items = [(p[i], _word(p, i + 1), _word(p, i + 3)) for i in range(0, len(p), 5)]
    return _read_list(chain, frame, now, items, frame.instruction == Instruction.FAST_BULK_READ)


def _sync_write(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    p = frame.params
    if frame.packet_id != BROADCAST_ID or len(p) < 4:
        return []
    address, length = _word(p, 0), _word(p, 2)
    stride = 1 + length
    for i in range(4, len(p) - stride + 1, stride):
        servo = chain.live(p[i])
        if servo is not None:
            servo.note_traffic(now)
            servo.write_bytes(address, p[i + 1 : i + stride])
    return []


def _bulk_write(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    p = frame.params
    i = 0
    while frame.packet_id == BROADCAST_ID and i + 5 <= len(p):
        dxl_id, address, length = p[i], _word(p, i + 1), _word(p, i + 3)
        servo = chain.live(dxl_id)
        if servo is not None:
            servo.note_traffic(now)
            servo.write_bytes(address, p[i + 5 : i + 5 + length])
        i += 5 + length
    return []


def _unknown(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    replies: list[Reply] = []
    for servo in addressed(chain, frame):
        servo.note_traffic(now)
        if frame.packet_id != BROADCAST_ID:
            replies += _answer(chain, servo, ErrorCode.INSTRUCTION, _SRL_ALL)
    return replies


_HANDLERS: dict[int, Callable[[SimChain, Frame, float], list[Reply]]] = {
    Instruction.PING: _ping,
    Instruction.READ: _read,
    Instruction.WRITE: _simple(_write),
    Instruction.REG_WRITE: _simple(_reg_write),
    Instruction.ACTION: _simple(lambda servo, _: servo.action()),
    Instruction.CLEAR: _simple(_clear),
    Instruction.REBOOT: _after_reply(lambda s, _: s.reboot(), broadcast_ok=lambda _: True),
    Instruction.FACTORY_RESET: _after_reply(
        _factory_reset, broadcast_ok=lambda p: bool(p) and p[0] != 0xFF
    ),
    Instruction.SYNC_READ: _sync_read,
    Instruction.FAST_SYNC_READ: _sync_read,
    Instruction.BULK_READ: _bulk_read,
    Instruction.FAST_BULK_READ: _bulk_read,
    Instruction.SYNC_WRITE: _sync_write,
    Instruction.BULK_WRITE: _bulk_write,
}


def dispatch(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    """Execute one instruction packet on the chain and return the replies, in bus order.

    Two servos sharing the addressed ID both execute it and answer at once: their replies
    collide on the wire, which the host sees as one packet with a bad CRC.
    """
    replies = _HANDLERS.get(frame.instruction, _unknown)(chain, frame, now)
    if frame.packet_id != BROADCAST_ID and len(replies) > 1:
        return chain.collide(replies)
    return replies
