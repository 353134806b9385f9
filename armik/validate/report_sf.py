"""Section 5.3 of the report: Soechting & Flanders' pointing postures, given back as hand poses."""

from __future__ import annotations

import math
from collections.abc import Sequence

from armik.kinematics.body import ArmBody
from armik.kinematics.limits import JointLimits
from armik.kinematics.solver import Method
from armik.kinematics.swivel_prior import SwivelPrior
from armik.validate.baselines import best_constant_swivel
from armik.validate.measured import MeasuredCase
from armik.validate.report_measured import marked
from armik.validate.sf_round_trip import (
    RoundTrip,
    constant_round_trip,
    reference_round_trip,
    round_trip,
    sf_pointing_poses,
)

SF_BLOCK = "sf-round-trip"

#: The methods scored, in the table's order.
SF_METHODS: tuple[Method, ...] = ("human", "rules", "optimization")


def sf_round_trips(
    body: ArmBody, limits: JointLimits, prior: SwivelPrior, cases: Sequence[MeasuredCase]
) -> tuple[RoundTrip, ...]:
    """Every method's round trip, the measured people's best constant swivel's, SF's own."""
    poses = sf_pointing_poses(body)
    methods = [
        round_trip(m, poses, body, limits, prior if m == "human" else None) for m in SF_METHODS
    ]
    constant = constant_round_trip(poses, best_constant_swivel(cases))
    return (*methods, constant, reference_round_trip(poses))


def sf_section(trips: Sequence[RoundTrip]) -> list[str]:
    """The section's lines: what is done, and the table (a marked block, for the docs)."""
    total = trips[0].total
    rows = [
        f"| `{t.name}` | {math.degrees(t.mean_abs_error_rad):.1f} | {t.slope:.2f} | "
        + ("—" if t.reached is None else f"{t.reached}/{t.total}")
        + " |"
        for t in trips
    ]
    return [
        "### 5.3 Soechting & Flanders' pointing postures as hand poses",
        "",
        f"People the methods were never fitted on: {total} arms from Soechting & Flanders' (1989) "
        "regressions for fingertip targets in front of the shoulder (reach 0.45–0.65 m, "
        "elevation −40° to +40°, azimuth −20° to +40°), each given as a hand pose (the hand "
        "along the SF forearm, the thumb as far up as it turns) and solved from rest with the "
        "shipped body and limits (`sf_round_trip`). Swivel error against SF's swivel, and the "
        "answer's swivel against the wrist's elevation (SF's own rises with it); `constant` is "
        "the measured people's best constant swivel, `sf1989` SF's own swivels:",
        "",
        *marked(
            SF_BLOCK,
            [
                "| predictor | mean absolute swivel error (°) | swivel per degree of elevation "
                "(°/°) | reached |",
                "|---|---|---|---|",
                *rows,
                "",
            ],
        ),
    ]


__all__ = ["SF_BLOCK", "SF_METHODS", "sf_round_trips", "sf_section"]
