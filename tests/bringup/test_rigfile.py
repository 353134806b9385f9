"""armik.bringup.rigfile: comment-preserving value edits and the diff."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from armik.bringup.rigfile import format_value, replace_servo_values, unified_diff
from armik.errors import ConfigError

SHIPPED = Path(__file__).resolve().parents[2] / "config" / "rig.toml"

ARRAY_STYLE = """\
# a rig in [[servo]] style
[[servo]]
joint = "elbow_flexion"   # the elbow
id = 4
zero_ticks = 1024         # measured 2024-01-01
direction = 1

[[servo]]
joint = "wrist_flexion"
id = 6
zero_ticks = 2048
"""


def test_shipped_rig_keeps_every_other_line() -> None:
    old = SHIPPED.read_text(encoding="utf-8")
    new = replace_servo_values(
        old,
        {
            "elbow_flexion": {"zero_ticks": 1100, "direction": -1},
            "wrist_abduction": {"direction": -1},
        },
    )
    old_lines, new_lines = old.splitlines(), new.splitlines()
    assert len(old_lines) == len(new_lines)
    changed = [(a, b) for a, b in zip(old_lines, new_lines, strict=True) if a != b]
    elbow = tomllib.loads(old)["servo"]["elbow_flexion"]
    assert changed == [
        (f"zero_ticks = {elbow['zero_ticks']}", "zero_ticks = 1100"),
        (f"direction = {elbow['direction']}", "direction = -1"),
        (
            f"direction = {tomllib.loads(old)['servo']['wrist_abduction']['direction']}",
            "direction = -1",
        ),
    ]
    data = tomllib.loads(new)
    assert data["servo"]["elbow_flexion"]["zero_ticks"] == 1100
    assert data["servo"]["elbow_flexion"]["direction"] == -1
    assert data["servo"]["wrist_abduction"]["direction"] == -1
    assert data["servo"]["wrist_flexion"] == tomllib.loads(old)["servo"]["wrist_flexion"]


def test_inline_comment_and_alignment_are_kept() -> None:
    new = replace_servo_values(ARRAY_STYLE, {"elbow_flexion": {"zero_ticks": 999}})
    assert "zero_ticks = 999         # measured 2024-01-01\n" in new
    assert tomllib.loads(new)["servo"][1]["zero_ticks"] == 2048


def test_missing_key_is_added_to_its_table() -> None:
    new = replace_servo_values(ARRAY_STYLE, {"wrist_flexion": {"direction": -1}})
    servos = tomllib.loads(new)["servo"]
    assert servos[1]["direction"] == -1 and servos[0]["direction"] == 1


def test_unknown_joint_is_an_error() -> None:
    with pytest.raises(ConfigError, match=r"no \[servo.shoulder_flexion\] table"):
        replace_servo_values(ARRAY_STYLE, {"shoulder_flexion": {"zero_ticks": 1}})


@pytest.mark.parametrize(
    ("value", "text"),
    [(True, "true"), (3, "3"), (-1, "-1"), (0.25, "0.25"), ('a "b"', '"a \\"b\\""')],
    ids=["bool", "int", "negative", "float", "string"],
)
def test_format_value(value: object, text: str) -> None:
    assert format_value(value) == text  # type: ignore[arg-type]


def test_format_value_rejects_nan() -> None:
    with pytest.raises(ConfigError):
        format_value(float("nan"))


def test_unified_diff() -> None:
    new = replace_servo_values(ARRAY_STYLE, {"elbow_flexion": {"zero_ticks": 999}})
    diff = unified_diff(ARRAY_STYLE, new, "a.toml", "b.toml")
    assert diff.startswith("--- a.toml\n+++ b.toml\n")
    assert "-zero_ticks = 1024" in diff and "+zero_ticks = 999" in diff
    assert unified_diff(ARRAY_STYLE, ARRAY_STYLE, "a", "b") == ""
