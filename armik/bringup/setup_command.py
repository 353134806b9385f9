"""The ``armik setup-servos`` and ``armik restore`` commands: from the box to the rig, and back.

`armik_hardware.setup_servos` does the work; this module owns the terminal (prompts on stdin,
one line per servo on stdout). Exit codes (README): 0 done, 1 a runtime failure (port,
a servo holding torque, or refusing a write in setup-servos), 2 bad usage or input (a bad rig
or backup file — a backup value that does not fit its register, or that the servo refuses —,
stdin ending before every servo was set up).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from armik_hardware.errors import RigError
from armik_hardware.port import open_port
from armik_hardware.rig_toml import load_rig

from armik.bringup.bus_commands import check_baud
from armik.errors import ConfigError, InputError

__all__ = ["add_setup_servos_command", "add_restore_command"]

SETUP_EXAMPLE = """example:
  armik setup-servos --rig config/rig.toml --port /dev/ttyUSB0
  # then, for each joint in rig order: connect only that servo, press Enter
"""
RESTORE_EXAMPLE = """example:
  armik restore ~/.local/state/armik/eeprom/id4-xm430-w350-1a2b3c4d5e.json \\
      --port /dev/ttyUSB0 --baud 1000000
"""


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _ask(prompt: str) -> str:
    return input(prompt + " ")


def _run_setup(args: argparse.Namespace) -> int:
    from armik_hardware.setup_servos import setup_servos

    check_baud(args.from_baud, "--from-baud")
    try:
        rig = load_rig(args.rig)
    except RigError as err:
        raise ConfigError(str(err)) from err
    handler = open_port(args.port, 57_600)
    done: list[Any] = []
    try:
        done = setup_servos(
            rig,
            handler,
            ask=_ask,
            tell=_say,
            backup_dir=Path(args.backup_dir) if args.backup_dir else None,
            **({"bauds": (args.from_baud,)} if args.from_baud else {}),
        )
    except EOFError as err:
        _say("")  # end the unanswered prompt's line
        raise InputError(
            f"input ended before all {len(rig.servos)} servos of {args.rig} were set up"
        ) from err
    finally:
        handler.closePort()
    _say(f"all {len(done)} servos answer at their rig IDs at {rig.bus.baud} baud")
    return 0


def add_setup_servos_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik setup-servos``."""
    parser = commands.add_parser(
        "setup-servos",
        help="give servos straight out of the box their rig ID and baud, one at a time",
        description="For each joint of the rig, in order: connect only that servo and press "
        "Enter; it is found at any standard baud (in the rig's protocol), its EEPROM is backed "
        "up, and it gets the rig's ID and baud. Servos set up before (in this run or an "
        "earlier one) may stay connected: each answering at its rig ID and baud as the rig's "
        "model is left as it is, with no prompt.",
        epilog=SETUP_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--rig", required=True, metavar="FILE", help="rig file (TOML)")
    parser.add_argument("--port", required=True, help="serial device, e.g. /dev/ttyUSB0")
    parser.add_argument(
        "--from-baud",
        type=int,
        metavar="B",
        help="look for each new servo only at this rate (e.g. 57600 out of the box; default: "
        "every standard rate, about 5 s per servo)",
    )
    parser.add_argument(
        "--backup-dir", metavar="DIR", help="EEPROM backups (default $XDG_STATE_HOME/armik/eeprom)"
    )
    parser.set_defaults(run=_run_setup)


def _run_restore(args: argparse.Namespace) -> int:
    from armik_hardware.control_table import model_table
    from armik_hardware.eeprom_backup import (
        BackupMismatchError,
        EepromGuard,
        RestoreError,
        RestoreRefused,
        load_backup,
        max_id,
        restore_backup,
    )
    from armik_hardware.servo_io import ServoIO

    try:
        backup = load_backup(args.file)
    except RestoreError as err:
        raise InputError(str(err)) from err
    check_baud(args.baud, "--baud")
    baud = args.baud or int(backup.get("baud", 1_000_000))
    protocol = args.protocol or float(backup.get("protocol", 2.0))
    if args.id is not None and not 0 <= args.id <= max_id(protocol):
        raise InputError(
            f"--id {args.id}: a servo's ID is 0..{max_id(protocol)} in Protocol {protocol:g}"
        )
    table = model_table(backup["model_number"])
    handler = open_port(args.port, baud)
    try:
        io = ServoIO(handler, {}, 2, 0.02, protocol=protocol)
        # Like every EEPROM write of armik's: the servo as it is now is backed up first, and
        # each write is logged, so a restore of the wrong file can be undone.
        io.eeprom_guard = EepromGuard(lambda _id: table, context={"port": args.port, "baud": baud})
        changes = restore_backup(io, backup, args.id)
    except BackupMismatchError as err:  # the wrong file (or --id) for this servo: exit 2
        raise InputError(str(err)) from err
    except RestoreRefused as err:  # values this servo cannot take: the file does not fit it
        for line in err.changes:
            _say(line)
        _say_backups(io.eeprom_guard)
        raise InputError(str(err)) from err
    finally:
        handler.closePort()
    for line in changes:
        _say(line)
    _say(f"restored {len(changes)} registers" if changes else "the servo already matches")
    _say_backups(io.eeprom_guard)
    return 0


def _say_backups(guard: Any) -> None:
    """Where the servo as it was before the restore is saved: the file that undoes it."""
    for path in dict.fromkeys(guard.backups.values()):
        _say(f"the servo as it was before: {path}")


def add_restore_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik restore``."""
    parser = commands.add_parser(
        "restore",
        help="put an EEPROM backup (made before armik's first write) back into its servo",
        description="Write every EEPROM value of a backup back into the servo (ID and baud "
        "last). A servo holding torque is refused: turn it off at rest first.",
        epilog=RESTORE_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", metavar="BACKUP.json", help="a backup from the state directory")
    parser.add_argument("--port", required=True, help="serial device, e.g. /dev/ttyUSB0")
    parser.add_argument("--baud", type=int, help="the servo's rate now (default: the backup's)")
    parser.add_argument("--protocol", type=float, choices=(1.0, 2.0), help="default: the backup's")
    parser.add_argument("--id", type=int, help="the servo's ID now (default: the backup's)")
    parser.set_defaults(run=_run_restore)
