"""Protocol 1.0 on the simulated bus: P1.0 instruction frames served by the P2.0 dispatch.

The instruction *semantics* (broadcast, Status Return Level, reply order, stalls, access rules)
are the same in both protocols; only the framing and the field widths differ. So a Protocol 1.0
request is rewritten into the Protocol 2.0 form `armik_hardware.sim.dispatch` serves (one-byte
addresses and lengths widened to two) and the replies are encoded as Protocol 1.0 status packets
by `SimChain` (error bits instead of an error number, see `armik_hardware.protocol1`).

What differs and is handled here (eManual protocol1, docs/dynamixel.md, 'Protocol 1.0 differences'):

* Ping: the reply carries no data (Protocol 2.0 sends the model number and firmware); the SDK
  reads the model number with a separate Read. A broadcast Ping is not answered (the replies of
  every servo would collide; dynamixel-sdk reports it as not available).
* Bulk Read (0x92): parameters ``00`` then ``LEN ID ADDR`` per servo; each servo answers with its
  own status packet, in the listed order. There is no Sync Read, Fast Read, Bulk Write or Clear.
  AX-12A/18A firmware has no Bulk Read (``bulk_read = false`` in ``models.toml``): an AX servo
  ignores it, and the servos listed after it wait for its reply forever, so they stay silent too.
* Reset (0x06) takes no parameter: everything goes back to factory values.
* Reboot (0x08) exists only on newer MX firmware; it is served like Protocol 2.0's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from armik_hardware.protocol import BROADCAST_ID, ErrorCode, Frame, Instruction
from armik_hardware.protocol1 import Instruction1

if TYPE_CHECKING:
    from armik_hardware.sim.engine import Reply, SimChain

__all__ = ["respond_p1"]

_SRL_ALL = 2
_UNKNOWN = 0xFF  # not a Protocol 2.0 instruction either: dispatch answers Instruction Error


def _w(value: int) -> bytes:
    return bytes([value & 0xFF, value >> 8])


def _to_p2(frame: Frame) -> Frame:
    """The Protocol 2.0 frame that asks the same as a Protocol 1.0 one."""
    p, inst = frame.params, frame.instruction
    if inst == Instruction1.READ and len(p) == 2:
        return Frame(frame.packet_id, Instruction.READ, _w(p[0]) + _w(p[1]))
    if inst in (Instruction1.WRITE, Instruction1.REG_WRITE) and len(p) >= 2:
        return Frame(frame.packet_id, inst, _w(p[0]) + p[1:])
    if inst == Instruction1.ACTION:
        return Frame(frame.packet_id, Instruction.ACTION, b"")
    if inst == Instruction1.RESET:
        return Frame(frame.packet_id, Instruction.FACTORY_RESET, b"\xff")
    if inst == Instruction1.REBOOT:
        return Frame(frame.packet_id, Instruction.REBOOT, b"")
    if inst == Instruction1.SYNC_WRITE and len(p) >= 2:
        return Frame(frame.packet_id, Instruction.SYNC_WRITE, _w(p[0]) + _w(p[1]) + p[2:])
    if inst == Instruction1.BULK_READ and len(p) >= 1 and (len(p) - 1) % 3 == 0:
        items = b"".join(bytes([p[i + 1]]) + _w(p[i + 2]) + _w(p[i]) for i in range(1, len(p), 3))
        return Frame(frame.packet_id, Instruction.BULK_READ, items)
    if inst in (Instruction1.READ, Instruction1.WRITE, Instruction1.REG_WRITE):
        return Frame(frame.packet_id, inst, b"")  # too short: dispatch answers a length error
    return Frame(frame.packet_id, _UNKNOWN, p)


def _ping(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    from armik_hardware.sim.dispatch import addressed

    if frame.packet_id == BROADCAST_ID:
        return []
    # Every servo with that ID that hears it answers (a box of new AX servos, all ID 1): the
    # replies collide, as in Protocol 2.0; before, one answered cleanly.
    replies: list[Reply] = []
    for servo in addressed(chain, frame):
        servo.note_traffic(now)
        replies += chain.reply(servo, ErrorCode.NONE)
    return chain.collide(replies) if len(replies) > 1 else replies


def respond_p1(chain: SimChain, frame: Frame, now: float) -> list[Reply]:
    """Serve one Protocol 1.0 instruction frame (from `StreamParser1`) on the chain."""
    from armik_hardware.sim.dispatch import dispatch

    if frame.instruction == Instruction1.PING:
        return _ping(chain, frame, now)
    if frame.instruction == Instruction1.BULK_READ:
        frame = _up_to_first_without_bulk_read(chain, frame)
    return dispatch(chain, _to_p2(frame), now)


def _up_to_first_without_bulk_read(chain: SimChain, frame: Frame) -> Frame:
    """A Bulk Read cut before the first listed servo whose firmware lacks it (AX)."""
    from armik_hardware.model_data import legacy_models

    p = frame.params
    for i in range(1, len(p) - 2, 3):
        servo = chain.live(p[i + 1])
        model = legacy_models().get(servo.model_number) if servo is not None else None
        if model is not None and not model.bulk_read:
            return Frame(frame.packet_id, frame.instruction, p[:i])
    return frame
