"""Fixtures for the servo-simulator tests: a virtual clock, a 7-servo chain, SDK objects."""

from __future__ import annotations

import sys
from collections.abc import Iterator

import pytest
from dynamixel_sdk import PacketHandler, PortHandler

from hardware.sim import ManualClock, SimChain, make_chain, sim_port_handler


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


@pytest.fixture(autouse=True)
def _quick_thread_handoff() -> Iterator[None]:
    """Hand the GIL over within 0.1 ms instead of 5 ms while these tests run.

    An in-process `PtyServer` thread must win the GIL from dynamixel-sdk, which polls the port
    in a busy loop while it waits for the reply; at the default 5 ms interval a few handoffs
    under load can outlast the SDK's ~34 ms reply timeout. Real servos answer from their own
    hardware (and ``armik demo`` runs its simulator in a child process).
    """
    previous = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        yield
    finally:
        sys.setswitchinterval(previous)
