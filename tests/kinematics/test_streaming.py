"""StreamingSolver: solve's answers, warm-started pose after pose, with the setup done once."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from armik.errors import InputError
from armik.kinematics._fast.wang1999 import WangParameters
from armik.kinematics.posture import (
    AnatomicalAngles,
    forward_kinematics,
    posture_from_anatomical,
    rest_posture,
)
from armik.kinematics.solver import HandTarget, StreamingSolver, solve, solve_path

FOLLOW = replace(WangParameters(), impose_comfort=False)


_CENTRE_DEG = (50.0, 65.0, 10.0, 75.0, 10.0, -5.0, 5.0)
_AMPLITUDE_DEG = (20.0, 12.0, 15.0, 20.0, 25.0, 8.0, 4.0)


def hand_path(count, body, *, side="right"):
    """Hand targets along a smooth in-limit joint trajectory (a few mm and ~1° apart)."""
    for i in range(count):
        phase = 0.03 * i
        angles = [
            math.radians(c + a * math.sin(phase * (1.0 + 0.3 * k)))
            for k, (c, a) in enumerate(zip(_CENTRE_DEG, _AMPLITUDE_DEG, strict=True))
        ]
        points = forward_kinematics(posture_from_anatomical(AnatomicalAngles(*angles)), body)
        target = HandTarget(points.wrist, points.R_shoulder_hand)
        yield target.mirrored() if side == "left" else target


def assert_same_result(a, b):
    assert (a.converged, a.iterations, a.fallback, a.active_limits) == (
        b.converged,
        b.iterations,
        b.fallback,
        b.active_limits,
    )
    np.testing.assert_allclose(
        a.posture.R_shoulder_humerus, b.posture.R_shoulder_humerus, atol=1e-12
    )
    assert a.posture.elbow_flexion_rad == pytest.approx(b.posture.elbow_flexion_rad, abs=1e-12)
    assert a.posture.forearm_pronation_rad == pytest.approx(
        b.posture.forearm_pronation_rad, abs=1e-12
    )
    assert a.position_error_m == pytest.approx(b.position_error_m, abs=1e-12)
    np.testing.assert_allclose(a.violations_rad, b.violations_rad, atol=1e-12)


@pytest.mark.parametrize("method", ["optimization", "rules", "middle"])
@pytest.mark.parametrize("side", ["right", "left"])
def test_a_stream_gives_solve_warm_started_from_each_previous_answer(method, side, body, limits):
    # The paper's stream (trajectory_dependent): the loop alone, from each previous answer. An
    # anchored stream is that loop's answer moved a step (tests/kinematics/test_anchor_step.py);
    # `middle` is never anchored (the flag is refused there).
    paper = method != "middle"
    stream = StreamingSolver(
        body, limits, method=method, side=side, params=FOLLOW, trajectory_dependent=paper
    )
    previous = rest_posture()
    reached = 0
    for target in hand_path(60, body, side=side):
        position = target.position_m
        ours = stream.update(position, target.R_shoulder_hand)
        expected = solve(
            target, previous, body=body, limits=limits, method=method,
            side=side, params=FOLLOW,
        )  # fmt: skip
        assert_same_result(ours, expected)
        assert stream.posture is ours.posture
        previous = expected.posture
        reached += ours.converged
        # Geometry, not bookkeeping: the hand is where the result says.
        wrist = ours.points.wrist
        assert np.linalg.norm(wrist - position) == pytest.approx(ours.position_error_m, abs=1e-12)
    assert reached == 60


def test_streaming_updates_cost_one_or_two_iterations(body, limits):
    stream = StreamingSolver(body, limits, params=FOLLOW)
    path = list(hand_path(80, body))
    first = stream.solve(path[0])
    assert first.converged
    iterations = [stream.solve(target).iterations for target in path[1:]]
    assert max(iterations) <= 2, iterations


def test_a_start_given_to_solve_replaces_the_current_posture(body, limits):
    stream = StreamingSolver(body, limits, params=FOLLOW)
    path = list(hand_path(10, body))
    for target in path[:5]:
        stream.solve(target)
    elsewhere = solve(path[0], body=body, limits=limits).posture
    ours = stream.solve(path[7], elsewhere)
    expected = solve(path[7], elsewhere, body=body, limits=limits, params=FOLLOW)
    assert_same_result(ours, expected)
    stream.reset()
    assert stream.posture.elbow_flexion_rad == rest_posture().elbow_flexion_rad
    after_reset = stream.solve(path[3])
    from_rest = solve(path[3], rest_posture(), body=body, limits=limits, params=FOLLOW)
    assert_same_result(after_reset, from_rest)


def test_a_bad_start_or_target_is_refused_and_leaves_the_stream_as_it_was(body, limits):
    # A review: update(start={...joint angles...}) stored the dict and raised AttributeError,
    # and every later update failed the same way; reset({...}) stored it before refusing it;
    # and update(bad_position, R, start=X) was refused but had taken X as the start.
    stream = StreamingSolver(body, limits, params=FOLLOW)
    path = list(hand_path(10, body))
    for target in path[:3]:
        stream.solve(target)
    before = stream.posture
    position, R = path[3].position_m, path[3].R_shoulder_hand
    with pytest.raises(InputError, match="start posture"):
        stream.update(position, R, start={"elbow_flexion": 0.3})
    with pytest.raises(InputError, match="start posture"):
        stream.reset({"x": 1})
    with pytest.raises(InputError):
        stream.update(np.array([np.nan, 0.0, 0.0]), R, start=rest_posture())
    assert stream.posture is before
    expected = StreamingSolver(body, limits, params=FOLLOW)
    for target in path[:4]:
        want = expected.solve(target)
    assert_same_result(stream.update(position, R), want)


def test_a_blocked_target_in_a_stream_takes_the_swivel_fallback_like_solve(body, limits, rng):
    # Targets FK'd from random in-limit postures: some stall and need the swivel search.
    from armik.kinematics.sampling import random_inlimit_postures

    stream = StreamingSolver(body, limits)  # paper parameters: every pose a cold-style solve
    fallbacks = 0
    for posture in random_inlimit_postures(limits, rng, 80):
        points = forward_kinematics(posture, body)
        target = HandTarget(points.wrist, points.R_shoulder_hand)
        stream.reset()
        ours = stream.solve(target)
        expected = solve(target, body=body, limits=limits)
        assert_same_result(ours, expected)
        assert ours.limits.ok
        fallbacks += ours.fallback is not None
    assert fallbacks > 0


def test_solve_path_is_a_stream_after_its_first_pose(body, limits):
    path = list(hand_path(30, body))
    results = solve_path(path, body=body, limits=limits, trajectory_dependent=True)
    first = solve(path[0], body=body, limits=limits)
    assert_same_result(results[0], first)
    previous = first.posture
    for target, result in zip(path[1:], results[1:], strict=True):
        expected = solve(target, previous, body=body, limits=limits, params=FOLLOW)
        assert_same_result(result, expected)
        previous = expected.posture


def test_an_unknown_method_or_side_fails_at_construction(body, limits):
    with pytest.raises(InputError, match="unknown method"):
        StreamingSolver(body, limits, method="fastest")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="unknown side"):
        StreamingSolver(body, limits, side="middle")  # type: ignore[arg-type]


def test_a_bad_pose_in_a_stream_is_an_input_error_and_keeps_the_posture(body, limits):
    stream = StreamingSolver(body, limits, params=FOLLOW)
    stream.solve(next(hand_path(1, body)))
    before = stream.posture
    with pytest.raises(InputError):
        stream.update(np.array([np.nan, 0.0, 0.0]), np.eye(3))
    with pytest.raises(InputError):
        stream.update(np.array([0.2, 0.2, -0.2]), 2.0 * np.eye(3))
    assert stream.posture is before


@pytest.mark.parametrize(
    ("position", "R", "message"),
    [
        ([10**400, 0.0, 0.0], np.eye(3), "array of numbers"),
        (["0.1", "0.2", "0.3"], np.eye(3), "array of numbers"),
        ([None, 0.0, 0.0], np.eye(3), "array of numbers"),
        ([6.0, 6.0, 6.0], np.eye(3), "within 10 m"),  # each axis under 10 m, not the point
        ([0.0, 24.5, -15.0], np.eye(3), "within 10 m"),  # centimetres given as metres
        ([0.2, 0.2, -0.2], [[10**400, 0, 0], [0, 1, 0], [0, 0, 1]], "array of numbers"),
        ([0.2, 0.2, -0.2], "eye", "array of numbers"),
    ],
)
def test_a_target_of_non_numbers_or_too_far_is_an_input_error_both_ways(
    position, R, message, body, limits
):
    with pytest.raises(InputError, match=message):
        HandTarget(position, R)
    with pytest.raises(InputError, match=message):
        StreamingSolver(body, limits).update(position, R)


def test_a_stream_whose_params_or_limits_change_solves_with_the_new_ones(body, limits):
    stream = StreamingSolver(body, limits, params=FOLLOW, trajectory_dependent=True)
    targets = list(hand_path(20, body))
    for target in targets[:10]:
        stream.update(target.position_m, target.R_shoulder_hand)
    elbow = limits.elbow_flexion  # a narrower elbow: the new limits decide some answers
    narrow = replace(limits, elbow_flexion=replace(elbow, low_rad=elbow.low_rad + 0.9))
    rules = replace(FOLLOW, max_iterations=FOLLOW.max_iterations + 1)
    stream.limits, stream.params, stream.method = narrow, rules, "rules"
    fresh = StreamingSolver(
        body, narrow, method="rules", params=rules, posture=stream.posture,
        trajectory_dependent=True,
    )  # fmt: skip
    for target in targets[10:]:
        ours = stream.update(target.position_m, target.R_shoulder_hand)
        assert_same_result(ours, fresh.update(target.position_m, target.R_shoulder_hand))
        assert ours.limits.checks == narrow.check(ours.posture).checks
