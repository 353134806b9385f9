"""The README and docs/algorithm.md say what the code does: joints, parameters, the commands."""

from __future__ import annotations

import io
import json
import math
import re
from pathlib import Path

from armik.cli import main
from armik.kinematics._fast.wang1999 import WangParameters
from armik.kinematics.posture import JOINT_NAMES, JOINT_POSITIVE_DIRECTION

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
ALGORITHM = (ROOT / "docs" / "algorithm.md").read_text(encoding="utf-8")


def _table_after(marker: str, text: str = ALGORITHM) -> list[list[str]]:
    assert text.count(marker) == 1, f"{marker} must appear exactly once"
    block = text.split(marker, 1)[1].strip().splitlines()
    rows = []
    for line in block:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows[2:]  # drop header and separator


def test_joint_table_matches_the_code():
    rows = _table_after("<!-- joint-table -->")
    assert [row[1].strip("`") for row in rows] == list(JOINT_NAMES)
    assert [int(row[0]) for row in rows] == list(range(1, 8))
    for row in rows:
        assert row[2] == JOINT_POSITIVE_DIRECTION[row[1].strip("`")]


def test_parameter_table_matches_the_defaults():
    defaults = WangParameters()
    table = {row[0]: row[1] for row in _table_after("<!-- parameter-table -->")}
    assert table["`k_sw`, `k_ep`, `k_wf`, `k_wa`"] == "1.5, 1, 2, 3"
    assert (defaults.k_sw, defaults.k_ep, defaults.k_wf, defaults.k_wa) == (1.5, 1.0, 2.0, 3.0)
    assert float(table["`position_step_m`"]) == defaults.position_step_m
    assert table["`orientation_step_rad`"] == f"{math.degrees(defaults.orientation_step_rad):.0f}°"
    assert table["`pivot_step_rad`"] == f"{math.degrees(defaults.pivot_step_rad):.0f}°"
    assert float(table["`far_threshold_m`"]) == defaults.far_threshold_m
    assert table["`impose_comfort`"] == str(defaults.impose_comfort).lower()
    assert table["`adaptive_steps`"] == str(defaults.adaptive_steps).lower()


def test_the_two_setup_commands_are_there():
    for marker in ("<!-- main-command -->", "<!-- test-command -->"):
        block = README.split(marker, 1)[1]
        command = re.search(r"```bash\n(.+?)\n```", block, re.S)
        assert (
            command and "python3 -m venv" in command.group(1) and "pip install" in command.group(1)
        )


def test_the_python_examples_run():
    section = README.split("### From Python", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.DOTALL)
    assert blocks
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)  # one session, as a reader would
    result = namespace["result"]
    assert result.converged  # type: ignore[attr-defined]
    assert namespace["answer"].converged  # type: ignore[attr-defined] -- the stream's last pose
    # a stream, not 200 solves: each pose a step from the last answer (with the comfort posture
    # imposed again every pose, as Solver's default parameters do, it took 17 iterations)
    assert namespace["answer"].iterations <= 2  # type: ignore[attr-defined]
    assert namespace["result"].method == "human"  # type: ignore[attr-defined]


def test_the_solve_example_prints_what_the_readme_shows(monkeypatch, capsys):
    section = README.split("### `armik solve`", 1)[1].split("\n### ", 1)[0]
    target_block, result_block = re.findall(r"```json\n(.*?)```", section, flags=re.DOTALL)[:2]
    monkeypatch.setattr("sys.stdin", io.StringIO(target_block))
    assert main(["solve", "-", "--method", "optimization"]) == 0
    result = json.loads(capsys.readouterr().out)
    found = {**result, **result["joints_deg"], **result["points_m"]}
    # every "key": value the README prints in full (the elided [..] and "..." are skipped)
    pattern = r'"(\w+)": (true|false|null|-?[\d.]+|"\w+"|\[[^\]\[.]*\]|\{\})'
    shown = dict(re.findall(pattern, result_block))
    assert {"iterations", "fallback", "discontinuity", "active_limits", "shoulder_flexion"} <= set(
        shown
    )
    for key, text in shown.items():
        assert found[key] == json.loads(text), key


def api_rows(section: str) -> set[str]:
    """The names of the docs/api.md table under the heading that starts with ``section``."""
    page = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    parts = page.split("\n## ")
    text = next(p for p in parts if p.startswith(section))
    return {
        line.split("`")[1].split("(")[0] for line in text.splitlines() if line.startswith("| `")
    }


def test_every_public_name_has_its_row_in_the_api_page():
    import armik
    import armik.kinematics

    assert api_rows("# The Python API") == set(armik.__all__)
    assert api_rows("`armik.kinematics`") == set(armik.kinematics.__all__)
    import armik.teleop

    assert api_rows("`armik.teleop`") == set(armik.teleop.__all__)


def test_every_name_of_the_servo_layers_front_door_is_documented():
    import armik_hardware

    text = (ROOT / "docs" / "hardware.md").read_text(encoding="utf-8")
    section = text.split("### From Python", 1)[1].split("\n## ", 1)[0]
    rows = {
        line.split("`")[1].split("(")[0] for line in section.splitlines() if line.startswith("| `")
    }
    assert rows == set(armik_hardware.__all__)
    for name in armik_hardware.__all__:
        assert getattr(armik_hardware, name) is not None


def test_the_readme_stays_within_250_lines():
    # What it is, the two commands, each command in a few lines, links to docs/ (the rest).
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 250, len(lines)
