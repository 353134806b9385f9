"""Simulated servos as they leave the factory, and the bus rate a simulated chain runs at.

Straight out of the box every Dynamixel has ID 1 and its factory baud rate (X series and MX:
57 600; AX: 1 Mbps), so a box of them on one bus is a clash. Bringing them up means connecting
one at a time: `out_of_the_box_chain` builds such a box with only the first servo plugged in,
and `plug_next` connects the next one (``armik sim --out-of-the-box`` does it on SIGUSR1).
`set_aside` disconnects every servo plugged in so far (SIGUSR2), as the owner of an AX rig must
when its first joint keeps the factory ID 1; once every servo has been plugged in, `plug_next`
connects the ones set aside again.
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Sequence

from armik_hardware.baud import register_from_baud
from armik_hardware.sim.device import Clock, SimServo
from armik_hardware.sim.engine import SimChain

__all__ = ["out_of_the_box_chain", "plug_next", "set_aside", "set_chain_baud"]


def out_of_the_box_chain(
    count: int,
    model: int | str = "xm430-w350",
    *,
    protocol: float = 2.0,
    clock: Clock = time.monotonic,
    models: Sequence[int | str] | None = None,
) -> SimChain:
    """`count` factory-fresh servos, all ID 1 at their factory baud; only the first plugged in.

    ``models``: one model per servo in plug-in order (a rig's, servo by servo), instead of
    `count` of `model`. The chain answers only at each servo's own rate (``strict_baud``).

    Raises:
        ValueError: `count` is not positive, or a model does not speak `protocol`.
    """
    from armik_hardware.sim import new_servo

    kinds = list(models) if models is not None else [model] * count
    if not kinds:
        raise ValueError(f"need at least one servo, got {len(kinds)}")
    servos = [new_servo(1, kind, protocol=protocol, clock=clock) for kind in kinds]
    for servo in servos[1:]:
        servo.connected = False
    chain = SimChain(servos, clock, protocol=protocol, strict_baud=True)
    _UNPLUGGED[chain] = servos[1:]
    return chain


#: The servos of each box chain not plugged in yet, in plug-in order (`out_of_the_box_chain`).
_UNPLUGGED: weakref.WeakKeyDictionary[SimChain, list[SimServo]] = weakref.WeakKeyDictionary()


def plug_next(chain: SimChain) -> bool:
    """Connect the next servo never plugged in; when none is left, those set aside again.

    Returns:
        False if every servo was already connected.
    """
    with chain.lock:
        waiting = _UNPLUGGED.get(chain)
        if waiting is None:  # not a box: the first unplugged servo in chain order
            waiting = [s for s in chain.all_servos if not s.connected][:1]
        if waiting:
            waiting.pop(0).connected = True
            return True
        aside = [s for s in chain.all_servos if not s.connected]
        for servo in aside:
            servo.connected = True
        return bool(aside)


def set_aside(chain: SimChain) -> int:
    """Disconnect every servo plugged in (the ones set up so far); returns how many."""
    with chain.lock:
        plugged = [s for s in chain.all_servos if s.connected]
        for servo in plugged:
            servo.connected = False
        return len(plugged)


def set_chain_baud(chain: SimChain, baud: int) -> None:
    """Set every servo's Baud_Rate register to `baud` and make the chain answer only at it.

    Raises:
        ValueError: A servo's model cannot run at that rate.
    """
    with chain.lock:
        for servo in chain.all_servos:
            servo.memory.set("Baud_Rate", register_from_baud(servo.memory.table, baud))
        chain.strict_baud = True
