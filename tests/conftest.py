"""Shared fixtures: the default body, its limits, a seeded random generator.

The compiled IK kernels are loaded (compiled, on a clean checkout) once before the first test, so
that a real-time test never waits seconds for numba in the middle of its loop.
"""

from __future__ import annotations

import os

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


def pytest_configure(config: pytest.Config) -> None:
    if config.getoption("--port"):
        os.environ["ARMIK_DXL_PORT"] = config.getoption("--port")
    if config.getoption("--rig"):
        os.environ["ARMIK_RIG"] = config.getoption("--rig")
