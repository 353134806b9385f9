"""Behavioural IK (Wang 1999): reaching, the paper's behaviours, paths, fallbacks, mirror."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from armik.kinematics._fast.chain import ChainState, chain_hand_from_design, hand_frame
from armik.kinematics._fast.frames import array_from_mat, mat_from_array
from armik.kinematics._fast.loop import apply_orientation_step, pivot_share
from armik.kinematics._fast.wang1999 import WangParameters
from armik.kinematics.frames import MIRROR_X, angle_between_rotations, mirror_hand_frame
from armik.kinematics.posture import (
    forward_kinematics,
    joints_from_posture,
    posture_from_joints,
    rest_posture,
)
from armik.kinematics.sampling import random_inlimit_postures
from armik.kinematics.solver import HandTarget, solve, solve_path
from armik.kinematics.swivel import feasible_arcs, swivel_circle
from armik.kinematics.tasks import CYLINDER_ORIENTATIONS_DEG, SteeringWheel, cylinder_target

rad = math.radians


def target_of(posture, body):
    points = forward_kinematics(posture, body)
    return HandTarget(points.wrist, points.R_shoulder_hand)


def assert_valid_geometry(result, body):
    points = result.points
    assert np.linalg.norm(points.elbow) == pytest.approx(body.upper_arm_m, abs=1e-9)
    assert np.linalg.norm(points.wrist - points.elbow) == pytest.approx(body.forearm_m, abs=1e-9)
    H = points.R_shoulder_hand
    np.testing.assert_allclose(H.T @ H, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("method", ["optimization", "rules", "middle"])
def test_reachable_targets_are_reached_inside_the_limits(method, body, limits, rng):
    postures = random_inlimit_postures(limits, rng, 60)
    for posture in postures:
        target = target_of(posture, body)
        result = solve(target, body=body, limits=limits, method=method)
        assert result.converged, (method, result.position_error_m, result.limits.describe())
        assert result.limits.ok
        assert result.position_error_m <= 1e-3
        assert result.orientation_error_rad <= rad(0.5)
        # The reported errors are the geometry's, not the loop's bookkeeping.
        points = result.points
        assert np.linalg.norm(points.wrist - target.position_m) == pytest.approx(
            result.position_error_m, abs=1e-12
        )
        assert angle_between_rotations(points.R_shoulder_hand, target.R_shoulder_hand) <= rad(0.5)
        assert_valid_geometry(result, body)


# --- the paper's behaviours as asserts -----------------------------------------------------------


def bent_arm_state():
    joints = {"shoulder_flexion": rad(40), "shoulder_abduction": rad(20), "elbow_flexion": rad(70)}
    return ChainState.from_posture(posture_from_joints(joints))


def wrist_of(state, body):
    from armik.kinematics._fast.chain import wrist_point

    return wrist_point(state, body.upper_arm_m, body.forearm_m)


def test_rules_far_phase_keeps_the_wrist_and_pivots(body):
    state = bent_arm_state()
    before = state.copy()
    axis = (0.6, 0.0, 0.8)
    apply_orientation_step(
        state, "rules", axis, rad(5), 0.2, wrist_of(state, body), hand_frame(state),
        WangParameters(),
    )  # fmt: skip
    assert state.wrist_flexion == before.wrist_flexion
    assert state.wrist_abduction == before.wrist_abduction
    assert state.pronation != before.pronation
    assert state.R_h != before.R_h  # the shoulder pivoted
    assert wrist_of(state, body) == pytest.approx(wrist_of(before, body), abs=1e-12)


def test_rules_near_phase_does_not_pivot_and_turns_the_hand_exactly(body):
    state = bent_arm_state()
    before = state.copy()
    axis, angle = (0.6, 0.0, 0.8), rad(5)
    apply_orientation_step(
        state, "rules", axis, angle, 0.02, wrist_of(state, body), hand_frame(state),
        WangParameters(),
    )  # fmt: skip
    assert state.R_h == before.R_h  # no shoulder motion at all
    turned = np.asarray(hand_frame(state)).reshape(3, 3)
    expected = _rot(axis, angle) @ np.asarray(hand_frame(before)).reshape(3, 3)
    np.testing.assert_allclose(turned, expected, atol=1e-12)


def _rot(axis, angle):
    from armik.kinematics.frames import rotation_about

    return rotation_about(np.asarray(axis), angle)


def straight_arm_forward():
    return ChainState.from_posture(posture_from_joints({"shoulder_flexion": rad(90)}))


def test_pronation_is_preferred_over_pivoting_with_the_paper_weights():
    # Straight arm: the pronation axis is −a_sw, so a turn about the arm's axis can be made by
    # either. Eq. (4): θ_sw / θ_o = k_ep / (k_sw + k_ep) = 1 / 2.5 (typed from the paper's weights).
    state = straight_arm_forward()
    F = mat_from_array(np.asarray(state.to_posture().R_shoulder_forearm()))
    a_sw = (0.0, 1.0, 0.0)
    share = pivot_share(F, hand_frame(state), a_sw, a_sw, WangParameters())
    assert share == pytest.approx(0.4)
    assert 1.0 - share > share  # the forearm takes the larger part


def test_changing_k_sw_shifts_the_share_to_the_shoulder():
    state = straight_arm_forward()
    F = mat_from_array(np.asarray(state.to_posture().R_shoulder_forearm()))
    a_sw = (0.0, 1.0, 0.0)
    cheap_pivot = pivot_share(F, hand_frame(state), a_sw, a_sw, WangParameters(k_sw=0.5))
    assert cheap_pivot == pytest.approx(1.0 / 1.5)
    costly_pivot = pivot_share(F, hand_frame(state), a_sw, a_sw, WangParameters(k_sw=10.0))
    assert costly_pivot == pytest.approx(1.0 / 11.0)


def test_optimization_step_turns_the_hand_exactly_and_keeps_the_wrist(body):
    state = bent_arm_state()
    before_wrist = wrist_of(state, body)
    H = hand_frame(state)
    axis, angle = (0.0, 0.6, 0.8), rad(5)
    apply_orientation_step(
        state, "optimization", axis, angle, 0.2, before_wrist, H, WangParameters()
    )
    expected = _rot(axis, angle) @ np.asarray(H).reshape(3, 3)
    np.testing.assert_allclose(np.asarray(hand_frame(state)).reshape(3, 3), expected, atol=1e-12)
    assert wrist_of(state, body) == pytest.approx(before_wrist, abs=1e-12)


def test_far_phase_of_a_whole_solve_keeps_the_comfort_wrist(body, limits):
    target = cylinder_target(rad(45), body)
    result = solve(
        HandTarget(target.position_m, target.R_shoulder_hand),
        body=body,
        limits=limits,
        method="rules",
        record_path=True,
    )
    assert result.converged
    # Step 5 pivots with the hand held and so moves the wrist; the claim is about the far phase
    # without it. Until step 5 first acts the far-phase wrist is the neutral comfort wrist, which
    # is inside the ellipse, so step 5 could first act there only for a shoulder or forearm limit
    # — which would then be among the active limits. The wrist ellipse alone (active near the
    # target on this task) leaves the far phase to steps 3–4. Asserted, not skipped.
    assert limits.wrist.violation(0.0, 0.0) < 0.0
    assert set(result.active_limits) <= {"wrist_ellipse"}, result.active_limits
    checked = 0
    for posture in result.path:
        error = np.linalg.norm(forward_kinematics(posture, body).wrist - target.position_m)
        if error > 0.05 + 0.04:  # still far after this iteration's position step
            assert posture.wrist_flexion_rad == 0.0
            assert posture.wrist_abduction_rad == 0.0
            checked += 1
    assert checked >= 3  # the far phase ran, and every one of its postures was checked


def test_step5_pivots_out_of_a_limit_with_the_hand_held(body, limits):
    from armik.kinematics._fast.chain import pivot, wrist_point
    from armik.kinematics._fast.limits import compile_violations
    from armik.kinematics._fast.loop import avoid_limits_in_place

    violation_of = compile_violations(limits)
    from armik.kinematics._fast.chain import violations

    state = bent_arm_state()
    assert limits.check(state.to_posture()).ok
    wrist = wrist_point(state, body.upper_arm_m, body.forearm_m)
    axis = tuple(np.asarray(wrist) / np.linalg.norm(wrist))
    # Swivel the arm (hand held) until some limit breaks: the hand pose is still reachable
    # inside the limits (the start posture proves it), so step 5 must find its way back.
    degrees = 0
    while degrees < 180 and max(violations(state, violation_of)) <= 0:
        pivot(state, axis, rad(1), hold_hand=True)
        degrees += 1
    assert not limits.check(state.to_posture()).ok
    H_held = hand_frame(state)
    active: set[str] = set()
    assert avoid_limits_in_place(state, wrist, limits, WangParameters(), active)
    assert active  # it says which limit made it pivot
    np.testing.assert_allclose(hand_frame(state), H_held, atol=1e-12)  # the hand is held
    assert wrist_point(state, body.upper_arm_m, body.forearm_m) == pytest.approx(wrist, abs=1e-12)
    assert limits.check(state.to_posture()).ok
    assert degrees > 1


# --- start-posture dependence (Fig. 3) -----------------------------------------------------------


def test_two_starts_same_target_different_elbows(body, limits):
    target = HandTarget(
        np.array([0.3, 0.3, 0.0]),
        np.column_stack([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]]),  # fingers forward, thumb up
    )
    rest = solve(target, rest_posture(), body=body, limits=limits)
    lateral = solve(
        target, posture_from_joints({"shoulder_abduction": rad(90)}), body=body, limits=limits
    )
    assert rest.converged and lateral.converged
    distance = np.linalg.norm(rest.points.elbow - lateral.points.elbow)
    assert distance > 0.04  # the algorithm depends on the start posture (paper §4)


# --- paths ---------------------------------------------------------------------------------------


def test_steering_wheel_path_is_continuous(body, limits):
    wheel = SteeringWheel()
    turns = np.radians(np.linspace(0.0, 90.0, 19))
    targets = [
        HandTarget(t.position_m, t.R_shoulder_hand)
        for t in map(lambda a: wheel.target(a, body), turns)
    ]
    results = solve_path(targets, body=body, limits=limits)
    assert all(r.converged for r in results)
    elbows = np.array([r.points.elbow for r in results])
    jumps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    rim_step = wheel.radius_m * rad(5.0)
    assert jumps.max() < 3 * rim_step + 0.005, jumps  # no jump: elbow moves with the hand
    joints = np.array([list(joints_from_posture(r.posture).values()) for r in results])
    assert np.abs(np.diff(joints, axis=0)).max() < rad(15)


def test_streaming_targets_within_one_step_cost_one_or_two_iterations(body, limits, rng):
    from armik.kinematics.posture import JOINT_NAMES

    params = replace(WangParameters(), impose_comfort=False)
    for stream in range(5):
        posture = random_inlimit_postures(limits, rng, 1)[0]
        joints = np.array([joints_from_posture(posture)[name] for name in JOINT_NAMES])
        first = solve(target_of(posture, body), body=body, limits=limits)
        current = first.posture
        steps = 0
        while steps < 30:
            trial = joints + rng.normal(0.0, rad(0.4), 7)
            moved = posture_from_joints(dict(zip(JOINT_NAMES, trial, strict=True)))
            if not limits.check(moved).ok:
                continue
            joints, steps = trial, steps + 1
            result = solve(target_of(moved, body), current, body=body, limits=limits, params=params)
            assert result.converged
            assert result.iterations <= 2, (stream, steps, result.iterations)
            current = result.posture


# --- side, fallbacks, middle ---------------------------------------------------------------------


def test_left_arm_is_the_mirror_of_the_right(body, limits, rng):
    for posture in random_inlimit_postures(limits, rng, 10):
        target = target_of(posture, body)
        right = solve(target, body=body, limits=limits)
        left = solve(target.mirrored(), body=body, limits=limits, side="left")
        assert left.converged == right.converged
        np.testing.assert_allclose(left.points.elbow, MIRROR_X @ right.points.elbow, atol=1e-9)
        np.testing.assert_allclose(
            left.points.R_shoulder_hand, mirror_hand_frame(right.points.R_shoulder_hand), atol=1e-9
        )
        assert joints_from_posture(left.posture) == pytest.approx(
            joints_from_posture(right.posture)
        )


def test_unreachable_target_returns_the_closest_in_limit_posture(body, limits):
    far = HandTarget(
        np.array([0.0, 0.9, 0.0]), np.column_stack([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    )
    result = solve(far, body=body, limits=limits)
    assert not result.converged
    assert result.fallback == "closest_in_limits"
    assert result.limits.ok
    assert result.position_error_m == pytest.approx(0.9 - 0.57, abs=0.01)  # arm stretched at it


def test_impossible_orientation_still_gets_an_in_limit_answer(body, limits):
    # Hand pointing back at the shoulder with the palm out: no in-limit posture holds it.
    H = np.column_stack([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]])
    result = solve(HandTarget(np.array([0.0, 0.35, -0.1]), H), body=body, limits=limits)
    assert result.limits.ok
    if not result.converged:
        assert result.fallback in ("swivel", "closest_in_limits")


def test_generating_posture_lies_in_a_feasible_arc(body, limits, rng):
    from armik.kinematics._fast.chain import chain_hand_from_design
    from armik.kinematics._fast.frames import array_from_mat

    for posture in random_inlimit_postures(limits, rng, 40):
        points = forward_kinematics(posture, body)
        circle = swivel_circle(points.wrist, body.upper_arm_m, body.forearm_m)
        H = array_from_mat(chain_hand_from_design(points.R_shoulder_hand))
        arcs = feasible_arcs(circle, H, limits)
        psi = circle.psi_of(points.elbow)
        assert any(arc.contains(psi) for arc in arcs)


def test_middle_elbow_is_the_middle_of_its_arc(body, limits):
    target = cylinder_target(rad(90), body)
    result = solve(
        HandTarget(target.position_m, target.R_shoulder_hand),
        body=body,
        limits=limits,
        method="middle",
    )
    assert result.converged and result.iterations == 0
    from armik.kinematics._fast.chain import chain_hand_from_design
    from armik.kinematics._fast.frames import array_from_mat

    circle = swivel_circle(target.position_m, body.upper_arm_m, body.forearm_m)
    arcs = feasible_arcs(
        circle, array_from_mat(chain_hand_from_design(target.R_shoulder_hand)), limits
    )
    psi = circle.psi_of(result.points.elbow)
    arc = next(a for a in arcs if a.contains(psi))
    assert math.remainder(psi - arc.middle_rad, 2 * math.pi) == pytest.approx(0, abs=1e-6)
    # Just outside each end is infeasible, just inside feasible: the ends are real limits.
    from armik.kinematics.fallback import posture_on_circle

    for end, inward in ((arc.start_rad, 1), (arc.end_rad, -1)):
        inside = posture_on_circle(circle, target.R_shoulder_hand, end + inward * rad(0.01))
        outside = posture_on_circle(circle, target.R_shoulder_hand, end - inward * rad(0.01))
        assert limits.check(inside).ok
        assert not limits.check(outside).ok


# --- the paper's cylinder task: rules ≈ optimisation --------------------------------------------


def test_rules_and_optimization_give_similar_elbows_on_the_cylinder_task(body, limits):
    """Table 1: rules and optimisation predict similar elbows — on arcs wide enough to differ.

    With the fingers straight ahead the cylinder poses leave feasible swivel arcs of a few
    degrees, on which any two in-limit answers agree within a centimetre or two whatever the
    strategies do. Here the hand takes its comfortable grasp (``cylinder_target(..., limits=)``:
    the turn about the thumb axis that leaves the widest arc), which leaves arcs of 20–35°. The
    chord of the arc holding both answers — the farthest apart two in-limit elbows can be — is
    checked to be at least 2.5 times the tolerance, and neither answer may come from a fallback
    (which would pick the same ψ for both), so agreement is the strategies' doing, not the
    limits'.
    """
    tolerance_m = 0.030  # Table 1: the two methods' mean |errors| differ by 9 mm at most
    for orientation in CYLINDER_ORIENTATIONS_DEG:
        task = cylinder_target(rad(orientation), body, limits=limits)
        target = HandTarget(task.position_m, task.R_shoulder_hand)
        rules = solve(target, body=body, limits=limits, method="rules")
        optimization = solve(target, body=body, limits=limits, method="optimization")
        assert rules.converged and optimization.converged
        assert rules.fallback is None and optimization.fallback is None, orientation
        circle = swivel_circle(task.position_m, body.upper_arm_m, body.forearm_m)
        arcs = feasible_arcs(
            circle, array_from_mat(chain_hand_from_design(task.R_shoulder_hand)), limits
        )
        psi_rules = circle.psi_of(rules.points.elbow)
        psi_optimization = circle.psi_of(optimization.points.elbow)
        arc = min(arcs, key=lambda a: a.distance(psi_rules))
        assert arc.distance(psi_rules) <= rad(0.01) and arc.distance(psi_optimization) <= rad(0.01)
        chord = 2.0 * circle.radius_m * math.sin(min(arc.width_rad, math.pi) / 2.0)
        assert chord >= 2.5 * tolerance_m, (orientation, math.degrees(arc.width_rad))
        distance = np.linalg.norm(rules.points.elbow - optimization.points.elbow)
        assert distance < tolerance_m, (orientation, distance)
