"""Fixtures of the kinematics tests: the calibrated measured postures of the shared data."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest


def _helper(name: str) -> ModuleType:
    # pytest imports test modules with --import-mode=importlib, so a helper module beside them is
    # not on sys.path; it is loaded from its file once, under its own name.
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
        assert spec is not None and spec.loader is not None  # narrowing: the file is ours
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


@pytest.fixture(scope="session")
def measured() -> ModuleType:
    """``measured_postures.py``: the shared data's start and final postures, calibrated."""
    return _helper("measured_postures")


@pytest.fixture(scope="session")
def hand_rings() -> ModuleType:
    """``hand_rings.py``: hand paths the stream tests share (``near_shell_ring``)."""
    return _helper("hand_rings")


@pytest.fixture
def short_cuts(monkeypatch):
    """Count a stream cycle's short cuts, and optionally refuse them (the long way answers).

    ``short_cuts(cycle_class, take)`` patches the class's ``__call__`` (``PriorCycleCall``,
    ``AnchorCycleCall``) and returns a list that gets True for each cycle it answered; with
    ``take`` False every cycle is declined, so the solver answers the long way.
    """

    def patch(cycle_class: type, take: bool) -> list[bool]:
        taken: list[bool] = []
        real = cycle_class.__call__

        def counted(self, *args, **kwargs):
            moved = real(self, *args, **kwargs)
            taken.append(moved is not None)
            return moved if take else None

        monkeypatch.setattr(cycle_class, "__call__", counted)
        return taken

    return patch
