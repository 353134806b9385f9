"""A ``"human"`` stream's cycle in one compiled call (``kinematics.prior_step``).

The short cut must give the answers of the long way round (the behavioural loop, then
``toward_prior`` with the arcs of the whole circle), and each answer must hold the hand and the
limits by independent geometry: numpy forward kinematics and ``JointLimits.check``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import armik.kinematics.solver as solver_module
from armik.config import load_swivel_prior
from armik.kinematics import HandTarget, Solver, forward_kinematics
from armik.kinematics._fast.chain import chain_hand_from_design
from armik.kinematics._fast.limits import limit_tables, packed_tables
from armik.kinematics._fast.swivel import circle_of_wrist, step_towards
from armik.kinematics.fallback import chain_hand, posture_on_circle
from armik.kinematics.swivel import circle_numbers, feasible_arcs, swivel_circle
from armik.teleop.motions import MOTIONS

PRIOR = load_swivel_prior()


def stream(body, limits, poses, short_cut: bool, short_cuts):
    """The human stream's answers to ``poses``, and how many cycles took the short cut."""
    taken = short_cuts(solver_module.PriorCycleCall, short_cut)
    solver = Solver(body, limits, method="human", prior=PRIOR)
    first = solver.solve(HandTarget(poses[0].position_m, poses[0].R_body_hand))
    results = [first] + [solver.update(p.position_m, p.R_body_hand) for p in poses[1:]]
    return results, sum(taken)


# (motion, elbow agreement): inside an arc the same posture; at an arc end (the cylinder reach
# stops there) the end bisected to 1e-5 rad in both, from different brackets.
# The cylinder reach meets an arc end 15.7 s into the motion.
@pytest.mark.parametrize(
    ("motion", "start_s", "atol_m"),
    [("figure8", 0.0, 1e-12), ("steering_wheel", 0.0, 1e-12), ("cylinder_reach", 14.0, 1e-5)],
)
def test_the_short_cut_gives_the_answers_of_the_arc_search(
    body, limits, motion, start_s, atol_m, short_cuts
):
    poses = [MOTIONS[motion].pose_at(start_s + k / 100.0) for k in range(400)]
    fast, used = stream(body, limits, poses, True, short_cuts)
    slow, _ = stream(body, limits, poses, False, short_cuts)
    assert used > 0.85 * len(poses)  # the short cut is what runs, almost every cycle
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a.points.elbow, b.points.elbow, atol=atol_m)
        assert (a.converged, a.limits.ok, a.fallback, a.method, a.discontinuity) == (
            b.converged, b.limits.ok, b.fallback, b.method, b.discontinuity,
        )  # fmt: skip
        assert a.position_error_m == pytest.approx(b.position_error_m, abs=1e-9)
        assert a.orientation_error_rad == pytest.approx(b.orientation_error_rad, abs=1e-9)
    if atol_m > 1e-12:  # an arc end was met: the two bisections differ there, within tolerance
        assert any(
            np.any(a.points.elbow != b.points.elbow) for a, b in zip(fast, slow, strict=True)
        )


def test_a_hair_beyond_the_elbow_s_reach_the_long_way_moves_the_elbow_as_the_short_cut(
    body, limits, short_cuts, hand_rings
):
    # A review: the loop converges a hair inside the elbow's nearest reach, and the compiled cycle
    # moved its answer onto that shell before the step; the long way (``toward_prior``) found
    # no circle there and left the answer unmoved: 138 of 144 elbows differed, by up to 8.4 mm.
    ring = hand_rings.near_shell_ring(body, limits)
    poses = [SimpleNamespace(position_m=p, R_body_hand=R) for p, R in ring] * 2
    fast, used = stream(body, limits, poses, True, short_cuts)
    slow, _ = stream(body, limits, poses, False, short_cuts)
    assert used > 0.2 * len(poses)  # on the shell's edge the short cut declines more often
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a.points.elbow, b.points.elbow, atol=1e-5)
        assert (a.converged, a.limits.ok, a.fallback) == (b.converged, b.limits.ok, b.fallback)
    elbows = np.array([r.points.elbow for r in fast])
    assert np.linalg.norm(np.diff(elbows, axis=0), axis=1).max() > 1e-3  # it does go round


def test_each_short_cut_answer_holds_the_hand_inside_the_limits(body, limits, short_cuts):
    poses = [MOTIONS["figure8"].pose_at(k / 100.0) for k in range(300)]
    results, used = stream(body, limits, poses, True, short_cuts)
    assert used > 250
    for pose, result in zip(poses[1:], results[1:], strict=True):
        points = forward_kinematics(result.posture, body)  # numpy, not the chain's scalar twin
        np.testing.assert_allclose(points.wrist, pose.position_m, atol=1e-9)
        np.testing.assert_allclose(points.R_shoulder_hand, pose.R_body_hand, atol=1e-9)
        assert np.linalg.norm(points.elbow) == pytest.approx(body.upper_arm_m, abs=1e-12)
        assert limits.check(result.posture).ok
        assert result.converged and result.method == "human"
    elbows = np.array([r.points.elbow for r in results[1:]])
    steps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    assert steps.max() < 0.03  # no jump between cycles 10 ms apart


def test_a_step_stops_at_the_arc_end_the_whole_circle_search_finds(body, limits):
    # A hand pose whose feasible swivels are one arc narrower than the circle.
    target = HandTarget(
        np.array([0.25, 0.30, -0.15]), np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0.0]])
    )
    circle = swivel_circle(target.position_m, body.upper_arm_m, body.forearm_m)
    arcs = feasible_arcs(circle, chain_hand(target.R_shoulder_hand), limits)
    assert arcs and arcs[0].width_rad < 2 * math.pi - 0.1
    arc = arcs[0]
    numbers, H = circle_numbers(circle), chain_hand_from_design(target.R_shoulder_hand)
    tolerance = math.radians(0.001)

    # The step as Python; its compiled twin runs inside the cycle (the parity test below).
    def step(a, b):
        return step_towards(limit_tables(limits), numbers, H, a, b, math.radians(0.5), tolerance)

    # Inside the arc: all the way, and the numpy model's violations there.
    inside = arc.end_rad - math.radians(0.3)
    psi, values = step(inside - math.radians(0.7), inside)
    expected = limits.check(posture_on_circle(circle, target.R_shoulder_hand, inside))
    assert psi == inside and expected.ok
    assert values == pytest.approx([c.violation_rad for c in expected.checks], abs=1e-9)
    # Across the arc's end: stopped there, on its feasible side, for either direction.
    for start, end, towards in (
        (inside, arc.end_rad + math.radians(0.7), arc.end_rad),
        (arc.start_rad + math.radians(0.3), arc.start_rad - math.radians(0.9), arc.start_rad),
    ):
        psi, values = step(start, end)
        assert abs(psi - towards) < 2 * tolerance, (psi, towards)
        assert max(values) <= 0.0
        assert limits.check(posture_on_circle(circle, target.R_shoulder_hand, psi)).ok


def test_the_scalar_circle_is_the_numpy_circle(body, rng):
    for _ in range(200):
        W = rng.normal(size=3)
        W *= rng.uniform(0.05, 0.55) / np.linalg.norm(W)
        expected = swivel_circle(W, body.upper_arm_m, body.forearm_m)
        got = circle_of_wrist(tuple(W.tolist()), body.upper_arm_m, body.forearm_m)
        if expected is None:
            assert got is None
            continue
        assert got is not None
        for a, b in zip(got, circle_numbers(expected), strict=True):
            assert a == pytest.approx(b, abs=1e-12)
    vertical = circle_of_wrist((0.0, 0.0, -0.4), body.upper_arm_m, body.forearm_m)
    assert vertical is not None and vertical[1] == pytest.approx((0.0, 1.0, 0.0))
    assert circle_of_wrist((0.0, 0.9, 0.0), body.upper_arm_m, body.forearm_m) is None


@pytest.mark.parametrize("method", ["optimization", "human"])
def test_a_left_arm_stream_is_the_mirrored_right_arm_cycle(body, limits, method):
    from armik.kinematics.frames import mirror_hand_frame, mirror_point

    poses = [MOTIONS["figure8"].pose_at(k / 100.0) for k in range(300)]
    left = [(mirror_point(p.position_m), mirror_hand_frame(p.R_body_hand)) for p in poses]
    prior = PRIOR if method == "human" else None
    streamed = Solver(body, limits, method=method, side="left", prior=prior)
    solved = Solver(body, limits, method=method, side="left", prior=prior)
    right = Solver(body, limits, method=method, prior=prior)
    for k, ((position, frame), pose) in enumerate(zip(left, poses, strict=True)):
        if k == 0:
            a = streamed.solve(HandTarget(position, frame))
            b = solved.solve(HandTarget(position, frame))
            c = right.solve(HandTarget(pose.position_m, pose.R_body_hand))
        else:
            a = streamed.update(position, frame)  # the fast cycle, mirrored
            b = solved.solve(HandTarget(position, frame))  # HandTarget.mirrored, the long way
            c = right.update(pose.position_m, pose.R_body_hand)
        np.testing.assert_allclose(a.points.elbow, b.points.elbow, atol=1e-12)
        assert (a.converged, a.limits.ok, a.method, a.side) == (
            b.converged, b.limits.ok, b.method, "left",
        )  # fmt: skip
        # Independent geometry: the left elbow is the right arm's, X negated, on the left pose.
        np.testing.assert_allclose(a.points.elbow, mirror_point(c.points.elbow), atol=1e-12)
        # The posture is the mirrored right arm's (right-arm sense), within the loop's 1 mm.
        wrist = forward_kinematics(a.posture, body).wrist
        assert np.linalg.norm(wrist - mirror_point(position)) <= 1e-3 + 1e-12


def test_the_compiled_cycle_gives_the_python_cycle_s_answers(body, limits):
    # The same kernel source runs as machine code and as Python (no numba): the same numbers.
    from armik.kinematics._fast.chain import ChainState
    from armik.kinematics._fast.jit import jit_requested
    from armik.kinematics._fast.loop import NO_PATH, settings_for
    from armik.kinematics._fast.prior import PRIOR_CYCLE, PriorCycle
    from armik.kinematics.swivel import ARC_GRID_RAD, ARC_TOLERANCE_RAD, reach_range

    if not jit_requested():
        pytest.skip("numba compilation is switched off (ARMIK_JIT=0)")
    assert PRIOR_CYCLE.get() is not None  # asked for and not there: a kernel numba refused
    fallbacks = PRIOR_CYCLE.fallbacks

    settings, packed = settings_for(Solver(body, limits).params, "optimization")
    near, far = reach_range(body.upper_arm_m, body.forearm_m, limits)
    solver = Solver(body, limits, method="human", prior=PRIOR)
    poses = [MOTIONS["cylinder_reach"].pose_at(13.0 + k / 20.0) for k in range(60)]
    answered = 0
    for before, pose in zip(poses, poses[1:], strict=False):
        start = ChainState.from_posture(
            solver.solve(HandTarget(before.position_m, before.R_body_hand)).posture
        )
        W = tuple(pose.position_m.tolist())
        H = chain_hand_from_design(pose.R_body_hand)
        common = (
            start.R_h, start.elbow, start.pronation, start.wrist_flexion, start.wrist_abduction,
            W, H, body.upper_arm_m, body.forearm_m, NO_PATH, near, far,
        )  # fmt: skip
        tail = (0.3, math.radians(1.0), ARC_GRID_RAD, ARC_TOLERANCE_RAD)
        compiled_args = (packed_tables(limits), packed, *common, np.array(PRIOR.numbers), *tail)
        python_args = (limit_tables(limits), settings, *common, PRIOR.numbers, *tail)
        fast = PriorCycle._make(PRIOR_CYCLE.run(compiled_args, python_args))
        slow = PRIOR_CYCLE.run(compiled_args, python_args, use_compiled=False)
        assert fast.answered == slow.answered and fast.iterations == slow.iterations
        assert fast.active == slow.active
        np.testing.assert_allclose(fast.R_h, slow.R_h, atol=1e-12)
        if fast.answered:
            answered += 1
            np.testing.assert_allclose(
                (fast.pronation, fast.wrist_flexion, fast.wrist_abduction, *fast.violations),
                (slow.pronation, slow.wrist_flexion, slow.wrist_abduction, *slow.violations),
                atol=1e-12,
            )
            assert fast.position_error_m == pytest.approx(slow.position_error_m, abs=1e-12)
    assert answered > 40
    assert PRIOR_CYCLE.fallbacks == fallbacks  # every "fast" answer came from machine code
