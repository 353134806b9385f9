"""From a box of servos to a rig: setup-servos one at a time, EEPROM backups, restore."""

from __future__ import annotations

import json

import pytest
from armik_hardware.eeprom_backup import EepromGuard, RestoreError, load_backup, restore_backup
from armik_hardware.rig import JOINT_NAMES, BusSpec, Rig, ServoSpec
from armik_hardware.scan import scan_handler
from armik_hardware.servo_io import ServoIO
from armik_hardware.setup_servos import SetupError, setup_servos
from armik_hardware.sim import ManualClock, make_chain, sim_port_handler
from armik_hardware.sim.box import out_of_the_box_chain


def rig_of(model: str, protocol: float = 2.0, n: int = 7) -> Rig:
    narrow = model in ("ax-12a", "xl320")  # 1024 ticks over 300 degrees, no Bus_Watchdog
    servos = tuple(
        ServoSpec(j, 10 + i, model, -1.0, 1.0, 2.0, zero_ticks=512 if narrow else 2048)
        for i, j in enumerate(JOINT_NAMES[:n])
    )
    bus = BusSpec(protocol=protocol, watchdog_timeout_s=0.0 if narrow else 0.1)
    return Rig(servos=servos, bus=bus)


class Owner:
    """Plays the rig owner: at each prompt, connects one more servo from the box."""

    def __init__(self, chain, *, unplug_previous: bool):
        self.chain, self.unplug, self.prompts, self.next = chain, unplug_previous, [], 0

    def ask(self, prompt: str) -> str:
        self.prompts.append(prompt)
        servos = self.chain.all_servos
        if self.unplug:
            for servo in servos:
                servo.connected = False
        servos[self.next].connected = True
        self.next += 1
        return ""


@pytest.mark.parametrize(
    ("model", "protocol", "unplug"),
    [
        ("xm430-w350", 2.0, True),
        ("xl430-w250", 2.0, False),
        ("ax-12a", 1.0, False),
        ("xl320", 2.0, True),
    ],
    ids=["x_one_at_a_time", "x_left_connected", "ax_p1_left_connected", "xl320_one_at_a_time"],
)
def test_box_to_rig_one_servo_at_a_time(tmp_path, model, protocol, unplug):
    n = 3
    clock = ManualClock()
    chain = out_of_the_box_chain(n, model, protocol=protocol, clock=clock)
    chain.all_servos[0].connected = False  # the owner plugs each in when asked
    port = sim_port_handler(chain, baudrate=57_600)
    owner, told = Owner(chain, unplug_previous=unplug), []
    rig = rig_of(model, protocol, n)
    results = setup_servos(
        rig, port, ask=owner.ask, tell=told.append, backup_dir=tmp_path, bauds=(57_600, 1_000_000)
    )
    assert owner.prompts[0].startswith("Connect only the shoulder flexion servo")
    assert [(r.old_id, r.new_id, r.new_baud) for r in results] == [
        (1, 10, 1_000_000),
        (1, 11, 1_000_000),
        (1, 12, 1_000_000),
    ]
    factory = 1_000_000 if model in ("ax-12a", "xl320") else 57_600  # eManual factory rates
    assert {r.old_baud for r in results} == {factory}
    for servo in chain.all_servos:
        servo.connected = True
    assert [s.id for s in chain.all_servos] == [10, 11, 12]
    found = scan_handler(port, (1_000_000,), (protocol,))
    assert [(r.id, r.baud) for r in found] == [(10, 1_000_000), (11, 1_000_000), (12, 1_000_000)]
    # Factory-fresh servos are indistinguishable: one backup (named by content) serves them all.
    backups = sorted(tmp_path.glob("id1-*.json"))
    assert len(backups) == 1 and {r.backup for r in results} == {backups[0]}
    saved = json.loads(backups[0].read_text())
    assert saved["eeprom"]["ID"] == 1 and saved["model"] == model
    log = [json.loads(line) for line in (tmp_path / "eeprom-writes.jsonl").read_text().splitlines()]
    # AX and XL-320 servos leave the factory at 1 Mbps already: only their ID is written.
    per_servo = ["ID"] if factory == 1_000_000 else ["ID", "Baud_Rate"]
    assert [e["register"] for e in log] == per_servo * n
    assert [e["value"] for e in log if e["register"] == "ID"] == [10, 11, 12]


def test_a_wrong_or_missing_servo_is_asked_for_again(tmp_path):
    clock = ManualClock()
    chain = make_chain([1], "xl430-w250", clock=clock, strict_baud=True)
    port = sim_port_handler(chain, baudrate=57_600)
    told: list[str] = []
    prompts: list[str] = []

    def ask(prompt: str) -> str:
        prompts.append(prompt)
        if len(prompts) > 2:
            raise EOFError  # stdin ends: the command stops with one line
        if len(prompts) == 2:
            chain.servo(1).connected = False  # unplugged: nothing answers
        return ""

    with pytest.raises(EOFError):
        setup_servos(
            rig_of("xm430-w350", n=1),
            port,
            ask=ask,
            tell=told.append,
            backup_dir=tmp_path,
            bauds=(57_600,),
        )
    assert told == [
        "that servo is a xl430-w250; the rig says shoulder_flexion is a xm430-w350: connect the "
        "right one, or fix the rig file",
        "no new servo answered (Protocol 2.0, 57600 baud): check its cable and power",
    ]
    assert len(prompts) == 3 and chain.servo(1).id == 1  # nothing was written


def test_a_servo_holding_torque_is_refused_not_dropped(tmp_path):
    clock = ManualClock()
    chain = make_chain([1], clock=clock, strict_baud=True)
    chain.servo(1).write("Torque_Enable", 1)
    port = sim_port_handler(chain, baudrate=57_600)
    with pytest.raises(SetupError, match="holds torque"):
        setup_servos(
            rig_of("xm430-w350", n=1),
            port,
            ask=lambda _: "",
            tell=print,
            backup_dir=tmp_path,
            bauds=(57_600,),
        )
    assert chain.servo(1).torque_enabled and chain.torque_offs() == ()
    assert not list(tmp_path.glob("*.json"))


def test_restore_puts_a_backup_back(tmp_path):
    clock = ManualClock()
    chain = make_chain([3], clock=clock)
    chain.servo(3).write("Homing_Offset", -300)  # a calibration made with another tool
    chain.servo(3).write("Drive_Mode", 1)
    port = sim_port_handler(chain)
    io = ServoIO(port, {}, 1, 0.02)
    from armik_hardware.control_table import model_table

    table = model_table("xm430-w350")
    io.eeprom_guard = EepromGuard(lambda _id: table, directory=tmp_path)
    io.write(3, table["Homing_Offset"], 0)
    io.write(3, table["Drive_Mode"], 0)
    assert (chain.servo(3).read("Homing_Offset"), chain.servo(3).read("Drive_Mode")) == (0, 0)
    (backup,) = io.eeprom_guard.backups.values()
    changes = restore_backup(ServoIO(port, {}, 1, 0.02), load_backup(backup))
    assert changes == ["Drive_Mode: 0 -> 1", f"Homing_Offset: 0 -> {(-300) & 0xFFFFFFFF}"]
    assert (chain.servo(3).read("Homing_Offset"), chain.servo(3).read("Drive_Mode")) == (-300, 1)
    chain.servo(3).write("Torque_Enable", 1)
    with pytest.raises(RestoreError, match="holds torque"):
        restore_backup(ServoIO(port, {}, 1, 0.02), load_backup(backup))
    with pytest.raises(RestoreError, match="not an armik EEPROM backup"):
        (tmp_path / "x.json").write_text("{}")
        load_backup(tmp_path / "x.json")


def test_connect_backs_up_another_tools_calibration_and_restore_brings_it_back(tmp_path):
    # A servo calibrated elsewhere (Wizard, LeRobot): connect zeroes its offset and drive mode
    # (the rig's mapping lives host side), but only after saving them.
    import os
    from pathlib import Path

    from armik_hardware.bus import DynamixelBus
    from armik_hardware.rig import TorquePolicy

    clock = ManualClock()
    chain = make_chain(range(1, 3), clock=clock,
                       initial={2: {"Homing_Offset": -200, "Drive_Mode": 1}})  # fmt: skip
    port = sim_port_handler(chain)
    servos = tuple(
        ServoSpec(j, i + 1, "xm430-w350", -1.0, 1.0, 2.0) for i, j in enumerate(JOINT_NAMES[:2])
    )
    rig = Rig(servos=servos, torque=TorquePolicy("off"))
    with DynamixelBus(rig, port_handler=port, sleep=clock.advance):
        pass
    assert (chain.servo(2).read("Homing_Offset"), chain.servo(2).read("Drive_Mode")) == (0, 0)
    state = Path(os.environ["XDG_STATE_HOME"]) / "armik" / "eeprom"
    (backup,) = state.glob("id2-*.json")
    saved = load_backup(backup)
    assert (
        saved["eeprom"]["Drive_Mode"] == 1
        and saved["eeprom"]["Homing_Offset"] == (-200) & 0xFFFFFFFF
    )
    log = [
        json.loads(line)["register"]
        for line in (state / "eeprom-writes.jsonl").read_text().splitlines()
    ]
    assert "Homing_Offset" in log and "Drive_Mode" in log
    restore_backup(ServoIO(port, {}, 1, 0.02), saved)
    assert (chain.servo(2).read("Homing_Offset"), chain.servo(2).read("Drive_Mode")) == (-200, 1)


def test_no_eeprom_write_without_a_backup(tmp_path):
    from armik_hardware.control_table import model_table
    from armik_hardware.errors import BackupError

    clock = ManualClock()
    chain = make_chain([1], clock=clock)
    io = ServoIO(sim_port_handler(chain), {}, 1, 0.02)
    blocked = tmp_path / "file"
    blocked.write_text("not a directory")
    table = model_table("xm430-w350")
    io.eeprom_guard = EepromGuard(lambda _id: table, directory=blocked / "eeprom")
    with pytest.raises(BackupError, match="armik writes no EEPROM without a backup"):
        io.write(1, table["Return_Delay_Time"], 0)
    assert chain.servo(1).read("Return_Delay_Time") == 250


def test_adopt_keeps_another_tools_offset_and_the_shaft_goes_where_it_would_without():
    """Seen from the servos: the adopted servo's shaft moves exactly as a plain one's."""
    import math

    from armik_hardware.bus import DynamixelBus
    from armik_hardware.rig import TorquePolicy

    clock = ManualClock()
    init = {1: {"Present_Position": 2048}, 2: {"Homing_Offset": -200, "Drive_Mode": 1}}
    chain = make_chain(range(1, 3), clock=clock, initial=init)
    chain.servo(2).write("Present_Position", 1848)  # the same shaft angle as servo 1, its terms
    servos = tuple(
        ServoSpec(j, i + 1, "xm430-w350", -1.0, 1.0, 2.0) for i, j in enumerate(JOINT_NAMES[:2])
    )
    rig = Rig(servos=servos, bus=BusSpec(adopt_calibration=True), torque=TorquePolicy("off"))
    goals = {JOINT_NAMES[0]: 0.3, JOINT_NAMES[1]: 0.3}
    with DynamixelBus(rig, port_handler=sim_port_handler(chain), sleep=clock.advance) as bus:
        assert (chain.servo(2).read("Homing_Offset"), chain.servo(2).read("Drive_Mode")) == (
            -200,
            1,
        )
        bus.torque_on()
        for _ in range(150):
            bus.write_goals(goals, dt_s=0.01)
            clock.advance(0.01)
            state = bus.read_present()
        for joint in goals:
            assert state.positions_rad[joint] == pytest.approx(0.3, abs=2 * math.pi / 4096)
        shafts = [chain.servo(i)._shaft.motion.position_ticks % 4096 for i in (1, 2)]
        assert shafts[0] == pytest.approx(2048 + 0.3 * 4096 / (2 * math.pi), abs=1)
        assert shafts[1] == pytest.approx(shafts[0], abs=1)
        # The adopted limits are in the servo's own terms: 1848 -/+ 651.9 ticks, reversed.
        assert (
            chain.servo(2).read("Min_Position_Limit"),
            chain.servo(2).read("Max_Position_Limit"),
        ) == (1197, 2499)


def test_adopt_refuses_an_offset_single_turn_mode_ignores():
    from armik_hardware.adopt import AdoptError
    from armik_hardware.bus import DynamixelBus

    clock = ManualClock()
    chain = make_chain([1], clock=clock, initial={1: {"Homing_Offset": 3000}})
    rig = Rig(servos=(ServoSpec(JOINT_NAMES[0], 1, "xm430-w350", -1.0, 1.0, 2.0),),
              bus=BusSpec(adopt_calibration=True))  # fmt: skip
    with pytest.raises(AdoptError, match=r"Homing_Offset 3000 is beyond ±1024"):
        DynamixelBus(rig, port_handler=sim_port_handler(chain)).connect()
    assert chain.servo(1).read("Homing_Offset") == 3000  # nothing was zeroed


def test_restore_refuses_to_give_a_servo_the_id_another_one_answers_at(tmp_path):
    # A review: `armik restore BACKUP_OF_ID_4 --id 5` on a chain with both 4 and 5 wrote ID 4 into
    # servo 5, then failed half-way through on the collision, two servos answering as 4.
    from armik_hardware.control_table import model_table

    clock = ManualClock()
    chain = make_chain([4, 5], clock=clock)
    port = sim_port_handler(chain)
    io = ServoIO(port, {}, 1, 0.02)
    table = model_table("xm430-w350")
    io.eeprom_guard = EepromGuard(lambda _id: table, directory=tmp_path)
    io.write(4, table["Drive_Mode"], 1)
    (backup,) = io.eeprom_guard.backups.values()
    saved = load_backup(backup)
    with pytest.raises(RestoreError, match="another servo answers at 4: .* nothing was written"):
        restore_backup(ServoIO(port, {}, 1, 0.02), saved, servo_id=5)
    assert chain.servo(5).read("ID") == 5 and chain.servo(4).read("ID") == 4
    assert chain.servo(5).read("Drive_Mode") == 0


def test_a_rig_whose_first_servo_is_id_1_asks_to_disconnect_it_before_the_next(tmp_path):
    # A review: config/rig-ax12.toml's first joint is ID 1 at 1 Mbps, exactly a factory AX. With
    # it left connected (as the prompt allowed), each new servo collided with it and set-up
    # repeated "no new servo answered" for ever. The prompt now says to disconnect it first.
    from dataclasses import replace

    class FollowsThePrompt(Owner):
        def ask(self, prompt: str) -> str:
            self.unplug = prompt.startswith("Disconnect the servos set up so far")
            return super().ask(prompt)

    clock = ManualClock()
    chain = out_of_the_box_chain(3, "ax-12a", protocol=1.0, clock=clock)
    chain.all_servos[0].connected = False
    port = sim_port_handler(chain, baudrate=1_000_000)
    base = rig_of("ax-12a", 1.0, 3)
    rig = replace(base, servos=tuple(replace(s, id=i + 1) for i, s in enumerate(base.servos)))
    owner, told = FollowsThePrompt(chain, unplug_previous=False), []
    results = setup_servos(
        rig, port, ask=owner.ask, tell=told.append, backup_dir=tmp_path, bauds=(1_000_000,)
    )
    assert [(r.old_id, r.new_id) for r in results] == [(1, 1), (1, 2), (1, 3)]
    assert len(owner.prompts) == 3 and not [t for t in told if "no new servo" in t]
    assert not owner.prompts[0].startswith("Disconnect")
    assert all(p.startswith("Disconnect the servos set up so far") for p in owner.prompts[1:])


def test_enter_pressed_with_the_id_1_servo_still_connected_never_renumbers_it(tmp_path):
    # A review: on the AX rig (first joint ID 1 at 1 Mbps, a factory AX exactly), Enter pressed
    # at the second prompt without disconnecting the first servo or connecting a new one took
    # the first joint's servo for the new one and gave it ID 2. It has its LED lit now.
    from dataclasses import replace

    from armik_hardware.sim.box import plug_next, set_aside

    class Careless:
        def __init__(self) -> None:
            self.prompts: list[str] = []

        def ask(self, prompt: str) -> str:
            self.prompts.append(prompt)
            if len(self.prompts) == 1:
                return ""  # the first servo is plugged in already
            if len(self.prompts) == 2:
                return ""  # Enter, nothing done
            set_aside(chain)  # then as the prompt says: disconnect, connect the next one
            plug_next(chain)
            return ""

    clock = ManualClock()
    chain = out_of_the_box_chain(3, "ax-12a", protocol=1.0, clock=clock)
    first, second, third = chain.all_servos
    port = sim_port_handler(chain, baudrate=1_000_000)
    base = rig_of("ax-12a", 1.0, 3)
    rig = replace(base, servos=tuple(replace(s, id=i + 1) for i, s in enumerate(base.servos)))
    owner, told = Careless(), []
    results = setup_servos(rig, port, ask=owner.ask, tell=told.append, backup_dir=tmp_path,
                           bauds=(1_000_000,))  # fmt: skip
    assert any("has its LED lit" in t for t in told), told
    assert [(r.old_id, r.new_id) for r in results] == [(1, 1), (1, 2), (1, 3)]
    assert (first.id, second.id, third.id) == (1, 2, 3)  # each servo its own joint's ID
    assert plug_next(chain) and all(s.connected for s in chain.all_servos)  # all back on the bus


def test_a_new_run_leaves_the_servos_an_earlier_one_set_up_and_goes_on_from_there(tmp_path):
    # A review: a second run knew none of the servos the first had set up, and asked for each
    # again; with them left connected, every prompt found them and said so.
    clock = ManualClock()
    chain = out_of_the_box_chain(3, "xm430-w350", clock=clock)
    for servo, rig_id in zip(chain.all_servos[:2], (10, 11), strict=True):
        servo.write("ID", rig_id)
        servo.write("Baud_Rate", 3)  # 1 Mbps: what the first run gave them
        servo.connected = True
    port = sim_port_handler(chain, baudrate=57_600)
    owner, told = Owner(chain, unplug_previous=False), []
    owner.next = 2  # at the one prompt, the owner plugs in the third servo
    results = setup_servos(
        rig_of("xm430-w350", n=3), port, ask=owner.ask, tell=told.append, backup_dir=tmp_path,
        bauds=(57_600, 1_000_000),
    )  # fmt: skip
    assert told[0] == (
        "already set up, left as they are: shoulder_flexion (ID 10), shoulder_abduction (ID 11) "
        "at 1000000 baud"
    )
    assert len(owner.prompts) == 1 and "shoulder rotation" in owner.prompts[0]
    assert [(r.old_id, r.old_baud, r.new_id, r.backup is None) for r in results] == [
        (10, 1_000_000, 10, True),
        (11, 1_000_000, 11, True),
        (1, 57_600, 12, False),
    ]
    log = [json.loads(line) for line in (tmp_path / "eeprom-writes.jsonl").read_text().splitlines()]
    assert [(e["register"], e["value"]) for e in log] == [("ID", 12), ("Baud_Rate", 3)]
    found = scan_handler(port, (1_000_000,), (2.0,))
    assert [r.id for r in found] == [10, 11, 12]


def test_a_run_on_a_rig_already_set_up_asks_nothing_and_writes_nothing(tmp_path):
    clock = ManualClock()
    chain = make_chain([10, 11], "xm430-w350", clock=clock, strict_baud=True,
                       initial={i: {"Baud_Rate": 3} for i in (10, 11)})  # fmt: skip
    port = sim_port_handler(chain, baudrate=57_600)
    asked: list[str] = []
    results = setup_servos(
        rig_of("xm430-w350", n=2), port, ask=asked.append, tell=lambda _: None,
        backup_dir=tmp_path,
    )  # fmt: skip
    assert asked == [] and [r.new_id for r in results] == [10, 11]
    assert not list(tmp_path.iterdir())  # no backup, no EEPROM write


def test_a_servo_at_a_rig_id_but_of_another_model_is_not_taken_for_set_up(tmp_path):
    clock = ManualClock()
    chain = make_chain([10], "xl430-w250", clock=clock, strict_baud=True,
                       initial={10: {"Baud_Rate": 3}})  # fmt: skip
    port = sim_port_handler(chain, baudrate=57_600)
    told: list[str] = []

    def ask(prompt: str) -> str:
        raise EOFError  # the owner gives up at the first prompt

    with pytest.raises(EOFError):
        setup_servos(rig_of("xm430-w350", n=1), port, ask=ask, tell=told.append,
                     backup_dir=tmp_path, bauds=(57_600,))  # fmt: skip
    assert told == []  # not named as set up: it is asked for
