"""Shared fixtures: the default body, its limits, a seeded random generator."""

from __future__ import annotations

import numpy as np
import pytest

from armik.config import load_body
from armik.kinematics.body import ArmBody
from armik.kinematics.limits import JointLimits


@pytest.fixture
def body() -> ArmBody:
    return load_body().body


@pytest.fixture
def limits() -> JointLimits:
    return load_body().limits


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)
