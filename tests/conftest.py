"""Shared fixtures: the default body, its limits, a seeded random generator.

The compiled IK kernels are loaded (compiled, on a clean checkout) once before the first test, so
that a real-time test never waits seconds for numba in the middle of its loop.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from armik.config import load_body
from armik.kinematics.body import ArmBody
from armik.kinematics.limits import JointLimits
from armik.kinematics.solver import warm_up


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels_loaded() -> None:
    config = load_body()
    warm_up(config.body, config.limits)


@pytest.fixture(scope="session", autouse=True)
def _ctrl_c_heard() -> None:
    """Ctrl-C raises KeyboardInterrupt here and in the commands the tests start, as at a terminal.

    A shell without job control starts a background job (``... &``, ``nohup``) with SIGINT
    ignored, and an ignored signal stays ignored across ``exec``: the tests that press Ctrl-C
    then saw a session run to its end. A handler installed here is reset to the default in
    every child.
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session", autouse=True)
def _state_kept_out_of_home(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """EEPROM backups (``armik_hardware.eeprom_backup``) go to a temporary state directory.

    Set in the environment, so the ``armik`` commands the tests start inherit it too: a test
    run never writes into the user's own ``~/.local/state/armik``.
    """
    before = os.environ.get("XDG_STATE_HOME")
    os.environ["XDG_STATE_HOME"] = str(tmp_path_factory.mktemp("state"))
    yield
    if before is None:
        os.environ.pop("XDG_STATE_HOME", None)
    else:
        os.environ["XDG_STATE_HOME"] = before


@pytest.fixture
def body() -> ArmBody:
    return load_body().body


@pytest.fixture
def limits() -> JointLimits:
    return load_body().limits


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def pytest_addoption(parser: pytest.Parser) -> None:
    # The real-chain tests are opt-in: `pytest -m hardware --port /dev/ttyUSB0 [--rig my.toml]`.
    parser.addoption("--port", help="serial port of a real Dynamixel chain (runs -m hardware)")
    parser.addoption("--rig", help="rig file for the real-chain tests (default: the shipped one)")


#: Test files that run the real-time loop in child processes against a simulator on a pty (the
#: demo, `armik teleop`: two processes each) or drive a headless browser. They share one xdist
#: group (``--dist loadgroup`` in pyproject.toml), so one worker runs them one at a time and never
#: two side by side: on a 2-core machine the full suite once starved a demo's simulator child for
#: 122 ms (a servo "not answering", exit 1), which a real servo, on its own hardware, never is.
REAL_TIME_FILES = frozenset(
    {"test_demo_cli.py", "test_teleop_cli.py", "test_newcomer.py", "test_webxr_source.py"}
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in REAL_TIME_FILES:
            item.add_marker(pytest.mark.xdist_group("real_time"))


def pytest_configure(config: pytest.Config) -> None:
    if config.getoption("--port"):
        os.environ["ARMIK_DXL_PORT"] = config.getoption("--port")
    if config.getoption("--rig"):
        os.environ["ARMIK_RIG"] = config.getoption("--rig")


def _gone(pid: int, timeout_s: float = 10.0) -> bool:
    """True once ``pid`` has exited (a zombie waiting for a reaper counts as exited)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return True
        if state in ("Z", "X"):
            return True
        time.sleep(0.05)
    return False


@pytest.fixture
def process_gone() -> Callable[[int], bool]:
    """``process_gone(pid)``: wait (up to 10 s) until a process has exited."""
    return _gone


@pytest.fixture(autouse=True)
def _quick_thread_handoff() -> Iterator[None]:
    """Hand the GIL over within 0.1 ms instead of 5 ms while a test runs.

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
