from __future__ import annotations

from typing import TypeVar

import numpy as np
import pytest


class FakeClock:
    """A clock the test advances by hand."""

    def __init__(self, start_s: float = 100.0) -> None:
        self.t = start_s

    def __call__(self) -> float:
        return self.t

    def advance(self, dt_s: float) -> None:
        self.t += dt_s


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


T = TypeVar("T")


def some(value: T | None) -> T:
    """The value, asserting it is not None (type narrowing for tests)."""
    assert value is not None
    return value
