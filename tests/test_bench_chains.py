"""The benchmark's peer chains (benchmarks/peer_chains.py) are armik's arm.

On random joint vectors each peer's own forward kinematics (ikpy ``Chain``, roboticstoolbox
``ETS``, Pinocchio ``Model``) gives armik's wrist centre and hand frame to 1e-9, so the peers in
``benchmarks/ik_bench.py`` solve the same arm. Each test is skipped when its peer is not installed
(``pip install -e '.[bench]'``).
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from armik.kinematics.body import ArmBody
from armik.kinematics.posture import (
    HAND_FROM_CHAIN,
    JOINT_NAMES,
    forward_kinematics,
    posture_from_joints,
)

PEER_CHAINS = Path(__file__).resolve().parents[1] / "benchmarks" / "peer_chains.py"
TOLERANCE = 1e-9


def _peer_chains() -> ModuleType:
    name = "armik_bench_peer_chains"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, PEER_CHAINS)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _joint_vectors(seed: int, count: int = 200) -> np.ndarray:
    """Random joint vectors over whole turns (not only inside the boxes) plus a few edge cases."""
    rng = np.random.default_rng(seed)
    edge = np.array(
        [
            np.zeros(7),
            [0.0, np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0],  # arm straight out to the side
            [np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0],
            [0.3, 0.4, -0.2, 0.9, 0.5, -0.3, 0.1],
        ]
    )
    return np.vstack([edge, rng.uniform(-np.pi, np.pi, (count, 7))])


def _check(
    peer_pose: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], body: ArmBody, seed: int
) -> None:
    for q in _joint_vectors(seed):
        points = forward_kinematics(
            posture_from_joints(dict(zip(JOINT_NAMES, q.tolist(), strict=True))), body
        )
        wrist, hand = peer_pose(q)
        np.testing.assert_allclose(wrist, points.wrist, rtol=0.0, atol=TOLERANCE)
        np.testing.assert_allclose(
            hand, points.R_shoulder_hand @ HAND_FROM_CHAIN.T, rtol=0.0, atol=TOLERANCE
        )


def test_ikpy_chain_is_armiks_arm(body: ArmBody) -> None:
    pytest.importorskip("ikpy")
    chains = _peer_chains()
    chain = chains.ikpy_chain(body)
    _check(lambda q: chains.ikpy_pose(chain, q), body, seed=1)


def test_roboticstoolbox_ets_is_armiks_arm(body: ArmBody) -> None:
    pytest.importorskip("roboticstoolbox")
    chains = _peer_chains()
    ets = chains.rtb_ets(body)
    assert ets.n == 7
    np.testing.assert_array_equal(ets.qlim, np.array([chains.LOW, chains.HIGH]))
    _check(lambda q: chains.rtb_pose(ets, q), body, seed=2)


def test_pinocchio_model_is_armiks_arm(body: ArmBody) -> None:
    pytest.importorskip("pinocchio")
    chains = _peer_chains()
    model = chains.pinocchio_model(body)
    assert (model.nq, model.nv, model.njoints) == (7, 7, 8)
    data = model.createData()
    _check(lambda q: chains.pinocchio_pose(model, data, q), body, seed=3)


def test_chains_scale_with_the_body(body: ArmBody) -> None:
    """A different body moves the wrist: the chains read the lengths, not the defaults."""
    pytest.importorskip("roboticstoolbox")
    pytest.importorskip("pinocchio")
    chains = _peer_chains()
    longer = ArmBody(upper_arm_m=0.35, forearm_m=0.31, hand_m=body.hand_m)
    ets = chains.rtb_ets(longer)
    model = chains.pinocchio_model(longer)
    data = model.createData()
    _check(lambda q: chains.rtb_pose(ets, q), longer, seed=4)
    _check(lambda q: chains.pinocchio_pose(model, data, q), longer, seed=5)
