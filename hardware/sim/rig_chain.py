"""A simulated chain shaped like a rig: its IDs and models, shafts where the rig says.

``make_chain`` builds identical servos with factory registers; a demo or a test of the whole
bridge wants the rig's own chain instead — mixed models, each servo standing at a chosen joint
angle (the rig's rest posture by default), so the arm "powers up" where a real one would hang.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

from hardware.mapping import fold_ticks, ticks_from_rad
from hardware.rig import Rig
from hardware.sim.device import Clock, SimServo
from hardware.sim.engine import SimChain


def chain_from_rig(
    rig: Rig,
    *,
    clock: Clock = time.monotonic,
    joint_angles_rad: Mapping[str, float] | None = None,
) -> SimChain:
    """Servos with the rig's IDs and models, each shaft at a joint angle.

    Args:
        rig: The rig to imitate (registers other than the position stay at factory values:
            ``DynamixelBus.connect`` writes the rig's settings, as on a real chain).
        clock: Time source, seconds.
        joint_angles_rad: Where each joint stands at power-up; default: the rig's torque-policy
            rest posture, 0 for joints it does not list.
    """
    angles = dict(rig.torque.rest_rad) if joint_angles_rad is None else dict(joint_angles_rad)
    servos = []
    for spec in rig.servos:
        servo = SimServo(spec.id, spec.model, clock=clock)
        ticks = ticks_from_rad(
            angles.get(spec.joint, 0.0), spec.zero_ticks, spec.direction, spec.gear_ratio
        )
        servo.write("Present_Position", fold_ticks(round(ticks)))
        servo.memory.set("Goal_Position", servo.read("Present_Position"))
        servos.append(servo)
    return SimChain(servos, clock)
