"""Scanning every baud and protocol, servos that answer only at their own rate, the factory box."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from armik_hardware.baud import baud_from_register, register_from_baud, same_baud
from armik_hardware.control_table import model_table
from armik_hardware.scan import format_scan, scan_handler
from armik_hardware.sim import ManualClock, make_chain, sim_port_handler
from armik_hardware.sim.box import out_of_the_box_chain, plug_next, set_chain_baud
from dynamixel_sdk import COMM_RX_TIMEOUT, COMM_SUCCESS, PacketHandler


@pytest.mark.parametrize(
    ("model", "value", "bps"),
    [
        ("xm430-w350", 1, 57_600),
        ("xm430-w350", 3, 1_000_000),
        ("ax-12a", 1, 1_000_000),  # 2 Mbps / (1 + 1)
        ("ax-12a", 34, 57_143),  # 2 Mbps / 35: talks to a 57 600 adapter
        ("mx-28-p1", 252, 3_000_000),
    ],
    ids=["x_57600", "x_1M", "ax_1M", "ax_57600", "mx_3M"],
)
def test_baud_register_values(model, value, bps):
    table = model_table(model)
    assert baud_from_register(table, value) == bps
    assert same_baud(baud_from_register(table, register_from_baud(table, bps)), bps)


def test_a_rate_the_model_cannot_run():
    with pytest.raises(ValueError, match="ax-12a cannot run at 4000000 bps"):
        register_from_baud(model_table("ax-12a"), 4_000_000)


@pytest.mark.parametrize("bps", [2_000_000, 2_250_000, 2_500_000, 3_000_000])
def test_an_ax_runs_at_1_mbps_at_the_most(bps, tmp_path):
    # A review found an AX rig at 3 Mbps given Baud_Rate 252, MX's 3 Mbps code: on an AX that is
    # 2 Mbps / 253 = 7.9 kbps, a rate no scan tries, and the servo is out of reach.
    table = model_table("ax-12a")
    with pytest.raises(ValueError, match="cannot run at"):
        register_from_baud(table, bps)
    assert baud_from_register(table, 252) == 0 and baud_from_register(table, 0) == 0
    assert baud_from_register(model_table("mx-28-p1"), 252) == 3_000_000  # MX does
    from armik_hardware.errors import RigError
    from armik_hardware.rig_toml import load_rig

    if bps not in (2_000_000, 3_000_000):
        return  # not a rate a rig file may name (the loader says so itself)
    rig = (Path(__file__).resolve().parents[2] / "config" / "rig-ax12.toml").read_text()
    assert "baud = 1000000 " in rig
    path = tmp_path / "ax_fast.toml"
    path.write_text(rig.replace("baud = 1000000 ", f"baud = {bps} ", 1))
    with pytest.raises(RigError, match=f"ax-12a cannot run at {bps} bps"):
        load_rig(path)


def test_a_strict_chain_answers_only_at_its_own_baud():
    clock = ManualClock()
    chain = make_chain(range(1, 3), clock=clock)
    set_chain_baud(chain, 57_600)
    ph = PacketHandler(2.0)
    assert ph.ping(sim_port_handler(chain, baudrate=1_000_000), 1)[1] == COMM_RX_TIMEOUT
    assert ph.ping(sim_port_handler(chain, baudrate=57_600), 1)[1] == COMM_SUCCESS


def test_full_scan_finds_both_protocols_at_their_rates():
    # Two buses' worth on one scan: X series on 2.0 at 1 Mbps, and a P1.0 chain at 57 600.
    clock = ManualClock()
    x = make_chain([3, 5], clock=clock)
    set_chain_baud(x, 1_000_000)
    ax = make_chain([2], "ax-12a", clock=clock, protocol=1.0)
    set_chain_baud(ax, 57_600)
    start = time.perf_counter()
    found_x = scan_handler(sim_port_handler(x))
    found_ax = scan_handler(sim_port_handler(ax))
    assert time.perf_counter() - start < 5.0  # virtual time: the SDK's waits cost nothing
    assert [(r.id, r.model_name, r.protocol, r.baud) for r in found_x] == [
        (3, "xm430-w350", 2.0, 1_000_000),
        (5, "xm430-w350", 2.0, 1_000_000),
    ]
    assert [(r.id, r.model_name, r.protocol, r.baud, r.firmware) for r in found_ax] == [
        (2, "ax-12a", 1.0, 57_600, 24)
    ]
    assert format_scan(found_ax).splitlines()[1].split() == ["2", "ax-12a", "24", "1.0", "57600"]


def test_out_of_the_box_every_servo_is_id_1_at_57600_one_plugged_in():
    clock = ManualClock()
    chain = out_of_the_box_chain(3, clock=clock)
    found = scan_handler(sim_port_handler(chain), protocols=(2.0,))
    assert [(r.id, r.baud) for r in found] == [(1, 57_600)]
    assert plug_next(chain) and plug_next(chain) and not plug_next(chain)
    ph = PacketHandler(2.0)
    # Three servos at ID 1 answer at once: their replies collide into a corrupt packet.
    assert ph.ping(sim_port_handler(chain, baudrate=57_600), 1)[1] != COMM_SUCCESS
    # So do a broadcast ping's, in ID 1's slot (a review: the scan saw one clean ID 1).
    assert scan_handler(sim_port_handler(chain), (57_600,), (2.0,)) == []


def test_protocol_1_servos_sharing_an_id_collide_on_a_ping_too():
    from armik_hardware.sim.box import set_aside

    clock = ManualClock()
    chain = out_of_the_box_chain(2, "ax-12a", protocol=1.0, clock=clock)
    port = sim_port_handler(chain, baudrate=1_000_000)
    assert [r.id for r in scan_handler(port, (1_000_000,), (1.0,))] == [1]
    assert plug_next(chain) and scan_handler(port, (1_000_000,), (1.0,)) == []
    assert set_aside(chain) == 2 and scan_handler(port, (1_000_000,), (1.0,)) == []
    assert plug_next(chain) and len(scan_handler(port, (1_000_000,), (1.0,))) == 0  # both back
