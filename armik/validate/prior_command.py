"""``armik fit-prior``: fit the human swivel prior on the measured people and write it out.

It prints, before writing, the leave-one-person-out elbow errors per task of the prior put
straight on the swivel circle, of ``--method human``, and of the best constant swivel, scored by
the same protocol as ``armik validate``, so the shipped coefficients always come with a fair
figure of what they do.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

FIT_PRIOR_EXAMPLE = """examples:
  armik fit-prior --out config/swivel_prior.toml     # what ships
  armik fit-prior --lambda 30 --out /tmp/prior.toml  # another penalty, then
  armik solve targets.jsonl --method human --prior /tmp/prior.toml"""


def add_fit_prior_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik fit-prior`` on the CLI's subparsers."""
    parser = commands.add_parser(
        "fit-prior",
        help="fit the human swivel prior (--method human) on the measured people",
        description="Fit the ridge regression of the elbow's swivel on the wrist direction, the "
        "reach and the start posture's swivel, on every measured person; print its "
        "leave-one-person-out errors next to the best constant swivel; write the TOML.",
        epilog=FIT_PRIOR_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", metavar="FILE.toml", help="write the prior here")
    parser.add_argument(
        "--lambda",
        dest="ridge_lambda",
        type=float,
        default=10.0,
        help="ridge penalty on the standardised coefficients (default 10)",
    )
    parser.set_defaults(run=run_fit_prior_command)


def run_fit_prior_command(args: argparse.Namespace) -> int:
    """Handler of ``armik fit-prior``."""
    import numpy as np

    from armik.config import check_writable, default_limits, exact_number, swivel_prior_toml
    from armik.errors import UsageError
    from armik.validate.measured import prepare_cases
    from armik.validate.prior_fit import (
        data_sha256,
        fit_prior,
        human_predictor,
        prior_only_predictor,
        prior_rows,
    )
    from armik.validate.protocol import leave_one_person_out
    from armik.validate.reference_data import DATA_FILE, load_adl_endpoints
    from armik.validate.registry import predictor_named
    from armik.validate.wrist_fit import held_out_limits

    lam = float(args.ridge_lambda)
    if not math.isfinite(lam) or lam < 0:
        raise UsageError("--lambda must be a finite number >= 0")
    check_writable(args.out, "--out")  # before the fit, not after it
    measured = load_adl_endpoints()
    rows = prior_rows(measured)
    cases = prepare_cases(measured, default_limits())
    people = sorted({r.row.participant for r in rows})
    out = sys.stdout
    out.write(f"leave-one-person-out over {len(people)} people, mean elbow error (mm):\n")
    labels = {
        "prior_only": "prior on the circle",
        "human": "--method human",
        "constant": "best constant swivel",
    }
    predictors = (prior_only_predictor(lam), human_predictor(lam), predictor_named("constant"))
    # each person answered with the wrist limit fitted without them, as `armik validate` does
    scored = leave_one_person_out(cases, predictors, held_out_limits(people, default_limits()))
    tasks = tuple(dict.fromkeys(r.row.task for r in rows))
    out.write(f"  {'':22s}" + "".join(f"{t:>15s}" for t in tasks) + "\n")
    for predictor in predictors:
        cells = [
            np.mean([s.elbow_error_m for s in scored if s.task == t and s.predictor == name]) * 1e3
            for t in tasks
            for name in (predictor.name,)
        ]
        out.write(f"  {labels[predictor.name]:22s}" + "".join(f"{c:15.1f}" for c in cells) + "\n")
    command = "armik fit-prior" + (f" --out {args.out}" if args.out else "")
    command += "" if lam == 10.0 else f" --lambda {exact_number(lam)}"  # as given, not rounded
    provenance = (
        ("data", f"armik/validate/data/{DATA_FILE}"),
        ("data_sha256", data_sha256()),
        ("people", ", ".join(people)),
        ("rows", str(len(rows))),
        ("command", command),
    )
    prior = fit_prior(rows, lam, provenance)
    text = swivel_prior_toml(prior)
    if args.out is None:
        out.write("\n" + text)
        return 0
    try:
        Path(args.out).write_text(text)
    except OSError as err:
        raise UsageError(f"--out {args.out}: cannot write it ({err.strerror})") from err
    out.write(f"wrote {args.out}\n")
    return 0
