"""The measured-posture loader: parsing, units, mirroring, derived columns, hand frames, errors."""

from __future__ import annotations

import csv
import math
from collections import Counter
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

from armik.errors import InputError
from armik.validate.reference_data import (
    Landmarks,
    MeasuredReach,
    ReferenceDataError,
    elbow_flexion_from_points_rad,
    hand_frame_from_landmarks,
    load_adl_endpoints,
    required_columns,
    segment_lengths_m,
    swivel_out_rad,
)

DATA = Path(str(files("armik.validate") / "data" / "ue_adl_endpoints.csv"))


@pytest.fixture(scope="module")
def reaches() -> list[MeasuredReach]:
    return load_adl_endpoints()


def test_row_count_and_design(reaches: list[MeasuredReach]) -> None:
    assert len(reaches) == 240
    cells = Counter((r.task, r.side) for r in reaches)
    tasks = ("reach_forward", "reach_across", "drink_grasp")
    assert cells == {(task, side): 40 for task in tasks for side in "RL"}
    assert len({r.participant for r in reaches}) == 8


def test_first_row_parsed_and_converted_to_metres(reaches: list[MeasuredReach]) -> None:
    # Values typed from the first data line of the CSV (millimetres and degrees there).
    r = reaches[0]
    assert (r.source_file, r.participant, r.sex, r.side, r.task) == (
        "ADL001/ADL001FR1.csv",
        "ADL001",
        "F",
        "R",
        "reach_forward",
    )
    assert (r.trial, r.frame, r.start_frame) == (1, 182, 1)
    assert r.height_m == pytest.approx(1.702)
    assert (r.upper_arm_m, r.lower_arm_m) == pytest.approx((0.325, 0.255))
    assert r.cluster_fit_rms_m == pytest.approx(0.00068)
    np.testing.assert_allclose(r.key.greater_tubercle_m, [0.0181, 0.0128, 0.0116])  # type: ignore[arg-type]
    np.testing.assert_allclose(r.key.elbow_m, [-0.0017, 0.2108, -0.1762])
    np.testing.assert_allclose(r.key.wrist_m, [0.0030, 0.4509, -0.2318])
    np.testing.assert_allclose(r.key.finger_base_m, [-0.0295, 0.5416, -0.2620])
    np.testing.assert_allclose(r.key.thumb_m, [-0.0808, 0.5396, -0.2858])  # type: ignore[arg-type]
    np.testing.assert_allclose(r.key.fingertip_m, [-0.0306, 0.6086, -0.2956])  # type: ignore[arg-type]
    np.testing.assert_allclose(r.key.sternum_m, [-0.1818, 0.0221, -0.0066])  # type: ignore[arg-type]
    np.testing.assert_allclose(r.start.elbow_m, [0.0430, -0.0039, -0.2713])
    np.testing.assert_allclose(r.start.wrist_m, [0.0178, 0.2407, -0.2478])
    np.testing.assert_allclose(r.start.finger_base_m, [-0.0254, 0.3215, -0.2321])
    np.testing.assert_allclose(r.shoulder_shift_m, [-0.0222, 0.0309, 0.0368])
    assert r.swivel_out_rad == pytest.approx(math.radians(-2.96))
    assert r.elbow_flexion_rad == pytest.approx(math.radians(26.91))
    assert r.start.thumb_m is None and r.start.fingertip_m is None
    np.testing.assert_array_equal(r.key.shoulder_m, np.zeros(3))


def test_points_are_read_only(reaches: list[MeasuredReach]) -> None:
    with pytest.raises(ValueError):
        reaches[0].key.wrist_m[0] = 1.0


def test_explicit_path_gives_the_same_rows(reaches: list[MeasuredReach]) -> None:
    again = load_adl_endpoints(DATA)
    assert [r.source_file for r in again] == [r.source_file for r in reaches]


@pytest.mark.parametrize("side", ["R", "L"])
def test_every_row_reads_as_a_right_arm(reaches: list[MeasuredReach], side: str) -> None:
    rows = [r for r in reaches if r.side == side]
    # Lateral landmarks on +X: the greater tubercle (25 mm lateral of S_est by construction) and
    # the lateral epicondyle. An unmirrored left arm would have them on −X.
    assert all(r.key.greater_tubercle_m[0] > 0 for r in rows)  # type: ignore[index]
    assert all(r.key.lateral_epicondyle_m[0] > r.key.medial_epicondyle_m[0] for r in rows)  # type: ignore[index]
    across = [r.key.wrist_m[0] for r in rows if r.task == "reach_across"]
    assert max(across) < -0.1  # the wrist crosses towards the contralateral side
    # Handedness: with a right-handed hand frame the thumb lies on the palmar side (w < 0).
    palmar = [
        float((r.key.thumb_m - r.key.wrist_m) @ hand_frame_from_landmarks(r.key)[:, 2]) < 0  # type: ignore[operator]
        for r in rows
    ]
    assert np.mean(palmar) > 0.9


def test_recomputed_swivel_and_flexion_match_the_file(reaches: list[MeasuredReach]) -> None:
    # The file's columns are rounded to 0.01° and the points to 0.1 mm.
    for r in reaches:
        s, e, w = r.key.shoulder_m, r.key.elbow_m, r.key.wrist_m
        assert math.degrees(swivel_out_rad(s, e, w) - r.swivel_out_rad) == pytest.approx(0, abs=0.1)
        flexion = elbow_flexion_from_points_rad(s, e, w)
        assert math.degrees(flexion - r.elbow_flexion_rad) == pytest.approx(0, abs=0.05)


@pytest.mark.parametrize(
    ("elbow", "expected_deg"),
    [
        ((0.0, 0.25, -0.1), 0.0),  # lowest elbow on the circle
        ((0.1, 0.25, 0.0), 90.0),  # outward
        ((-0.1, 0.25, 0.0), -90.0),  # inward
        ((0.0, 0.25, 0.1), 180.0),  # up
    ],
    ids=["low", "out", "in", "up"],
)
def test_swivel_sign_convention(elbow: tuple[float, float, float], expected_deg: float) -> None:
    # Wrist straight ahead of the shoulder: n = +Y, u = −Z, v = u × n = +X (outward positive).
    got = swivel_out_rad(np.zeros(3), np.array(elbow), np.array([0.0, 0.5, 0.0]))
    assert math.degrees(got) == pytest.approx(expected_deg)


def test_swivel_undefined_for_a_vertical_axis() -> None:
    with pytest.raises(InputError):
        swivel_out_rad(np.zeros(3), np.array([0.1, 0.0, -0.2]), np.array([0.0, 0.0, -0.5]))


def test_elbow_flexion_from_points() -> None:
    s, e = np.zeros(3), np.array([0.0, 0.0, -0.3])
    assert elbow_flexion_from_points_rad(s, e, np.array([0.0, 0.0, -0.6])) == pytest.approx(0.0)
    right = elbow_flexion_from_points_rad(s, e, np.array([0.0, 0.27, -0.3]))
    assert math.degrees(right) == pytest.approx(90.0)


def test_segment_lengths(reaches: list[MeasuredReach]) -> None:
    key = np.array([segment_lengths_m(r.key) for r in reaches])
    start = np.array([segment_lengths_m(r.start) for r in reaches])
    assert key.min() > 0.2 and key.max() < 0.35
    # S_est rides on the upper-arm cluster, so |S−E| is the same at both instants.
    np.testing.assert_allclose(key[:, 0], start[:, 0], atol=0.001)
    # E and W ride on different clusters: the forearm length moves a little (soft tissue).
    assert np.median(np.abs(key[:, 1] - start[:, 1])) < 0.01
    # README: the tape UA (from the acromion) is ≈ 30 mm longer than |S_est − E| on average.
    tape = np.array([r.upper_arm_m for r in reaches])
    assert 0.015 < float(np.mean(tape - key[:, 0])) < 0.05


@pytest.mark.parametrize("instant", ["key", "start"])
def test_hand_frames_orthonormal_right_handed(reaches: list[MeasuredReach], instant: str) -> None:
    for r in reaches:
        marks: Landmarks = getattr(r, instant)
        H = hand_frame_from_landmarks(marks)
        np.testing.assert_allclose(H.T @ H, np.eye(3), atol=1e-12)
        assert np.linalg.det(H) == pytest.approx(1.0)
        assert float((marks.wrist_m - marks.elbow_m) @ H[:, 0]) > 0  # u continues the forearm
        if marks.fingertip_m is not None:
            assert float((marks.fingertip_m - marks.wrist_m) @ H[:, 0]) > 0.05


def test_hand_frame_of_the_zero_posture() -> None:
    # docs/algorithm.md zero posture: u = −Z, v = +Y (thumb forward), w = +X.
    w = np.array([0.0, 0.0, -0.57])
    marks = Landmarks(
        elbow_m=np.array([0.0, 0.0, -0.3]),
        wrist_m=w,
        radial_styloid_m=w + [0.0, 0.025, 0.0],
        ulnar_styloid_m=w - [0.0, 0.025, 0.0],
        finger_base_m=w + [0.0, 0.01, -0.09],  # not exactly along −Z: v is orthogonalised
    )
    H = hand_frame_from_landmarks(marks)
    u = np.array([0.0, 0.01, -0.09]) / math.hypot(0.01, 0.09)
    np.testing.assert_allclose(H[:, 0], u, atol=1e-12)
    np.testing.assert_allclose(H[:, 1], np.array([0.0, 0.09, 0.01]) / math.hypot(0.01, 0.09))
    np.testing.assert_allclose(H[:, 2], [1.0, 0.0, 0.0], atol=1e-12)


def test_hand_frame_rejects_degenerate_landmarks() -> None:
    w = np.zeros(3)
    marks = Landmarks(elbow_m=w, wrist_m=w, radial_styloid_m=w, ulnar_styloid_m=w, finger_base_m=w)
    with pytest.raises(InputError, match="coincide"):
        hand_frame_from_landmarks(marks)


# ---------------------------------------------------------------- corrupted copies
def _write_copy(tmp_path: Path, edit_header: str | None, cell: tuple[int, str, str] | None) -> Path:
    """Copy the data file, dropping column `edit_header` or setting (data row, column, text)."""
    with DATA.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    header = [c for c in rows[0] if c != edit_header]
    if cell is not None:
        rows[cell[0]][cell[1]] = cell[2]
    out = tmp_path / "broken.csv"
    with out.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=header, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    return out


def test_missing_column_is_a_one_line_error(tmp_path: Path) -> None:
    path = _write_copy(tmp_path, "E_y_mm", None)
    with pytest.raises(ReferenceDataError) as caught:
        load_adl_endpoints(path)
    message = str(caught.value)
    assert "\n" not in message
    assert message == f"{path}: line 1, column 'E_y_mm': missing from the header"
    assert (caught.value.line, caught.value.column) == (1, "E_y_mm")


@pytest.mark.parametrize(
    ("row", "column", "text", "fragment"),
    [
        (4, "W_z_mm", "abc", "'abc' is not a number"),
        (0, "swivel_out_deg", "", "'' is not a number"),
        (239, "height_m", "nan", "'nan' is not a number"),
        (10, "trial", "2.5", "2.5 is not an integer"),
        (7, "side", "X", "'X' is not one of R, L"),
    ],
    ids=["text in number", "empty", "nan", "fractional int", "bad side"],
)
def test_bad_cell_is_a_one_line_error(
    tmp_path: Path, row: int, column: str, text: str, fragment: str
) -> None:
    path = _write_copy(tmp_path, None, (row, column, text))
    with pytest.raises(ReferenceDataError) as caught:
        load_adl_endpoints(path)
    message = str(caught.value)
    assert "\n" not in message
    # data row 0 is line 2 (after the header)
    assert message == f"{path}: line {row + 2}, column '{column}': {fragment}"
    assert isinstance(caught.value, InputError)


def test_required_columns_are_all_in_the_file() -> None:
    with DATA.open(newline="") as stream:
        header = next(csv.reader(stream))
    assert set(required_columns()) <= set(header)
    assert len(required_columns()) == len(header)  # every column of the file is read


def test_missing_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read reference data"):
        load_adl_endpoints(tmp_path / "absent.csv")


def _shipped_folder_holding(tmp_path: Path, data: bytes | None) -> Path:
    """A stand-in for the installed ``armik.validate`` folder whose data file holds ``data``."""
    (tmp_path / "data").mkdir()
    if data is not None:
        (tmp_path / "data" / "ue_adl_endpoints.csv").write_bytes(data)
    return tmp_path


@pytest.mark.parametrize(
    ("damage", "says"),
    [
        (lambda b: b[: len(b) // 2], "not the published file"),  # cut short: half the rows
        (lambda b: b.replace(b"drink_grasp", b"reach_across", 1), "not the published file"),
        (lambda b: None, "cannot be read"),  # gone
    ],
    ids=["cut", "edited", "missing"],
)
def test_a_damaged_shipped_file_is_refused_in_one_line_not_read(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys, damage, says
) -> None:
    import armik.validate.reference_data as reference_data
    from armik.cli import main

    folder = _shipped_folder_holding(tmp_path, damage(DATA.read_bytes()))
    monkeypatch.setattr(reference_data, "files", lambda package: folder)
    with pytest.raises(InputError, match=says) as caught:
        load_adl_endpoints()
    assert caught.value.source == "armik.validate/data/ue_adl_endpoints.csv"
    assert "reinstall armik" in str(caught.value)
    assert main(["fit-prior", "--out", str(tmp_path / "prior.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err
    assert not (tmp_path / "prior.toml").exists()


def test_the_shipped_file_is_the_published_one_whose_hash_the_prior_records() -> None:
    import hashlib

    from armik.config import load_swivel_prior
    from armik.validate.reference_data import DATA_SHA256

    assert hashlib.sha256(DATA.read_bytes()).hexdigest() == DATA_SHA256
    assert dict(load_swivel_prior().provenance)["data_sha256"] == DATA_SHA256
    assert len(load_adl_endpoints()) == 240
