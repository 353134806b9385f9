"""The rig's torque policy, applied when a `DynamixelBus` closes (every exit path).

A real arm has gravity: a joint whose torque goes off away from rest falls. So the policy acts
only on servos this session turned on, and never on a faulty one (a servo with a hardware error,
one that stopped answering or rebooted is left exactly as it is: touching it can only make things
worse). First every healthy servo's bus watchdog is switched off, which also clears a trip (a
tripped servo refuses goals), so that the servos hold whatever happens to the host. A servo that
does not answer is asked again, `EXIT_PASSES` times `EXIT_RETRY_WAIT_S` apart (a bus that stalls
for a second as the exit begins, a USB adapter's hiccup, is waited for: the arm is still up);
one that never answers is given up on, left as it is, and named in the error the exit path
ends with. Then:

* ``hold``: one more status read (a servo that rebooted since the last health poll is limp, and
  is named in the error), then nothing more; the servos keep holding their last goal.
* ``rest_then_off``: lower the healthy joints to the rest posture (`move_to_rest`: one
  `armik_hardware.joint_move.JointMove`, every joint at most ``rest_speed_rad_s``, all arriving
  together), then torque off on the joints that are at rest. A servo that faults on the way is
  dropped from the move, the others go on. If the arm does not arrive, or the move is interrupted
  (a second Ctrl-C), it is left holding where it stopped: torque never goes off away from rest. A
  joint without a rest angle is left holding where it is. Torque goes off on a joint at rest only
  when no other joint of its arm may still hold away from rest (`release_at_rest`): under a
  faulted shoulder that still holds (an input-voltage error, a silent servo) or one without a
  rest angle, the elbow at its rest angle carries the forearm, and released it would let it fall;
  above an elbow that still holds bent, the shoulder at rest carries the forearm held out in
  front, and released it would let the arm swing.
* ``off``: torque off at once on the healthy servos (the user asked for a limp arm).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from armik_hardware.errors import BusError, CommError, PortLost, ServoFault
from armik_hardware.joint_move import JointMove
from armik_hardware.rig import GRIPPER, ServoSpec, arm_of
from armik_hardware.servo_bus import PresentState

if TYPE_CHECKING:
    from armik_hardware.bus import DynamixelBus

__all__ = [
    "INTERRUPTED_LOWERING",
    "REST_TOLERANCE_RAD",
    "RestOutcome",
    "apply_torque_policy",
    "move_to_rest",
    "release_at_rest",
]

logger = logging.getLogger(__name__)

REST_TOLERANCE_RAD = math.radians(2.0)
"""A joint this close to its rest angle counts as arrived."""

EXIT_PASSES = 6
"""How many times the exit path asks a servo that does not answer (module docstring)."""
EXIT_RETRY_WAIT_S = 0.25
"""The wait between those passes: 1.25 s in all, beyond a second's stall of the bus."""
EXIT_PATIENCE_S = 2.0
"""Wall time the passes after the first may take in all: each asks every silent servo with the
rig's retries and reply timeout, so on a dead bus of 14 servos they took 5.5 s, and with the
largest timeouts a rig file allows, minutes."""


@dataclass(frozen=True, slots=True)
class RestOutcome:
    """How a move to rest ended.

    Attributes:
        arrived: Every joint with a rest angle that is still driven got there (within
            `REST_TOLERANCE_RAD` of the rest angle itself, not of a goal clamped short of it); a
            joint that faults is dropped from the move.
        at_rest: The servos whose joints are at rest: the only ones whose torque may go off.
        away_deg: Joint -> how far from rest it stayed, degrees (the joints that did not arrive).
        unlisted: Joints without a rest angle: they hold where they are, torque on.
    """

    arrived: bool
    at_rest: tuple[ServoSpec, ...] = ()
    away_deg: Mapping[str, float] = field(default_factory=dict)
    unlisted: tuple[str, ...] = ()


def move_to_rest(bus: DynamixelBus) -> RestOutcome:
    """Lower the active joints to the rig's rest posture in one `JointMove`, cycle by cycle.

    Time is counted in cycles (``cycle_s`` each, waited with ``bus.sleep``), so the speeds hold
    on a simulated clock too, and a host slower than its cycle only makes the move slower. The
    move starts only once every active joint has been read (a joint whose reply is lost is read
    again until it answers or faults); a servo that faults during the move is dropped from it
    (the bus marks it), the others go on. If the arm does not get to rest, every joint is told to
    stay where it is (goal = present), so that none keeps pushing against what stopped it.

    Raises:
        PortLost: The port itself failed.
        BusError: The joints could not all be read before the move.
    """
    rig = bus.rig
    cycle = rig.bus.cycle_s
    state = _read_everyone(bus)
    bus.reseed(state)
    rest_rad = rig.torque.rest
    active = bus.active_servos()
    unlisted = tuple(s.joint for s in active if s.joint not in rest_rad)
    rest = {s.joint: rest_rad[s.joint] for s in active if s.joint in rest_rad}
    if not rest:
        return RestOutcome(True, (), {}, unlisted)
    speeds = {s.joint: min(rig.torque.rest_speed_rad_s, s.max_speed_rad_s) for s in active}
    move = JointMove.plan({j: state.positions_rad[j] for j in rest}, rest, speeds)
    holders = [f"{j} (faulted, may still hold)" for j in _faulted_but_maybe_holding(bus)]
    holders += [f"{j} (no rest angle)" for j in unlisted if _holds_arm(j)]
    under = f", except in the arm of {', '.join(holders)}" if holders else ""
    bus.notify(
        f"lowering {_arms_of(bus)} to rest ({move.duration_s:.1f} s), then torque off{under}"
    )
    steps = math.ceil(move.duration_s / cycle) + math.ceil(rig.torque.rest_timeout_s / cycle)
    for step in range(steps + 1):
        moving = {s.joint for s in bus.active_servos()} & set(rest)
        if not moving:  # every joint of the move faulted on the way: none is left to lower
            return RestOutcome(True, (), {}, unlisted)
        goals = move.at(step * cycle)
        bus.write_goals({j: goals[j] for j in moving}, dt_s=cycle)
        state = _read_containing(bus)
        away = _away_from_rest(state.positions_rad, rest, moving)
        if step * cycle >= move.duration_s and not state.stale and not away:
            at_rest = tuple(s for s in bus.active_servos() if s.joint in rest)
            return RestOutcome(True, at_rest, {}, unlisted)
        bus.sleep(cycle)
    bus.reseed(state)
    bus.write_goals({})  # stop where it is: no joint keeps pushing towards a rest it cannot reach
    moving = {s.joint for s in bus.active_servos()} & set(rest)
    return RestOutcome(False, (), _away_from_rest(state.positions_rad, rest, moving), unlisted)


@dataclass(frozen=True, slots=True)
class Release:
    """What `release_at_rest` did.

    Attributes:
        released: The joints whose torque went off.
        kept: Joints at rest kept holding, because another joint of their arm may hold it away
            from rest.
        above: Those other joints: faulted and maybe holding, or without a rest angle.
    """

    released: tuple[str, ...]
    kept: tuple[str, ...]
    above: tuple[str, ...]

    def kept_note(self) -> str:
        """The kept joints in words for a message ("" when none were kept)."""
        if not self.kept:
            return ""
        return (
            f"{', '.join(self.kept)} kept holding at rest (torque on), since "
            f"{', '.join(self.above)} in the same arm may still hold it away from rest, and "
            "released the arm would fall or swing"
        )


def release_at_rest(bus: DynamixelBus, outcome: RestOutcome) -> Release:
    """Torque off on the joints at rest whose arm no other joint may hold away from rest.

    A joint's load depends on the whole arm's posture: at its rest angle an elbow hangs only if
    the shoulder does, and a shoulder at rest carries no load only if the elbow hangs too (a
    review: with the elbow locked at 90° the forearm's weight sits in front of the shoulder). So
    an arm joint that may still hold torque away from rest — faulted but not known limp
    (`DynamixelBus.limp`), or without a rest angle — keeps every other joint of its arm holding;
    a limp one has already let the arm hang. A gripper holds nothing of the arm's posture.

    Raises:
        CommError: A servo to release could not be reached (the others are off); its message
            names the joints kept holding, if any.
    """
    above = _faulted_but_maybe_holding(bus) + list(outcome.unlisted)
    kept = tuple(s.joint for s in outcome.at_rest if any(_loads(h, s.joint) for h in above))
    release = [s for s in outcome.at_rest if s.joint not in kept]
    holders = tuple(h for h in above if any(_loads(h, k) for k in kept))
    done = Release(tuple(s.joint for s in release), kept, holders)
    try:
        bus.torque_off(release)
    except CommError as err:  # the kept joints still hold: the failure must not hide them
        if not kept:
            raise
        raise CommError(
            f"{err}; {done.kept_note()}",
            servo_id=err.servo_id, result_code=err.result_code, result_text=err.result_text,
        ) from err  # fmt: skip
    return done


def _faulted_but_maybe_holding(bus: DynamixelBus) -> list[str]:
    """The faulted arm joints not known limp: each may still hold the arm where it stopped."""
    return [j for j in bus.faulted if j not in bus.limp and _holds_arm(j)]


def _holds_arm(joint: str) -> bool:
    """True for an arm joint; a gripper's jaws hold nothing of the arm's posture."""
    return arm_of(joint)[1] != GRIPPER


def _loads(holder: str, joint: str) -> bool:
    """True when ``holder``, held away from rest, loads ``joint``: another joint of its arm."""
    (arm_h, servo_h), (arm, servo) = arm_of(holder), arm_of(joint)
    return arm == arm_h and servo != servo_h and _holds_arm(holder)


def _away_from_rest(
    positions: Mapping[str, float], rest: Mapping[str, float], joints: set[str]
) -> dict[str, float]:
    """Joint -> degrees from its rest angle, for the joints farther than the tolerance."""
    far = {j: abs(positions[j] - rest[j]) for j in joints}
    return {j: math.degrees(d) for j, d in far.items() if not d <= REST_TOLERANCE_RAD}


def _read_everyone(bus: DynamixelBus) -> PresentState:
    """A reading of every active joint, retried while a reply is lost (or until it faults)."""
    spec = bus.rig.bus
    tries = max(3, math.ceil((2 * spec.comm_fault_timeout_s) / spec.cycle_s) + 10)
    for _ in range(tries):
        state = _read_containing(bus)
        if not state.stale:
            return state
        bus.sleep(spec.cycle_s)
    raise BusError(f"no reading of {', '.join(state.stale)} to plan the move to rest from")


def _read_containing(bus: DynamixelBus) -> PresentState:
    """Read the active servos; a servo that faults is dropped (the bus marks it), then again."""
    for _ in range(len(bus.rig.servos) + 1):
        try:
            return bus.read_present()
        except PortLost:
            raise
        except ServoFault as fault:
            logger.error("while moving to rest: %s; that joint is left as it is", fault)
    raise BusError("every servo faulted while moving to rest")


def _reach_at_exit(bus: DynamixelBus) -> list[ServoSpec]:
    """Switch every active servo's watchdog off, asking again those that do not answer.

    Returns:
        The servos that never answered (`EXIT_PASSES` tries, `EXIT_RETRY_WAIT_S` apart, the
        later ones within `EXIT_PATIENCE_S` of wall time).
    """
    pending = bus.disable_watchdog(bus.active_servos())
    deadline = time.monotonic() + EXIT_PATIENCE_S
    for _ in range(EXIT_PASSES - 1):
        if not pending or time.monotonic() > deadline:
            break
        bus.sleep(EXIT_RETRY_WAIT_S)
        pending = bus.disable_watchdog(pending)
    for spec in pending:
        logger.warning(
            "servo ID %d (%s) did not answer at exit: left as it is", spec.id, spec.joint
        )
    return pending


def _faulted_since_the_poll(bus: DynamixelBus) -> dict[str, str]:
    """Joint -> fault of the servos found faulted by one more status read at exit.

    The health poll runs every ``health_poll_s``: a servo that rebooted (limp) just before the
    session ended would otherwise go unsaid when nothing else reads the bus again (``hold``).
    """
    found: dict[str, str] = {}
    for _ in range(len(bus.rig.servos)):
        try:
            bus.check_health()
            break
        except PortLost:
            raise
        except ServoFault as fault:
            found.update({bus.rig.servo_by_id(i).joint: str(fault) for i in fault.servo_ids})
    return found


def _silent_at_exit(servos: list[ServoSpec], what: str, first: str = "") -> BusError:
    """The exit path's error for servos that never answered it: they hold, if powered."""
    return BusError(
        f"{', '.join(s.joint for s in servos)} did not answer at exit, asked again for up to "
        f"{EXIT_PATIENCE_S:g} s: {what}, so still holding if powered; {first}check the cable "
        "and power, then `armik check` the port"
    )


#: Set on the KeyboardInterrupt or SignalExit that cut a move to rest short: the operator
#: stopped the lowering, so a second bus closing after it leaves its arm holding as well.
INTERRUPTED_LOWERING = "armik_interrupted_lowering"


def _arms_of(bus: DynamixelBus) -> str:
    """The arm(s) a bus still drives, in words: "the arm", "the left arm", "both arms"."""
    driven = {arm_of(s.joint)[0] for s in bus.active_servos()}
    arms = [a for a in bus.rig.arms if a in driven]
    return "both arms" if len(arms) > 1 else f"the {arms[0]} arm" if arms else "the arm"


def apply_torque_policy(bus: DynamixelBus) -> None:
    """Apply ``bus.rig.torque.policy`` to the healthy servos of a bus whose torque is on.

    Raises:
        BusError: Torque could not be taken off some servo, or the arm was left holding because
            it did not reach rest (``rest_then_off``); the message says which.
    """
    policy = bus.rig.torque.policy
    faulted_before = set(bus.faulted)
    unreachable = _reach_at_exit(bus)
    bus.mark_faulted(unreachable, "did not answer at exit")
    if policy == "hold":
        lost = _faulted_since_the_poll(bus)
        if unreachable:  # silent: maybe unpowered, so maybe limp; nothing may be said "held"
            first = f"{'; '.join(lost.values())}; " if lost else ""
            raise _silent_at_exit(unreachable, "left as they are", first)
        if lost:  # the arm is not all held, and the summary read "bus OK"
            raise BusError(
                f"{', '.join(lost)} faulted as the session ended ({'; '.join(lost.values())}); "
                "the other servos keep holding their last goal"
            )
        logger.info("torque policy hold: servos keep holding their last goal")
        return
    if policy == "off":
        bus.torque_off(bus.active_servos())
        if unreachable:  # asked for a limp arm: these are not, and nothing said so
            raise _silent_at_exit(unreachable, "their torque could not be turned off")
        logger.info("torque policy off: torque off")
        return
    try:
        outcome = move_to_rest(bus)
    except PortLost:
        raise
    except (KeyboardInterrupt, SystemExit) as stop:
        logger.error("interrupted while moving %s to rest: left holding", _arms_of(bus))
        setattr(stop, INTERRUPTED_LOWERING, True)  # another bus then leaves its arm holding too
        raise
    except BusError as err:
        raise BusError(f"moving to rest failed ({err}): the arm is left holding") from err
    if not outcome.arrived:
        far = ", ".join(f"{j} {d:.0f}° from rest" for j, d in outcome.away_deg.items())
        raise BusError(
            f"the arm did not reach its rest posture ({far or 'stale readings'}): it is left "
            "holding where it stopped (torque on); support it before turning torque off"
        )
    release = release_at_rest(bus, outcome)
    kept = release.kept_note()
    if outcome.unlisted:
        arms = dict.fromkeys(arm_of(j)[0] for j in outcome.unlisted)
        table = " or ".join(f"[arm.{a}.rest_rad]" if a else "[torque.rest_rad]" for a in arms)
        bus.notify(
            f"{', '.join(outcome.unlisted)}: no rest angle in {table}, so left holding "
            "where it is (torque on); add one to lower it" + (f"; {kept}" if kept else "")
        )
    if unreachable:  # never lowered: whatever the others did, these are as they were
        first = "support the arm, " + (f"{kept}; " if kept else "")
        raise _silent_at_exit(unreachable, "never lowered", first)
    lost = {j: why for j, why in bus.faulted.items() if j not in faulted_before}
    if lost:  # the others are at rest with torque off; these never got there
        raise BusError(  # a silent servo still holds; a shut-down or rebooted one hangs limp
            f"{', '.join(lost)} faulted while moving to rest ({'; '.join(lost.values())}): armik "
            "sent it nothing more, so it is as the fault left it; "
            + (f"{kept}; " if kept else "")
            + "support it before you turn its torque off, reboot or power-cycle it"
        )
    if kept and set(release.above) - set(outcome.unlisted):  # a fault before the exit holds on
        raise BusError(
            f"{kept}; support the arm, then power it off (or fix the fault and connect again)"
        )
    logger.info("torque policy rest_then_off: torque off at rest")
