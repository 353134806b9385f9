"""Fixtures for the servo-simulator tests: a virtual clock, a 7-servo chain, SDK objects."""

from __future__ import annotations

import pytest
from armik_hardware.sim import ManualClock, SimChain, make_chain, sim_port_handler
from dynamixel_sdk import PacketHandler, PortHandler


@pytest.fixture(autouse=True)
def _state_dir(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    # EEPROM backups and the write log go to $XDG_STATE_HOME/armik: never the real one here.
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path_factory.mktemp("state")))


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()


@pytest.fixture
def chain(clock: ManualClock) -> SimChain:
    return make_chain(range(1, 8), clock=clock)


@pytest.fixture
def port(chain: SimChain) -> PortHandler:
    return sim_port_handler(chain)


@pytest.fixture
def ph() -> PacketHandler:
    return PacketHandler(2.0)
