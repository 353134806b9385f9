"""The elbow's one free choice: the swivel prior, elbow hints and ``method="human"``.

Geometry is checked against geometry built here (circles by hand, brute-force scans of the
swivel circle with the limit report), never against the code's own choice.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from armik.config import load_body, load_swivel_prior
from armik.errors import InputError
from armik.kinematics import HandTarget, StreamingSolver, forward_kinematics, solve
from armik.kinematics.fallback import posture_on_circle
from armik.kinematics.posture import joints_from_posture
from armik.kinematics.swivel import swivel_circle
from armik.kinematics.swivel_choice import posture_at_swivel
from armik.kinematics.swivel_prior import PRIOR_FEATURES, SwivelPrior, fit_ridge, swivel_out_of

CONFIG = load_body()
BODY, LIMITS = CONFIG.body, CONFIG.limits
#: The hand in front of the chest, palm in, thumb up: a pose with a wide feasible arc.
FRONT = HandTarget(np.array([0.05, 0.35, -0.15]), np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0.0]]))


def elbow_at_swivel_out(wrist, upper_arm, forearm, angle):
    """An elbow at ``swivel_out`` = angle, built from the definition (not from the code)."""
    d = float(np.linalg.norm(wrist))
    n = wrist / d
    down = np.array([0.0, 0.0, -1.0])
    u = down - (down @ n) * n
    u /= np.linalg.norm(u)
    v = np.cross(u, n)
    along = (upper_arm**2 + d**2 - forearm**2) / (2 * d)  # law of cosines
    radius = math.sqrt(upper_arm**2 - along**2)
    return along * n + radius * (math.cos(angle) * u + math.sin(angle) * v)


def constant_prior(swivel_out_deg: float) -> SwivelPrior:
    n = len(PRIOR_FEATURES)
    return SwivelPrior(math.radians(swivel_out_deg), (0.0,) * n, (0.0,) * n, (1.0,) * n, 0.0)


def feasible_scan(target: HandTarget, step_deg: float = 0.25):
    """(ψ, posture) of every in-limit swivel on a grid, by the limit report itself."""
    circle = swivel_circle(target.position_m, BODY.upper_arm_m, BODY.forearm_m)
    out = []
    for psi in np.radians(np.arange(-180.0, 180.0, step_deg)):
        posture = posture_on_circle(circle, target.R_shoulder_hand, float(psi))
        if LIMITS.check(posture).ok:
            out.append((float(psi), posture))
    return circle, out


def assert_holds_the_hand(posture, target: HandTarget) -> None:
    points = forward_kinematics(posture, BODY)
    np.testing.assert_allclose(points.wrist, target.position_m, atol=1e-9)
    np.testing.assert_allclose(points.R_shoulder_hand, target.R_shoulder_hand, atol=1e-9)
    assert LIMITS.check(posture).ok


@pytest.mark.parametrize("angle_deg", [-120.0, -30.0, 0.0, 15.0, 75.0, 170.0])
def test_swivel_out_of_an_elbow_built_at_a_known_swivel(angle_deg):
    wrist = np.array([0.1, 0.35, -0.2])
    elbow = elbow_at_swivel_out(wrist, 0.30, 0.27, math.radians(angle_deg))
    assert swivel_out_of(elbow, wrist) == pytest.approx(math.radians(angle_deg), abs=1e-9)


def test_swivel_out_is_undefined_for_a_straight_or_vertical_arm():
    assert swivel_out_of(np.array([0.0, 0.0, -0.3]), np.array([0.0, 0.0, -0.57])) is None
    assert swivel_out_of(np.array([0.0, 0.3, 0.0]), np.array([0.0, 0.57, 0.0])) is None  # straight
    assert swivel_out_of(np.array([0.1, 0.2, -0.1]), np.array([0.0, 0.0, -0.4])) is None  # vertical


def test_ridge_without_penalty_recovers_a_linear_law():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(200, 4))
    y = 0.3 + X @ np.array([0.1, -0.2, 0.4, 0.25])
    prior = fit_ridge(X, y, ridge_lambda=0.0)
    for x, want in zip(X[:10], y[:10], strict=True):
        z = (x - np.array(prior.means)) / np.array(prior.scales)
        assert prior.intercept_rad + z @ np.array(prior.coefficients) == pytest.approx(want)
    shrunk = fit_ridge(X, y, ridge_lambda=1e6)  # a huge penalty leaves the mean
    assert max(abs(c) for c in shrunk.coefficients) < 1e-3
    assert shrunk.intercept_rad == pytest.approx(float(y.mean()))


def test_posture_at_a_feasible_swivel_is_that_swivel_holding_the_hand():
    circle, feasible = feasible_scan(FRONT)
    psi_wanted = feasible[len(feasible) // 2][0]
    posture = posture_at_swivel(FRONT, BODY, LIMITS, psi_wanted)
    assert_holds_the_hand(posture, FRONT)
    assert circle.psi_of(forward_kinematics(posture, BODY).elbow) == pytest.approx(
        psi_wanted, abs=1e-9
    )


def test_an_infeasible_wanted_swivel_gets_the_nearest_feasible_one():
    circle, feasible = feasible_scan(FRONT)
    feasible_psi = np.array([p for p, _ in feasible])
    infeasible = [
        p
        for p in np.radians(np.arange(-180, 180, 5.0))
        if np.min(np.abs(np.angle(np.exp(1j * (feasible_psi - p))))) > 0.1
    ]
    assert infeasible, "the test pose needs a swivel outside its feasible arcs"
    for psi in infeasible[:: max(1, len(infeasible) // 5)]:
        posture = posture_at_swivel(FRONT, BODY, LIMITS, psi)
        assert_holds_the_hand(posture, FRONT)
        got = circle.psi_of(forward_kinematics(posture, BODY).elbow)
        nearest = np.min(np.abs(np.angle(np.exp(1j * (feasible_psi - psi)))))
        assert abs(np.angle(np.exp(1j * (got - psi)))) <= nearest + math.radians(0.3)


def test_an_elbow_hint_puts_the_elbow_at_the_in_limit_swivel_nearest_it():
    circle, feasible = feasible_scan(FRONT)
    for hint in (
        np.array([0.25, 0.10, -0.15]),
        np.array([0.0, 0.05, -0.30]),
        np.array([-0.2, 0.3, 0.1]),
    ):
        result = solve(FRONT, body=BODY, limits=LIMITS, elbow_hint=hint)
        assert result.converged and result.limits.ok
        assert_holds_the_hand(result.posture, FRONT)
        best = min(np.linalg.norm(forward_kinematics(p, BODY).elbow - hint) for _, p in feasible)
        assert np.linalg.norm(result.points.elbow - hint) <= best + 1e-3


def test_a_left_arm_hint_is_mirrored_with_the_target():
    hint = np.array([0.25, 0.10, -0.15])
    right = solve(FRONT, body=BODY, limits=LIMITS, elbow_hint=hint)
    left = solve(
        FRONT.mirrored(), body=BODY, limits=LIMITS, side="left", elbow_hint=hint * [-1, 1, 1]
    )
    np.testing.assert_allclose(left.points.elbow, right.points.elbow * [-1, 1, 1], atol=1e-9)


@pytest.mark.parametrize(
    "hint", [[0.1, math.nan, 0.0], [100.0, 100.0, 100.0], [1e300, 0.0, 0.0]], ids=str
)
def test_a_bad_or_far_hint_is_an_input_error(hint):
    with pytest.raises(InputError, match="elbow hint"):
        solve(FRONT, body=BODY, limits=LIMITS, elbow_hint=np.array(hint))


@pytest.mark.parametrize("fraction", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("off_m", [0.0, 1e-7, 0.009])
def test_a_hint_on_the_shoulder_wrist_line_names_no_swivel_and_is_left_out(fraction, off_m):
    # Every elbow of the circle is as near such a hint: before, a hint 1e-7 m either side of
    # the line swung the answer across the circle. Now the answer is the method's own.
    W = FRONT.position_m
    side = np.cross(W, [0.0, 0.0, 1.0])
    hint = fraction * W + off_m * side / np.linalg.norm(side)
    plain = solve(FRONT, body=BODY, limits=LIMITS)
    hinted = solve(FRONT, body=BODY, limits=LIMITS, elbow_hint=hint)
    np.testing.assert_allclose(hinted.points.elbow, plain.points.elbow, atol=1e-12)


def test_a_hint_just_off_the_line_is_followed():
    W = FRONT.position_m
    side = np.cross(W, [0.0, 0.0, 1.0])
    hint = 0.5 * W + 0.05 * side / np.linalg.norm(side)  # 5 cm off: a swivel it names
    plain = solve(FRONT, body=BODY, limits=LIMITS)
    hinted = solve(FRONT, body=BODY, limits=LIMITS, elbow_hint=hint)
    assert np.linalg.norm(hinted.points.elbow - plain.points.elbow) > 0.01


@pytest.mark.parametrize("swivel_out_deg", [5.0, 25.0, 45.0])
def test_human_moves_the_elbow_to_the_prior_swivel_when_the_arc_allows(swivel_out_deg):
    circle, feasible = feasible_scan(FRONT)
    wanted_psi = -math.radians(swivel_out_deg)
    assert any(abs(p - wanted_psi) < math.radians(0.3) for p, _ in feasible)
    result = solve(
        FRONT, body=BODY, limits=LIMITS, method="human", prior=constant_prior(swivel_out_deg)
    )
    assert result.method == "human" and result.converged
    assert_holds_the_hand(result.posture, FRONT)
    points = result.points
    assert swivel_out_of(points.elbow, points.wrist) == pytest.approx(
        math.radians(swivel_out_deg), abs=1e-6
    )


def test_human_needs_a_prior_and_streams_refuse_it():
    with pytest.raises(InputError, match="load_swivel_prior"):
        solve(FRONT, body=BODY, limits=LIMITS, method="human")
    with pytest.raises(InputError, match="load_swivel_prior"):
        StreamingSolver(BODY, LIMITS, method="human")


def test_the_shipped_prior_rises_with_target_elevation():
    prior = load_swivel_prior()
    predictions = []
    elevations = np.radians(np.arange(-40.0, 21.0, 10.0))  # the data reach from below to level
    for elevation in elevations:
        wrist = 0.45 * np.array([0.0, math.cos(elevation), math.sin(elevation)])
        predictions.append(prior.predict_out_rad(wrist, 0.57, None))
    slopes = np.diff(predictions) / np.diff(elevations)
    assert np.all(slopes > 0.1) and np.all(slopes < 1.0), np.round(slopes, 2)


def test_the_prior_has_no_say_where_the_shoulder_wrist_axis_is_vertical():
    from armik.kinematics._fast.prior import prior_weight

    # Tilt from the vertical, either way up: none below 10°, all above 25°, a smoothstep between
    # (at the middle, 17.5°, exactly one half).
    for tilt_deg, weight in [(0.0, 0.0), (9.9, 0.0), (17.5, 0.5), (25.1, 1.0), (90.0, 1.0)]:
        t = math.radians(tilt_deg)
        for sign in (-1.0, 1.0):
            wrist = (0.5 * math.sin(t), 0.0, sign * 0.5 * math.cos(t))
            assert prior_weight(wrist) == pytest.approx(weight, abs=1e-12), tilt_deg


def assert_segments(result) -> None:
    points = result.points
    assert np.linalg.norm(points.elbow - points.shoulder) == pytest.approx(BODY.upper_arm_m)
    assert np.linalg.norm(points.wrist - points.elbow) == pytest.approx(BODY.forearm_m)


def test_a_hand_hanging_below_the_shoulder_gets_one_elbow_not_one_per_millimetre():
    # A review found --method human "chaotic" for a hand below the shoulder: targets 2 mm apart
    # put the elbow 145 mm apart, inside the trunk on one side, with ±78° of shoulder rotation.
    prior = load_swivel_prior()
    R = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])
    elbows, rotations = [], []
    for offset in ([0.001, 0, 0], [-0.001, 0, 0], [0, 0.001, 0], [0, -0.001, 0], [0, 0, 0]):
        target = HandTarget(np.array([0.0, 0.0, -0.55]) + offset, R)
        result = solve(target, body=BODY, limits=LIMITS, method="human", prior=prior)
        assert result.converged and LIMITS.check(result.posture).ok
        assert_segments(result)
        np.testing.assert_allclose(result.points.wrist, target.position_m, atol=1e-3)
        elbows.append(result.points.elbow)
        rotations.append(
            abs(math.degrees(joints_from_posture(result.posture)["shoulder_rotation"]))
        )
    spread = max(np.linalg.norm(a - b) for a in elbows for b in elbows)
    assert spread < 0.005, spread
    assert max(rotations) < 5.0, rotations


def test_a_human_sweep_past_the_vertical_moves_the_elbow_smoothly():
    # A hanging hand swung forward about the shoulder's lateral axis, from 10° back through
    # straight below to 40° forward, in 0.5° steps: each step moves the wrist 4.8 mm, so the
    # elbow may move about as much, plus what the prior's pull adds as it fades in; nothing like
    # a swing across the circle.
    prior = load_swivel_prior()
    hanging = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])
    previous = None
    for tilt in np.radians(np.arange(-10.0, 40.01, 0.5)):
        c, s = math.cos(tilt), math.sin(tilt)
        swing = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        target = HandTarget(swing @ np.array([0.01, 0.0, -0.55]), swing @ hanging)
        result = solve(target, body=BODY, limits=LIMITS, method="human", prior=prior)
        assert result.converged
        assert_segments(result)
        if previous is not None:
            assert np.linalg.norm(result.points.elbow - previous) < 0.015, math.degrees(tilt)
        previous = result.points.elbow


def test_a_human_stream_held_under_the_shoulder_does_not_wander_with_the_jitter():
    # A teleop stream of a hanging hand with a tracker's millimetre of jitter: before, each pose
    # drew the elbow a degree towards a swivel that spun with the jitter.
    from armik.kinematics import Solver

    prior = load_swivel_prior()
    R = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])
    stream = Solver(BODY, LIMITS, method="human", prior=prior)
    first = stream.solve(HandTarget(np.array([0.0, 0.0, -0.55]), R))
    rng = np.random.default_rng(7)
    rotations = []
    for _ in range(300):
        wrist = np.array([0.0, 0.0, -0.55]) + rng.uniform(-0.001, 0.001, 3)
        result = stream.update(wrist, R)
        assert result.converged
        rotations.append(math.degrees(joints_from_posture(result.posture)["shoulder_rotation"]))
    start = math.degrees(joints_from_posture(first.posture)["shoulder_rotation"])
    assert max(abs(r - start) for r in rotations) < 1.5, (start, min(rotations), max(rotations))


def test_on_a_pose_no_in_limit_posture_holds_human_keeps_the_wrist_and_the_human_elbow():
    # Where no in-limit posture holds the hand, `human` keeps the wrist as near as the paper's
    # closest answer, then puts the elbow where people do (the prior's swivel, clamped into the
    # limits), then turns the hand as near as the limits allow from there. Before, the prior
    # could only choose among answers within 0.5° of the closest hand turn, and on people
    # scored with a wrist limit fitted without them the elbow went 41-110 mm astray.
    from scipy.spatial.transform import Rotation

    from armik.kinematics.posture import rest_posture
    from armik.kinematics.swivel_prior import prior_weight

    prior = load_swivel_prior()
    rest = forward_kinematics(rest_posture(), BODY)
    start_out = prior.start_of(rest.elbow, rest.wrist)
    arm_m = BODY.upper_arm_m + BODY.forearm_m
    rng = np.random.default_rng(3)
    targets = [
        HandTarget(
            np.array([-0.08075536791998117, 0.46546124330806105, 0.16348753106516908]),
            Rotation.from_quat([0.309019404, 0.775845119, 0.544953469, 0.074813605]).as_matrix(),
        )
    ]
    for _ in range(60):  # random hand poses within reach: many have no in-limit posture
        direction = rng.normal(size=3)
        wrist = direction / np.linalg.norm(direction) * rng.uniform(0.2, 0.55)
        targets.append(HandTarget(wrist, Rotation.random(random_state=rng).as_matrix()))
    compared = nearer = 0
    for target in targets:
        paper = solve(target, body=BODY, limits=LIMITS)
        human = solve(target, body=BODY, limits=LIMITS, method="human", prior=prior)
        if paper.fallback != "closest_in_limits":
            continue
        compared += 1
        assert LIMITS.check(human.posture).ok
        assert human.position_error_m <= paper.position_error_m + 1e-3
        wanted = prior.predict_out_rad(target.position_m, arm_m, start_out)
        if prior_weight(tuple(target.position_m)) < 1.0:
            continue  # near the vertical the prior only pulls part of the way
        off = {
            name: abs(math.remainder(swivel_out_of(r.points.elbow, r.points.wrist) - wanted,
                                     2 * math.pi))
            for name, r in (("human", human), ("paper", paper))
        }  # fmt: skip
        assert off["human"] <= off["paper"] + 1e-6
        nearer += off["human"] < off["paper"] - math.radians(5.0)
    assert compared >= 10 and nearer >= 5, (compared, nearer)


def in_limit_target(rng: np.random.Generator) -> HandTarget:
    """The hand pose of a random in-limit posture (the joint angles drawn in wide boxes)."""
    from armik.kinematics import posture_from_joints

    while True:
        joints = {
            "shoulder_flexion": rng.uniform(-0.5, 2.5), "shoulder_abduction": rng.uniform(-0.3, 1.8),
            "shoulder_rotation": rng.uniform(-1.0, 1.0), "elbow_flexion": rng.uniform(0.1, 2.3),
            "forearm_pronation": rng.uniform(-1.4, 1.2), "wrist_flexion": rng.uniform(-0.8, 0.8),
            "wrist_abduction": rng.uniform(-0.3, 0.3),
        }  # fmt: skip
        posture = posture_from_joints(joints)
        if LIMITS.check(posture).ok:
            points = forward_kinematics(posture, BODY)
            return HandTarget(points.wrist, points.R_shoulder_hand)


def test_a_hint_step_goes_the_way_the_elbows_arc_goes():
    # A review: the step towards a hint went the shortest way round the circle, ran into the near
    # end of the elbow's own arc and stayed there, 412 mm from the hint where a point of the same
    # arc 67 mm away could be reached the other way along it.
    from armik.kinematics import Solver, WangParameters

    rng = np.random.default_rng(11)
    cases = 0
    while cases < 2:
        target = in_limit_target(rng)
        circle, feasible = feasible_scan(target, step_deg=0.5)
        psis = np.array([p for p, _ in feasible])
        if circle.radius_m < 0.1 or len(psis) < 80 or len(psis) > 560:
            continue  # an arc of 40-280°
        steps = np.diff(np.concatenate([psis, psis[:1] + 2 * math.pi]))
        if np.count_nonzero(steps > math.radians(1.0)) != 1:
            continue  # exactly one arc (one gap)
        gap_at = int(np.argmax(steps))
        end, start = psis[gap_at], psis[(gap_at + 1) % len(psis)]  # the arc runs start → end
        gap = steps[gap_at]
        into_gap = max(math.radians(10), gap - math.radians(170))
        if into_gap > gap / 2 - math.radians(10):
            continue
        hint_psi = start - into_gap  # in the gap, nearer the arc's start than its end...
        now = end - math.radians(5)  # ...the elbow near its end: the short way runs into it
        if (hint_psi - now) % (2 * math.pi) >= math.pi:
            continue
        cases += 1
        hint = circle.elbow(hint_psi)
        stream = Solver(
            BODY, LIMITS, posture=posture_on_circle(circle, target.R_shoulder_hand, now),
            params=WangParameters(impose_comfort=False),
        )  # fmt: skip
        for _ in range(300):
            result = stream.solve(target, elbow_hint=hint, hint_step_rad=math.radians(1.5))
        best = min(np.linalg.norm(forward_kinematics(p, BODY).elbow - hint) for _, p in feasible)
        assert result.limits.ok
        assert np.linalg.norm(result.points.elbow - hint) <= best + 2e-3


@pytest.mark.parametrize("outside_deg", [0.1, 0.4])
def test_a_start_a_hair_past_its_arcs_end_is_no_jump_for_the_swivel_fallback(outside_deg):
    # A review: a stream riding the end of a shrinking arc sat 0.09° outside it at the next pose;
    # the exact test flagged a discontinuity for an elbow step of 0.5 mm (and teleop would HOLD).
    from armik.kinematics.fallback import swivel_fallback

    circle, feasible = feasible_scan(FRONT, step_deg=0.05)
    psis = np.array([p for p, _ in feasible])
    steps = np.diff(np.concatenate([psis, psis[:1] + 2 * math.pi]))
    assert steps.max() > math.radians(5)
    end = float(psis[int(np.argmax(steps))])  # an arc's end: the next feasible swivel is far
    start = posture_on_circle(circle, FRONT.R_shoulder_hand, end + math.radians(outside_deg))
    assert not LIMITS.check(start).ok
    answer = swivel_fallback(FRONT, start, BODY, LIMITS, start=start)
    assert answer.kind == "swivel" and not answer.discontinuity
    moved = forward_kinematics(answer.posture, BODY).elbow - forward_kinematics(start, BODY).elbow
    assert np.linalg.norm(moved) < 0.003
    assert LIMITS.check(answer.posture).ok


def leaves_limits(circle, target: HandTarget, psi: float, turn: float) -> bool:
    """Whether the elbow, swivelled by ``turn`` from ``psi``, passes out of the limits."""
    return any(
        not LIMITS.check(posture_on_circle(circle, target.R_shoulder_hand, p)).ok
        for p in np.linspace(psi, psi + turn, 90)
    )


def test_a_stream_hint_naming_the_other_arc_is_a_flagged_jump():
    # A review: `armik solve --path` with a hint over the other feasible arc moved the elbow
    # 109 mm across an out-of-limit stretch in one line, discontinuity false.
    from armik.kinematics import Solver, WangParameters
    from armik.kinematics.fallback import chain_hand
    from armik.kinematics.frames import wrap_angle
    from armik.kinematics.swivel import feasible_arcs

    rng = np.random.default_rng(5)
    while True:
        target = in_limit_target(rng)
        circle = swivel_circle(target.position_m, BODY.upper_arm_m, BODY.forearm_m)
        arcs = feasible_arcs(circle, chain_hand(target.R_shoulder_hand), LIMITS)
        if len(arcs) == 2 and min(a.width_rad for a in arcs) > math.radians(15):
            on_first, on_other = arcs[0].middle_rad, arcs[1].middle_rad
            turn = wrap_angle(on_other - on_first)
            ways = (turn, turn - math.copysign(2 * math.pi, turn))
            if all(leaves_limits(circle, target, on_first, way) for way in ways):
                break  # two arcs: either way round from one middle to the other leaves the limits
    stream = Solver(
        BODY, LIMITS, posture=posture_on_circle(circle, target.R_shoulder_hand, on_first),
        params=WangParameters(impose_comfort=False),
    )  # fmt: skip
    assert not stream.solve(target).discontinuity
    jumped = stream.solve(target, elbow_hint=circle.elbow(on_other))
    assert jumped.converged and jumped.limits.ok and jumped.discontinuity
    assert not stream.solve(target).discontinuity  # and from there it goes on


def test_a_middle_stream_follows_a_hint_and_flags_no_jump_it_did_not_make():
    # A review: each pose's middle answer is the arc's middle afresh, and the hint's step was
    # taken from it, so a held hint never drew the elbow more than 1.5° from the middle (162 mm
    # from the hint); with a hint on every line, `solve --path --method middle` flagged lines
    # whose elbow did not move.
    from armik.kinematics import Solver, WangParameters, posture_from_joints

    posture = posture_from_joints(
        {"shoulder_flexion": 0.9, "shoulder_abduction": 0.3, "elbow_flexion": 1.4}
    )
    points = forward_kinematics(posture, BODY)
    target = HandTarget(points.wrist, points.R_shoulder_hand)
    circle, feasible = feasible_scan(target, step_deg=0.5)
    psis = np.array([p for p, _ in feasible])
    middle_answer = solve(target, body=BODY, limits=LIMITS, method="middle")
    middle_psi = circle.psi_of(middle_answer.points.elbow)
    # an in-limit swivel 40° or more from the middle, reached from it along in-limit swivels
    far = [p for p in psis if abs(wrap(p - middle_psi)) > math.radians(40)]
    far = [p for p in far if not leaves_limits(circle, target, middle_psi, wrap(p - middle_psi))]
    assert far
    hint = circle.elbow(far[0])
    params = WangParameters(impose_comfort=False)
    stream = Solver(BODY, LIMITS, method="middle", params=params)
    for _ in range(100):
        result = stream.solve(target, elbow_hint=hint, hint_step_rad=math.radians(1.5))
        assert result.limits.ok
    assert np.linalg.norm(result.points.elbow - hint) < 0.003
    path = Solver(BODY, LIMITS, method="middle", params=params)
    answers = [path.solve(target, elbow_hint=hint) for _ in range(4)]
    assert [a.discontinuity for a in answers[1:]] == [False, False, False]


def wrap(angle: float) -> float:
    return math.remainder(angle, 2 * math.pi)
