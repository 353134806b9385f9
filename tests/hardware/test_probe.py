"""armik_hardware.probe: read-only probing against the simulator."""

from __future__ import annotations

import pytest
from armik_hardware.probe import (
    ServoProbe,
    bus_ticks,
    probe_servo,
    probe_servos,
    unwrapped_bus_ticks,
)
from armik_hardware.sim import HW_OVERLOAD, ManualClock, SimChain, make_chain, sim_port_handler


@pytest.fixture
def chain() -> SimChain:
    return make_chain(
        [1, 2, 3],
        initial={
            1: {"Present_Position": 1500},
            2: {"Homing_Offset": -200, "Drive_Mode": 1, "Present_Position": 900},
            3: {"Hardware_Error_Status": HW_OVERLOAD, "Present_Position": 10},
        },
        clock=ManualClock(),
    )


def _memory(chain: SimChain) -> list[dict[str, int]]:
    return [
        {name: servo.read(name) for name in servo.memory.registers if "Indirect" not in name}
        for servo in chain.servos
    ]


def test_probe_reads_state_and_writes_nothing(chain: SimChain) -> None:
    port = sim_port_handler(chain)
    before = _memory(chain)
    probes = probe_servos(port, {1: "xm430-w350", 2: "xm430-w350"}, ["Return_Delay_Time"])
    after = _memory(chain)
    # Only the clock-fed registers may change: no configuration register was written.
    for old, new in zip(before, after, strict=True):
        changed = {k for k in old if old[k] != new[k]} - {"Realtime_Tick"}
        assert not changed
    p1 = probes[1]
    assert p1.answered and p1.model_number == 1020 and p1.model_name == "xm430-w350"
    assert p1.get("Present_Position") == 1500
    assert p1.get("Torque_Enable") == 0
    assert p1.get("Firmware_Version") == 48
    assert p1.get("Return_Delay_Time") == 250
    assert probes[2].get("Homing_Offset") == -200  # signed


def test_missing_servo_has_no_model(chain: SimChain) -> None:
    probe = probe_servo(sim_port_handler(chain), 9, model="xm430-w350")
    assert not probe.answered and probe.model_name == "none" and not probe.registers


def test_alert_and_hardware_error_are_reported(chain: SimChain) -> None:
    probe = probe_servo(sim_port_handler(chain), 3)
    assert probe.alert
    assert probe.get("Hardware_Error_Status") == HW_OVERLOAD


def test_wrong_model_is_read_with_its_own_table() -> None:
    chain = make_chain([1], "xl430-w250", clock=ManualClock(), initial={1: {"Present_Position": 7}})
    probe = probe_servo(sim_port_handler(chain), 1, model="xm540-w270")
    assert probe.model_name == "xl430-w250" and probe.get("Present_Position") == 7


def test_unanswered_reads_are_listed() -> None:
    chain = make_chain([1], clock=ManualClock(), initial={1: {"Status_Return_Level": 0}})
    probe = probe_servo(sim_port_handler(chain), 1)
    assert probe.answered  # ping always answers
    assert "Present_Position" in probe.failed and bus_ticks(probe) is None


@pytest.mark.parametrize(
    ("registers", "present", "expected"),
    [
        ({}, 1500, 1500),
        ({"Homing_Offset": 100}, 1600, 1500),
        ({"Homing_Offset": -200, "Drive_Mode": 1}, -1700, 1500),
        ({"Homing_Offset": 2000, "Operating_Mode": 3}, 1500, 1500),  # ignored beyond ±1024
        ({}, 4096 + 1500, 1500),  # multi-turn count with torque off: folded
    ],
    ids=["plain", "homing", "reversed", "homing-ignored", "multi-turn"],
)
def test_bus_ticks(registers: dict[str, int], present: int, expected: int) -> None:
    probe = ServoProbe(1, 1020, {**registers, "Present_Position": present})
    assert bus_ticks(probe) == expected
    assert unwrapped_bus_ticks(probe, present) % 4096 == expected


def test_bus_ticks_matches_the_simulated_servo_after_configuration(chain: SimChain) -> None:
    port = sim_port_handler(chain)
    predicted = bus_ticks(probe_servo(port, 2))
    servo = chain.servo(2)
    servo.write("Homing_Offset", 0)
    servo.write("Drive_Mode", 0)
    servo.write("Torque_Enable", 1)  # torque-on folds the reading into one turn
    assert servo.read("Present_Position") == predicted
