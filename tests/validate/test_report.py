"""`armik validate`: the report's sections and figures, and the command through `armik.cli`."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

import armik
from armik import cli
from armik.validate import report
from armik.validate.command import DEFAULT_OUT
from armik.validate.reference_data import MeasuredReach

SECTIONS = (
    "## Headline",
    "## 1 The cylinder grasp of Wang (1999) §3 (Table 1)",
    "**Sign convention**",
    "## 2 Ergonomic scores of the §3 predictions",
    "## 3 Start dependence (Wang 1999 §4, Fig. 3)",
    "## 4 Turning a steering wheel (Wang 1999 §4, Fig. 4)",
    "## 5 Measured human elbows",
    "**Protocol: leave one person out.**",
    "**Where each method stands.**",
    "### 5.2 The hand-landmark correction",
    "### 5.3 Soechting & Flanders' pointing postures as hand poses",
    "## 6 What this does not show",
)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def few_rows(two_people_rows: list[MeasuredReach]) -> list[MeasuredReach]:
    return two_people_rows


@pytest.fixture(scope="module")
def run(
    tmp_path_factory: pytest.TempPathFactory, few_rows: list[MeasuredReach]
) -> report.ValidationRun:
    return report.run_validate(
        tmp_path_factory.mktemp("validate"), rows=few_rows, command="test cmd"
    )


def test_report_has_every_section_and_its_provenance(run: report.ValidationRun) -> None:
    text = run.report_path.read_text(encoding="utf-8")
    assert run.report_path.name == "report.md"
    for heading in SECTIONS:
        assert heading in text, heading
    assert f"`test cmd` with armik {armik.__version__}" in text.splitlines()[2]
    header = next(
        line for line in text.splitlines() if line.startswith("| task (rows) | statistic")
    )
    for name in ("optimization", "rules", "lowest", "constant", "task_mean", "sf1989", "middle"):
        assert f"| `{name}` |" in header
    assert "| all (6) | mean error (mm) |" in text
    for block in ("measured-results", "measured-correction"):
        assert text.count(f"<!-- {block}:begin -->") == text.count(f"<!-- {block}:end -->") == 1
    assert "- **`optimization` " in text and "- **`rules` " in text
    assert "| `wrist_ellipse` |" in text
    assert "RULA Table A" in text and "ISO 11226" in text
    assert "HOLDS" in text


def test_figures_exist_are_png_and_are_linked(run: report.ValidationRun) -> None:
    text = run.report_path.read_text(encoding="utf-8")
    assert len(run.figure_paths) == 6
    for path in run.figure_paths:
        assert path.parent == run.report_path.parent
        assert path.read_bytes()[:8] == PNG_MAGIC
        assert f"]({path.name})" in text


def test_headline_has_the_findings_and_the_measured_errors(run: report.ValidationRun) -> None:
    assert any(line.startswith(("HOLDS", "DOES NOT HOLD")) for line in run.headline)
    start = "measured elbows (6 rows, 2 people, leave-one-person-out), mean error mm"
    measured = [line for line in run.headline if line.startswith(start)]
    assert len(measured) == 1
    for method in ("optimization", "rules", "middle", "lowest", "constant", "dls"):
        assert f" {method} " in measured[0]


def _parser_factory() -> Callable[[], cli._Parser]:
    """The real parser: `validate` and `fit-weights` are registered in `armik.cli.COMMANDS`."""
    return cli.build_parser


def test_command_registers_with_its_default() -> None:
    args = _parser_factory()().parse_args(["validate"])
    assert args.out == DEFAULT_OUT == Path("out/validate")
    assert args.run.__name__ == "run_validate_command"


def test_armik_validate_runs_through_cli_main(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    few_rows: list[MeasuredReach],
) -> None:
    monkeypatch.setattr(report, "load_adl_endpoints", lambda: few_rows)
    monkeypatch.setattr(cli, "build_parser", _parser_factory())
    out = tmp_path / "tmp"
    assert cli.main(["validate", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"report {out / 'report.md'}" in printed
    assert "measured elbows (6 rows, 2 people, leave-one-person-out)" in printed
    assert (out / "report.md").exists()


def test_bad_usage_exits_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(cli, "build_parser", _parser_factory())
    assert cli.main(["validate", "--bogus"]) == 2
    assert "unrecognized arguments: --bogus" in capsys.readouterr().err


def test_fit_weights_rejects_an_empty_split(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(cli, "build_parser", _parser_factory())
    everyone = ",".join(f"ADL{k:03d}" for k in range(1, 9))
    assert cli.main(["fit-weights", "--train", everyone]) == 2
    assert "240 training and 0 test rows" in capsys.readouterr().err
    assert cli.main(["fit-weights", "--train", "ADL099"]) == 2
    assert "no participant ADL099 in the data" in capsys.readouterr().err
