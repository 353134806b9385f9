"""EEPROM backups before the first write, a log of every EEPROM write, and restoring a backup.

A servo's EEPROM holds what another tool may have set on purpose: a calibration made with the
Dynamixel Wizard or LeRobot lives in Homing_Offset, Drive_Mode and the position limits. Before
armik writes the first EEPROM cell of a servo in a session, `EepromGuard` reads every EEPROM
register of that servo into a JSON file (named by servo, model and content, so an unchanged
servo reuses its file) in the state directory
(``$XDG_STATE_HOME/armik/eeprom``, default ``~/.local/state/armik/eeprom``), and every EEPROM
write is logged, as a warning-free ``INFO`` line and as one JSON line in ``eeprom-writes.jsonl``
beside the backups. ``armik restore FILE --port PORT`` writes a backup back (`restore_backup`).

Restoring never turns torque off: a servo that holds torque is refused, because EEPROM is
writable only with torque off and a holding joint may be carrying a load.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from armik_hardware.control_table import ModelTable, Register, model_table
from armik_hardware.errors import BackupError, BackupMismatchError, BusError, RestoreError

__all__ = [
    "READ_ONLY_EEPROM",
    "SIGNED_EEPROM",
    "state_dir",
    "EepromGuard",
    "read_eeprom",
    "restore_backup",
    "RestoreRefused",
    "RestoreError",
    "BackupMismatchError",
    "BackupError",
]

logger = logging.getLogger(__name__)

_LOG_MAX_BYTES = 1_000_000

READ_ONLY_EEPROM = frozenset({"Model_Number", "Model_Information", "Firmware_Version"})
"""EEPROM registers that are read-only on every model: backed up, never written back."""

SIGNED_EEPROM = frozenset({"Homing_Offset", "Multi_Turn_Offset"})
"""EEPROM registers that hold a signed number (the eManuals' ranges go below zero).

A backup stores what the servo reads, two's complement included; a person editing one may write
these as signed numbers instead. Every other EEPROM register is unsigned: a negative value there
is a mistake, not a number to wrap.
"""


def state_dir() -> Path:
    """Where backups and the EEPROM write log go: ``$XDG_STATE_HOME/armik/eeprom``."""
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "armik" / "eeprom"


def read_eeprom(io: Any, servo_id: int, table: ModelTable) -> dict[str, int]:
    """Every EEPROM register of a servo, by name (unsigned raw values as read).

    Raises:
        CommError: The servo stopped answering.
    """
    values: dict[str, int] = {}
    for reg in sorted(table.registers.values(), key=lambda r: r.address):
        if reg.eeprom:
            values[reg.name], _ = io.read(servo_id, reg)
    return values


@dataclass
class EepromGuard:
    """Backs up each servo before armik's first EEPROM write to it, and logs every such write.

    `armik_hardware.servo_io.ServoIO` calls `before_write` for every write to an EEPROM
    register when a guard is attached (``io.eeprom_guard = guard``).

    Attributes:
        table_for: The model table of a servo ID (None: unknown, nothing is backed up).
        directory: Where backups and the log go (default `state_dir`).
        context: Recorded in each backup: the port and baud, so a restore can find the servo.
        backups: Backup file per servo ID written in this session.
    """

    table_for: Callable[[int], ModelTable | None]
    directory: Path = field(default_factory=state_dir)
    context: dict[str, Any] = field(default_factory=dict)
    backups: dict[int, Path] = field(default_factory=dict)
    _busy: bool = False

    def before_write(self, io: Any, servo_id: int, reg: Register, value: int) -> None:
        """Back the servo up if this is its first EEPROM write in the session; log the write.

        Raises:
            CommError: The backup could not be read (the write must not go ahead).
            BackupError: The backup could not be stored (idem).
        """
        if self._busy:
            return
        table = self.table_for(servo_id)
        if servo_id not in self.backups and table is not None:
            self._busy = True
            try:
                self.backups[servo_id] = self._backup(io, servo_id, table)
            except OSError as err:
                raise BackupError(
                    f"cannot back up the EEPROM of ID {servo_id} to {self.directory} "
                    f"({err.strerror or err}); armik writes no EEPROM without a backup: make "
                    "that directory writable or choose another (--backup-dir, or XDG_STATE_HOME)"
                ) from err
            finally:
                self._busy = False
        if reg.name == "ID" and servo_id in self.backups:
            self.backups.setdefault(value, self.backups[servo_id])  # the same servo, renamed
        logger.info("EEPROM write: ID %d %s = %d", servo_id, reg.name, value)
        self.directory.mkdir(parents=True, exist_ok=True)
        entry = {"t": time.time(), "id": servo_id, "register": reg.name, "value": value}
        log_path = self.directory / "eeprom-writes.jsonl"
        if log_path.exists() and log_path.stat().st_size > _LOG_MAX_BYTES:
            log_path.replace(log_path.with_suffix(".jsonl.1"))  # keep one older generation
        with log_path.open("a", encoding="utf-8") as log:
            log.write(json.dumps(entry | self.context) + "\n")

    def _backup(self, io: Any, servo_id: int, table: ModelTable) -> Path:
        values = read_eeprom(io, servo_id, table)
        self.directory.mkdir(parents=True, exist_ok=True)
        model = table.model_name.replace("_", "-")
        record = {
            "id": servo_id,
            "model_number": table.model_number,
            "model": model,
            "protocol": float(getattr(io, "protocol", 2.0)),
            "eeprom": values,
        } | self.context
        # Named by content: the same servo with the same EEPROM (a simulator, a rig connected
        # again before anything changed) reuses its backup instead of piling up copies.
        digest = hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()[:10]
        path = self.directory / f"id{servo_id}-{model}-{digest}.json"
        if path.exists():
            logger.info("EEPROM of ID %d unchanged since backup %s", servo_id, path)
            return path
        record["saved_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
        logger.info("EEPROM of ID %d backed up to %s", servo_id, path)
        return path


def load_backup(path: str | Path) -> dict[str, Any]:
    """Read a backup file.

    Raises:
        RestoreError: Missing, not JSON, or not an armik EEPROM backup.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8-sig"))
    except (OSError, ValueError) as err:
        raise RestoreError(f"cannot read backup {path}: {err}") from err
    if not isinstance(data, dict) or not isinstance(data.get("eeprom"), dict):
        raise RestoreError(f"{path} is not an armik EEPROM backup (no 'eeprom' table)")
    _check_backup(data, str(path))
    return data


def max_id(protocol: float) -> int:
    """The highest ID a servo may take: 252 in Protocol 2.0, 253 in 1.0 (254 is broadcast)."""
    return 253 if protocol == 1.0 else 252


def _integer(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _check_backup(data: dict[str, Any], path: str) -> None:
    """Refuse a backup whose fields or values no servo could take, before anything is written.

    A value wider than its register was written modulo its size: an ID of 300 renumbered the
    servo to 44 without a word.

    Raises:
        RestoreError: A field is missing or of the wrong type, the model is unknown, a register
            is not the model's or not in its EEPROM, or a value does not fit its register (an
            ID above `max_id`).
    """
    for key in ("id", "model_number"):
        if not _integer(data.get(key)):
            raise RestoreError(f"{path}: '{key}' must be an integer, got {data.get(key)!r}")
    if "baud" in data and not _integer(data["baud"]):
        raise RestoreError(f"{path}: 'baud' must be an integer, got {data['baud']!r}")
    if "protocol" in data and data["protocol"] not in (1.0, 2.0):
        raise RestoreError(f"{path}: 'protocol' must be 1.0 or 2.0, got {data['protocol']!r}")
    try:
        table = model_table(data["model_number"])
    except BusError as err:  # unknown or unsupported
        raise RestoreError(f"{path}: {err}") from err
    named = data.get("model")
    if named is not None and str(named).lower().replace("-", "_") != table.model_name:
        raise RestoreError(
            f"{path}: 'model' {named!r} is not model number {table.model_number} (a "
            f"{table.model_name.replace('_', '-')}): which servo is the file of? nothing was "
            "written"
        )
    for name, value in data["eeprom"].items():
        if not _integer(value):
            raise RestoreError(f"{path}: eeprom '{name}' must be an integer, got {value!r}")
        if not table.has(name):  # misspelt by hand: restore skipped it without a word
            near = difflib.get_close_matches(name, sorted(table.registers), n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise RestoreError(
                f"{path}: eeprom '{name}' is not a register of the {table.model_name}{hint}; "
                "nothing was written"
            )
        if not table[name].eeprom:  # Torque_Enable or Goal_Position: it would move the joint
            raise RestoreError(
                f"{path}: '{name}' is a RAM register of the {table.model_name}, not EEPROM: a "
                "backup restores EEPROM only; nothing was written"
            )
        size = table[name].size
        top = max_id(data.get("protocol", 2.0)) if name == "ID" else 256**size - 1
        low = -(256**size // 2) if name in SIGNED_EEPROM else 0  # signed: as a person writes it
        if not low <= value <= top:
            raise RestoreError(
                f"{path}: eeprom '{name}' = {value} does not fit that register ({low}..{top}); "
                "nothing was written"
            )


class RestoreRefused(RestoreError):
    """The servo refused one of a backup's values (out of its range); the restore was undone.

    Attributes:
        changes: What was written and put back, one line per write, the refused one included.
        refused: The register it refused.
        kept: Registers that could not be put back (empty: the servo is as it was).
    """

    def __init__(self, changes: list[str], refused: str, kept: list[str]) -> None:
        self.changes, self.refused, self.kept = changes, refused, kept
        undone = (
            "nothing of the backup was kept, the servo is as it was"
            if not kept
            else f"{', '.join(kept)} could not be put back: restore the servo as it was before "
            "from the file named above"
        )
        super().__init__(
            f"the servo refused {refused} (see the error code above): the backup does not "
            f"fit it; {undone}"
        )


def restore_backup(io: Any, backup: dict[str, Any], servo_id: int | None = None) -> list[str]:
    """Write a backup's EEPROM values back into the servo they came from.

    Args:
        io: A `ServoIO` on the servo's bus, at its current baud and protocol.
        backup: From `load_backup`.
        servo_id: The servo's ID now (default: the ID in the backup).

    Returns:
        What changed, one line per register (ID and then Baud_Rate last: after them the servo
        answers at its old ID and rate).

    All or nothing: where the servo refuses a value (beyond its range), what was written before
    it is put back, last first, and the restore stops there (`RestoreRefused`).

    Raises:
        BackupMismatchError: The servo is another model than the backup's (bad input).
        RestoreError: The servo holds torque, or would take the ID of another servo on the bus.
        RestoreRefused: The servo refused a value; what was written before it was put back.
        CommError: The servo stopped answering.
    """
    current = int(backup["id"]) if servo_id is None else servo_id
    table = model_table(int(backup["model_number"]))
    model, _ = io.read(current, table["Model_Number"])
    if model != table.model_number:
        raise BackupMismatchError(
            f"ID {current} is model number {model}, the backup is of a {backup['model']}"
        )
    if table.has("Torque_Enable") and io.read(current, table["Torque_Enable"])[0]:
        raise RestoreError(
            f"ID {current} holds torque; armik writes no EEPROM into a holding servo (on X "
            "servos it is writable only with torque off) and never drops a holding joint: "
            "lower the arm to rest and turn torque off first (`armik teleop --lower-to-configure` "
            "with the rig's torque policy rest_then_off, or support the joint by hand)"
        )
    saved: dict[str, int] = {str(k): int(v) for k, v in backup["eeprom"].items()}
    for name, value in saved.items():  # a signed value written by hand: as the servo reads it
        if value < 0 and table.has(name):
            saved[name] = value + 256 ** table[name].size
    wanted_id = saved.get("ID", current)
    if wanted_id != current and io.ping(wanted_id)[0] is not None:
        raise RestoreError(
            f"the backup gives ID {current} the ID {wanted_id}, and another servo answers at "
            f"{wanted_id}: two servos with one ID collide on the bus; nothing was written "
            f"(disconnect the other servo, or restore with --id {wanted_id} if it is this one)"
        )
    order = [n for n in saved if n not in READ_ONLY_EEPROM and n not in ("ID", "Baud_Rate")]
    order += [n for n in ("ID", "Baud_Rate") if n in saved]
    changes: list[str] = []
    written: list[tuple[str, int]] = []  # (register, the value it held), in the order written
    for name in order:
        if not table.has(name):
            continue
        reg = table[name]
        now, _ = io.read(current, reg)
        if now == saved[name]:
            continue
        error = io.write(current, reg, saved[name])
        if error & 0x7F:
            changes.append(f"{name}: {now} -> {saved[name]} refused (error {error:#x})")
            kept = _put_back(io, table, current, written, changes)
            raise RestoreRefused(changes, name, kept)
        changes.append(f"{name}: {now} -> {saved[name]}")
        written.append((name, now))
        if name == "ID":
            current = saved[name]
    return changes


def _put_back(
    io: Any, table: ModelTable, servo_id: int, written: list[tuple[str, int]], changes: list[str]
) -> list[str]:
    """Write back what a refused restore had written, last first; the registers that stayed.

    Baud_Rate is written last of all, so no refusal follows it: the servo still answers at the
    rate the restore found it at. Only ID may have changed; written last but one, it is put back
    first, and the others then go back at the ID the servo had.
    """
    kept: list[str] = []
    for name, before in reversed(written):
        try:
            failed = bool(io.write(servo_id, table[name], before) & 0x7F)
        except BusError as err:
            logger.warning("putting %s back on ID %d failed: %s", name, servo_id, err)
            failed = True
        if failed:
            changes.append(f"{name}: could not be put back to {before}")
            kept.append(name)
            continue
        changes.append(f"{name}: put back to {before}")
        if name == "ID":
            servo_id = before
    return kept
