"""`armik solve --method human`, elbow hints, `--path`, and `armik fit-prior`."""

from __future__ import annotations

import io
import json
import math
import sys

import numpy as np

from armik.cli import main
from armik.config import load_swivel_prior, swivel_prior_from_dict

FRONT = {
    "position": [0.05, 0.35, -0.15],
    "orientation": {"matrix": [[0, 0, 1], [1, 0, 0], [0, 1, 0]]},
}


def run(monkeypatch, capsys, lines, *args):
    monkeypatch.setattr(sys, "stdin", io.StringIO("".join(line + "\n" for line in lines)))
    code = main(["solve", *args])
    captured = capsys.readouterr()
    return code, [json.loads(line) for line in captured.out.splitlines()], captured.err


def swivel_out_deg(result):
    """The answer's swivel_out, from its own points (independent of the solver's circle)."""
    elbow, wrist = (np.array(result["points_m"][k]) for k in ("elbow", "wrist"))
    n = wrist / np.linalg.norm(wrist)
    down = np.array([0.0, 0.0, -1.0])
    u = down - (down @ n) * n
    u /= np.linalg.norm(u)
    radial = elbow - (elbow @ n) * n
    return math.degrees(math.atan2(radial @ np.cross(u, n), radial @ u))


def test_human_takes_the_shipped_prior_and_holds_the_hand(monkeypatch, capsys):
    code, (result,), err = run(monkeypatch, capsys, [json.dumps(FRONT)], "--method", "human")
    assert code == 0 and err == ""
    assert result["method"] == "human" and result["converged"] and result["limits_ok"]
    assert result["position_error_mm"] < 1.0 and result["orientation_error_deg"] < 0.5
    prior = load_swivel_prior()
    wanted = math.degrees(prior.predict_out_rad(np.array(FRONT["position"]), 0.57, None))
    assert abs(swivel_out_deg(result) - wanted) < 0.1  # the front pose's arc holds it


def test_an_elbow_hint_moves_the_elbow_towards_it(monkeypatch, capsys):
    hinted = dict(FRONT, elbow=[0.25, 0.10, -0.15])
    code, (plain, with_hint), err = run(
        monkeypatch, capsys, [json.dumps(FRONT), json.dumps(hinted)]
    )
    assert code == 0
    hint = np.array(hinted["elbow"])
    d_plain = np.linalg.norm(np.array(plain["points_m"]["elbow"]) - hint)
    d_hint = np.linalg.norm(np.array(with_hint["points_m"]["elbow"]) - hint)
    assert d_hint < d_plain - 0.05 and with_hint["converged"] and with_hint["limits_ok"]
    np.testing.assert_allclose(with_hint["points_m"]["wrist"], FRONT["position"], atol=1e-3)


def test_a_bad_elbow_hint_is_one_line_naming_it(monkeypatch, capsys):
    bad = dict(FRONT, elbow=[0.1, "x", 0.0])
    code, results, err = run(monkeypatch, capsys, [json.dumps(FRONT), json.dumps(bad)])
    assert code == 2 and len(results) == 1
    assert len(err.strip().splitlines()) == 1 and "line 2" in err and "elbow" in err


def test_path_goes_on_from_the_previous_answer(monkeypatch, capsys):
    lines = []
    for k in range(12):
        target = dict(FRONT, position=[0.05 + 0.01 * k, 0.35, -0.15 - 0.005 * k])
        lines.append(json.dumps(target))
    code, results, _ = run(monkeypatch, capsys, lines, "--path")
    assert code == 0 and all(r["converged"] for r in results)
    elbows = np.array([r["points_m"]["elbow"] for r in results])
    assert np.max(np.linalg.norm(np.diff(elbows, axis=0), axis=1)) < 0.03  # no jump
    assert all(r["iterations"] <= 3 for r in results[1:])  # warm-started: a step or two each


def test_fit_prior_writes_the_shipped_prior_again(tmp_path, capsys):
    out = tmp_path / "prior.toml"
    assert main(["fit-prior", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "--method human" in printed and "best constant swivel" in printed
    import tomllib

    fitted = swivel_prior_from_dict(tomllib.loads(out.read_text()), str(out))
    shipped = load_swivel_prior()
    assert dict(fitted.provenance)["data_sha256"] == dict(shipped.provenance)["data_sha256"]
    np.testing.assert_allclose(fitted.coefficients, shipped.coefficients, atol=1e-7)
    assert abs(fitted.intercept_rad - shipped.intercept_rad) < 1e-7


def test_fit_prior_refuses_a_negative_penalty(capsys):
    assert main(["fit-prior", "--lambda", "-1"]) == 2
    assert "--lambda" in capsys.readouterr().err


def test_fit_prior_records_the_command_as_given_and_checks_out_first(tmp_path, capsys):
    # A review: the recorded command always read `--out config/swivel_prior.toml` and `--lambda`
    # rounded to 6 digits (12.3456789 -> 12.3457, the TOML's ridge_lambda too); an unwritable
    # --out was refused only after the whole fit.
    import tomllib

    out = tmp_path / "mine.toml"
    assert main(["fit-prior", "--out", str(out), "--lambda", "12.3456789"]) == 0
    written = tomllib.loads(out.read_text())
    assert written["model"]["ridge_lambda"] == 12.3456789
    assert f"armik fit-prior --out {out} --lambda 12.3456789" in out.read_text()
    capsys.readouterr()
    assert main(["fit-prior", "--out", str(tmp_path / "no" / "such" / "x.toml")]) == 2
    printed = capsys.readouterr()
    assert "--out" in printed.err and printed.out == ""  # refused before the fit printed a line
