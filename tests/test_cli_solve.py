"""`armik solve`: the JSON Lines contract of the README, and its one-line input errors."""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from armik.cli import main
from armik.kinematics._fast import jit

CYLINDER = {
    "position": [0.0, 0.245, 0.0],
    "orientation": {"matrix": [[0, 0, 1], [1, 0, 0], [0, 1, 0]]},
}


def run(monkeypatch, capsys, lines, *args):
    monkeypatch.setattr(sys, "stdin", io.StringIO("".join(line + "\n" for line in lines)))
    code = main(["solve", *args])
    captured = capsys.readouterr()
    return code, [json.loads(line) for line in captured.out.splitlines()], captured.err


def test_solve_reaches_the_target_and_reports_every_field(monkeypatch, capsys):
    code, results, err = run(monkeypatch, capsys, [json.dumps(CYLINDER)])
    assert code == 0 and err == ""
    (result,) = results
    assert set(result) >= {
        "converged", "method", "iterations", "position_error_mm", "orientation_error_deg",
        "limits_ok", "joints_deg", "points_m", "hand_matrix",
    }  # fmt: skip
    assert result["converged"] and result["limits_ok"] and result["method"] == "optimization"
    assert list(result["joints_deg"]) == [
        "shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion",
        "forearm_pronation", "wrist_flexion", "wrist_abduction",
    ]  # fmt: skip
    points = result["points_m"]
    assert np.allclose(points["wrist"], CYLINDER["position"], atol=1e-3)
    assert np.linalg.norm(points["elbow"]) == pytest.approx(0.30, abs=1e-6)
    assert np.allclose(result["hand_matrix"], CYLINDER["orientation"]["matrix"], atol=0.01)


def azimuth_sweep() -> list[str]:
    """The hand at 0.45 m, thumb up, swept 10° a line from straight ahead round to behind."""
    lines = []
    for azimuth in np.radians(np.arange(0.0, 271.0, 10.0)):
        s, c = math.sin(azimuth), math.cos(azimuth)
        matrix = [[s, 0.0, c], [c, 0.0, -s], [0.0, 1.0, 0.0]]
        position = [0.45 * s, 0.45 * c, -0.135]
        lines.append(json.dumps({"position": position, "orientation": {"matrix": matrix}}))
    return lines


@pytest.mark.parametrize("method", ["optimization", "rules", "middle", "human"])
def test_a_path_says_where_its_elbow_jumps(monkeypatch, capsys, method):
    # A review: with --path --method middle the elbow jumped 263 mm between two lines of this
    # sweep (the hand behind the body, no in-limit posture) with "discontinuity": false. --path
    # solved each line on its own from the last answer, so middle's stream check never ran.
    code, results, _ = run(monkeypatch, capsys, azimuth_sweep(), "--path", "--method", method)
    assert code == 0 and len(results) == 28
    for before, after in zip(results, results[1:], strict=False):
        moved = np.linalg.norm(np.subtract(after["points_m"]["elbow"], before["points_m"]["elbow"]))
        if moved > 0.15:  # the wrist moves 78 mm a line: an elbow 150 mm away has jumped
            assert after["discontinuity"], (method, moved)


@pytest.mark.parametrize("side", ["right", "left"])
def test_written_joint_angles_read_back_inside_the_limits_the_answer_holds(
    monkeypatch, capsys, side
):
    # Rounded to 4 decimals, an answer on a limit read back 1e-6 rad outside it (a user's check
    # of the printed angles disagreed with limits_ok on 4 of 10 answers).
    from armik.config import load_body
    from armik.kinematics.posture import posture_from_joints

    lines = azimuth_sweep()
    code, results, err = run(monkeypatch, capsys, lines, "--method", "human", "--side", side)
    assert code == 0, err
    limits = load_body().limits
    held = [r for r in results if r["limits_ok"]]
    assert len(held) >= 20  # the sweep's answers are mostly in limits, many on one
    for result in held:
        joints = {name: math.radians(deg) for name, deg in result["joints_deg"].items()}
        assert limits.check(posture_from_joints(joints)).ok, result["joints_deg"]
    assert sum(len(str(d).split(".")[-1]) <= 4 for r in held for d in r["joints_deg"].values())


def test_quaternion_orders_and_methods(monkeypatch, capsys):
    # Hand frame of CYLINDER as quaternions: rotation taking I to [[0,0,1],[1,0,0],[0,1,0]].
    half = 0.5
    wxyz = {
        "position": CYLINDER["position"],
        "orientation": {"quat_wxyz": [half, half, half, half]},
    }
    xyzw = {
        "position": CYLINDER["position"],
        "orientation": {"quat_xyzw": [half, half, half, half]},
    }
    for method in ("optimization", "rules", "middle"):
        code, results, _ = run(
            monkeypatch, capsys, [json.dumps(wxyz), json.dumps(xyzw)], "--method", method
        )
        assert code == 0
        assert all(r["converged"] and r["method"] == method for r in results)
        assert np.allclose(results[0]["hand_matrix"], results[1]["hand_matrix"], atol=1e-6)


def test_start_as_joints_or_geometry_and_per_line_body(monkeypatch, capsys):
    lines = [
        json.dumps({**CYLINDER, "start": {"joints_deg": {"shoulder_abduction": 90}}}),
        json.dumps(
            {**CYLINDER, "start": {"elbow": [0, 0, -0.3], "wrist": [0, 0.27, -0.3],
                                   "hand_matrix": [[0, 0, 1], [1, 0, 0], [0, 1, 0]]}}
        ),
        json.dumps({**CYLINDER, "body": {"upper_arm_m": 0.33, "forearm_m": 0.29}}),
    ]  # fmt: skip
    code, results, _ = run(monkeypatch, capsys, lines)
    assert code == 0 and results[0]["converged"] and results[1]["converged"]
    assert results[2]["limits_ok"]  # a longer arm folds more for the same target
    assert np.linalg.norm(results[2]["points_m"]["elbow"]) == pytest.approx(0.33, abs=1e-6)
    forearm = np.subtract(results[2]["points_m"]["wrist"], results[2]["points_m"]["elbow"])
    assert np.linalg.norm(forearm) == pytest.approx(0.29, abs=1e-6)


def test_left_side_mirrors_the_target(monkeypatch, capsys):
    left = CYLINDER  # u and v have no lateral part: the mirrored hand frame is the same matrix
    code, results, _ = run(monkeypatch, capsys, [json.dumps(left)], "--side", "left")
    assert code == 0
    code, right, _ = run(monkeypatch, capsys, [json.dumps(CYLINDER)])
    assert results[0]["converged"]
    elbow_left, elbow_right = results[0]["points_m"]["elbow"], right[0]["points_m"]["elbow"]
    assert elbow_left == pytest.approx([-elbow_right[0], elbow_right[1], elbow_right[2]], abs=1e-6)
    assert results[0]["joints_deg"] == right[0]["joints_deg"]


def test_unreachable_target_still_answers(monkeypatch, capsys):
    far = {"position": [0.0, 1.0, 0.0], "orientation": CYLINDER["orientation"]}
    code, results, _ = run(monkeypatch, capsys, [json.dumps(far)])
    assert code == 0
    assert results[0]["converged"] is False and results[0]["limits_ok"] is True


def test_ergonomics_fields(monkeypatch, capsys):
    code, results, _ = run(monkeypatch, capsys, [json.dumps(CYLINDER)], "--ergonomics")
    assert code == 0
    assert {"rula", "reba"} <= set(results[0]["ergonomics"])


def test_ergonomics_of_raised_arms_a_hair_behind_the_frontal_plane(monkeypatch, capsys):
    # A review: these read as extension (flexion −132°, −90°; RULA upper arm 2 and 3) because
    # the humerus lay a little behind the frontal plane: extension had been sin φ < 0.
    overhead = {
        "position": [0.3, -0.05, 0.45],
        "orientation": {"matrix": [[0, 0, -1], [0, 1, 0], [1, 0, 0]]},
    }
    sideways = {"position": [0.57, 0, 0], "orientation": {"matrix": np.eye(3).tolist()}}
    lines = [json.dumps(overhead), json.dumps(sideways)]
    code, results, _ = run(monkeypatch, capsys, lines, "--ergonomics")
    assert code == 0
    up, side = (r["ergonomics"] for r in results)
    assert up["posture"]["plane_of_elevation_deg"] < -20.0  # behind, but above the shoulder
    assert up["upper_arm_flexion_deg"] == pytest.approx(up["posture"]["elevation_deg"])
    assert up["upper_arm_flexion_deg"] > 90.0
    assert (up["rula"]["upper_arm"], up["reba"]["upper_arm"]) == (4, 4)  # > 90°, abduction < 45°
    assert side["upper_arm_flexion_deg"] == pytest.approx(90.0, abs=1e-3)
    assert side["upper_arm_abduction_deg"] == pytest.approx(90.0, abs=1e-3)
    assert (side["rula"]["upper_arm"], side["reba"]["upper_arm"]) == (4, 4)  # 45–90° 3, abducted +1


BAD_LINES = {
    "not_json": ("{oops", "line 2: message: not valid JSON"),
    "missing_orientation": ('{"position": [0, 0.3, 0]}', "line 2: orientation: missing"),
    "non_numeric": ('{"position": [0, "a", 0], "orientation": {"quat_wxyz": [1, 0, 0, 0]}}', "position"),
    "nan": ('{"position": [0, NaN, 0], "orientation": {"quat_wxyz": [1, 0, 0, 0]}}', "NaN"),
    "zero_quaternion": ('{"position": [0, 0.3, 0], "orientation": {"quat_wxyz": [0, 0, 0, 0]}}', "zero quaternion"),
    "not_orthonormal": ('{"position": [0, 0.3, 0], "orientation": {"matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}}', "not a rotation"),
    "unknown_joint": ('{"position": [0, 0.3, 0], "orientation": {"quat_wxyz": [1, 0, 0, 0]}, "start": {"joints_deg": {"knee": 3}}}', "knee"),
    "huge_integer": ('{"position": [1' + "0" * 400 + ', 0.3, 0], "orientation": {"quat_wxyz": [1, 0, 0, 0]}}', "too large"),
    "negative_body": ('{"position": [0, 0.3, 0], "orientation": {"quat_wxyz": [1, 0, 0, 0]}, "body": {"upper_arm_m": -1}}', "body.upper_arm_m"),
}  # fmt: skip


@pytest.mark.parametrize(("line", "expected"), BAD_LINES.values(), ids=BAD_LINES.keys())
def test_bad_input_exits_2_with_one_line_naming_the_line(monkeypatch, capsys, line, expected):
    code, results, err = run(monkeypatch, capsys, [json.dumps(CYLINDER), line])
    assert code == 2
    assert len(results) == 1  # the good first line was answered before the bad one
    assert len(err.strip().splitlines()) == 1
    assert expected in err and "Traceback" not in err
    assert jit.defer_loading(False) is False  # the caller's setting is back, even after an error


def test_the_installed_command_runs_without_traceback(tmp_path):
    targets = tmp_path / "targets.jsonl"
    targets.write_text(json.dumps(CYLINDER) + "\n" + "[1, 2]\n")
    done = subprocess.run(
        [sys.executable, "-m", "armik.cli", "solve", str(targets)],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert done.returncode == 2
    assert len(done.stdout.splitlines()) == 1
    assert "line 2" in done.stderr and "Traceback" not in done.stderr
    missing = subprocess.run(
        [sys.executable, "-m", "armik.cli", "solve", str(tmp_path / "nope.jsonl")],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert missing.returncode == 2 and "cannot read" in missing.stderr
    assert math.isfinite(json.loads(done.stdout)["position_error_mm"])


_WITHOUT_NUMBA = """
import sys
if sys.argv[1] == "missing":
    sys.modules["numba"] = None  # import numba -> ImportError
else:
    class Broken:  # import numba -> OSError, as when llvmlite's library fails to load
        def find_spec(self, name, path=None, target=None):
            if name == "numba" or name.startswith("numba."):
                raise OSError("libllvmlite.so: cannot open shared object file")
    sys.meta_path.insert(0, Broken())
import armik.cli as cli
cli.SOLVE_PYTHON_BUDGET_S = 0  # load numba from the first line (a short job would not)
sys.exit(cli.main(["solve", "-"]))
"""


@pytest.mark.parametrize("numba", ["missing", "broken"])
def test_solve_without_a_working_numba_answers_in_python(numba):
    env = {k: v for k, v in os.environ.items() if k != "ARMIK_JIT"}  # numba wanted, not found
    done = subprocess.run(
        [sys.executable, "-c", _WITHOUT_NUMBA, numba],
        input=json.dumps(CYLINDER) + "\n",
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["converged"]
    assert "Traceback" not in done.stderr
    if numba == "broken":  # said once, in one line; a missing numba is a normal install choice
        assert done.stderr.count("pure-Python IK loop") == 1 and "libllvmlite" in done.stderr
    else:
        assert done.stderr == ""


_SOLVE_WITH_BUDGET = """
import sys
import armik.cli as cli
cli.SOLVE_PYTHON_BUDGET_S = float(sys.argv[1])
code = cli.main(["solve", "-"])
sys.stderr.write(f"numba loaded: {'numba' in sys.modules}\\n")
sys.exit(code)
"""


def test_a_short_job_answers_in_python_with_the_compiled_answers():
    # Loading numba costs more than a few Python solves: armik solve defers it, same answers.
    lines = "".join(json.dumps({**CYLINDER, "start": {"joints_deg": {"elbow_flexion": e}}}) + "\n"
                    for e in (10, 40, 70))  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "ARMIK_JIT"}
    answers = {}
    for budget in ("60", "0"):
        done = subprocess.run(
            [sys.executable, "-c", _SOLVE_WITH_BUDGET, budget],
            input=lines, capture_output=True, text=True, timeout=120, env=env, check=False,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        answers[budget] = done.stdout, done.stderr.strip().splitlines()[-1]
    assert answers["60"][1] == "numba loaded: False"
    assert answers["0"][1] == "numba loaded: True"
    assert answers["60"][0] == answers["0"][0]
    assert len(answers["0"][0].splitlines()) == 3


def test_a_line_that_is_not_utf8_is_a_one_line_error_after_the_earlier_answers(tmp_path, capsys):
    path = tmp_path / "targets.jsonl"
    path.write_bytes(json.dumps(CYLINDER).encode() + b"\n" + b'{"position": [0.1, \xff0.3]}\n')
    assert main(["solve", str(path)]) == 2
    captured = capsys.readouterr()
    assert len(captured.out.splitlines()) == 1  # the first line answered
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "line 2" in err[0] and "JSON" in err[0]


def test_a_prior_without_method_human_is_bad_usage(monkeypatch, capsys):
    code, results, err = run(monkeypatch, capsys, [json.dumps(CYLINDER)], "--prior", "p.toml")
    assert code == 2 and results == [] and "--method human" in err


def test_trajectory_dependent_without_path_is_bad_usage(monkeypatch, capsys):
    code, results, err = run(monkeypatch, capsys, [json.dumps(CYLINDER)], "--trajectory-dependent")
    assert code == 2 and results == [] and "add --path" in err


@pytest.mark.parametrize("method", ["human", "middle"])
def test_trajectory_dependent_is_only_for_the_papers_methods(monkeypatch, capsys, method):
    # A review: it was taken and ignored with human and middle, whose streams it does not touch.
    lines = [json.dumps(CYLINDER)]
    code, results, err = run(
        monkeypatch, capsys, lines, "--path", "--trajectory-dependent", "--method", method
    )
    assert code == 2 and results == [] and "optimization or rules" in err and err.count("\n") == 1


@pytest.mark.parametrize("method", ["optimization", "rules"])
def test_a_closed_path_repeats_lap_after_lap_unless_asked_for_the_papers_drift(
    monkeypatch, capsys, method
):
    # The ring tests/kinematics/test_continuity.py climbs on, four laps as JSON lines.
    hand = {"matrix": [[0, 0, 1], [1, 0, 0], [0, 1, 0]]}
    angles = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    ring = [
        json.dumps({"position": [0.1 + 0.1 * np.cos(a), 0.35, -0.25 + 0.1 * np.sin(a)],
                    "orientation": hand})
        for a in angles
    ]  # fmt: skip
    laps = {}
    for flags in ([], ["--trajectory-dependent"]):
        code, results, err = run(
            monkeypatch, capsys, ring * 4, "--path", "--method", method, *flags
        )
        assert code == 0 and err == "" and len(results) == 4 * 72
        elbows = np.array([r["points_m"]["elbow"] for r in results]).reshape(4, 72, 3)
        laps[bool(flags)] = np.linalg.norm(elbows[3] - elbows[2], axis=1).max()
    assert laps[False] < 1e-4  # anchored: the same answers every lap
    assert laps[True] > 0.02  # the paper's loop alone: the elbow some 26 mm on, a lap later


@pytest.mark.parametrize("path", [[], ["--path"]])
def test_a_hint_meters_off_names_its_line_as_every_field_error_does(monkeypatch, capsys, path):
    # A review: "elbow hint 300 m from the shoulder" came without the line it was on.
    far = {**CYLINDER, "elbow": [0, 300, 0]}
    code, results, err = run(monkeypatch, capsys, [json.dumps(CYLINDER), json.dumps(far)], *path)
    assert code == 2 and len(results) == 1  # the good line is answered
    assert "line 2: elbow hint 300 m from the shoulder" in err and err.count("\n") == 1


def test_a_body_file_says_which_of_its_settings_it_ignored_and_names_itself_in_errors(
    tmp_path, caplog
):
    # A review: stature_m beside explicit lengths silently took the stature's (|elbow| 0.326 m
    # for upper_arm_m = 0.5), and a bad length's error did not name the file.
    from armik.config import load_body
    from armik.errors import ConfigError

    both = tmp_path / "both.toml"
    both.write_text("[body]\nstature_m = 1.75\nupper_arm_m = 0.5\nforearm_m = 0.45\n")
    body = load_body(both).body
    assert math.isclose(body.upper_arm_m, 0.186 * 1.75)  # Drillis & Contini, as documented
    assert "upper_arm_m, forearm_m ignored" in caplog.text
    bad = tmp_path / "bad.toml"
    bad.write_text("[body]\nupper_arm_m = -0.3\nforearm_m = 0.25\n")
    with pytest.raises(ConfigError, match=r"bad\.toml \[body\]: .*upper_arm_m"):
        load_body(bad)


def test_a_path_line_with_its_own_body_goes_on_from_the_previous_answer(monkeypatch, capsys):
    # A review: a --path line with a "body" (even one changing only hand_m, which the IK never
    # reads) was solved from rest: 23 iterations and another elbow; DESIGN: each line starts
    # from the previous answer unless it gives its own start.
    hand = {"matrix": [[0, 0, 1], [1, 0, 0], [0, 1, 0]]}
    first = {"position": [0.05, 0.3, 0.0], "orientation": hand}
    second = {"position": [0.05, 0.305, 0.0], "orientation": hand}
    body = {"upper_arm_m": 0.30, "forearm_m": 0.27, "hand_m": 0.081}  # the shipped lengths
    lines = [json.dumps(first), json.dumps(second)]
    _, plain, _ = run(monkeypatch, capsys, lines, "--path")
    lines[1] = json.dumps({**second, "body": body})
    code, with_body, _ = run(monkeypatch, capsys, lines, "--path")
    assert code == 0 and with_body[1]["iterations"] == plain[1]["iterations"] <= 3
    np.testing.assert_allclose(
        with_body[1]["points_m"]["elbow"], plain[1]["points_m"]["elbow"], atol=1e-9
    )
