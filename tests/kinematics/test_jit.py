"""The compiled solver loop gives the pure-Python loop's answers, and falls back to it."""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import types
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armik.config import load_body
from armik.kinematics._fast import jit, wang1999
from armik.kinematics._fast import loop as wang_loop
from armik.kinematics._fast.chain import ChainState, chain_hand_from_design
from armik.kinematics._fast.loop import BoundLoop, LoopOutcome, run_loop
from armik.kinematics._fast.settings import unpack_settings
from armik.kinematics._fast.wang1999 import WangParameters
from armik.kinematics.posture import forward_kinematics, rest_posture
from armik.kinematics.sampling import random_inlimit_postures

pytest.importorskip("numba")


def loop(start, target, R_hand, body, limits, params, strategy, *, compiled, path=False):
    fallbacks = wang_loop.LOOP.fallbacks
    outcome = run_loop(
        ChainState.from_posture(start),
        tuple(float(x) for x in target),
        chain_hand_from_design(R_hand),
        body.upper_arm_m,
        body.forearm_m,
        limits,
        params,
        strategy,
        record_path=path,
        use_compiled=compiled,
    )
    # A compiled call that failed and quietly went to Python would make the comparison vacuous.
    assert wang_loop.LOOP.fallbacks == fallbacks
    return outcome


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
    if wang_loop.LOOP.get() is None:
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


@pytest.mark.parametrize("strategy", ["optimization", "rules"])
def test_compiled_loop_gives_the_python_answers_when_blocked_or_out_of_reach(
    compiled_available, strategy, body, limits, rng
):
    outcomes = {"converged": 0, "stalled": 0, "step5": 0}
    for params in (WangParameters(), WangParameters(adaptive_steps=True, max_iterations=60)):
        for target, R in arbitrary_targets(body, rng, 50):
            fast = loop(rest_posture(), target, R, body, limits, params, strategy, compiled=True)
            slow = loop(rest_posture(), target, R, body, limits, params, strategy, compiled=False)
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


def stream_targets(count=40):
    """A smooth hand path (targets as the loop takes them)."""
    for i in range(count):
        angle = 0.04 * i
        target = (0.25 + 0.05 * math.cos(angle), 0.25, -0.2 + 0.05 * math.sin(angle))
        R = Rotation.from_rotvec([0.0, 0.3 * angle, 0.0]).as_matrix()
        yield target, chain_hand_from_design(R)


def python_loop(state, target, H, body, limits, params, strategy):
    """``loop_result`` in Python: what a bound loop must answer."""
    return wang_loop.loop_result(
        state, target, H, body.upper_arm_m, body.forearm_m, limits, params, strategy,
        use_compiled=False,
    )  # fmt: skip


def bound_loop(body, limits, params, strategy):
    return BoundLoop(limits, params, strategy, body.upper_arm_m, body.forearm_m)


def from_rest(body, limits, strategy):
    """The paper's parameters, a bound loop of them and the rest posture's chain state."""
    params = WangParameters()
    return (
        params,
        bound_loop(body, limits, params, strategy),
        ChainState.from_posture(rest_posture()),
    )


def test_a_bound_loop_runs_the_machine_code_with_the_loops_answers(
    compiled_available, body, limits, monkeypatch
):
    params = replace(WangParameters(), impose_comfort=False)
    bound = bound_loop(body, limits, params, "optimization")
    dispatched = []
    dispatcher = wang_loop.LOOP.get()

    def counting(*args):
        dispatched.append(1)
        return dispatcher(*args)

    state = ChainState.from_posture(rest_posture())
    for k, (target, H) in enumerate(stream_targets()):
        if k == 1:  # the machine code is found on the first call; from then on no dispatch
            monkeypatch.setattr(wang_loop.LOOP, "_compiled", counting)
        ours = bound(state, target, H)
        compiled = wang_loop.loop_result(
            state, target, H, body.upper_arm_m, body.forearm_m, limits, params, "optimization"
        )
        python = python_loop(state, target, H, body, limits, params, "optimization")
        assert ours == compiled  # the same machine code: bit for bit
        np.testing.assert_allclose(ours.R_h, python.R_h, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ours[1:5], python[1:5], rtol=0, atol=1e-12)
        assert ours.converged == python.converged and ours.iterations == python.iterations
        state = ChainState(ours.R_h, ours.elbow, ours.pronation, ours.wrist_flexion,
                           ours.wrist_abduction)  # fmt: skip
    assert len(dispatched) == 39  # only the loop_result comparisons went through the dispatcher
    assert bound.binds(limits, params, "optimization", body.upper_arm_m, body.forearm_m)
    assert not bound.binds(limits, WangParameters(), "optimization", body.upper_arm_m,
                           body.forearm_m)  # fmt: skip


def test_a_bound_loop_without_machine_code_answers_in_python(body, limits, monkeypatch):
    kernel = jit.CompiledKernel(wang1999.behaviour_loop)
    monkeypatch.setattr(kernel, "_tried", True)  # as without numba: get() gives None
    monkeypatch.setattr(wang_loop, "LOOP", kernel)
    params, bound, state = from_rest(body, limits, "rules")
    target, H = next(stream_targets())
    expected = python_loop(state, target, H, body, limits, params, "rules")
    assert bound(state, target, H) == expected


def test_a_bound_loop_whose_machine_code_fails_answers_through_loop_result(
    compiled_available, body, limits
):
    params, bound, state = from_rest(body, limits, "optimization")
    target, H = next(stream_targets())
    bound(state, target, H)  # finds the machine code
    refused = []

    def refusing(*args):
        refused.append(1)
        raise TypeError("cannot convert")

    bound._direct._code = refusing
    python = python_loop(state, target, H, body, limits, params, "optimization")
    ours = bound(state, target, H)
    assert refused == [1]
    np.testing.assert_allclose(ours.R_h, python.R_h, rtol=0, atol=1e-12)
    assert ours.iterations == python.iterations and ours.converged == python.converged


def test_a_bound_loop_first_called_with_ints_never_truncates_later_floats(
    compiled_available, body, limits
):
    params, bound, state = from_rest(body, limits, "optimization")
    _, H = next(stream_targets())
    bound(state, (0, 0, -1), H)  # a first target of ints: no machine code built for ints
    for target, H in stream_targets(5):
        python = python_loop(state, target, H, body, limits, params, "optimization")
        ours = bound(state, target, H)
        np.testing.assert_allclose(ours.R_h, python.R_h, rtol=0, atol=1e-12)
        assert ours.elbow == pytest.approx(python.elbow, abs=1e-12)
    assert bound._direct._code is not None  # found on the first call of floats


def test_a_bound_loop_given_ints_for_ever_stops_looking_for_machine_code(
    compiled_available, body, limits, monkeypatch
):
    params, bound, state = from_rest(body, limits, "optimization")
    _, H = next(stream_targets())
    looks = []
    find = wang_loop.LOOP.machine_code
    monkeypatch.setattr(wang_loop.LOOP, "machine_code", lambda a: looks.append(1) or find(a))
    for _ in range(20):
        answer = bound(state, (0, 0, -1), H)
    python = python_loop(state, (0.0, 0.0, -1.0), H, body, limits, params, "optimization")
    np.testing.assert_allclose(answer.R_h, python.R_h, rtol=0, atol=1e-12)
    assert answer.elbow == pytest.approx(python.elbow, abs=1e-12)
    assert len(looks) == jit.MAX_LOOKUPS and bound._direct._code is None


def test_a_bound_loop_stops_using_machine_code_once_compilation_is_switched_off(
    compiled_available, body, limits, monkeypatch
):
    params, bound, state = from_rest(body, limits, "rules")
    target, H = next(stream_targets())
    bound(state, target, H)
    code = bound._direct._code
    assert code is not None
    called = []
    bound._direct._code = lambda *args: called.append(1) or code(*args)
    monkeypatch.setattr(wang_loop.LOOP, "_compiled", None)  # as after LOOP.disable()
    expected = python_loop(state, target, H, body, limits, params, "rules")
    assert bound(state, target, H) == expected and called == []


def broken_loop(monkeypatch, error):
    """``wang_loop.LOOP`` replaced by a kernel whose compiled function raises ``error``."""

    def broken(*args):
        raise error

    kernel = jit.CompiledKernel(wang1999.behaviour_loop)
    monkeypatch.setattr(kernel, "_tried", True)
    monkeypatch.setattr(kernel, "_compiled", broken)
    monkeypatch.setattr(wang_loop, "LOOP", kernel)
    return kernel


def plain_loop(*args, **kwargs):
    """``loop`` with the fallback counter left alone (the kernel is meant to fail here)."""
    return run_loop(
        ChainState.from_posture(args[0]), tuple(float(x) for x in args[1]),
        chain_hand_from_design(args[2]), args[3].upper_arm_m, args[3].forearm_m, args[4],
        args[5], args[6], **kwargs,
    )  # fmt: skip


def test_a_numba_error_switches_to_python_for_good_with_one_warning(
    compiled_available, body, limits, rng, monkeypatch, caplog
):
    from numba.core.errors import TypingError

    kernel = broken_loop(monkeypatch, TypingError("no machine code today"))
    target, R = next(reachable_targets(body, limits, rng, 1))
    params = WangParameters()
    with caplog.at_level(logging.WARNING, logger="armik.kinematics._fast.jit"):
        first = plain_loop(rest_posture(), target, R, body, limits, params, "optimization")
        second = plain_loop(rest_posture(), target, R, body, limits, params, "optimization")
    expected = loop(rest_posture(), target, R, body, limits, params, "optimization", compiled=False)
    assert_same(first, expected)
    assert_same(second, expected)
    assert kernel.get() is None and kernel.fallbacks == 1
    warnings = [r for r in caplog.records if "pure-Python IK loop" in r.getMessage()]
    assert len(warnings) == 1 and "no machine code today" in warnings[0].getMessage()


def test_another_error_sends_only_that_call_to_python(body, limits, rng, monkeypatch, caplog):
    kernel = broken_loop(monkeypatch, OverflowError("int too big to convert"))
    target, R = next(reachable_targets(body, limits, rng, 1))
    params = WangParameters()
    with caplog.at_level(logging.WARNING, logger="armik.kinematics._fast.jit"):
        answer = plain_loop(rest_posture(), target, R, body, limits, params, "optimization")
    expected = loop(rest_posture(), target, R, body, limits, params, "optimization", compiled=False)
    assert_same(answer, expected)
    assert kernel.get() is not None and kernel.fallbacks == 1  # still compiled for the next call
    assert not caplog.records


def test_numba_that_cannot_set_up_a_kernel_means_python_with_a_warning(monkeypatch, caplog):
    import numba

    def no_cache(*args, **kwargs):
        raise RuntimeError("cannot cache function 'kernel': no locator available")

    monkeypatch.setattr(numba, "njit", no_cache)
    monkeypatch.setattr(jit, "_setup_failed", False)
    monkeypatch.setenv(jit.JIT_ENVIRONMENT_VARIABLE, "1")  # also when the suite runs ARMIK_JIT=0

    def kernel(x: float) -> float:
        return x + 1.0

    with caplog.at_level(logging.WARNING, logger="armik.kinematics._fast.jit"):
        assert jit.compiled(kernel) is None
        assert jit.compiled(kernel) is None  # and the next kernel: no second warning
    assert "NUMBA_CACHE_DIR" in caplog.text and "no locator" in caplog.text
    assert len(caplog.records) == 1


def test_armik_jit_0_switches_compilation_off(monkeypatch):
    def kernel(x: float) -> float:
        return x + 1.0

    monkeypatch.setenv(jit.JIT_ENVIRONMENT_VARIABLE, "0")
    assert jit.compiled(kernel) is None
    monkeypatch.setenv(jit.JIT_ENVIRONMENT_VARIABLE, "1")
    compiled = jit.compiled(kernel)
    assert compiled is not None and compiled(1.0) == 2.0 and compiled is not kernel


def test_deferred_loading_answers_in_python_until_released(compiled_available):
    def kernel(x: float) -> float:
        return x + 1.0

    def python(x: float) -> float:
        return x - 1.0  # distinguishable here only: real twins give the same answers

    late = jit.CompiledKernel(kernel, python=python)
    assert jit.defer_loading(True) is False  # the previous setting, to restore
    try:
        assert late.run((1.0,), (1.0,)) == 0.0  # not loaded: Python, and numba not asked
        assert late.fallbacks == 0
        assert wang_loop.LOOP.get() is not None  # a kernel already loaded stays compiled
    finally:
        jit.defer_loading(False)
    assert late.run((1.0,), (1.0,)) == 2.0
    jit.defer_loading(True)
    try:
        assert late.run((1.0,), (1.0,)) == 2.0  # loaded now: deferring changes nothing
    finally:
        jit.defer_loading(False)


_HELPER = """
from armik.kinematics._fast.jit import jitable


@jitable
def helper(x):
    return x + {step}
"""

_KERNEL = """
from helper_module import helper


def kernel(x):
    return helper(x)
"""

_RUN = """
import sys
sys.path.insert(0, sys.argv[1])
import helper_module, kernel_module
from armik.kinematics._fast.jit import compiled
print(compiled(kernel_module.kernel)(1.0))
"""


def test_an_edited_helper_is_compiled_afresh_not_served_from_the_cache(tmp_path):
    # numba keys its disk cache on the kernel's own file: an edit in a helper's file must not
    # leave the old machine code in use. Each run is a fresh process with the cache on disk.
    (tmp_path / "kernel_module.py").write_text(_KERNEL)
    kernel_file_before = (tmp_path / "kernel_module.py").stat().st_mtime_ns

    def run(step: str) -> str:
        (tmp_path / "helper_module.py").write_text(_HELPER.format(step=step))
        done = subprocess.run(
            [sys.executable, "-c", _RUN, str(tmp_path)],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, jit.JIT_ENVIRONMENT_VARIABLE: "1"},
        )
        assert done.returncode == 0, done.stderr
        return done.stdout.strip()

    assert run("1.0") == "2.0"
    assert run("1.0") == "2.0"  # from the cache
    assert list((tmp_path / "__pycache__").glob("kernel_module.kernel_*.nbi"))
    assert run("2.0") == "3.0"  # the edited helper, not the cached kernel
    assert (tmp_path / "kernel_module.py").stat().st_mtime_ns == kernel_file_before
    # ... and the build of the old helper is gone from the cache, not left to pile up
    builds = list((tmp_path / "__pycache__").glob("kernel_module.kernel_*"))
    assert len([b for b in builds if b.suffix == ".nbi"]) == 1, builds
    assert len([b for b in builds if b.suffix == ".nbc"]) == 1, builds


def test_tidying_the_cache_removes_only_older_builds_of_that_kernel(tmp_path):
    def kern() -> None: ...

    kern.__module__, kern.__qualname__ = "pkg.mod", "kern"
    current, older = "0123456789ab", "ba9876543210"
    names = {
        f"mod.kern_{current}-10.py311.nbi": True,
        f"mod.kern_{current}-10.py311.1.nbc": True,
        f"mod.kern_{older}-10.py311.nbi": False,
        f"mod.kern_{older}-12.py311.2.nbc": False,
        f"mod.kern_helper_{older}-3.py311.nbi": True,  # another kernel sharing the prefix
        f"mod.kernel_{older}-10.py311.nbi": True,
        f"other.kern_{older}-10.py311.nbi": True,
        f"mod.kern_{older}-10.py311.nbi.lock": True,  # not numba's: left alone
    }
    for name in names:
        (tmp_path / name).write_text("")
    cache = types.SimpleNamespace(_cache_path=str(tmp_path))
    jit._forget_older_builds(types.SimpleNamespace(_cache=cache), kern, current)
    assert {name: (tmp_path / name).exists() for name in names} == names
    jit._forget_older_builds(object(), kern, current)  # no cache at all: silently nothing


def test_compiled_swivel_scan_finds_the_numpy_arcs(compiled_available, body, limits, rng):
    from armik.kinematics import swivel
    from armik.kinematics._fast import swivel as swivel_scan
    from armik.kinematics.swivel import feasible_arcs, swivel_circle

    if swivel_scan.SCAN.get() is None:
        pytest.skip("numba compilation is switched off (ARMIK_JIT=0)")
    python_only = jit.CompiledKernel(swivel_scan.scan_grid)
    python_only._tried = True  # never compiles: the numpy scan and the Python bisection
    python_refine = jit.CompiledKernel(swivel_scan.refine_ends)
    python_refine._tried = True
    seen_partial = 0
    fallbacks = (swivel_scan.SCAN.fallbacks, swivel_scan.REFINE.fallbacks)
    poses = [*reachable_targets(body, limits, rng, 60), *arbitrary_targets(body, rng, 60)]
    for target, R in poses:
        circle = swivel_circle(target, body.upper_arm_m, body.forearm_m)
        if circle is None:
            continue
        H = np.asarray(chain_hand_from_design(R)).reshape(3, 3)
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
    assert (swivel_scan.SCAN.fallbacks, swivel_scan.REFINE.fallbacks) == fallbacks
    assert seen_partial >= 20  # arcs with real ends, so the bisection was compared too


@pytest.mark.parametrize(("cone_points", "axial_points"), [(2, 2), (3, 10), (20, 30)])
def test_packed_tables_unpack_to_the_tables_for_any_table_length(cone_points, axial_points):
    from armik.kinematics._fast.limits import limit_tables, packed_tables, unpack_tables
    from armik.kinematics.limits import AxialRotationRange, JointLimits, ShoulderCone

    shipped = load_body().limits
    plane = np.linspace(-2.5, 3.0, cone_points)
    elevation = np.linspace(0.0, 3.0, axial_points)
    limits = JointLimits(
        ShoulderCone(tuple(plane), tuple(1.0 + 0.1 * np.sin(plane)), overhead_cap_rad=0.2),
        AxialRotationRange(
            tuple(elevation),
            tuple(1.0 - 0.2 * elevation),
            tuple(0.5 + 0.1 * elevation),
            overhead_plane_rad=0.7,
            overhead_from_rad=1.5,
            overhead_to_rad=2.9,
        ),
        shipped.elbow_flexion,
        shipped.forearm_pronation,
        shipped.wrist,
    )
    packed = packed_tables(limits)
    assert len(packed) == 2 + 2 * cone_points + 3 * axial_points + 14
    unpacked = unpack_tables(packed)
    for ours, theirs in zip(unpacked, limit_tables(limits), strict=True):
        np.testing.assert_array_equal(np.asarray(ours), np.asarray(theirs))


def _settings_round_trip(packed):
    return unpack_settings(packed)


def test_packed_settings_unpack_to_every_field_with_its_type(compiled_available):
    from armik.kinematics._fast.settings import loop_settings, packed_settings

    params = WangParameters(
        k_sw=2.5, impose_comfort=False, adaptive_steps=True, max_iterations=77,
        max_pivot_steps=33, stall_iterations=5, comfort_pronation_rad=-0.25,
    )  # fmt: skip
    compiled = jit.compiled(_settings_round_trip)  # what the compiled loop reads
    for strategy in ("rules", "optimization"):
        settings = loop_settings(params, strategy)
        for round_trip in (_settings_round_trip, compiled):
            unpacked = round_trip(packed_settings(settings))
            assert tuple(unpacked) == tuple(settings)
        assert [type(v) for v in compiled(packed_settings(settings))] == [type(v) for v in settings]


_AFTER_WARM_UP = """
import importlib, json, pkgutil
import numpy as np
import armik.kinematics._fast as fast
from armik.config import load_body, load_swivel_prior
from armik.kinematics import HandTarget, Solver, warm_up
from armik.kinematics._fast.jit import CompiledKernel

kernels = {}
for info in pkgutil.iter_modules(fast.__path__):
    module = importlib.import_module(f"{fast.__name__}.{info.name}")
    for name, value in vars(module).items():
        if isinstance(value, CompiledKernel):
            kernels[f"{info.name}.{name}"] = value

def loaded():
    return {name: len(k.get().signatures) for name, k in kernels.items()}

config = load_body()
body, limits = config.body, config.limits
warm_up(body, limits)
before = loaded()
forward = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
targets = [
    HandTarget(np.array([0.05, 0.3, -0.2]), np.eye(3)),  # the loop stalls: the swivel fallback
    HandTarget(np.array([0.0, 0.9, 0.0]), np.eye(3)),  # out of reach: closest_in_limits
    HandTarget(np.array([0.1, 0.35, -0.15]), forward),
]
for method in ("optimization", "rules", "middle", "human"):
    prior = load_swivel_prior() if method == "human" else None
    solver = Solver(body, limits, method=method, prior=prior)
    for target in targets:
        solver.solve(target)
        solver.update(target.position_m, target.R_shoulder_hand)
        solver.solve(target, elbow_hint=np.array([0.1, 0.1, -0.2]), hint_step_rad=0.05)
print(json.dumps({"before": before, "after": loaded()}))
"""


def test_after_warm_up_no_solve_loads_or_compiles_a_kernel(compiled_available):
    # A kernel first needed inside a control cycle compiles there (seconds on a fresh install:
    # the servos' watchdog trips) or loads from the cache (0.1 s). A fresh process counts each
    # kernel's loaded variants after warm_up, then solves what a session meets: stalls, poses
    # out of reach, every method, streams, elbow hints.
    import json
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _AFTER_WARM_UP], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    counts = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(counts["before"]) >= 5  # the loop, scan, refine, step, violations kernels
    assert all(n >= 1 for n in counts["before"].values()), counts
    assert counts["after"] == counts["before"]
