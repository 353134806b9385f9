"""Servos straight out of the box get their rig ID and baud, one at a time (``armik setup-servos``).

Every new Dynamixel answers at ID 1 and its factory rate (57 600 for X and MX, 1 Mbps for AX),
so a box of them on one bus clash. As LeRobot's motor set-up does, the owner connects one servo
at a time when asked ("connect only the elbow servo, press Enter"); this module then finds it
wherever it answers (every standard rate, in the rig's protocol), checks its model against the
rig, backs up its EEPROM (`EepromGuard`), writes its ID and then its Baud_Rate, and checks it
answers as the rig expects. Servos set up before may stay connected, by this run or an earlier
one: before the first prompt, every servo already answering at its rig ID and the rig's rate,
as the rig's model, is named and left as it is (no prompt, no write), so a set-up cut short
goes on where it stopped; the servos set up as the run goes are recognised the same way. Once
one of them is ID 1 (an AX rig's first joint at 1 Mbps is a factory AX exactly), the owner is
asked to disconnect them first, since every new servo answers as ID 1 too; that servo's LED is
lit (a RAM register, off again at power-up), so a servo at ID 1 whose LED reads on is the set-up
one still connected, never taken for the new one and renumbered (Enter pressed without
disconnecting it renamed the first joint's servo to the second joint's ID).

A servo that holds torque is refused rather than torqued off: EEPROM is writable only with
torque off, and a holding joint may carry a load.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from armik_hardware.baud import SCAN_BAUDS, baud_from_register, register_from_baud
from armik_hardware.control_table import ModelTable, Register, model_table
from armik_hardware.eeprom_backup import EepromGuard
from armik_hardware.errors import CommError, SetupError
from armik_hardware.rig import Rig, ServoSpec
from armik_hardware.scan import ScanResult, scan_handler
from armik_hardware.servo_io import ServoIO
from dynamixel_sdk import PortHandler

__all__ = ["SetupResult", "SetupError", "setup_servos"]


@dataclass(frozen=True, slots=True)
class SetupResult:
    """What one servo was given.

    Attributes:
        joint: Rig joint name.
        model_name: Its model.
        old_id: ID it answered at.
        old_baud: Rate it answered at.
        new_id: The rig's ID.
        new_baud: The rig's rate.
        backup: Its EEPROM backup file (None if nothing had to be written).
    """

    joint: str
    model_name: str
    old_id: int
    old_baud: int
    new_id: int
    new_baud: int
    backup: Path | None


FACTORY_ID = 1
"""The ID every Dynamixel has out of the box."""


def _one_table(table: ModelTable) -> Callable[[int], ModelTable | None]:
    """The same model table for every ID: set-up talks to one servo at a time."""
    return lambda _servo_id: table


def _find_one(
    spec: ServoSpec,
    handler: PortHandler,
    rig: Rig,
    done: set[tuple[int, int]],
    ask: Callable[[str], str],
    tell: Callable[[str], None],
    bauds: Sequence[int],
) -> ScanResult:
    want = model_table(spec.model)
    prompt = (
        f"Connect only the {spec.joint.replace('_', ' ')} servo ({spec.model}; it becomes "
        f"ID {spec.id} at {rig.bus.baud} baud), then press Enter"
    )
    at_one = sorted(baud for servo_id, baud in done if servo_id == FACTORY_ID)
    if at_one:  # a servo set up as ID 1: a new one, also ID 1, collides with it at that rate
        prompt = (
            f"Disconnect the servos set up so far (one is ID {FACTORY_ID} at {at_one[0]} baud, "
            f"the ID every new servo has), then {prompt[0].lower()}{prompt[1:]}"
        )
    while True:
        ask(prompt)
        found = scan_handler(handler, bauds, (rig.bus.protocol,))
        # With the servos set up so far disconnected (``at_one``), a servo at ID 1 is a new one,
        # unless its LED is lit: the set-up one, still connected.
        new = [r for r in found if (r.id, r.baud) not in done or (at_one and r.id == FACTORY_ID)]
        marked = [r for r in new if (r.id, r.baud) in done and _marked(handler, rig, r)]
        if marked:
            tell(
                f"the servo at ID {FACTORY_ID} ({marked[0].baud} baud) has its LED lit: it is "
                "one set up already, still connected; disconnect it"
            )
            continue
        if len(new) == 1 and new[0].model_number == want.model_number:
            return new[0]
        if not new:
            rates = "any baud" if len(bauds) > 1 else f"{bauds[0]} baud"
            tell(
                f"no new servo answered (Protocol {rig.bus.protocol:.1f}, {rates}): check its "
                "cable and power"
                + (", and that the servos set up so far are disconnected" if at_one else "")
            )
        elif len(new) > 1:
            where = ", ".join(f"ID {r.id} at {r.baud}" for r in new)
            tell(f"{len(new)} servos answer ({where}): connect only the one to set up")
        else:
            tell(
                f"that servo is a {new[0].model_name}; the rig says {spec.joint} is a "
                f"{spec.model}: connect the right one, or fix the rig file"
            )


def _io(handler: PortHandler, rig: Rig, baud: int) -> ServoIO:
    """A `ServoIO` on the port at ``baud``, in the rig's protocol."""
    handler.setBaudRate(baud)
    return ServoIO(handler, {}, 2, rig.bus.rx_timeout_s, protocol=rig.bus.protocol)


def _mark(handler: PortHandler, rig: Rig, servo_id: int, table: ModelTable, baud: int) -> None:
    """Light the LED of a servo set up at `FACTORY_ID` (module docstring)."""
    if servo_id == FACTORY_ID and table.has("LED"):
        _io(handler, rig, baud).write(servo_id, table["LED"], 1)


def _marked(handler: PortHandler, rig: Rig, found: ScanResult) -> bool:
    """True when the servo answering as ``found`` has its LED lit (or cannot be read: unsure)."""
    table = model_table(found.model_number)
    if not table.has("LED"):
        return False
    try:
        return bool(_io(handler, rig, found.baud).read(found.id, table["LED"])[0])
    except CommError:
        return True


def _already_set_up(rig: Rig, handler: PortHandler) -> dict[str, ScanResult]:
    """By joint, the rig's servos that answer at their rig ID and rate as the rig's model."""
    found = {r.id: r for r in scan_handler(handler, (rig.bus.baud,), (rig.bus.protocol,))}
    return {
        spec.joint: found[spec.id]
        for spec in rig.servos
        if spec.id in found and found[spec.id].model_number == model_table(spec.model).model_number
    }


def setup_servos(
    rig: Rig,
    handler: PortHandler,
    *,
    ask: Callable[[str], str],
    tell: Callable[[str], None],
    backup_dir: Path | None = None,
    bauds: Sequence[int] = SCAN_BAUDS,
) -> list[SetupResult]:
    """Give every servo of the rig its ID and baud, one connected at a time, in joint order.

    Args:
        rig: The rig (its IDs, models, ``[bus] baud`` and ``protocol``).
        handler: The open port.
        ask: Shows a prompt and waits for Enter (``input``; raises EOFError when stdin ends).
        tell: Prints one line for the owner.
        backup_dir: Where EEPROM backups go (default: the state directory).
        bauds: Rates to look for a new servo at.

    Returns:
        One result per servo, in rig order (a servo that was set up already: its ID and rate
        twice, no backup).

    Raises:
        SetupError: A servo holds torque or refuses a write.
        CommError: A servo stopped answering.
        EOFError: `ask` ran out of input.
    """
    rates = tuple(bauds)
    ready = _already_set_up(rig, handler)
    if ready:
        names = ", ".join(f"{joint} (ID {r.id})" for joint, r in ready.items())
        tell(f"already set up, left as they are: {names} at {rig.bus.baud} baud")
    done = {(r.id, r.baud) for r in ready.values()}
    for r in ready.values():
        _mark(handler, rig, r.id, model_table(r.model_number), r.baud)
    results: list[SetupResult] = []
    for spec in rig.servos:
        if spec.joint in ready:
            r = ready[spec.joint]
            results.append(SetupResult(spec.joint, r.model_name, r.id, r.baud, r.id, r.baud, None))
            continue
        found = _find_one(spec, handler, rig, done, ask, tell, rates)
        table = model_table(found.model_number)
        guard = EepromGuard(_one_table(table), context={"port": handler.getPortName()})
        if backup_dir is not None:
            guard.directory = backup_dir
        io = _io(handler, rig, found.baud)
        io.eeprom_guard = guard
        if table.has("Torque_Enable") and io.read(found.id, table["Torque_Enable"])[0]:
            raise SetupError(
                f"ID {found.id} ({spec.joint}) holds torque: armik does not turn a holding "
                "servo off to write its EEPROM; power it down and up, then run setup-servos again"
            )
        guard.context["baud"] = found.baud
        current_id = found.id
        if found.id != spec.id:
            _write(io, current_id, table["ID"], spec.id, spec)
            current_id = spec.id
        code = register_from_baud(table, rig.bus.baud)
        if baud_from_register(table, io.read(current_id, table["Baud_Rate"])[0]) != (
            baud_from_register(table, code)
        ):
            _write(io, current_id, table["Baud_Rate"], code, spec)
        handler.setBaudRate(rig.bus.baud)
        model, _ = io.read(spec.id, table["Model_Number"])
        if model != table.model_number:
            raise SetupError(f"{spec.joint}: after setup, ID {spec.id} reads model {model}")
        done.add((spec.id, rig.bus.baud))
        _mark(handler, rig, spec.id, table, rig.bus.baud)
        result = SetupResult(
            spec.joint,
            found.model_name,
            found.id,
            found.baud,
            spec.id,
            rig.bus.baud,
            guard.backups.get(found.id),
        )
        tell(
            f"{spec.joint}: ID {found.id} at {found.baud} -> ID {spec.id} at {rig.bus.baud}"
            + (f" (EEPROM backed up to {result.backup})" if result.backup else "")
        )
        results.append(result)
    return results


def _write(io: ServoIO, servo_id: int, reg: Register, value: int, spec: ServoSpec) -> None:
    error = io.write(servo_id, reg, value)
    if error & 0x7F:
        raise SetupError(
            f"{spec.joint}: ID {servo_id} refused {reg.name} = {value} (error {error:#x})"
        )
