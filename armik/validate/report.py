"""``armik validate``: run every experiment and write a self-contained Markdown report with PNGs.

``run_validate(out_dir)`` runs the paper's experiments (``experiments``), the measured-data
comparison (``scores``, leave-one-person-out, with and without the landmark correction) and the
ergonomic scores of the §3 predictions, draws the figures (``figures``) and writes ``report.md``
beside them. Each ``*_section`` function returns the Markdown lines of one section; numbers are
SI inside and millimetres / degrees only here.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from armik import __version__
from armik.config import load_body, load_swivel_prior
from armik.validate import figure_methods, figures
from armik.validate.experiments import (
    Finding,
    run_cylinder_experiment,
    run_start_dependence,
    run_steering_wheel,
)
from armik.validate.measured import prepare_cases
from armik.validate.reference_data import MeasuredReach, load_adl_endpoints
from armik.validate.report_measured import measured_findings, measured_headline, measured_section
from armik.validate.report_sections import (
    cylinder_section,
    ergonomics_section,
    limitations_section,
    start_section,
    steering_section,
    verdict,
)
from armik.validate.report_sf import sf_round_trips, sf_section
from armik.validate.scores import MeasuredComparison, compare_measured

logger = logging.getLogger(__name__)

REPORT_NAME = "report.md"
#: Grip distances (fraction of the upper-limb length) of the §3 sensitivity rerun.
SENSITIVITY_FRACTIONS: tuple[float, ...] = (0.6, 0.7)


@dataclass(frozen=True, slots=True)
class ValidationRun:
    """What ``run_validate`` wrote and the few numbers the command prints.

    Attributes:
        report_path: The Markdown report.
        figure_paths: The PNGs beside it.
        headline: One line per headline number, for the terminal.
        elapsed_s: Wall time of the run.
    """

    report_path: Path
    figure_paths: tuple[Path, ...]
    headline: tuple[str, ...]
    elapsed_s: float


def run_validate(
    out_dir: Path,
    *,
    rows: Sequence[MeasuredReach] | None = None,
    command: str = "armik validate",
) -> ValidationRun:
    """Run every experiment and write ``out_dir/report.md`` with its figures.

    Args:
        out_dir: Output folder (created if missing).
        rows: Measured rows to compare (default: every row of ``load_adl_endpoints()``).
        command: The command line to record at the top of the report.

    Returns:
        Paths written and the headline lines.

    Raises:
        InputError: The output folder cannot be created or written.
    """
    from armik.errors import InputError

    started = time.perf_counter()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot create output folder {out_dir}: {err.strerror}") from err
    config = load_body()
    body, limits = config.body, config.limits
    cylinder = run_cylinder_experiment(body, limits)
    sensitivity = [run_cylinder_experiment(body, limits, f) for f in SENSITIVITY_FRACTIONS]
    start = run_start_dependence(body, limits)
    wheel = run_steering_wheel(body, limits)
    measured_rows = list(rows) if rows is not None else load_adl_endpoints()
    comparison = compare_measured(measured_rows, limits)
    measured_cases = prepare_cases(measured_rows, limits)
    uncorrected = compare_measured(measured_rows, limits, correct_landmarks=False)
    logger.info("experiments done in %.1f s", time.perf_counter() - started)

    at_starts = figure_methods.start_dependence_by_method(body, limits)
    along_turn = figure_methods.steering_by_method(body, limits, wheel.turns_rad)
    paths = (
        figures.draw_cylinder(cylinder, body, out_dir / "cylinder.png"),
        figures.draw_start_dependence(
            start, body, out_dir / "fig3_start_dependence.png", at_starts
        ),
        figures.draw_steering_postures(wheel, out_dir / "fig4_wheel_postures.png", along_turn),
        figures.draw_steering_joints(wheel, out_dir / "fig4_wheel_joints.png"),
        figures.draw_measured(comparison, out_dir / "measured_elbows.png"),
        figures.draw_measured(uncorrected, out_dir / "measured_elbows_uncorrected.png"),
    )
    findings = [*cylinder.findings, start.finding, wheel.finding, *measured_findings(comparison)]
    headline = _headline(findings, comparison)
    header = [
        "# armik validate: is the predicted arm posture human-like?",
        "",
        f"Produced by `{command}` with armik {__version__} on "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        f"Model: upper arm {body.upper_arm_m * 1e3:.0f} mm, forearm {body.forearm_m * 1e3:.0f} mm, "
        f"hand {body.hand_m * 1e3:.0f} mm (shipped body), shipped joint limits "
        "(docs/joint_limits.md); the measured comparison uses each row's own segment lengths.",
        "",
        "## Headline",
        "",
        *(f"- {line}" for line in headline),
        "",
    ]
    sections = [
        header,
        cylinder_section(cylinder, sensitivity, paths[0].name),
        ergonomics_section(cylinder),
        start_section(start, paths[1].name),
        steering_section(wheel, paths[2].name, paths[3].name),
        measured_section(
            comparison, uncorrected, measured_rows, limits, paths[4].name, paths[5].name
        ),
        sf_section(sf_round_trips(body, limits, load_swivel_prior(), measured_cases)),
        limitations_section(),
    ]
    report_path = out_dir / REPORT_NAME
    text = "\n".join(line for section in sections for line in section) + "\n"
    try:
        report_path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise InputError(f"cannot write {report_path}: {err.strerror}") from err
    return ValidationRun(report_path, paths, tuple(headline), time.perf_counter() - started)


def _headline(findings: Sequence[Finding], comparison: MeasuredComparison) -> list[str]:
    """The headline lines: each finding's verdict, then the measured elbow errors."""
    return [*(verdict(f) for f in findings), measured_headline(comparison)]
