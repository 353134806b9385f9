"""The measured-data findings read the interval over people, not the point estimate alone."""

from __future__ import annotations

from dataclasses import dataclass

from armik.validate.bootstrap import Interval
from armik.validate.report_measured import measured_findings


@dataclass
class _Predictor:
    name: str
    role: str


class _Comparison:
    """The few members ``measured_findings`` reads, with hand-chosen differences (metres)."""

    names = ("human", "constant")
    predictors = (_Predictor("human", "method"), _Predictor("constant", "baseline"))
    tasks = ("reach_forward", "drink_grasp")

    def __init__(self, gaps: dict[str, Interval]) -> None:
        self.gaps = gaps

    def best_baseline(self, task: str) -> str:
        return "constant"

    def versus(self, method: str, other: str, task: str) -> Interval:
        return self.gaps[task]


def _interval(estimate_mm: float, low_mm: float, high_mm: float) -> Interval:
    return Interval(estimate_mm / 1e3, low_mm / 1e3, high_mm / 1e3, 8)


def test_a_lower_mean_inside_the_interval_is_not_a_win():
    # A review found the report's headline "HOLDS: human is lower … on every task" beside a page
    # saying "beats the best baseline on 0 of 3 tasks": the finding read the estimates only.
    tied = _Comparison(
        {"reach_forward": _interval(-0.1, -3.9, 3.8), "drink_grasp": _interval(-4.0, -15.0, 5.4)}
    )
    (finding,) = measured_findings(tied)
    assert not finding.holds
    assert "not distinguishable" in finding.evidence
    clear = _Comparison(
        {"reach_forward": _interval(-5.0, -8.0, -1.0), "drink_grasp": _interval(-4.0, -7.0, -0.5)}
    )
    (finding,) = measured_findings(clear)
    assert finding.holds
