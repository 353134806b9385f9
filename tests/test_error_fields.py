"""armik's exceptions name what is at fault in fields, not only in their message.

Each case makes the error the way a user meets it (a body file, a rig file, an ``armik solve``
line, a pose list) and reads the fields a program would: the file, the dotted key, the field,
the line. Expected values are written out by hand from the input each test builds.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import numpy as np
import pytest

import armik
from armik.config import load_body, load_swivel_prior, shipped_config_path
from armik.errors import ConfigError, InputError
from armik.teleop.pose import MessageFieldError
from armik.teleop.session import load_setup


def _shipped(name: str) -> str:
    return shipped_config_path(name).read_text(encoding="utf-8")


def test_a_bad_limit_in_a_body_file_names_the_file_and_the_dotted_key(tmp_path: Path):
    body = tmp_path / "body.toml"
    body.write_text(_shipped("body.toml").replace("a_deg = 81.5", "a_deg = 95.0", 1))
    with pytest.raises(ConfigError) as caught:
        load_body(body)
    assert caught.value.path == str(body)
    assert caught.value.key == "limits.wrist_ellipse.a_deg"
    assert str(body) in str(caught.value)  # and the person still reads it in the message


def test_a_missing_and_an_unreadable_body_file_name_the_file_but_no_key(tmp_path: Path):
    missing = tmp_path / "none.toml"
    with pytest.raises(ConfigError) as caught:
        load_body(missing)
    assert (caught.value.path, caught.value.key) == (str(missing), None)
    broken = tmp_path / "broken.toml"
    broken.write_text("[body\n")
    with pytest.raises(ConfigError) as caught:
        load_body(broken)
    assert (caught.value.path, caught.value.key) == (str(broken), None)


@pytest.mark.parametrize(
    ("lengths", "key"),
    [
        ("upper_arm_m = 0.3\nforarm_m = 0.25", "body.forarm_m"),  # misspelt
        ("upper_arm_m = -0.3\nforearm_m = 0.25", "body.upper_arm_m"),  # ArmBody's own check
    ],
)
def test_a_bad_key_of_a_body_file_is_the_key_at_fault(tmp_path: Path, lengths, key):
    body = tmp_path / "body.toml"
    body.write_text(f"[body]\n{lengths}\n")
    with pytest.raises(ConfigError) as caught:
        load_body(body)
    assert caught.value.key == key


def test_a_swivel_prior_without_a_coefficient_names_it(tmp_path: Path):
    prior = tmp_path / "prior.toml"
    text = _shipped("swivel_prior.toml")
    lines = [line for line in text.splitlines() if not line.startswith("ridge_lambda")]
    prior.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as caught:
        load_swivel_prior(prior)
    assert (caught.value.path, caught.value.key) == (str(prior), "model.ridge_lambda")


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ("[teleop]\nrate_hz = -5\n", "teleop.rate_hz"),
        ("[teleop]\nrat_hz = 50\n", "teleop.rat_hz"),
        ("[filter]\nposition = { beta = 'fast' }\n", "filter.position.beta"),
        ("[operator]\nscale = 0\n", "operator.scale"),
        ("[operator]\noffset_m = [0, 1]\n", "operator.offset_m"),
        ("[telop]\nrate_hz = 50\n", "telop"),
    ],
)
def test_a_bad_rig_file_value_names_the_rig_file_and_its_key(tmp_path: Path, table, key):
    rig = tmp_path / "rig.toml"
    rig.write_text(_rig_with(table))
    with pytest.raises(ConfigError) as caught:
        load_setup(rig)
    assert (caught.value.path, caught.value.key) == (str(rig), key)


def _rig_with(table: str) -> str:
    """The shipped rig file with its table of the same name (if any) replaced by ``table``."""
    name = table.splitlines()[0]
    shipped = _shipped("rig.toml")
    kept = re.sub(rf"(?ms)^{re.escape(name)}$.*?(?=^\[|\Z)", "", shipped)
    assert kept != shipped or name == "[telop]"  # the table was there, and is gone
    return kept + "\n" + table


def test_a_bad_line_of_armik_solve_names_its_file_line_and_field(tmp_path: Path, capsys):
    from armik.cli import main

    lines = tmp_path / "targets.jsonl"
    good = '{"position": [0.1, 0.3, -0.2], "orientation": {"quat_wxyz": [1, 0, 0, 0]}}'
    bad = '{"position": [0.1, "x", -0.2], "orientation": {"quat_wxyz": [1, 0, 0, 0]}}'
    lines.write_text(f"{good}\n\n{bad}\n")
    with pytest.raises(InputError) as caught:
        _solve_lines(lines)
    assert (caught.value.source, caught.value.line) == (str(lines), 3)
    assert caught.value.field == "position[1]"
    assert main(["solve", str(lines)]) == 2  # the command still says it in one line
    assert f"{lines}: line 3: position[1]" in capsys.readouterr().err


def _solve_lines(path: Path) -> None:
    """``armik solve FILE``'s own run, so that its error reaches the test unprinted."""
    from armik.cli import build_parser

    args = build_parser().parse_args(["solve", str(path)])
    args.run(args)


def test_a_bad_pose_of_a_pose_list_names_its_place_in_the_list():
    good = ([0.1, 0.3, -0.2], np.eye(3))
    with pytest.raises(InputError) as caught:
        armik.solve_path([good, ([0.1, 0.3], np.eye(3))])
    assert caught.value.field == "poses[1].position"
    with pytest.raises(InputError) as caught:
        armik.solve_path([good, good, "no pose"])
    assert caught.value.field == "poses[2]"


@pytest.mark.parametrize(
    ("position", "orientation", "field"),
    [
        ([0.1, 0.3], np.eye(3), "position"),
        ([30.0, 0.0, 0.0], np.eye(3), "position"),  # 30 m: millimetres given as metres
        ([0.1, 0.3, -0.2], np.diag([1.0, 1.0, -1.0]), "orientation"),  # a reflection
        ([0.1, 0.3, -0.2], [[1, 0], [0, 1]], "orientation"),
    ],
)
def test_armik_solve_names_the_argument_at_fault(position, orientation, field):
    with pytest.raises(InputError) as caught:
        armik.solve(position, orientation)
    assert caught.value.field == field


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        (', "elbow": [0.1, 0.2]', "elbow"),
        (', "elbow": [3.0, 0.0, 0.0]', "elbow"),  # 3 m from the shoulder: no arm's elbow
        (', "start": {"joints_deg": {"elbow_flexion": -90}}', "start"),  # hyperextended 90°
        (', "start": {"joints_deg": {"elbow_flexion": "x"}}', "start.joints_deg.elbow_flexion"),
    ],
)
def test_a_bad_hint_or_start_of_a_solve_line_names_it(tmp_path: Path, extra, field):
    lines = tmp_path / "targets.jsonl"
    lines.write_text(
        '{"position": [0.1, 0.3, -0.2], "orientation": {"quat_wxyz": [1, 0, 0, 0]}' + extra + "}\n"
    )
    with pytest.raises(InputError) as caught:
        _solve_lines(lines)
    assert (caught.value.field, caught.value.line) == (field, 1)


def test_a_filter_value_out_of_range_names_its_own_key(tmp_path: Path):
    rig = tmp_path / "rig.toml"
    rig.write_text(_shipped("rig.toml").replace("beta = 5.0", "beta = -1.0", 1))
    with pytest.raises(ConfigError) as caught:
        load_setup(rig)
    assert (caught.value.path, caught.value.key) == (str(rig), "filter.position.beta")


def test_the_fields_survive_pickling_as_a_worker_process_sends_them():
    config = pickle.loads(pickle.dumps(ConfigError("m", path="rig.toml", key="teleop.rate_hz")))
    assert (str(config), config.path, config.key) == ("m", "rig.toml", "teleop.rate_hz")
    line = pickle.loads(pickle.dumps(InputError("m", field="position", source="-", line=4)))
    assert (line.field, line.source, line.line) == ("position", "-", 4)
    sent = MessageFieldError("elbow[2]", "not a number")
    sent.source, sent.line = "poses.jsonl", 7
    message = pickle.loads(pickle.dumps(sent))
    assert (message.field, message.problem, str(message)) == (
        "elbow[2]",
        "not a number",
        "elbow[2]: not a number",
    )
    assert (message.source, message.line) == ("poses.jsonl", 7)


@pytest.mark.parametrize(
    ("own", "key"),
    [
        ("[arm.left.teleop]\nrate_hz = 50\n", "arm.left.teleop.rate_hz"),  # the session's
        ("[arm.left.teleop]\nmax_hand_speed_m_s = 0\n", "arm.left.teleop.max_hand_speed_m_s"),
    ],
)
def test_a_bad_value_of_one_arm_of_a_two_arm_rig_names_that_arm(tmp_path: Path, own, key):
    rig = tmp_path / "two_arms.toml"
    rig.write_text(_shipped("two_arms.toml") + "\n" + own)
    with pytest.raises(ConfigError) as caught:
        load_setup(rig)
    assert (caught.value.path, caught.value.key) == (str(rig), key)


@pytest.mark.parametrize(
    ("change", "key"),
    [
        # a shared table's value is the shared key, though it fails building the first arm
        (('method = "human"', 'method = "bogus"'), "teleop.method"),
        (("[arm.right]\n", "[arm.right]\nfilter = 5\n"), "arm.right.filter"),
        (("[arm.right]\n", "[arm.right]\nteleop = 5\n"), "arm.right.teleop"),
    ],
    ids=["shared-value", "arm-table-not-a-table", "arm-teleop-not-a-table"],
)
def test_a_two_arm_rig_names_the_shared_or_the_arms_own_key(tmp_path: Path, change, key):
    rig = tmp_path / "two_arms.toml"
    shipped = _shipped("two_arms.toml")
    assert change[0] in shipped
    rig.write_text(shipped.replace(*change, 1))
    with pytest.raises(ConfigError) as caught:
        load_setup(rig)
    assert (caught.value.path, caught.value.key) == (str(rig), key)
    assert str(rig) in str(caught.value)
