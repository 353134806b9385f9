"""The in-limit forearm-and-wrist turn nearest a hand orientation (``kinematics.hand_turn``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import check_grad
from scipy.spatial.transform import Rotation

import armik
from armik.kinematics.frames import angle_between_rotations, rot_x
from armik.kinematics.hand_turn import _trace_and_slopes, turned_nearest
from armik.kinematics.limits import RangeLimit
from armik.kinematics.posture import (
    HAND_FROM_CHAIN,
    ArmPosture,
    forward_kinematics,
    posture_from_joints,
)

#: A pose no in-limit posture holds (a review's): the hand had been turned 158° / 68° from it.
FAR_TURN = (np.array([0.1679, 0.412, 0.0028]),
            Rotation.from_quat([-0.1389, -0.4548, -0.776, 0.4143]).as_matrix())  # fmt: skip


def test_the_score_is_the_trace_of_the_hand_frames_and_its_slopes_are_its_derivatives(rng):
    # Independent of the code's own products: the posture's hand frame, and finite differences.
    for _ in range(5):
        arm = posture_from_joints(dict(zip(("shoulder_flexion", "shoulder_abduction",
                                            "shoulder_rotation", "elbow_flexion"),
                                           rng.uniform(-1, 1, 4).tolist(), strict=True)))  # fmt: skip
        H = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        rho, f, a = rng.uniform(-1, 1, 3).tolist()
        turned = ArmPosture(arm.R_shoulder_humerus, arm.elbow_flexion_rad, rho, f, a)
        M = HAND_FROM_CHAIN @ H.T @ arm.R_shoulder_humerus @ rot_x(arm.elbow_flexion_rad)
        expected = float(np.trace(H.T @ turned.R_shoulder_hand()))
        value, *slopes = _trace_and_slopes(M, rho, f, a)
        assert value == pytest.approx(expected, abs=1e-12)
        error = check_grad(  # the slopes against finite differences of the score
            lambda x, M=M: _trace_and_slopes(M, *x)[0],
            lambda x, M=M: np.array(_trace_and_slopes(M, *x)[1:]),
            np.array([rho, f, a]),
        )
        assert error < 1e-6


def test_a_forearm_that_cannot_turn_is_held_not_a_crash(body, limits):
    # A review: a range narrower than the search's margins (min = max) made SLSQP raise, and
    # the clamp put pronation 1e-9 rad outside it (limits_ok false).
    fixed = dataclasses.replace(limits, forearm_pronation=RangeLimit(0.0, 0.0))
    result = armik.solve(*FAR_TURN, body=body, limits=fixed)
    assert result.fallback == "closest_in_limits" and result.limits.ok
    assert result.posture.forearm_pronation_rad == pytest.approx(0.0, abs=1e-12)


def test_the_turn_keeps_the_wrist_and_never_turns_the_hand_further(body, limits, rng):
    checked = 0
    for _ in range(20):
        joints = dict(zip(("shoulder_flexion", "shoulder_abduction", "shoulder_rotation",
                           "elbow_flexion"), rng.uniform(0.1, 1.2, 4).tolist(), strict=True))  # fmt: skip
        arm = posture_from_joints(joints)
        if not limits.check(arm).ok:
            continue
        H = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        turned = turned_nearest(arm, H, limits)
        before, after = forward_kinematics(arm, body), forward_kinematics(turned, body)
        np.testing.assert_allclose(after.wrist, before.wrist, atol=1e-12)
        assert limits.check(turned).ok
        assert (
            angle_between_rotations(after.R_shoulder_hand, H)
            <= angle_between_rotations(before.R_shoulder_hand, H) + 1e-12
        )
        checked += 1
    assert checked >= 5


@pytest.mark.parametrize("method", ["optimization", "rules", "middle", "human"])
def test_an_elbow_hint_moves_the_elbow_where_no_in_limit_posture_holds_the_hand(
    body, limits, method
):
    # A review: three very different hints left the elbow exactly where it was, every method.
    # The elbow goes to the swivel nearest each hint that still holds the wrist on the target.
    from armik.config import load_swivel_prior

    prior = load_swivel_prior() if method == "human" else None
    plain = armik.solve(*FAR_TURN, method=method, prior=prior, body=body, limits=limits)
    assert plain.fallback == "closest_in_limits"
    W = FAR_TURN[0]
    axis = W / np.linalg.norm(W)
    moved = []
    for turn_deg in (-40.0, 0.0, 40.0):  # the plain answer's elbow turned about the S-W axis
        hint = Rotation.from_rotvec(np.radians(turn_deg) * axis).apply(plain.points.elbow)
        hinted = armik.solve(*FAR_TURN, method=method, prior=prior, body=body, limits=limits,
                             elbow_hint=hint)  # fmt: skip
        points = forward_kinematics(hinted.posture, body)
        assert hinted.limits.ok
        assert np.linalg.norm(points.wrist - W) <= max(1e-3, plain.position_error_m) + 1e-9
        off_plain = np.linalg.norm(plain.points.elbow - hint)
        # never further, up to the 0.5° grid of swivels (about 1 mm on this circle)
        assert np.linalg.norm(points.elbow - hint) <= off_plain + 1e-3
        moved.append(np.linalg.norm(points.elbow - plain.points.elbow))
    assert max(moved) > 0.02  # some hint does move the elbow
