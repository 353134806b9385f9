"""``armik init-rig FILE``: a commented copy of the shipped rig file, for the user to edit.

The shipped ``rig.toml`` lives inside the installed package (``armik_config``), where nobody
should edit it. A new user starts from a copy in their own folder: the same text with every
comment kept, under a short header saying what to change first and which commands come next.
An existing file is never overwritten unless ``--force`` says so.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from armik_hardware.rig_toml import rig_from_dict

from armik.config import read_toml, shipped_config_path
from armik.errors import ArmikError, UsageError

__all__ = ["add_init_rig_command", "rig_copy_text", "write_rig_copy"]

INIT_RIG_EXAMPLE = """examples:
  armik init-rig my_rig.toml                     # then edit [bus] port and each [servo.*] id
  armik init-rig --ax12 my_ax.toml               # an AX-12A arm (Protocol 1.0); --two-arms
  armik sim --rig my_rig.toml --link /tmp/dxl &  # try it on a simulated rig first
  armik teleop --rig my_rig.toml --port /tmp/dxl --source udp://127.0.0.1:9870
"""


def _header(name: str, two_arms: bool = False) -> str:
    servo = "[arm.X.servo.*]" if two_arms else "[servo.<joint>]"
    gripper = (
        "[arm.X.gripper] a hand servo, if the arm has one (remove the table if not)"
        if two_arms
        else "[gripper]       a hand servo, if the arm has one (the commented example below)"
    )
    return (
        f"# {name}: your rig, written by `armik init-rig` from the shipped rig file.\n"
        "# Edit it for your arm, top to bottom:\n"
        "#   [bus] port      the USB adapter (/dev/ttyUSB0, COM3); `armik scan --port PORT` lists\n"
        "#                   the servos on it (ID, model, firmware)\n"
        f"#   {servo} each joint's id and model; leave out a joint your arm does not have\n"
        f"#   {gripper}\n"
        f"# Then: `armik check --rig {name}` (read-only), `armik calibrate --rig {name}` (zero\n"
        "# ticks and directions, the arm moved by hand), and `armik teleop --rig "
        f"{name} --source ...`.\n"
        f"# Without hardware: `armik sim --rig {name} --link /tmp/dxl &`, then `--port /tmp/dxl`.\n"
        "#\n"
    )


#: The shipped rig files ``armik init-rig`` copies: the default arm, ``--two-arms``, ``--ax12``.
SHIPPED_RIGS = {"arm": "rig.toml", "two_arms": "two_arms.toml", "ax12": "rig-ax12.toml"}


def rig_copy_text(name: str, kind: str = "arm") -> str:
    """The text ``armik init-rig`` writes: the header for ``name``, then a shipped rig file.

    ``kind``: a key of `SHIPPED_RIGS` (``"two_arms"``: left and right arm; ``"ax12"``: the
    AX-12A rig on Protocol 1.0).
    """
    path = shipped_config_path(SHIPPED_RIGS[kind])
    return _header(name, kind == "two_arms") + path.read_text(encoding="utf-8")


def write_rig_copy(path: str | Path, *, force: bool = False, kind: str = "arm") -> Path:
    """Write the commented copy of a shipped rig to ``path`` (atomically; ``rig_copy_text``).

    Raises:
        UsageError: The file exists and ``force`` is false, or its folder does not exist.
        ArmikError: The file could not be written.
    """
    target = Path(path)
    if target.exists() and not force:
        raise UsageError(f"{target} exists; pass --force to overwrite it")
    if target.exists() and not target.is_file():  # --force replaces a file, not /dev/full
        raise UsageError(f"{target} is not a regular file: give the rig file's own path")
    if target.is_dir():
        raise UsageError(f"{target} is a folder; give a file name such as my_rig.toml")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{target}: the folder {folder} does not exist")
    text = rig_copy_text(target.name, kind)
    try:
        handle, temporary = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(text)
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp's 0600 is for secrets; this is not one
        os.replace(temporary, target)
    except OSError as err:
        raise ArmikError(f"cannot write {target}: {err.strerror}") from err
    rig_from_dict(read_toml(target), str(target))  # what was written loads as a rig
    return target


def _umask() -> int:
    """The process's file-creation mask (read by setting it, then putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _run_init_rig(args: argparse.Namespace) -> int:
    kind = "two_arms" if args.two_arms else "ax12" if args.ax12 else "arm"
    target = write_rig_copy(args.file, force=args.force, kind=kind)
    servos = "[arm.left.servo.*] and [arm.right.servo.*]" if args.two_arms else "[servo.*]"
    sys.stdout.write(
        f"wrote {target}: edit [bus] port and the {servos} ids, then\n"
        f"  armik check --rig {target}\n"
    )
    return 0


def add_init_rig_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik init-rig`` on the CLI's subcommands."""
    parser = commands.add_parser(
        "init-rig",
        help="write a commented copy of the shipped rig file to edit",
        description="Write the shipped rig file (the default 7-servo arm) with all its comments "
        "to FILE, under a header saying what to edit first. Refuses to overwrite FILE unless "
        "--force.",
        epilog=INIT_RIG_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", metavar="FILE", help="the rig file to write, e.g. my_rig.toml")
    parser.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    which = parser.add_mutually_exclusive_group()
    which.add_argument(
        "--two-arms", action="store_true", help="the shipped two-arm rig (left and right arm)"
    )
    which.add_argument(
        "--ax12",
        action="store_true",
        help="the shipped 7-servo AX-12A rig on Protocol 1.0 (try: armik demo --rig FILE)",
    )
    parser.set_defaults(run=_run_init_rig)
