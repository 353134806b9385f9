"""Continuous answers on paths, and the closest in-limit posture when no posture holds the hand.

A path's elbow may only jump when the feasible arc it is on closes, and then the answer says so
(``discontinuity``). Checked on closed hand loops by the elbow's own displacement between
neighbouring targets (geometry), never by the solver's arcs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from armik.config import load_body
from armik.kinematics import HandTarget, StreamingSolver, forward_kinematics, solve, solve_path
from armik.kinematics.fallback import posture_on_circle
from armik.kinematics.swivel import swivel_circle
from armik.teleop.motions import MOTIONS

CONFIG = load_body()
BODY, LIMITS = CONFIG.body, CONFIG.limits
THUMB_UP_POINTING = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0.0]])  # u forward, v up
JUMP_M = 0.10  # neighbours 9 mm apart on the ring: an elbow step this large is a jump


def ring(centre, radius=0.10, n=72):
    cx, cy, cz = centre
    return [
        HandTarget(
            np.array([cx + radius * math.cos(a), cy, cz + radius * math.sin(a)]),
            THUMB_UP_POINTING,
        )
        for a in np.linspace(0, 2 * math.pi, n, endpoint=False)
    ]


@pytest.mark.parametrize("centre", [(0.05, 0.35, -0.15), (0.10, 0.30, -0.10), (0.0, 0.30, 0.0)])
def test_a_closed_loop_never_jumps_silently(centre):
    results = solve_path(ring(centre) * 3, body=BODY, limits=LIMITS)
    elbows = np.array([r.points.elbow for r in results])
    steps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    for k in np.flatnonzero(steps > JUMP_M):
        assert results[k + 1].discontinuity, f"silent jump of {steps[k] * 1e3:.0f} mm at {k + 1}"
    assert all(r.limits.ok for r in results)


#: The second ring: no limit nearby, so the paper's own stream climbs for 10 laps and more.
CLIMBING_RING = (0.10, 0.35, -0.25)


@pytest.mark.parametrize("centre", [(0.05, 0.35, -0.15), CLIMBING_RING])
@pytest.mark.parametrize("method", ["rules", "optimization"])
def test_after_its_first_lap_a_feasible_loop_stays_on_one_arc_without_drift(centre, method):
    # Every target of these rings holds an in-limit posture (arcs of 30° and more). The paper's
    # loop alone drifts lap after lap here (the test below); the anchored stream draws each
    # answer towards the loop's answer from the path's start, a function of the target: after
    # its first lap it repeats, without a jump.
    targets = ring(centre)
    results = solve_path(targets * 4, body=BODY, limits=LIMITS, method=method)
    assert all(r.converged and r.limits.ok for r in results)
    elbows = np.array([r.points.elbow for r in results]).reshape(4, len(targets), 3)
    for lap in (1, 2, 3):
        steps = np.linalg.norm(np.diff(elbows[lap], axis=0), axis=1)
        assert steps.max() < 0.03
        assert not any(
            r.discontinuity for r in results[lap * len(targets) : (lap + 1) * len(targets)]
        )
    assert np.linalg.norm(elbows[3] - elbows[2], axis=1).max() < 1e-4  # periodic
    assert np.linalg.norm(elbows[2] - elbows[1], axis=1).max() < 1e-4


@pytest.mark.parametrize("method", ["rules", "optimization"])
def test_the_papers_own_stream_drifts_on_a_closed_loop_as_section_4_says(method):
    # Wang (1999, §4): the loop "has the property of end-effector trajectory dependence (Klein
    # and Huang, 1983)". With trajectory_dependent=True the stream is the loop alone, each
    # answer from the previous one: on the climbing ring its elbow comes back some 26 mm from
    # where it was a lap before, and higher (docs/interpretations.md §15).
    targets = ring(CLIMBING_RING)
    solver = StreamingSolver(BODY, LIMITS, method=method, trajectory_dependent=True)
    results = solver.solve_path(targets * 4)
    assert all(r.converged and r.limits.ok for r in results)
    elbows = np.array([r.points.elbow for r in results]).reshape(4, len(targets), 3)
    for lap in (1, 2):
        assert np.linalg.norm(elbows[lap + 1] - elbows[lap], axis=1).max() > 0.02
        assert elbows[lap + 1, 0, 2] - elbows[lap, 0, 2] > 0.005


def test_the_anchor_is_the_loops_answer_from_the_paths_start():
    # Once drawn in, a stream's answer at a target is what the one-off solve from the path's
    # start gives that target (without the comfort posture, as every later pose of a path).
    from dataclasses import replace

    targets = ring(CLIMBING_RING)
    results = solve_path(targets * 2, body=BODY, limits=LIMITS, method="rules")
    params = replace(StreamingSolver(BODY, LIMITS).params, impose_comfort=False)
    for k in (72, 90, 108, 126):
        alone = solve(targets[k % 72], body=BODY, limits=LIMITS, method="rules", params=params)
        np.testing.assert_allclose(results[k].points.elbow, alone.points.elbow, atol=1e-9)


def solid_angle_rad(points: list[np.ndarray]) -> float:
    """The oriented solid angle a closed polygon of directions subtends (Van Oosterom–Strackee).

    Summed over the triangles (centroid direction, a, b) of the polygon's edges.
    """
    n = [p / np.linalg.norm(p) for p in points]
    c = sum(n) / np.linalg.norm(sum(n))
    return sum(
        2.0 * math.atan2(float(c @ np.cross(a, b)), 1.0 + c @ a + c @ b + a @ b)
        for a, b in zip(n, n[1:] + n[:1], strict=True)
    )


def test_a_rules_stream_turns_the_elbow_by_the_solid_angle_its_loop_subtends():
    # Eq. 1 turns the upper arm by the minimal rotation that carries the shoulder–wrist direction:
    # a parallel transport, whose turn round a closed loop of directions is the solid angle the
    # loop encloses. Near the target the rules do not pivot, so that is the whole drift.
    targets = ring(CLIMBING_RING)
    omega = solid_angle_rad([t.position_m for t in targets])
    assert math.radians(-7.5) < omega < math.radians(-7.0)  # the ring, seen from the shoulder
    solver = StreamingSolver(BODY, LIMITS, method="rules", trajectory_dependent=True)
    results = solver.solve_path(targets * 4)
    circle = swivel_circle(targets[0].position_m, BODY.upper_arm_m, BODY.forearm_m)
    assert circle is not None
    psi = [circle.psi_of(results[lap * len(targets)].points.elbow) for lap in range(4)]
    for before, after in zip(psi, psi[1:], strict=False):
        turned = math.remainder(after - before, 2.0 * math.pi)
        assert turned == pytest.approx(omega, abs=math.radians(0.1))


@pytest.mark.parametrize("trajectory_dependent", [False, True])
def test_a_stream_over_the_same_loop_agrees_with_the_path(trajectory_dependent):
    targets = ring((0.05, 0.35, -0.15))
    path = StreamingSolver(BODY, LIMITS, trajectory_dependent=trajectory_dependent).solve_path(
        targets * 2
    )
    stream = StreamingSolver(BODY, LIMITS, trajectory_dependent=trajectory_dependent)
    from dataclasses import replace

    stream.solve(targets[0])
    stream.params = replace(stream.params, impose_comfort=False)
    # the teleop loop's way in (arrays, no target built), against the path's (solve)
    streamed = [path[0]] + [
        stream.update(t.position_m, t.R_shoulder_hand) for t in (targets * 2)[1:]
    ]
    for a, b in zip(path, streamed, strict=True):
        assert a.discontinuity == b.discontinuity
        np.testing.assert_allclose(a.points.elbow, b.points.elbow, atol=1e-9)


def wrist_feasible_swivels(target):
    """Swivels at which only the forearm/wrist limits fail (the shoulder is inside), by report."""
    circle = swivel_circle(target.position_m, BODY.upper_arm_m, BODY.forearm_m)
    found = []
    for psi in np.radians(np.arange(-180.0, 180.0, 1.0)):
        report = LIMITS.check(posture_on_circle(circle, target.R_shoulder_hand, float(psi)))
        shoulder = [
            c for c in report.checks if c.name.startswith("shoulder") and c.violation_rad > 0
        ]
        if not shoulder:
            found.append(float(psi))
    return found


def infeasible_targets(count, seed=7):
    """Random hand poses within reach that no in-limit posture holds."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        direction = rng.normal(size=3)
        wrist = direction / np.linalg.norm(direction) * rng.uniform(0.25, 0.52)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        R = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        target = HandTarget(wrist, R)
        result = solve(target, body=BODY, limits=LIMITS)
        if result.fallback == "closest_in_limits":
            out.append((target, result))
    return out


def test_closest_in_limits_is_always_inside_the_limits_and_converged_only_within_tolerance():
    # The hand turned nearest the target inside the limits may come within the 0.5° tolerance
    # where no exact in-limit posture holds it (1 of these 40): then, and only then, converged.
    from armik.kinematics import WangParameters
    from armik.kinematics.frames import angle_between_rotations

    params = WangParameters()
    for target, result in infeasible_targets(40):
        assert result.limits.ok, result.limits.describe()
        reached = forward_kinematics(result.posture, BODY)
        within = (
            np.linalg.norm(reached.wrist - target.position_m) <= params.position_tolerance_m
            and angle_between_rotations(reached.R_shoulder_hand, target.R_shoulder_hand)
            <= params.orientation_tolerance_rad
        )
        assert result.converged == within


def test_closest_in_limits_turns_the_hand_as_near_as_any_in_limit_forearm_and_wrist_would():
    # A review: a hand turned 158° from its target (`human`; 68° `optimization`) where the same
    # shoulder and elbow, with forearm and wrist inside their limits, hold it 13° (26°) off; the
    # review's random sampling found 17° (20°).
    # Checked against 20 000 random in-limit forearm and wrist angles on the answer's own arm.
    from scipy.spatial.transform import Rotation

    from armik.config import load_swivel_prior
    from armik.kinematics import ArmPosture
    from armik.kinematics.frames import angle_between_rotations

    rng = np.random.default_rng(3)
    w, x, y, z = 0.4143, -0.1389, -0.4548, -0.776
    q = Rotation.from_quat([x, y, z, w]).as_matrix()
    target = HandTarget(np.array([0.1679, 0.412, 0.0028]), q)
    pronation = LIMITS.forearm_pronation
    for method, prior in (("optimization", None), ("human", load_swivel_prior())):
        result = solve(target, body=BODY, limits=LIMITS, method=method, prior=prior)
        assert result.fallback == "closest_in_limits" and result.limits.ok
        arm = result.posture
        best = math.pi
        for rho, flexion, abduction in zip(
            rng.uniform(pronation.low_rad, pronation.high_rad, 20_000),
            rng.uniform(-1.6, 1.6, 20_000), rng.uniform(-0.8, 0.8, 20_000), strict=True,
        ):  # fmt: skip
            turned = ArmPosture(arm.R_shoulder_humerus, arm.elbow_flexion_rad, rho, flexion,
                                abduction)  # fmt: skip
            if LIMITS.is_inside(turned):
                best = min(best, angle_between_rotations(turned.R_shoulder_hand(), q))
        assert best < math.radians(30.0)  # the samples do find a near turn
        assert result.orientation_error_rad <= best + math.radians(0.5), (method, best)


def test_closest_in_limits_keeps_the_wrist_where_only_the_hand_must_give():
    checked = 0
    for target, result in infeasible_targets(40, seed=11):
        if wrist_feasible_swivels(target):
            checked += 1
            assert result.position_error_m < 1e-6, result.position_error_m
    assert checked >= 5


@pytest.mark.parametrize("x", [0.0, 0.05, 0.10])
def test_an_overhead_target_is_answered_above_the_shoulder(x):
    up = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], np.cross([0, 0, 1.0], [0, 1.0, 0])])
    result = solve(HandTarget(np.array([x, 0.02, 0.55]), up), body=BODY, limits=LIMITS)
    points = forward_kinematics(result.posture, BODY)
    assert points.wrist[2] > 0.4 and points.elbow[2] > 0.1
    assert result.limits.ok


@pytest.mark.parametrize("centre", [(0.05, 0.35, -0.15), CLIMBING_RING])
def test_human_on_a_closed_loop_repeats_itself_lap_after_lap(centre):
    # The behaviour alone turns the elbow a few degrees a lap (see the xfail above); the human
    # stream draws it towards the prior's swivel, a function of the target: periodic.
    from armik.config import load_swivel_prior

    targets = ring(centre)
    results = solve_path(
        targets * 3, body=BODY, limits=LIMITS, method="human", prior=load_swivel_prior()
    )
    assert all(r.converged and r.limits.ok and not r.discontinuity for r in results)
    elbows = np.array([r.points.elbow for r in results]).reshape(3, len(targets), 3)
    assert np.linalg.norm(elbows[2] - elbows[1], axis=1).max() < 1e-4  # no drift at all
    assert np.linalg.norm(np.diff(elbows[2], axis=0), axis=1).max() < 0.03  # and no jump


def test_a_middle_stream_flags_the_jumps_of_its_arc_middle_and_nothing_else():
    # The middle of the feasible arc jumps when the arc merges with another or splits: before,
    # a stream's elbow moved 76 and 83 mm in one pose with discontinuity false.
    hand = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
    stream = StreamingSolver(BODY, LIMITS, method="middle")
    elbows, flags = [], []
    for k in range(200):  # the README's stream: the hand 1.1 mm a pose
        result = stream.update(np.array([0.0, 0.245 - 0.0005 * k, -0.001 * k]), hand)
        elbows.append(result.points.elbow)
        flags.append(result.discontinuity)
    steps = np.linalg.norm(np.diff(np.array(elbows), axis=0), axis=1)
    jumps = np.flatnonzero(steps > 0.03) + 1
    assert len(jumps) >= 2 and all(flags[k] for k in jumps)
    assert sum(flags) == len(jumps)  # a smooth step is never flagged
    smooth = StreamingSolver(BODY, LIMITS, method="middle")
    poses = [MOTIONS["figure8"].pose_at(k / 100.0) for k in range(300)]
    assert not any(smooth.update(p.position_m, p.R_body_hand).discontinuity for p in poses[1:])


def slerped_path(p0, p1, q0_xyzw, q1_xyzw, n=200):
    """``n`` hand poses on the segment p0 → p1, the hand turning along the slerp q0 → q1."""
    from scipy.spatial.transform import Rotation, Slerp

    turn = Slerp([0.0, 1.0], Rotation.from_quat([q0_xyzw, q1_xyzw]))
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    return [HandTarget(p0 + (p1 - p0) * t, turn([t]).as_matrix()[0]) for t in np.linspace(0, 1, n)]


def unflagged_leaps(targets, results, leap_m=0.03):
    """Poses whose elbow or wrist moved more than ``leap_m`` from the last, unflagged (geometry)."""
    elbows = np.array([r.points.elbow for r in results])
    wrists = np.array([r.points.wrist for r in results])
    moved = np.maximum(
        np.linalg.norm(np.diff(elbows, axis=0), axis=1),
        np.linalg.norm(np.diff(wrists, axis=0), axis=1),
    )
    return [
        (k + 1, round(float(moved[k]) * 1e3))
        for k in np.flatnonzero(moved > leap_m)
        if results[k + 1].fallback is not None and not results[k + 1].discontinuity
    ]


#: A reviewer's path: the hand 2 mm a pose past the chest, no in-limit posture holding it for
#: dozens of poses. A `human` stream's elbow leapt 527 mm across the circle at pose 52, unflagged.
PAST_THE_CHEST = (
    (-0.0081, 0.2211, -0.1459), (-0.0279, 0.0276, 0.0159),
    (-0.2559, 0.5983, 0.1788, -0.7379), (-0.5817, 0.5169, 0.5885, 0.2194),
)  # fmt: skip


@pytest.mark.parametrize("method", ["human", "optimization", "rules"])
def test_a_stream_past_the_chest_flags_every_leap_where_it_happens(method):
    from armik.config import load_swivel_prior

    targets = slerped_path(*PAST_THE_CHEST)
    prior = load_swivel_prior() if method == "human" else None
    results = solve_path(targets, body=BODY, limits=LIMITS, method=method, prior=prior)
    assert sum(r.fallback == "closest_in_limits" for r in results) > 20
    assert unflagged_leaps(targets, results) == []
    assert all(r.limits.ok for r in results)


def random_segments(count, seed):
    """Straight hand paths between random points 0.2-0.5 m from the shoulder, hands turning."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    for _ in range(count):
        ends = rng.normal(size=(2, 3))
        ends *= rng.uniform(0.2, 0.5, size=(2, 1)) / np.linalg.norm(ends, axis=1)[:, None]
        q = Rotation.random(2, random_state=int(rng.integers(1_000_000_000))).as_quat()
        yield slerped_path(ends[0], ends[1], q[0], q[1])


@pytest.mark.parametrize("method", ["human", "optimization"])
def test_streams_through_unreachable_stretches_never_leap_silently(method):
    # Closest-in-limits answers, pose after pose, 2-4 mm apart: before, 10-11 of 25 such paths
    # had a fallback answer whose elbow or wrist moved 25-57 mm in one pose, unflagged; these
    # are four of them (all 25 take a minute).
    from armik.config import load_swivel_prior

    prior = load_swivel_prior() if method == "human" else None
    leaps = {}
    for k, targets in enumerate(random_segments(20, seed=0)):
        if k not in (4, 15, 18, 19):
            continue
        results = solve_path(targets, body=BODY, limits=LIMITS, method=method, prior=prior)
        found = unflagged_leaps(targets, results)
        if found:
            leaps[k] = found
    assert leaps == {}


def test_the_prior_adds_no_leap_to_a_stream_past_the_chest():
    # Where no in-limit posture holds the hand, a `human` stream still moves its elbow at most a
    # step a pose towards the prior: its answer at pose 52 had gone straight to the prior's
    # swivel, 527 mm away, while the optimisation stream it refines stayed put until pose 55.
    from armik.config import load_swivel_prior

    # Since `human` goes on from its own last elbow there (not from the optimisation answer's,
    # which leaps 400-500 mm twice on this path), it leaps less often than the stream it refines.
    targets = slerped_path(*PAST_THE_CHEST)
    human = solve_path(targets, body=BODY, limits=LIMITS, method="human", prior=load_swivel_prior())
    paper = solve_path(targets, body=BODY, limits=LIMITS, method="optimization")
    assert unflagged_leaps(targets, human) == []
    assert 0 < sum(r.discontinuity for r in human) < sum(r.discontinuity for r in paper)
    elbows = np.array([r.points.elbow for r in human])
    steps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    assert max(s for k, s in enumerate(steps) if not human[k + 1].discontinuity) < 0.03


def test_closest_in_limits_turns_the_hand_least_among_postures_that_hold_the_wrist_as_near():
    # A review: on 272 random poses no in-limit posture holds, another method's in-limit answer
    # held the wrist as near and turned the hand less in 33 (118° against 95°, say): the ranking
    # by violation only stands in for the errors. It now measures its best candidates.
    from scipy.spatial.transform import Rotation

    from armik.config import load_swivel_prior

    prior = load_swivel_prior()
    rng = np.random.default_rng(12)
    cases = dominated = 0
    for i in range(150):
        target = HandTarget(
            rng.normal(0, 0.3, 3), Rotation.random(random_state=100 + i).as_matrix()
        )
        answers = {
            m: solve(target, body=BODY, limits=LIMITS, method=m, prior=prior)
            for m in ("optimization", "rules", "middle", "human")
        }
        fallback = answers["optimization"]
        if fallback.fallback != "closest_in_limits":
            continue
        cases += 1
        errors = {}
        for m, r in answers.items():  # the errors from the answers' own points, not their report
            assert r.limits.ok
            wrist = float(np.linalg.norm(r.points.wrist - target.position_m))
            turn = Rotation.from_matrix(r.points.R_shoulder_hand.T @ target.R_shoulder_hand)
            errors[m] = (wrist, math.degrees(turn.magnitude()))
        mine = errors["optimization"]
        dominated += any(w <= mine[0] + 1e-5 and t < mine[1] - 2.0 for w, t in errors.values())
    assert cases > 100
    assert dominated <= 3, (dominated, cases)


def behind_the_hip(n=600):
    """A reviewer's path: the hand hanging (fingers down, thumb forward), the wrist sliding from
    beside the hip to behind it, 0.4-1.4 mm a pose."""
    hanging = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)
    return [
        HandTarget(np.array([0.1 * math.cos(a) - 0.05, -0.25 * math.sin(a) + 0.05, -0.45]), hanging)
        for a in np.linspace(0.0, 1.6, n)
    ]


@pytest.mark.parametrize("method", ["human", "optimization", "rules"])
def test_where_the_answers_arc_closes_the_elbow_moves_on_only_with_the_flag(method):
    # The behavioural answer sat on a feasible arc 0.6° wide, closing between the shoulder cone
    # and the axial-rotation limit; the human step's search of the circle no longer found that
    # arc and took the nearest other one: the elbow leapt 118 mm in one pose, converged, with
    # discontinuity false.
    from armik.config import load_swivel_prior

    targets = behind_the_hip()
    prior = load_swivel_prior() if method == "human" else None
    results = solve_path(targets, body=BODY, limits=LIMITS, method=method, prior=prior)
    elbows = np.array([r.points.elbow for r in results])
    steps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    silent = [(k + 1, round(steps[k] * 1e3)) for k in np.flatnonzero(steps > 0.03)
              if not results[k + 1].discontinuity]  # fmt: skip
    assert silent == []
    assert all(r.limits.ok for r in results)


@pytest.mark.parametrize("method", ["human", "optimization", "middle", "rules"])
def test_pushed_past_full_reach_the_rotation_and_pronation_keep_their_split(method):
    # A review: the hand pointing forward, the wrist pushed 0.50 → 0.575 m out; where the arm
    # went straight, humeral rotation and pronation (one axis then: only their sum is fixed)
    # leapt about 50° each, in opposite ways, in one pose, unflagged. The points never moved,
    # the servos would have. Read from the joint angles themselves.
    from armik.config import load_swivel_prior
    from armik.kinematics import joints_from_posture

    forward = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
    targets = [HandTarget(np.array([0.1, r, -0.05]), forward) for r in np.linspace(0.5, 0.575, 100)]
    prior = load_swivel_prior() if method == "human" else None
    results = solve_path(targets, body=BODY, limits=LIMITS, method=method, prior=prior)
    joints = np.degrees([list(joints_from_posture(r.posture).values()) for r in results])
    steps = np.abs(np.diff(joints, axis=0))
    rotation, pronation = steps[:, 2], steps[:, 4]
    assert rotation.max() < 5.0 and pronation.max() < 5.0
    assert all(r.limits.ok for r in results)


def joint_leaps_deg(results, joints=(2, 4)):
    """The largest step of shoulder rotation and forearm pronation between answers, degrees."""
    from armik.kinematics import joints_from_posture

    angles = np.degrees([list(joints_from_posture(r.posture).values()) for r in results])
    return float(np.abs(np.diff(angles, axis=0))[:, list(joints)].max())


def test_the_teleop_human_cycle_keeps_a_straight_arms_split_too():
    # A review: Solver.update (the teleop loop's cycle, compiled) still read a straight arm's
    # swivel off its elbow: rotation 3.8 -> 62 and pronation -3.8 -> -62 in one pose, unflagged.
    from armik.config import load_swivel_prior

    forward = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
    stream = StreamingSolver(BODY, LIMITS, method="human", prior=load_swivel_prior())
    results = [
        stream.update(np.array([0.1, r, -0.05]), forward) for r in np.linspace(0.5, 0.575, 100)
    ]
    assert joint_leaps_deg(results) < 5.0


@pytest.mark.parametrize("method", ["optimization", "rules", "middle"])
def test_a_hand_sweeping_past_full_reach_at_a_centimetre_a_pose_keeps_the_split(method):
    # A review: the straight start arm pointing a degree off the next target's axis is more
    # than 5 mm off it, so its elbow was read again: rotation and pronation swapped 81 degrees.
    forward = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
    targets = [
        HandTarget(0.6 * np.array([math.sin(a), math.cos(a), -0.08]), forward)
        for a in np.linspace(-0.3, 0.3, 30)
    ]  # 12.4 mm a pose, all past the arm's 0.57 m
    results = solve_path(targets, body=BODY, limits=LIMITS, method=method)
    assert joint_leaps_deg(results) < 5.0
    assert all(r.limits.ok for r in results)


def test_a_middle_stream_at_full_reach_flags_no_jump_it_did_not_make():
    # A review: at full reach the middle stream's jump check read the elbow's swivel, which is
    # noise there, and flagged 395 of 399 poses moving 0.45 mm: the teleop loop would hold.
    forward = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float)
    stream = StreamingSolver(BODY, LIMITS, method="middle")
    results = [
        stream.update(np.array([0.1, r, -0.05]), forward) for r in np.linspace(0.56, 0.6, 120)
    ]
    elbows = np.array([r.points.elbow for r in results])
    steps = np.linalg.norm(np.diff(elbows, axis=0), axis=1)
    flagged = [k for k, r in enumerate(results[1:], start=1) if r.discontinuity]
    assert all(steps[k - 1] > 0.01 for k in flagged), [(k, steps[k - 1]) for k in flagged]
