"""Eq. (1) and Eqs. (3)–(4) of Wang (1999) against numerics built here, not the code's own maths.

The expected values come from this file only: forward kinematics written out from the chain's
documented geometry (``_fast/chain.py``: ``R_h Rx(φ_ef) Rz(ρ) Ry(wf) Rx(wa)``, the wrist at
``R_h (−L1 z + Rx(φ_ef)(−L2 z))``, the shoulder at the origin), scipy's rotation maps for the
decomposition of a hand frame into pronation and wrist angles, a scalar minimiser for Eq. (3) and
a finite-difference Jacobian with a pseudoinverse for Eq. (1). The code under test
(``wang1999.orientation_step`` through ``_fast.loop.apply_orientation_step``, and
``wang1999.position_step``) is called only for the value being checked.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

from armik.kinematics._fast.chain import Chain, ChainState, hand_frame, wrist_point
from armik.kinematics._fast.loop import apply_orientation_step
from armik.kinematics._fast.wang1999 import WangParameters, position_step

rad = math.radians
_Z = np.array([0.0, 0.0, 1.0])


# --- the test's own geometry ---------------------------------------------------------------------


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(axis, dtype=float) * angle).as_matrix()


def _wrist(R_h: np.ndarray, elbow: float, l1: float, l2: float) -> np.ndarray:
    return R_h @ (-l1 * _Z - l2 * (_rx(elbow) @ _Z))


def _hand(R_h: np.ndarray, elbow: float, p: float, f: float, a: float) -> np.ndarray:
    return R_h @ _rx(elbow) @ _rz(p) @ _ry(f) @ _rx(a)


def _distal(R_h: np.ndarray, elbow: float, H: np.ndarray) -> np.ndarray:
    """(pronation, wrist flexion, wrist abduction) that make ``H``: intrinsic Z–Y–X of scipy."""
    return Rotation.from_matrix((R_h @ _rx(elbow)).T @ H).as_euler("ZYX")


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.remainder(angle + math.pi, 2.0 * math.pi) - math.pi


def _random_state(
    rng: np.random.Generator, bent_wrist: bool
) -> tuple[np.ndarray, float, float, float, float]:
    """A random arm: any humerus frame, elbow 20–130°, pronation ±60°, wrist ±40° / ±15°."""
    R_h = Rotation.random(random_state=rng).as_matrix()
    elbow = rng.uniform(rad(20), rad(130))
    pronation = rng.uniform(rad(-60), rad(60))
    if bent_wrist:
        flexion, abduction = rng.uniform(rad(-40), rad(40)), rng.uniform(rad(-15), rad(15))
    else:
        flexion = abduction = 0.0
    return R_h, elbow, pronation, flexion, abduction


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _mat(R: np.ndarray) -> tuple[float, ...]:
    return tuple(float(x) for x in R.ravel())


def test_the_tests_geometry_is_the_chains_documented_one(body, rng):
    # Not an expected value: a guard that the FK below is the convention the code documents, so
    # that a failure further down is about the equations, not about a mismatched frame.
    for _ in range(20):
        R_h, elbow, p, f, a = _random_state(rng, bent_wrist=True)
        state = ChainState(_mat(R_h), elbow, p, f, a)
        np.testing.assert_allclose(
            wrist_point(state, body.upper_arm_m, body.forearm_m),
            _wrist(R_h, elbow, body.upper_arm_m, body.forearm_m),
            atol=1e-14,
        )
        H = _hand(R_h, elbow, p, f, a)
        np.testing.assert_allclose(np.reshape(hand_frame(state), (3, 3)), H, atol=1e-14)
        np.testing.assert_allclose(_distal(R_h, elbow, H), (p, f, a), atol=1e-12)


# --- Eqs. (3)–(4): the optimisation step ---------------------------------------------------------


def _eq3_cost(theta, R_h, elbow, distal0, H_goal, a_sw, k):
    """Eq. (3) over one step: the pivot θ_sw (hand carried), then the distal angles it forces.

    After the pivot the humerus is ``Rot(a_sw, θ) R_h``; pronation and the wrist must bring the
    hand to ``H_goal``, which fixes their new angles (``_distal``); the cost is the paper's
    ``k_sw θ_sw² + k_ep θ_ep² + k_wf θ_wf² + k_wa θ_wa²`` on the angle changes.
    """
    k_sw, k_ep, k_wf, k_wa = k
    d = _wrap(_distal(_rot(a_sw, theta) @ R_h, elbow, H_goal) - distal0)
    return k_sw * theta**2 + k_ep * d[0] ** 2 + k_wf * d[1] ** 2 + k_wa * d[2] ** 2


def _numerical_pivot(R_h, elbow, distal0, H_goal, a_sw, k, step):
    # |θ_sw| ≤ ½ √(Σ k_i g_i²/k_sw) Δo by Cauchy–Schwarz on Eq. (4): well inside ±3 Δo here.
    found = minimize_scalar(
        _eq3_cost,
        bounds=(-3.0 * step, 3.0 * step),
        method="bounded",
        args=(R_h, elbow, distal0, H_goal, a_sw, k),
        options={"xatol": 1e-6 * step**2},
    )
    assert found.success
    assert abs(found.x) < 2.9 * step  # an interior minimum, not the bracket's edge
    return float(found.x)


def _code_pivot(R_h, elbow, distal0, axis, step, body, params):
    """Run the code's optimisation step; return (its pivot about a_sw, the new state, W, a_sw)."""
    W = _wrist(R_h, elbow, body.upper_arm_m, body.forearm_m)
    a_sw = W / np.linalg.norm(W)
    H = _hand(R_h, elbow, *distal0)
    state = ChainState(_mat(R_h), elbow, *distal0)
    apply_orientation_step(state, "optimization", tuple(axis), step, 0.0, tuple(W), _mat(H), params)
    turn = Rotation.from_matrix(np.reshape(state.R_h, (3, 3)) @ R_h.T).as_rotvec()
    theta = float(turn @ a_sw)
    # The shoulder moved by a pivot about the shoulder–wrist axis and nothing else.
    np.testing.assert_allclose(turn, theta * a_sw, atol=1e-13)
    return theta, state, W, a_sw


#: Eq. (3)'s weights: the paper's (k_sw, k_ep, k_wf, k_wa), and a set that makes pivoting cheap.
PAPER_WEIGHTS = (1.5, 1.0, 2.0, 3.0)
OTHER_WEIGHTS = (0.4, 2.5, 1.0, 6.0)
WEIGHTS = pytest.mark.parametrize(
    "weights", [PAPER_WEIGHTS, OTHER_WEIGHTS], ids=["paper-weights", "other-weights"]
)
WRISTS = pytest.mark.parametrize("bent_wrist", [False, True], ids=["neutral-wrist", "bent-wrist"])

#: Eq. (4) is a rate: θ_sw = share · Δo. The rate of the numerical minimiser is taken as the
#: symmetric difference (θ_min(+h) − θ_min(−h)) / 2h, whose error is O(h²) (the even, second-order
#: part of θ_min(Δo) cancels); at h = 0.5° it is ≤ 1.3e-4 (1.7 h²) here and on other seeds tried.
#: The shares themselves reach 0.5–1.1, so 1e-3 leaves an 8-fold margin yet catches any
#: first-order error (a wrong weight, axis or projection) above a thousandth of the step; wrong
#: weights miss by 4e-3 or more (``test_the_eq3_check_tells_wrong_weights_apart``).
SHARE_TOLERANCE = 1e-3
RATE_STEP = rad(0.5)

#: |θ_code − θ_min| ≤ C Δo² for a finite step: the minimiser of the finite cost (rotations do not
#: commute; the Z–Y–X wrist angles curve, most at bent wrists) differs from the rate of Eq. (4) at
#: second order. C is ≤ 1.2 on these states (1.8 seen on others, with cheap pivoting); 3 leaves
#: margin. At Δo = 5° that allows 1.3°, so this test is about the finite step and the hand it
#: reaches; the sharp check of Eq. (4) is the rate test above.
SECOND_ORDER_C = 3.0


def _setup(rng, bent_wrist):
    R_h, elbow, *distal = _random_state(rng, bent_wrist)
    return R_h, elbow, np.array(distal), _unit(rng)


def _params(weights):
    return WangParameters(k_sw=weights[0], k_ep=weights[1], k_wf=weights[2], k_wa=weights[3])


def _numerical_share(R_h, elbow, distal0, axis, a_sw, weights, h=RATE_STEP):
    H = _hand(R_h, elbow, *distal0)
    plus = _numerical_pivot(R_h, elbow, distal0, _rot(axis, h) @ H, a_sw, weights, h)
    minus = _numerical_pivot(R_h, elbow, distal0, _rot(axis, -h) @ H, a_sw, weights, h)
    return (plus - minus) / (2.0 * h)


@WEIGHTS
@WRISTS
def test_eq4_pivot_share_is_the_rate_of_the_eq3_minimiser(body, weights, bent_wrist):
    """Eq. (4)'s pivot = argmin of Eq. (3), pronation and wrist forced by the rest of the turn.

    Neutral wrist: ``a_ep, a_wf, a_wa`` are orthonormal, Eq. (4) as printed. Bent wrist: the
    general form of derivations.md §3; the cost is still Eq. (3) on the joint-angle changes.
    """
    rng = np.random.default_rng(1999 + int(bent_wrist) + 2 * int(weights == OTHER_WEIGHTS))
    for _ in range(30):
        R_h, elbow, distal0, axis = _setup(rng, bent_wrist)
        theta, _, _, a_sw = _code_pivot(
            R_h, elbow, distal0, axis, RATE_STEP, body, _params(weights)
        )
        expected = _numerical_share(R_h, elbow, distal0, axis, a_sw, weights)
        assert theta / RATE_STEP == pytest.approx(expected, abs=SHARE_TOLERANCE)


@WEIGHTS
@WRISTS
@pytest.mark.parametrize("step_deg", [5.0, 0.5])
def test_finite_optimisation_step_is_near_the_eq3_optimum(body, weights, bent_wrist, step_deg):
    """At the paper's Δo = 5° (and 0.5°) the pivot is within C Δo² of the finite-step optimum.

    And pronation and the wrist take the rest: the hand turns exactly by n_o Δo, W stays.
    """
    rng = np.random.default_rng(99 + int(bent_wrist) + 2 * int(weights == OTHER_WEIGHTS))
    step = rad(step_deg)
    for _ in range(20):
        R_h, elbow, distal0, axis = _setup(rng, bent_wrist)
        theta, state, W, a_sw = _code_pivot(R_h, elbow, distal0, axis, step, body, _params(weights))
        H_goal = _rot(axis, step) @ _hand(R_h, elbow, *distal0)
        expected = _numerical_pivot(R_h, elbow, distal0, H_goal, a_sw, weights, step)
        assert abs(theta - expected) <= SECOND_ORDER_C * step**2, (theta / step, expected / step)
        R_new = np.reshape(state.R_h, (3, 3))
        H_new = _hand(
            R_new, state.elbow, state.pronation, state.wrist_flexion, state.wrist_abduction
        )
        np.testing.assert_allclose(H_new, H_goal, atol=1e-12)
        np.testing.assert_allclose(
            _wrist(R_new, state.elbow, body.upper_arm_m, body.forearm_m), W, atol=1e-14
        )


def test_the_eq3_check_tells_wrong_weights_apart(body):
    # The tolerance resolves the weights: against a cost with k_wf and k_wa swapped, or with the
    # pivot twice as dear, the code's (correct) pivot fails the same check on every state. A check
    # that passed for any weights would not test Eq. (4).
    rng = np.random.default_rng(7)
    wrong = [(1.5, 1.0, 3.0, 2.0), (3.0, 1.0, 2.0, 3.0)]
    failures = [0, 0]
    trials = 20
    for _ in range(trials):
        R_h, elbow, distal0, axis = _setup(rng, bent_wrist=True)
        theta, _, _, a_sw = _code_pivot(
            R_h, elbow, distal0, axis, RATE_STEP, body, WangParameters()
        )
        for i, weights in enumerate(wrong):
            other = _numerical_share(R_h, elbow, distal0, axis, a_sw, weights)
            failures[i] += abs(theta / RATE_STEP - other) > SHARE_TOLERANCE
    assert min(failures) == trials, failures


# --- Eq. (1): the position step -------------------------------------------------------------------


def _wrist_jacobian(R_h, elbow, l1, l2, eps=1e-6):
    """∂W/∂(ω_x, ω_y, ω_z, φ_ef) by central differences.

    ω is a shoulder rotation vector in the body frame (``R_h → Rot(ω) R_h``), so |ω|² is the
    squared shoulder rotation angle, Eq. (1)'s ``a_s θ_s``; φ_ef is the elbow flexion.
    """
    J = np.empty((3, 4))
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        J[:, k] = (
            _wrist(Rotation.from_rotvec(e).as_matrix() @ R_h, elbow, l1, l2)
            - _wrist(Rotation.from_rotvec(-e).as_matrix() @ R_h, elbow, l1, l2)
        ) / (2 * eps)
    J[:, 3] = (_wrist(R_h, elbow + eps, l1, l2) - _wrist(R_h, elbow - eps, l1, l2)) / (2 * eps)
    return J


#: How far inside its limits the elbow stays (the step would clamp it at a limit).
ELBOW_MARGIN = rad(5)


def _law_of_cosines(W: np.ndarray, l1: float, l2: float) -> float:
    return math.acos((W @ W - l1 * l1 - l2 * l2) / (2.0 * l1 * l2))


def _reachable_step(rng, body, limits, length, margin=ELBOW_MARGIN):
    """A random arm and a wrist step of ``length`` whose end needs an elbow well inside limits."""
    l1, l2 = body.upper_arm_m, body.forearm_m
    low, high = limits.elbow_flexion.low_rad + margin, limits.elbow_flexion.high_rad - margin
    while True:
        R_h, elbow, *_ = _random_state(rng, bent_wrist=False)
        W = _wrist(R_h, elbow, l1, l2)
        d = length * _unit(rng)
        reach = (np.linalg.norm(W + d) ** 2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if abs(reach) < 1.0 and low < math.acos(reach) < high and low < elbow < high:
            return R_h, elbow, W, d


def _code_position_step(R_h, elbow, target, step_m, body, limits):
    moved = position_step(
        Chain(_mat(R_h), elbow, 0.1, 0.2, 0.3), tuple(target), step_m, body.upper_arm_m,
        body.forearm_m, limits.elbow_flexion.low_rad, limits.elbow_flexion.high_rad,
    )  # fmt: skip
    assert moved[2:] == (0.1, 0.2, 0.3)  # the hand is carried: the distal angles stay
    return np.reshape(moved.R_h, (3, 3)), moved.elbow


def test_position_step_moves_the_wrist_straight_by_dp(body, limits):
    """Step 3 with the paper's Δp = 40 mm: the wrist lands on W + Δp (the exact finite variant).

    Both cases: a target one step away (the wrist lands on it) and a far target (the wrist moves
    exactly Δp along the straight line to it). The hand is carried: the distal angles are not
    touched by the step (it returns none), so only the wrist position is checked here.
    """
    rng = np.random.default_rng(41)
    l1, l2 = body.upper_arm_m, body.forearm_m
    step_m = 0.040
    for _ in range(40):
        R_h, elbow, W, d = _reachable_step(rng, body, limits, step_m)
        R, flexion = _code_position_step(R_h, elbow, W + d, step_m, body, limits)
        np.testing.assert_allclose(_wrist(R, flexion, l1, l2), W + d, atol=1e-12)
        assert flexion == pytest.approx(_law_of_cosines(W + d, l1, l2), abs=1e-12)
        far_target = W + d * 7.5  # 0.3 m away, maybe out of reach: only one step is taken
        R, flexion = _code_position_step(R_h, elbow, far_target, step_m, body, limits)
        np.testing.assert_allclose(_wrist(R, flexion, l1, l2), W + d, atol=1e-12)


def test_position_step_is_the_pseudoinverse_step_to_first_order(body, limits):
    """The joint change of step 3 is pinv(J) Δp up to O(|Δp|²).

    derivations.md §2 derives the seed's "shoulder minimal motion a_sn Δθ_sn and elbow Δθ_ef" as the
    minimum-norm solution of Eq. (1), i.e. the pseudoinverse of the wrist Jacobian in (shoulder
    rotation vector, elbow flexion) with no component about the shoulder–wrist axis; the paper
    (§4) calls its algorithm "a variation of the generalized pseudoinverse method". The code
    takes finite exact steps (law of cosines, then the minimal rotation), which must agree with
    the linear step to first order. Checked two ways: the discrepancy is below 5 % of the step
    at |Δp| = 1 mm (observed ≤ 2.4 %, the worst near a straight elbow), and it falls as |Δp|²
    (ratio 4 when Δp halves; observed 3.9–4.1, asserted 3–5) — an error of first order (a pivot
    share, a wrong elbow rate) would fall only by 2.
    """
    rng = np.random.default_rng(11)
    l1, l2 = body.upper_arm_m, body.forearm_m
    for _ in range(60):
        R_h, elbow, W, d = _reachable_step(rng, body, limits, 1e-3)
        pinv = np.linalg.pinv(_wrist_jacobian(R_h, elbow, l1, l2))
        gaps = []
        for scale in (1.0, 0.5):
            R, flexion = _code_position_step(R_h, elbow, W + scale * d, 0.040, body, limits)
            change = np.r_[Rotation.from_matrix(R @ R_h.T).as_rotvec(), flexion - elbow]
            expected = pinv @ (scale * d)
            gaps.append(np.linalg.norm(change - expected))
            if scale == 1.0:
                assert gaps[0] <= 0.05 * np.linalg.norm(expected), (change, expected)
        assert 3.0 <= gaps[0] / gaps[1] <= 5.0, gaps


def test_position_step_shoulder_rotation_is_the_smallest_that_carries_the_wrist(body, limits):
    """The paper's "minimal shoulder rotation" at the finite 40 mm step.

    Once the elbow has its new flexion, every shoulder rotation taking the wrist onto W + Δp is
    the code's one followed by a turn λ about the new shoulder–wrist axis; none is smaller.
    """
    rng = np.random.default_rng(5)
    lambdas = np.radians(np.linspace(-30.0, 30.0, 601))
    for _ in range(30):
        R_h, elbow, W, d = _reachable_step(rng, body, limits, 0.040)
        R, _ = _code_position_step(R_h, elbow, W + d, 0.040, body, limits)
        shoulder = Rotation.from_matrix(R @ R_h.T)
        a_sw = (W + d) / np.linalg.norm(W + d)
        others = Rotation.from_rotvec(np.outer(lambdas, a_sw)) * shoulder
        assert shoulder.magnitude() <= others.magnitude().min() + 1e-12
