"""`armik.solve` and `armik.Solver` at the door: what a newcomer passes, and what comes back."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import armik
from armik.config import load_body
from armik.errors import InputError

TARGET = [0.05, 0.35, -0.15]
HAND = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]
SHIPPED = load_body()


def test_a_scipy_rotation_is_the_same_hand_frame_as_its_matrix():
    by_matrix = armik.solve(TARGET, HAND)
    by_rotation = armik.solve(TARGET, Rotation.from_matrix(HAND))
    np.testing.assert_allclose(by_rotation.points.elbow, by_matrix.points.elbow, atol=1e-12)
    assert by_rotation.converged


@pytest.mark.parametrize(
    ("call", "says"),
    [
        (lambda: armik.solve(TARGET, HAND, start=[0.0] * 7), "start posture must be ArmPosture"),
        (lambda: armik.solve(TARGET, HAND, body={"upper_arm_m": 0.3}), "body must be ArmBody"),
        (lambda: armik.solve(TARGET, HAND, limits={}), "limits must be JointLimits"),
        (lambda: armik.solve(TARGET, HAND, method="human", prior="x"), "prior must be"),
        (lambda: armik.Solver(SHIPPED.limits, SHIPPED.body), "body must be ArmBody"),
        (lambda: armik.Solver(SHIPPED.body, SHIPPED.limits).solve(np.array(TARGET)), "HandTarget"),
    ],
    ids=["joints as start", "dict body", "dict limits", "str prior", "swapped", "array target"],
)
def test_a_wrong_type_is_an_input_error_saying_what_to_pass(call, says):
    # Before, each ended deep inside as an AttributeError or TypeError.
    with pytest.raises(InputError, match=says) as info:
        call()
    assert "make one with" in str(info.value) or "update" in str(info.value)


def test_a_matrix_rounded_to_four_decimals_is_taken_as_its_rotation_as_the_cli_does():
    exact = Rotation.from_euler("xyz", [-80, 10, 95], degrees=True).as_matrix()
    rounded = np.round(exact, 4)  # orthonormal to about 1e-4: refused before
    a, b = armik.solve(TARGET, exact), armik.solve(TARGET, rounded)
    np.testing.assert_allclose(b.points.elbow, a.points.elbow, atol=1e-3)
    with pytest.raises(InputError, match="not a rotation"):
        armik.solve(TARGET, exact * 1.01)  # 1 % off: no rounding does that


def test_solve_path_is_at_the_front_door_with_the_shipped_defaults():
    # A review: the docs' solve_path was only at armik.kinematics; armik.solve_path was missing.
    import math

    import numpy as np

    import armik
    from armik.config import load_body
    from armik.kinematics import HandTarget, solve_path

    R = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0.0]])
    poses = [([0.05 + 0.01 * k, 0.35, -0.15], R) for k in range(5)]
    results = armik.solve_path(poses, method="human")
    body = load_body()
    expected = solve_path(
        [HandTarget(np.array(p), R) for p, _ in poses], body=body.body, limits=body.limits,
        method="human", prior=armik.api.load_swivel_prior(),
    )  # fmt: skip
    assert len(results) == 5 and all(r.converged for r in results)
    for got, want in zip(results, expected, strict=True):
        np.testing.assert_allclose(got.points.elbow, want.points.elbow, atol=1e-12)
    for (position, _), result in zip(poses, results, strict=True):
        assert np.linalg.norm(result.points.wrist - position) < 1e-3  # the hand is where asked
        assert math.isclose(np.linalg.norm(result.points.elbow), body.body.upper_arm_m)
    with pytest.raises(armik.errors.InputError, match="pose 1"):
        armik.solve_path([poses[0], ([0.0, 0.3], R)])


def test_a_matrix_printed_to_three_decimals_is_taken_and_a_bad_one_names_the_tolerance():
    # A review: 77 of 300 random rotations rounded to 3 decimals were refused ("error 0.0011 >
    # 1e-06") by an API that promised to take rounding; a tracker printing 3 decimals stopped.
    from scipy.spatial.transform import Rotation

    for seed in range(60):
        exact = Rotation.random(random_state=seed).as_matrix()
        a, b = armik.solve(TARGET, exact), armik.solve(TARGET, np.round(exact, 3))
        np.testing.assert_allclose(b.points.wrist, a.points.wrist, atol=2e-3)
    with pytest.raises(InputError, match=r"0\.03; rounding stays within 0\.01"):
        armik.solve(TARGET, np.eye(3) * 1.01)


def test_a_hand_target_and_a_stream_take_three_decimals_as_armik_solve_does():
    # A review: armik.solve took a matrix printed to 3 decimals, HandTarget and Solver.update
    # refused it ("0.0003 > 1e-06"), so the README's tracker stream stopped on tracker data.
    from scipy.spatial.transform import Rotation

    body = load_body()
    stream = armik.Solver(body.body, body.limits)
    for seed in range(20):
        exact = Rotation.random(random_state=seed).as_matrix()
        rounded = np.round(exact, 3)
        target = armik.HandTarget(TARGET, rounded)
        np.testing.assert_allclose(target.R_shoulder_hand @ target.R_shoulder_hand.T, np.eye(3),
                                   atol=1e-12)  # fmt: skip
        assert np.abs(target.R_shoulder_hand - exact).max() < 2e-3
        result = stream.update(np.asarray(TARGET, float), rounded)
        assert result.position_error_m < 1e-3 or result.fallback
    with pytest.raises(InputError, match="not a rotation"):
        armik.HandTarget(TARGET, np.diag([1.0, 1.0, -1.0]))  # a mirror is no rounding


def test_empty_params_and_no_poses_are_one_line_errors():
    with pytest.raises(InputError, match="params must be WangParameters"):
        armik.solve(TARGET, np.eye(3)[:, [2, 0, 1]], params={})
    with pytest.raises(InputError, match="poses must be a list"):
        armik.solve_path(None)


def test_every_public_name_is_there_but_import_armik_loads_no_solver():
    # Every command imports `armik` first; a Ctrl-C while it loaded numpy and the solver (a third
    # of a second, before the command line's handlers) printed a traceback.
    import subprocess
    import sys

    probe = (
        "import sys, armik, armik.cli\n"
        "print(sorted(m for m in ('numpy', 'scipy', 'numba', 'armik.kinematics') if m in sys.modules))\n"
        "print(all(getattr(armik, name) is not None for name in armik.__all__))\n"
        "print(sorted(set(armik.__all__) - set(dir(armik))))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert out[:3] == ["[]", "True", "[]"]
    assert armik.Solver is armik.kinematics.solver.Solver
    with pytest.raises(AttributeError, match="no attribute 'Solvr'"):
        armik.Solvr  # noqa: B018


@pytest.mark.parametrize(("elbow_deg", "refused"), [(200.0, True), (-50.0, True), (-5.0, False)])
def test_a_start_no_arm_can_take_is_refused_a_little_hyperextension_is_not(elbow_deg, refused):
    # A review: an elbow bent 200° (or hyperextended 50°) as the start gave an answer, and not
    # the one a 142° start gives, without a word.
    from armik.kinematics.posture import posture_from_joints

    start = posture_from_joints({"elbow_flexion": np.radians(elbow_deg)})
    if refused:
        with pytest.raises(InputError, match="elbow_flexion .* is no arm's"):
            armik.solve(TARGET, HAND, start=start)
    else:
        assert armik.solve(TARGET, HAND, start=start).converged


def test_a_rigs_own_start_is_taken_as_it_is_and_a_path_line_start_is_checked(monkeypatch, capsys):
    # The teleop loop starts its stream from the rig's reading, whose range is the rig's: a
    # wide-range elbow reading -30° must not stop a session. A typed start is checked, on a
    # `--path` line as on a one-off solve.
    import io

    from armik.cli import main
    from armik.kinematics.posture import posture_from_joints

    reading = posture_from_joints({"elbow_flexion": np.radians(-30.0)})
    stream = armik.Solver(SHIPPED.body, SHIPPED.limits, posture=reading)
    stream.reset(reading)
    stream.posture = reading  # the loop's hint cycle starts from the rig's posture so
    hinted = stream.solve(armik.HandTarget(np.array(TARGET), np.array(HAND, float)),
                          elbow_hint=np.array([0.1, 0.1, -0.25]), hint_step_rad=0.03)  # fmt: skip
    assert hinted.limits.ok
    line = (
        '{"position": [0, 0.245, 0], "orientation": {"matrix": [[0,0,1],[1,0,0],[0,1,0]]}, '
        '"start": {"joints_deg": {"elbow_flexion": 200}}}\n'
    )
    monkeypatch.setattr("sys.stdin", io.StringIO(line))
    assert main(["solve", "--path"]) == 2
    assert "elbow_flexion 200.0° is no arm's" in capsys.readouterr().err


@pytest.mark.parametrize("step", [-0.1, 0.0, float("nan"), float("inf"), True, "0.1"])
def test_a_hint_step_that_is_no_positive_number_is_refused(step):
    # A review: -0.1 moved the elbow away from the hint (119.5 -> 122.1 mm; +0.1: 97.1 mm).
    stream = armik.Solver(SHIPPED.body, SHIPPED.limits)
    target = armik.HandTarget(np.array(TARGET), np.eye(3)[:, [2, 0, 1]])
    with pytest.raises(InputError, match="hint_step_rad must be a positive number"):
        stream.solve(target, elbow_hint=np.array([0.1, 0.1, -0.25]), hint_step_rad=step)


@pytest.mark.parametrize("hint", [[0.1, float("nan"), -0.25], [0.1, 0.1], "elbow"])
def test_a_bad_hint_leaves_the_solver_as_it_was(hint):
    # A review: the start was taken and the loop run before the hint was checked, so the next
    # solve went on from the refused call's start.
    stream = armik.Solver(SHIPPED.body, SHIPPED.limits)
    target = armik.HandTarget(np.array(TARGET), np.eye(3)[:, [2, 0, 1]])
    before = stream.solve(target)
    elsewhere = armik.solve(
        [0.2, 0.2, -0.3], np.eye(3)[:, [2, 0, 1]], body=SHIPPED.body, limits=SHIPPED.limits
    ).posture
    with pytest.raises(InputError):
        stream.solve(target, elsewhere, elbow_hint=hint)
    assert stream.posture is before.posture
    again = stream.solve(target)
    assert np.allclose(again.points.elbow, before.points.elbow, atol=1e-9)


def test_the_subpackages_are_attributes_of_a_plain_import_armik():
    # A review: `import armik; armik.kinematics` raised AttributeError in a fresh process.
    import subprocess
    import sys

    code = (
        "import armik; print(armik.kinematics.Solver.__name__, armik.errors.InputError.__name__,"
        " armik.config.load_body.__name__, 'kinematics' in dir(armik))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["Solver", "InputError", "load_body", "True"]
