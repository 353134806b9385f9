"""The rig's torque policy, applied when a `DynamixelBus` closes (every exit path).

* ``hold``: torque stays on where the arm is; the bus watchdog is switched off first, or the
  servos would stop holding (and refuse goals) once the host stops talking.
* ``rest_then_off``: move to the rest posture through the normal clamp and rate limit (one sync
  write per cycle, at most ``rest_timeout_s``), then torque off. If moving fails (e.g. a servo
  stopped answering, which is often why we are exiting), torque goes off straight away.
* ``off``: torque off at once.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

from hardware.errors import BusError
from hardware.mapping import Clamp

if TYPE_CHECKING:
    from hardware.bus import DynamixelBus

__all__ = ["REST_TOLERANCE_RAD", "apply_torque_policy", "move_to_rest"]

logger = logging.getLogger(__name__)

REST_TOLERANCE_RAD = math.radians(2.0)
"""A joint this close to its rest angle counts as arrived."""


def move_to_rest(bus: DynamixelBus) -> bool:
    """Stream the rest posture at the rate limit until the arm is there or the time is up.

    Time is counted in cycles (``cycle_s`` each, waited with ``bus.sleep``), so the bound holds
    on a simulated clock too.

    Returns:
        True if every joint reached its rest angle within `REST_TOLERANCE_RAD`.

    Raises:
        BusError: A servo fault or comm failure while moving.
    """
    rig = bus.rig
    rest = {j: a for j, a in rig.torque.rest.items() if j in bus.joints}
    if not rest:
        return True
    cycle = rig.bus.cycle_s
    for _ in range(max(1, math.ceil(rig.torque.rest_timeout_s / cycle))):
        sent = bus.write_goals(rest, dt_s=cycle)
        state = bus.read_present()
        commanded = all(not (r.clamps & Clamp.RATE) for r in sent.values())
        arrived = all(
            abs(state.positions_rad[j] - sent[j].sent_rad) <= REST_TOLERANCE_RAD for j in rest
        )
        if commanded and arrived and not state.stale:
            return True
        bus.sleep(cycle)
    logger.warning("rest posture not reached within %.1f s", rig.torque.rest_timeout_s)
    return False


def apply_torque_policy(bus: DynamixelBus) -> None:
    """Apply ``bus.rig.torque.policy`` to a configured bus.

    Raises:
        BusError: Torque could not be taken off some servo (``rest_then_off`` / ``off``).
    """
    policy = bus.rig.torque.policy
    if policy == "hold":
        if bus.torque_enabled:
            bus.disable_watchdog()
            logger.info("torque policy hold: servos keep holding their last goal")
        return
    try:
        if policy == "rest_then_off" and bus.torque_enabled:
            try:
                move_to_rest(bus)
            except BusError as err:
                logger.error("moving to rest failed (%s): torque off where the arm is", err)
    finally:  # also when a second Ctrl-C interrupts the move: torque goes off, then it propagates
        bus.torque_off()
        logger.info("torque policy %s: torque off", policy)
