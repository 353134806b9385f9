"""`armik sim` and `armik scan` end to end: a simulator process, the real SDK scanning it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from armik.bringup.bus_commands import parse_ids
from armik.cli import main
from armik.errors import UsageError


def start_sim(tmp_path, *args):
    link = tmp_path / "dxl"
    process = subprocess.Popen(
        [sys.executable, "-m", "armik.cli", "sim", "--link", str(link), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    first_line = process.stdout.readline().strip()
    deadline = time.monotonic() + 10
    while not link.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    return process, link, first_line


def stop(process):
    process.send_signal(signal.SIGTERM)
    return process.wait(timeout=10)


def test_scan_finds_the_simulated_servos(tmp_path, capsys):
    process, link, first_line = start_sim(tmp_path, "--ids", "1-3,7", "--model", "xl430-w250")
    try:
        assert first_line.startswith("/dev/")
        assert os.path.realpath(link) == first_line
        assert main(["scan", "--port", str(link), "--baud", "1000000", "--protocol", "2.0"]) == 0
        table = capsys.readouterr().out.splitlines()
        assert [line.split()[0] for line in table[1:]] == ["1", "2", "3", "7"]
        assert all(line.split()[1] == "xl430-w250" for line in table[1:])
        # Nobody at another rate: a runtime failure (DESIGN.md), not a table saying so, exit 0.
        assert main(["scan", "--port", str(link), "--baud", "57600", "--protocol", "2.0"]) == 1
        out, err = capsys.readouterr()
        assert out == "" and err.startswith("armik scan: no servos answered (check power"), err
    finally:
        assert stop(process) == 0
    assert not link.exists()  # the link is removed on SIGTERM


def test_sim_from_the_rig_serves_its_mixed_models(tmp_path, capsys):
    process, link, _ = start_sim(
        tmp_path, "--rig", str(Path(__file__).resolve().parents[1] / "config" / "rig.toml")
    )
    try:
        assert main(["scan", "--port", str(link), "--baud", "1000000", "--protocol", "2.0"]) == 0
        models = [line.split()[1] for line in capsys.readouterr().out.splitlines()[1:]]
        assert models[0] == "xm540-w270" and len(models) == 7
    finally:
        stop(process)


def test_sim_reports_the_torque_writes_it_receives(tmp_path):
    import json

    from dynamixel_sdk import PacketHandler, PortHandler

    log = tmp_path / "torque.jsonl"
    rig = str(Path(__file__).resolve().parents[1] / "config" / "rig.toml")
    process, link, _ = start_sim(tmp_path, "--rig", rig, "--gravity", "--torque-log", str(log))
    try:
        port, ph = PortHandler(str(link)), PacketHandler(2.0)
        assert port.openPort()
        assert ph.write1ByteTxRx(port, 4, 64, 1)[0] == 0  # elbow: torque on
        assert ph.write1ByteTxRx(port, 4, 64, 0)[0] == 0  # and off
        assert ph.write1ByteTxRx(port, 4, 64, 0)[0] == 0  # off again: redundant
        port.closePort()
        deadline = time.monotonic() + 5
        while len(log.read_text().splitlines()) < 3 and time.monotonic() < deadline:
            time.sleep(0.05)  # written as it happens, not only at exit
        lines = [json.loads(line) for line in log.read_text().splitlines()]
    finally:
        assert stop(process) == 0
    assert [(e["id"], e["torque"], e["cause"], e["redundant"]) for e in lines] == [
        (4, "on", "write", False),
        (4, "off", "write", False),
        (4, "off", "write", True),
    ]
    assert all(isinstance(e["present_ticks"], int) for e in lines)


def test_sim_gravity_needs_a_rig(capsys):
    assert main(["sim", "--gravity"]) == 2
    assert "--gravity needs --rig" in capsys.readouterr().err


def test_sim_out_of_the_box_of_a_rig_of_another_protocol_is_a_usage_error(capsys):
    # A review: --out-of-the-box was silently ignored beside --rig, and the rig's servos then
    # answered at every baud, so setup-servos saw 47 "new" servos. Now it is that rig's box.
    assert main(["sim", "--out-of-the-box", "--rig", "--protocol", "1.0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "--protocol 1.0 but the shipped rig says 2.0" in err[-1]
    assert main(["sim", "--out-of-the-box", "--rig", "--gravity"]) == 2
    assert "no arm yet" in capsys.readouterr().err


def test_a_scan_row_whose_firmware_read_failed_says_so():
    from armik_hardware.scan import ScanResult, format_scan

    row = format_scan([ScanResult(3, 12, "ax-12a", None, 1.0, 1_000_000)]).splitlines()[1]
    assert row.split() == ["3", "ax-12a", "?", "1.0", "1000000"]  # it printed firmware 0


def test_scan_of_a_missing_port_is_one_line_exit_1(capsys):
    assert main(["scan", "--port", "/dev/armik-no-such-port"]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "could not open" in err


def test_bad_sim_arguments_exit_2(capsys):
    assert main(["sim", "--ids", "1-x"]) == 2
    assert main(["sim", "--model", "no-such-model"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--ids" in err[0] and "unknown Dynamixel model" in err[1]


def test_a_baud_no_dynamixel_speaks_and_a_link_in_no_folder_exit_2(tmp_path, capsys):
    assert main(["scan", "--port", "/dev/armik-no-such-port", "--baud", "12345"]) == 2
    assert main(["sim", "--ids", "1-2", "--link", str(tmp_path / "nowhere" / "dxl")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "not a Dynamixel baud rate" in err[0] and "[Errno" not in err[1]
    assert "cannot make a link in" in err[1]


def test_parse_ids():
    assert parse_ids("1-7") == [1, 2, 3, 4, 5, 6, 7]
    assert parse_ids("1,3,5-6") == [1, 3, 5, 6]
    with pytest.raises(UsageError, match="no IDs .*low-high"):
        parse_ids("7-1")  # before: "IDs must be unique"


TWO_SERVO_RIG = """
[bus]
baud = 1000000
protocol = {protocol}

[servo.shoulder_flexion]
id = 5
model = "{model}"
min_rad = -1.0
max_rad = 1.0
max_speed_rad_s = 1.0

[servo.elbow_flexion]
id = 6
model = "{model}"
min_rad = -1.0
max_rad = 1.0
max_speed_rad_s = 1.0
"""


def set_up_the_box(tmp_path, capsys, monkeypatch, rig, *sim_args):
    """`armik setup-servos` of ``rig`` on `armik sim --out-of-the-box` with ``sim_args``: the
    owner plugs in the next servo (SIGUSR1) before pressing Enter for the second joint.

    Returns the simulator (running), its link, the prompts and setup-servos' output lines."""
    process, link, _ = start_sim(tmp_path, "--out-of-the-box", *sim_args)
    prompts: list[str] = []

    def enter(prompt: str = "") -> str:
        prompts.append(prompt)
        if len(prompts) == 2:
            process.send_signal(signal.SIGUSR1)
            time.sleep(0.2)
        assert len(prompts) <= 3, f"asked again and again: {prompt}"
        return ""

    monkeypatch.setattr("builtins.input", enter)
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    try:
        assert main(["setup-servos", "--rig", str(rig), "--port", str(link),
                     "--from-baud", "57600"]) == 0  # fmt: skip
    except BaseException:
        stop(process)
        raise
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("shoulder_flexion: ID 1 at 57600 -> ID 5 at 1000000")
    assert out[1].startswith("elbow_flexion: ID 1 at 57600 -> ID 6 at 1000000")
    return process, link, prompts


def test_setup_servos_from_the_box_over_a_pty(tmp_path, capsys, monkeypatch):
    # Two factory servos (ID 1, 57600) in `armik sim --out-of-the-box`.
    rig = tmp_path / "rig.toml"
    rig.write_text(TWO_SERVO_RIG.format(protocol="2.0", model="xl430-w250"))
    process, link, prompts = set_up_the_box(
        tmp_path, capsys, monkeypatch, rig, "--ids", "1-2", "--model", "xl430-w250"
    )
    try:
        assert prompts[1].startswith("Connect only the elbow flexion servo (xl430-w250")
        assert main(["scan", "--port", str(link), "--baud", "1000000", "--protocol", "2.0"]) == 0
        table = capsys.readouterr().out.splitlines()
        assert [line.split()[0] for line in table[1:]] == ["5", "6"]
        backups = sorted((tmp_path / "state" / "armik" / "eeprom").glob("id1-*.json"))
        assert len(backups) == 1  # two factory-fresh servos: the same content, one file
        # Put the first servo's factory EEPROM back (it answers at ID 5, 1 Mbps now).
        assert main(["restore", str(backups[0]), "--port", str(link), "--id", "5",
                     "--baud", "1000000"]) == 0  # fmt: skip
        assert capsys.readouterr().out.splitlines()[:2] == ["ID: 5 -> 1", "Baud_Rate: 3 -> 1"]
    finally:
        stop(process)


def test_a_box_of_a_mixed_rigs_servos_is_set_up_end_to_end(tmp_path, capsys, monkeypatch):
    # A newcomer: the shipped rig mixes models, and `--out-of-the-box --ids` served one model, so
    # setup-servos refused its first joint for ever; `--rig` was refused. Now the box is the
    # rig's own models, in its order.
    rig = tmp_path / "rig.toml"
    two_models = TWO_SERVO_RIG.format(protocol="2.0", model="xl430-w250")
    rig.write_text(two_models.replace('"xl430-w250"', '"xm540-w270"', 1))
    process, link, _ = set_up_the_box(tmp_path, capsys, monkeypatch, rig, "--rig", str(rig))
    try:
        assert main(["scan", "--port", str(link), "--baud", "1000000", "--protocol", "2.0"]) == 0
        table = capsys.readouterr().out.splitlines()
        assert [line.split()[:2] for line in table[1:]] == [
            ["5", "xm540-w270"],
            ["6", "xl430-w250"],
        ]
    finally:
        stop(process)


def test_a_link_onto_a_file_that_is_not_a_link_is_exit_2(tmp_path, capsys):
    # The simulator refused it only when it started (exit 1): a path the user typed is input.
    precious = tmp_path / "notes.txt"
    precious.write_text("mine")
    assert main(["sim", "--ids", "1-2", "--link", str(precious)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists and is not a link" in err[0]
    assert precious.read_text() == "mine"


def test_restore_of_another_models_backup_is_bad_input_exit_2(tmp_path, capsys):
    # The backup names the servo it came from: put into another model it is the wrong file (or
    # the wrong --id), input to fix, not a runtime fault (README: 2 bad usage or input).
    backup = tmp_path / "id1-mx-28-p1.json"
    record = {"id": 1, "model_number": 29, "model": "mx-28-p1", "protocol": 1.0,
              "eeprom": {"ID": 1, "Baud_Rate": 1, "Return_Delay_Time": 250}}  # fmt: skip
    backup.write_text(json.dumps(record))
    process, link, _ = start_sim(tmp_path, "--ids", "1", "--model", "xm540-w270")
    try:
        assert main(["restore", str(backup), "--port", str(link), "--baud", "1000000",
                     "--protocol", "2.0"]) == 2  # fmt: skip
        out, err = capsys.readouterr()
        assert out == ""
        assert err == "armik restore: ID 1 is model number 1120, the backup is of a mx-28-p1\n"
    finally:
        assert stop(process) == 0


def test_restore_refuses_values_no_register_holds_and_says_what_the_servo_refused(
    tmp_path, capsys, monkeypatch
):
    # A review: an ID of 300 was written modulo 256 (the servo became ID 44, nothing said so);
    # a limit the servo refused was counted as restored, exit 0; and restore itself backed up
    # and logged nothing, so the wrong file could not be undone.
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    process, link, _ = start_sim(tmp_path, "--ids", "1", "--model", "xm430-w350")
    backup = tmp_path / "b.json"

    def restore(eeprom):
        record = {"id": 1, "model_number": 1020, "model": "xm430-w350", "eeprom": eeprom}
        backup.write_text(json.dumps(record))
        code = main(["restore", str(backup), "--port", str(link), "--baud", "1000000"])
        return code, *capsys.readouterr()

    try:
        code, out, err = restore({"ID": 300, "Return_Delay_Time": 0})
        assert code == 2 and out == "" and "'ID' = 300 does not fit" in err
        code, out, err = restore({"Return_Delay_Time": 0, "Max_Position_Limit": 99999})
        assert code == 2 and "restored" not in out
        assert out.splitlines()[:3] == [
            "Return_Delay_Time: 250 -> 0",
            "Max_Position_Limit: 4095 -> 99999 refused (error 0x4)",
            "Return_Delay_Time: put back to 250",  # half a restore was left in the servo
        ]
        assert "the servo as it was before: " in out  # the file that undoes this
        assert "refused Max_Position_Limit" in err and "the servo is as it was" in err
        assert len(err.strip().splitlines()) == 1
        code, out, err = restore({"Return_Delay_Time": 250})  # read back from the servo
        assert code == 0 and out.startswith("the servo already matches"), out
        # refused after the ID moved: the ID goes back first, then the delay at the old ID
        code, out, err = restore({"Return_Delay_Time": 0, "ID": 3, "Baud_Rate": 200})
        assert code == 2 and out.splitlines()[:5] == [
            "Return_Delay_Time: 250 -> 0",
            "ID: 1 -> 3",
            "Baud_Rate: 3 -> 200 refused (error 0x4)",
            "ID: put back to 1",
            "Return_Delay_Time: put back to 250",
        ], out
        code, out, err = restore({"Homing_Offset": -100})  # signed, as a person writes it
        assert code == 0 and f"Homing_Offset: 0 -> {2**32 - 100}" in out, err
        code, out, err = restore({"Torque_Enable": 1, "Goal_Position": 10})  # RAM: it moved
        assert code == 2 and out == "" and "'Torque_Enable' is a RAM register" in err
        code, out, err = restore({"Homing_Ofset": 100})  # misspelt: it was skipped, exit 0
        assert code == 2 and out == "" and "did you mean 'Homing_Offset'" in err
        code, out, err = restore({"Homing_Offset": -(2**31) - 1})
        assert code == 2 and "does not fit that register (-2147483648.." in err
        code, out, err = restore({"Return_Delay_Time": -56})  # unsigned: it was written as 200
        assert code == 2 and out == "" and "does not fit that register (0..255)" in err
        record = {"id": 1, "model_number": 1020, "model": "xm540-w270", "eeprom": {"ID": 1}}
        backup.write_text(json.dumps(record))  # a name that is not its number: which servo?
        assert main(["restore", str(backup), "--port", str(link), "--baud", "1000000"]) == 2
        assert "'model' 'xm540-w270' is not model number 1020" in capsys.readouterr().err
        record["model"] = "xm430-w350"
        backup.write_text(json.dumps(record))
        assert main(["restore", str(backup), "--port", str(link), "--id", "999"]) == 2
        err = capsys.readouterr().err  # it was a protocol error on the wire, exit 1
        assert err.strip() == "armik restore: --id 999: a servo's ID is 0..252 in Protocol 2", err
        backup.write_text(json.dumps({"id": 1, "eeprom": {"ID": 1}}))  # no model number
        assert main(["restore", str(backup), "--port", str(link), "--baud", "1000000"]) == 2
        assert "'model_number' must be an integer" in capsys.readouterr().err
        assert main(["scan", "--port", str(link), "--baud", "1000000", "--protocol", "2.0"]) == 0
        assert [r.split()[0] for r in capsys.readouterr().out.splitlines()[1:]] == ["1"]
        state = tmp_path / "state" / "armik" / "eeprom"
        # The servo as it was before each write: the same content each time, until the offset.
        assert len(list(state.glob("id1-*.json"))) == 1
        logged = [json.loads(r)["register"] for r in (state / "eeprom-writes.jsonl").open()]
        assert logged == [
            "Return_Delay_Time", "Max_Position_Limit", "Return_Delay_Time",
            "Return_Delay_Time", "ID", "Baud_Rate", "ID", "Return_Delay_Time", "Homing_Offset",
        ]  # fmt: skip
    finally:
        stop(process)
