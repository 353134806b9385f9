"""docs/validation.md carries the report's generated blocks, for the current predictor list."""

from __future__ import annotations

from pathlib import Path

import pytest

from armik.errors import InputError
from armik.validate.docs_sync import blocks, main, sync_blocks
from armik.validate.registry import PREDICTORS

PAGE = Path(__file__).resolve().parents[2] / "docs" / "validation.md"

REPORT = """# report
<!-- a:begin -->

| x | 1 |
<!-- a:end -->
text
<!-- b:begin -->
new b
<!-- b:end -->
"""


def test_blocks_are_replaced_by_name_and_the_rest_is_kept() -> None:
    page = (
        "intro\n<!-- b:begin -->\nold b\n<!-- b:end -->\nmiddle\n<!-- a:begin -->\n<!-- a:end -->\n"
    )
    updated = sync_blocks(REPORT, page)
    assert updated == (
        "intro\n<!-- b:begin -->\nnew b\n<!-- b:end -->\nmiddle\n"
        "<!-- a:begin -->\n\n| x | 1 |\n<!-- a:end -->\n"
    )
    assert sync_blocks(REPORT, updated) == updated


def test_a_page_without_blocks_or_with_unknown_ones_is_refused() -> None:
    with pytest.raises(InputError, match="no <!-- NAME:begin -->"):
        sync_blocks(REPORT, "nothing marked")
    with pytest.raises(InputError, match="no block c"):
        sync_blocks(REPORT, "<!-- c:begin -->\n<!-- c:end -->")


def test_main_rewrites_the_page(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report, page = tmp_path / "report.md", tmp_path / "page.md"
    report.write_text(REPORT, encoding="utf-8")
    page.write_text("<!-- b:begin -->\n<!-- b:end -->\n", encoding="utf-8")
    assert main([str(report), str(page)]) == 0
    assert "new b" in page.read_text(encoding="utf-8")
    assert main([str(report)]) == 2
    assert main([str(tmp_path / "missing.md"), str(page)]) == 1
    assert "docs_sync:" in capsys.readouterr().err


def test_the_validation_page_holds_generated_tables_for_every_predictor() -> None:
    text = PAGE.read_text(encoding="utf-8")
    found = blocks(text)
    assert set(found) == {"measured-results", "measured-correction", "sf-round-trip"}
    for method in ("human", "rules", "optimization", "constant", "sf1989"):
        assert f"| `{method}` |" in found["sf-round-trip"]
    header = next(
        line for line in found["measured-results"].splitlines() if line.startswith("| task")
    )
    assert (
        header
        == "| task (rows) | statistic | " + " | ".join(f"`{p.name}`" for p in PREDICTORS) + " |"
    ), "refresh docs/validation.md: armik validate, then armik.validate.docs_sync"
    for task in ("reach_forward (80)", "reach_across (80)", "drink_grasp (80)", "all (240)"):
        assert f"| {task} | mean error (mm) |" in found["measured-results"]
    assert "- **`optimization` " in found["measured-results"]
    assert "armik validate --out out/validate" in text
