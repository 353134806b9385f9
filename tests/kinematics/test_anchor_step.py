"""Anchored streams of the paper's strategies (``kinematics.anchor_step``).

A ``rules`` or ``optimization`` stream's answer is the loop's from the previous answer, moved a
step along its arc towards the loop's answer from the stream's start. The compiled short cut
must give the long way's answers (``toward_anchor``, with the arcs of the whole circle); each
answer must hold the hand and the limits by independent geometry; a closed path driven through
``update`` must repeat.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import armik.kinematics.solver as solver_module
from armik.kinematics import HandTarget, Solver, forward_kinematics, solve
from armik.kinematics.posture import rest_posture
from armik.teleop.motions import MOTIONS

FOLLOW_STEP_RAD = math.radians(1.0)


def stream(body, limits, poses, method, short_cut, short_cuts, side="right"):
    """The anchored stream's answers to ``poses`` by ``update``, and how many took the short cut."""
    taken = short_cuts(solver_module.AnchorCycleCall, short_cut)
    solver = Solver(body, limits, method=method, side=side)
    first = solver.solve(HandTarget(*poses[0]))
    solver.params = replace(solver.params, impose_comfort=False)
    results = [first] + [solver.update(position, R) for position, R in poses[1:]]
    return results, sum(taken)


def motion(name, count=300):
    """``count`` poses of a demo motion, 10 ms apart, as (position, hand frame) pairs."""
    poses = [MOTIONS[name].pose_at(k / 100.0) for k in range(count)]
    return [(p.position_m, p.R_body_hand) for p in poses]


def astuple(target):
    return target.position_m, target.R_shoulder_hand


def poses_named(name, body, limits, hand_rings):
    if name == "near_shell":  # a review: the long way did not anchor there, the short cut did
        return hand_rings.near_shell_ring(body, limits) * 4
    if name == "arc_edge":  # 1.5 mm apart: answers a hair outside the exact hand's arc
        return ring_poses((0.05, 0.35, -0.15), n=418) * 2
    return motion(name)


@pytest.mark.parametrize("method", ["rules", "optimization"])
@pytest.mark.parametrize(
    ("name", "side"),
    [("figure8", "right"), ("steering_wheel", "right"), ("figure8", "left"),
     ("near_shell", "right"), ("arc_edge", "right")],
)  # fmt: skip
def test_the_short_cut_gives_the_answers_of_the_arc_search(
    body, limits, method, name, side, short_cuts, hand_rings
):
    poses = poses_named(name, body, limits, hand_rings)
    if side == "left":  # the same motion done by a left arm (sagittal mirror)
        poses = [astuple(HandTarget(position, R).mirrored()) for position, R in poses]
    fast, used = stream(body, limits, poses, method, True, short_cuts, side)
    slow, _ = stream(body, limits, poses, method, False, short_cuts, side)
    # The short cut is what runs, almost every cycle; on the shell's edge it declines more often
    # (an answer on its elbow limit reads as crossed), and the long way answers.
    assert used > (0.2 if name == "near_shell" else 0.8) * len(poses)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a.points.elbow, b.points.elbow, atol=1e-5)
        assert (a.converged, a.limits.ok, a.fallback, a.method, a.discontinuity) == (
            b.converged, b.limits.ok, b.fallback, b.method, b.discontinuity,
        )  # fmt: skip


@pytest.mark.parametrize("method", ["rules", "optimization"])
def test_each_anchored_answer_holds_the_hand_inside_the_limits(body, limits, method, short_cuts):
    poses = motion("figure8")
    results, used = stream(body, limits, poses, method, True, short_cuts)
    assert used > 250
    for (position, _), result in zip(poses[1:], results[1:], strict=True):
        points = forward_kinematics(result.posture, body)  # numpy, not the chain's scalar twin
        np.testing.assert_allclose(points.wrist, position, atol=1e-3)
        assert limits.check(result.posture).ok
        assert result.converged
    elbows = np.array([r.points.elbow for r in results])
    swivel_steps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    assert swivel_steps.max() < 0.03  # continuous: no answer leaps


def ring_poses(centre, n=72):
    hand = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0.0]])  # pointing forward, thumb up
    cx, cy, cz = centre
    return [
        (np.array([cx + 0.1 * math.cos(a), cy, cz + 0.1 * math.sin(a)]), hand)
        for a in np.linspace(0, 2 * math.pi, n, endpoint=False)
    ]


@pytest.mark.parametrize("method", ["rules", "optimization"])
def test_an_updated_stream_round_a_closed_ring_repeats_lap_after_lap(body, limits, method):
    # The ring the paper's own stream climbs 26 mm a lap on (test_continuity.py).
    poses = ring_poses((0.10, 0.35, -0.25)) * 4
    solver = Solver(body, limits, method=method)
    elbows = np.array([solver.update(p, R).points.elbow for p, R in poses]).reshape(4, 72, 3)
    assert np.linalg.norm(elbows[3] - elbows[2], axis=1).max() < 1e-4
    assert np.linalg.norm(elbows[2] - elbows[1], axis=1).max() < 1e-4


def test_a_reset_anchors_the_stream_at_its_new_start(body, limits):
    # The anchor is the loop's answer from the stream's start: after reset(posture), from that
    # posture; the one-off solve from it (no comfort posture) is where a repeated target ends.
    position, R = ring_poses((0.10, 0.35, -0.25))[0]
    start = solve(HandTarget(np.array([0.2, 0.2, -0.35]), np.eye(3)), body=body,
                  limits=limits).posture  # fmt: skip
    solver = Solver(body, limits, method="rules")
    solver.update(np.array([0.15, 0.3, -0.2]), R)
    solver.reset(start)
    solver.params = replace(solver.params, impose_comfort=False)
    for _ in range(200):  # the same target over and over: drawn all the way in
        answer = solver.update(position, R)
    alone = solve(HandTarget(position, R), start, body=body, limits=limits, method="rules",
                  params=solver.params)  # fmt: skip
    from_rest = solve(HandTarget(position, R), rest_posture(), body=body, limits=limits,
                      method="rules", params=solver.params)  # fmt: skip
    np.testing.assert_allclose(answer.points.elbow, alone.points.elbow, atol=1e-9)
    assert np.linalg.norm(alone.points.elbow - from_rest.points.elbow) > 0.01  # it matters


@pytest.mark.parametrize("method", ["rules", "optimization", "human"])
@pytest.mark.parametrize("step_deg", [0.5, 1.5])
def test_a_stream_follows_an_elbow_hint_at_its_step_undrawn(body, limits, method, step_deg):
    # A review: the draw to the anchor (or the prior) ran before the hint's step and took
    # 1° of it back every solve: a 0.5° hint step never moved, 1.5° crept at 0.5°.
    from armik.config import load_swivel_prior
    from armik.kinematics.fallback import arm_swivel, posture_on_circle, reachable_circle

    position, R = ring_poses((0.10, 0.35, -0.25))[0]
    target = HandTarget(position, R)
    prior = load_swivel_prior() if method == "human" else None
    solver = Solver(body, limits, method=method, prior=prior)
    first = solver.solve(target)
    solver.params = replace(solver.params, impose_comfort=False)  # a stream's, as solve_path's
    circle, _ = reachable_circle(target, body, limits)
    psi_first = arm_swivel(circle, first.posture, body)
    hint = forward_kinematics(
        posture_on_circle(circle, R, psi_first + math.radians(30.0)), body
    ).elbow
    swivels = []
    for _ in range(70):
        answer = solver.solve(target, elbow_hint=hint, hint_step_rad=math.radians(step_deg))
        swivels.append(math.degrees(arm_swivel(circle, answer.posture, body) - psi_first))
    assert swivels[0] == pytest.approx(step_deg, abs=0.01)
    assert swivels[9] == pytest.approx(10 * step_deg, abs=0.01)
    assert swivels[-1] == pytest.approx(30.0, abs=0.01)  # the hint's swivel, reached


@pytest.mark.parametrize("method", ["rules", "human"])
def test_solve_path_on_a_streaming_solver_goes_on_without_a_jump(body, limits, method):
    # A review: its first pose went all the way to the anchor (126.8 mm for a 9 mm hand step).
    from armik.config import load_swivel_prior

    poses = ring_poses((0.10, 0.35, -0.25))
    prior = load_swivel_prior() if method == "human" else None
    solver = Solver(body, limits, method=method, prior=prior)
    solver.solve(HandTarget(*poses[0]))
    solver.params = replace(solver.params, impose_comfort=False)
    circle_hint = solver.solve(  # moves the elbow 30° off what the draw wants
        HandTarget(*poses[1]), elbow_hint=np.array([0.25, 0.1, -0.1]), hint_step_rad=None
    )
    results = solver.solve_path([HandTarget(*p) for p in poses[2:6]])
    elbows = [circle_hint.points.elbow] + [r.points.elbow for r in results]
    assert max(np.linalg.norm(np.diff(elbows, axis=0), axis=1)) < 0.03
    assert not any(r.discontinuity for r in results)


@pytest.mark.parametrize("method", ["rules", "optimization"])
def test_an_anchored_stream_whose_limits_change_takes_the_new_ones_both_ways(
    body, limits, method, short_cuts
):
    elbow = limits.elbow_flexion  # a narrower elbow: the new limits decide some answers
    narrow = replace(limits, elbow_flexion=replace(elbow, low_rad=elbow.low_rad + 0.9))
    poses = motion("figure8", 200)
    answers = {}
    for short_cut in (True, False):
        short_cuts(solver_module.AnchorCycleCall, short_cut)
        solver = Solver(body, limits, method=method)
        results = [solver.update(p, R) for p, R in poses[:100]]
        solver.limits = narrow
        results += [solver.update(p, R) for p, R in poses[100:]]
        answers[short_cut] = results
    for a, b in zip(answers[True][100:], answers[False][100:], strict=True):
        np.testing.assert_allclose(a.points.elbow, b.points.elbow, atol=1e-5)
        assert a.limits.ok == narrow.check(a.posture).ok
        assert not a.converged or narrow.check(a.posture).ok


def test_the_paper_stream_is_the_loop_alone(body, limits):
    # trajectory_dependent=True: no anchor; the answer is the warm loop's, bit for bit.
    poses = ring_poses((0.10, 0.35, -0.25))
    paper = Solver(body, limits, trajectory_dependent=True)
    previous = rest_posture()
    for position, R in poses[:20]:
        ours = paper.update(position, R)
        expected = solve(HandTarget(position, R), previous, body=body, limits=limits,
                         params=paper.params)  # fmt: skip
        np.testing.assert_array_equal(ours.points.elbow, expected.points.elbow)
        previous = expected.posture


def test_trajectory_dependent_must_be_a_bool(body, limits):
    from armik.errors import InputError

    with pytest.raises(InputError, match="trajectory_dependent"):
        Solver(body, limits, trajectory_dependent="no")  # type: ignore[arg-type]


@pytest.mark.parametrize("method", ["human", "middle"])
def test_trajectory_dependent_is_refused_where_it_would_change_nothing(body, limits, method):
    # A user's trial: accepted with `human` and `middle`, and the answers were the default's
    # (the CLI refused the same request).
    import armik
    from armik.config import load_swivel_prior
    from armik.errors import InputError

    prior = load_swivel_prior() if method == "human" else None
    with pytest.raises(InputError, match=f"not '{method}'"):
        Solver(body, limits, method=method, prior=prior, trajectory_dependent=True)
    with pytest.raises(InputError, match="paper's loop alone"):
        armik.solve_path(ring_poses((0.10, 0.35, -0.25))[:3], method=method,
                         trajectory_dependent=True)  # fmt: skip


def test_an_anchored_stream_calls_the_machine_code_directly(body, limits):
    # jit.DirectCall finds the entry point by the arguments' flat types; an entry point taking
    # *args was never found, and every cycle went through numba's dispatcher without a word.
    from armik.kinematics._fast.anchor import ANCHORED_CYCLE

    if ANCHORED_CYCLE.get() is None:
        pytest.skip("numba compilation is switched off (ARMIK_JIT=0)")
    solver = Solver(body, limits)
    for position, R in ring_poses((0.10, 0.35, -0.25))[:5]:
        solver.update(position, R)
    assert solver._anchor_cycle is not None
    assert solver._anchor_cycle._direct.machine_code(()) is not None
