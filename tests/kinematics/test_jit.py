"""The compiled solver loop gives the pure-Python loop's answers, and falls back to it."""

from __future__ import annotations

import logging
import math
import os
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armik.kinematics import jit, wang1999
from armik.kinematics.chain import ChainState, hand_gaps_from_design
from armik.kinematics.posture import forward_kinematics, rest_posture
from armik.kinematics.sampling import random_inlimit_postures
from armik.kinematics.wang1999 import LoopOutcome, WangParameters, run_loop

pytest.importorskip("numba")


def loop(start, target, R_hand, body, limits, params, strategy, *, compiled, path=False):
    return run_loop(
        ChainState.from_posture(start),
        tuple(float(x) for x in target),
        hand_gaps_from_design(R_hand),
        body.upper_arm_m,
        body.forearm_m,
        limits,
        params,
        strategy,
        record_path=path,
        use_compiled=compiled,
    )


def assert_same(a: LoopOutcome, b: LoopOutcome) -> None:
    assert (a.converged, a.iterations, a.stalled, a.limits_ok) == (
        b.converged,
        b.iterations,
        b.stalled,
        b.limits_ok,
    )
    assert a.active_limits == b.active_limits
    np.testing.assert_allclose(a.state.R_h, b.state.R_h, rtol=0, atol=1e-12)
    ours = (a.state.elbow, a.state.pronation, a.state.wrist_flexion, a.state.wrist_abduction)
    theirs = (b.state.elbow, b.state.pronation, b.state.wrist_flexion, b.state.wrist_abduction)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12)
    assert a.position_error_m == pytest.approx(b.position_error_m, abs=1e-12)
    assert a.orientation_error_rad == pytest.approx(b.orientation_error_rad, abs=1e-12)
    np.testing.assert_allclose(a.violations, b.violations, rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def compiled_available():
    if wang1999.LOOP.get() is None:
        pytest.skip("numba compilation is switched off (ARMIK_JIT=0)")


def reachable_targets(body, limits, rng, count):
    for posture in random_inlimit_postures(limits, rng, count):
        points = forward_kinematics(posture, body)
        yield points.wrist, points.R_shoulder_hand


def arbitrary_targets(body, rng, count):
    """Hand poses anywhere near the arm's reach, most of them blocked or out of reach."""
    reach = body.upper_arm_m + body.forearm_m
    for _ in range(count):
        direction = rng.normal(size=3)
        position = direction / np.linalg.norm(direction) * rng.uniform(0.1, 1.3) * reach
        yield position, Rotation.random(random_state=rng).as_matrix()


@pytest.mark.parametrize("strategy", ["optimization", "rules"])
def test_compiled_loop_gives_the_python_answers_on_reachable_targets(
    compiled_available, strategy, body, limits, rng
):
    params = WangParameters()
    converged = 0
    for target, R in reachable_targets(body, limits, rng, 60):
        fast = loop(rest_posture(), target, R, body, limits, params, strategy, compiled=True)
        slow = loop(rest_posture(), target, R, body, limits, params, strategy, compiled=False)
        assert_same(fast, slow)
        converged += fast.converged
    assert converged >= 50  # the rest stall at a limit and go to the solver's swivel search


def test_compiled_loop_gives_the_python_answers_when_blocked_or_out_of_reach(
    compiled_available, body, limits, rng
):
    outcomes = {"converged": 0, "stalled": 0, "step5": 0}
    for params in (WangParameters(), WangParameters(adaptive_steps=True, max_iterations=60)):
        for target, R in arbitrary_targets(body, rng, 60):
            fast = loop(
                rest_posture(), target, R, body, limits, params, "optimization", compiled=True
            )
            slow = loop(
                rest_posture(), target, R, body, limits, params, "optimization", compiled=False
            )
            assert_same(fast, slow)
            outcomes["converged"] += fast.converged
            outcomes["stalled"] += fast.stalled
            outcomes["step5"] += bool(fast.active_limits)
    # The comparison covered every way the loop can end, and step 5 at work.
    assert all(count > 0 for count in outcomes.values()), outcomes


def test_compiled_loop_records_the_same_path(compiled_available, body, limits, rng):
    target, R = next(reachable_targets(body, limits, rng, 1))
    params = WangParameters()
    fast = loop(rest_posture(), target, R, body, limits, params, "rules", compiled=True, path=True)
    slow = loop(rest_posture(), target, R, body, limits, params, "rules", compiled=False, path=True)
    assert fast.path is not None and slow.path is not None
    assert len(fast.path) == len(slow.path) == fast.iterations + 1
    for a, b in zip(fast.path, slow.path, strict=True):
        np.testing.assert_allclose(a.R_h, b.R_h, rtol=0, atol=1e-12)
        assert a.elbow == pytest.approx(b.elbow, abs=1e-12)


def test_compiled_loop_gives_the_python_answers_streaming(compiled_available, body, limits):
    # A smooth hand path, warm-started from the previous answer (as solve_path does).
    params = replace(WangParameters(), impose_comfort=False)
    fast_start = slow_start = rest_posture()
    for i in range(40):
        angle = 0.04 * i
        target = np.array([0.25 + 0.05 * math.cos(angle), 0.25, -0.2 + 0.05 * math.sin(angle)])
        R = Rotation.from_rotvec([0.0, 0.3 * angle, 0.0]).as_matrix()
        fast = loop(fast_start, target, R, body, limits, params, "optimization", compiled=True)
        slow = loop(slow_start, target, R, body, limits, params, "optimization", compiled=False)
        assert_same(fast, slow)
        fast_start, slow_start = fast.state.to_posture(), slow.state.to_posture()


def test_a_failing_compiled_loop_falls_back_to_python_with_one_warning(
    body, limits, rng, monkeypatch, caplog
):
    def broken(*args):
        raise RuntimeError("no machine code today")

    kernel = jit.CompiledKernel(wang1999.behaviour_loop)
    monkeypatch.setattr(kernel, "_tried", True)
    monkeypatch.setattr(kernel, "_compiled", broken)
    monkeypatch.setattr(wang1999, "LOOP", kernel)
    target, R = next(reachable_targets(body, limits, rng, 1))
    params = WangParameters()
    with caplog.at_level(logging.WARNING, logger="armik.kinematics.wang1999"):
        first = loop(rest_posture(), target, R, body, limits, params, "optimization", compiled=True)
        second = loop(
            rest_posture(), target, R, body, limits, params, "optimization", compiled=True
        )
    expected = loop(rest_posture(), target, R, body, limits, params, "optimization", compiled=False)
    assert_same(first, expected)
    assert_same(second, expected)
    warnings = [r for r in caplog.records if "pure-Python loop" in r.getMessage()]
    assert len(warnings) == 1 and "no machine code today" in warnings[0].getMessage()


def test_armik_jit_0_switches_compilation_off(monkeypatch):
    def kernel(x: float) -> float:
        return x + 1.0

    monkeypatch.setenv(jit.JIT_ENVIRONMENT_VARIABLE, "0")
    assert jit.compiled(kernel) is None
    monkeypatch.setenv(jit.JIT_ENVIRONMENT_VARIABLE, "1")
    compiled = jit.compiled(kernel)
    assert compiled is not None and compiled(1.0) == 2.0 and compiled is not kernel


def test_an_edited_helper_invalidates_the_cached_kernel(tmp_path, monkeypatch):
    # numba keys its disk cache on the kernel's file alone; a newer helper file must touch it.
    kernel_file = tmp_path / "kernel_module.py"
    helper_file = tmp_path / "helper_module.py"
    kernel_file.write_text("def kernel(x):\n    return x\n")
    helper_file.write_text("def helper(x):\n    return x\n")
    os.utime(kernel_file, (1_000_000, 1_000_000))
    os.utime(helper_file, (2_000_000, 2_000_000))
    namespace: dict[str, object] = {}
    exec(compile(kernel_file.read_text(), str(kernel_file), "exec"), namespace)
    helpers: dict[str, object] = {}
    exec(compile(helper_file.read_text(), str(helper_file), "exec"), helpers)
    monkeypatch.setattr(jit, "_JITABLE", [helpers["helper"]])
    jit._invalidate_stale_cache(namespace["kernel"])  # type: ignore[arg-type]
    assert os.stat(kernel_file).st_mtime > 2_000_000


def test_compiled_swivel_scan_finds_the_numpy_arcs(compiled_available, body, limits, rng):
    from armik.kinematics import swivel, swivel_scan
    from armik.kinematics.swivel import feasible_arcs, swivel_circle

    if swivel_scan.SCAN.get() is None:
        pytest.skip("numba compilation is switched off (ARMIK_JIT=0)")
    python_only = jit.CompiledKernel(swivel_scan.scan_grid)
    python_only._tried = True  # never compiles: the numpy scan and the Python bisection
    python_refine = jit.CompiledKernel(swivel_scan.refine_ends)
    python_refine._tried = True
    seen_partial = 0
    poses = [*reachable_targets(body, limits, rng, 60), *arbitrary_targets(body, rng, 60)]
    for target, R in poses:
        circle = swivel_circle(target, body.upper_arm_m, body.forearm_m)
        if circle is None:
            continue
        H = np.asarray(hand_gaps_from_design(R)).reshape(3, 3)
        fast = feasible_arcs(circle, H, limits)
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(swivel, "SCAN", python_only)
            patch.setattr(swivel, "REFINE", python_refine)
            slow = feasible_arcs(circle, H, limits)
        assert len(fast) == len(slow)
        for a, b in zip(fast, slow, strict=True):
            assert a.start_rad == pytest.approx(b.start_rad, abs=1e-12)
            assert a.width_rad == pytest.approx(b.width_rad, abs=1e-12)
        seen_partial += len(fast) > 0 and fast[0].width_rad < 2 * math.pi
    assert seen_partial >= 20  # arcs with real ends, so the bisection was compared too
