from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armik.errors import InputError
from armik.kinematics.frames import orthonormality_error
from armik.teleop.pose import (
    HandPose,
    MessageFieldError,
    message_from_pose,
    orientation_from_message,
    pose_from_json,
    pose_from_message,
    unknown_fields,
)

R_Z90 = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]


def message(**overrides: object) -> dict[str, object]:
    base: dict[str, object] = {
        "t": 1.5,
        "position": [0.1, 0.2, -0.3],
        "orientation": {"matrix": R_Z90},
    }
    base.update(overrides)
    return base


def test_valid_message_parses() -> None:
    pose = pose_from_message(message())
    assert pose.t_s == 1.5
    np.testing.assert_array_equal(pose.position_m, [0.1, 0.2, -0.3])
    np.testing.assert_allclose(pose.R_body_hand, R_Z90)
    assert pose.enabled is True
    assert pose_from_message(message(enabled=False)).enabled is False


def test_pose_arrays_are_read_only_copies() -> None:
    position = np.array([0.1, 0.2, 0.3])
    pose = HandPose(0.0, position, np.eye(3))
    position[0] = 9.0
    assert pose.position_m[0] == 0.1
    with pytest.raises(ValueError):
        pose.position_m[0] = 1.0


def test_quaternion_orders_give_the_same_matrix(rng: np.random.Generator) -> None:
    for xyzw in Rotation.random(20, random_state=1).as_quat():
        scaled = 3.7 * xyzw  # not unit: must be normalised
        wxyz = [scaled[3], *scaled[:3]]
        from_wxyz = orientation_from_message({"quat_wxyz": list(wxyz)})
        from_xyzw = orientation_from_message({"quat_xyzw": list(scaled)})
        np.testing.assert_allclose(from_wxyz, from_xyzw, atol=1e-12)
        np.testing.assert_allclose(from_xyzw, Rotation.from_quat(xyzw).as_matrix(), atol=1e-12)


@pytest.mark.parametrize("scale", [1e-300, 1e-12, 1e300])
def test_a_quaternion_of_any_non_zero_norm_is_its_direction(scale: float) -> None:
    # DESIGN.md: "a quaternion of any non-zero norm is accepted (normalised)"; below a norm of
    # 1e-9 it had been refused as a zero quaternion.
    c = math.cos(math.pi / 4)
    np.testing.assert_allclose(
        orientation_from_message({"quat_wxyz": [c * scale, 0, 0, c * scale]}), R_Z90, atol=1e-12
    )


def test_wxyz_order_is_really_w_first() -> None:
    # 90° about Z: w = cos 45°, z = sin 45°.
    c = math.cos(math.pi / 4)
    np.testing.assert_allclose(
        orientation_from_message({"quat_wxyz": [c, 0, 0, c]}), R_Z90, atol=1e-12
    )
    np.testing.assert_allclose(
        orientation_from_message({"quat_xyzw": [0, 0, c, c]}), R_Z90, atol=1e-12
    )


def test_q_and_minus_q_are_the_same_orientation() -> None:
    q = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_quat()
    a = orientation_from_message({"quat_xyzw": list(q)})
    b = orientation_from_message({"quat_xyzw": list(-q)})
    np.testing.assert_allclose(a, b, atol=1e-12)


NOT_ORTHONORMAL = [
    [1.0, 0.05, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
]  # 3 decimals of rounding: 2e-3
REFLECTION = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]

BAD_MESSAGES = [
    ("missing t", {"position": [0, 0, 0], "orientation": {"matrix": R_Z90}}, "t", "missing"),
    ("missing position", {"t": 0, "orientation": {"matrix": R_Z90}}, "position", "missing"),
    ("missing orientation", {"t": 0, "position": [0, 0, 0]}, "orientation", "missing"),
    ("t string", message(t="1.0"), "t", "number"),
    ("t bool", message(t=True), "t", "number"),
    ("position short", message(position=[0, 0]), "position", "3 numbers"),
    ("position huge int", message(position=[10**400, 0, 0]), "position[0]", "too large"),
    ("position not list", message(position="0,0,0"), "position", "array"),
    ("position string item", message(position=[0, "x", 0]), "position[1]", "number"),
    ("position inf", message(position=[0, 0, math.inf]), "position[2]", "not finite"),
    ("position nan", message(position=[math.nan, 0, 0]), "position[0]", "not finite"),
    ("enabled string", message(enabled="no"), "enabled", "true or false"),
    ("misspelt top key", message(enable=False), "enable", "did you mean 'enabled'"),
    ("orientation not object", message(orientation=[1, 0, 0, 0]), "orientation", "object"),
    ("orientation empty", message(orientation={}), "orientation", "exactly one"),
    (
        "matrix and quaternion",
        message(orientation={"matrix": R_Z90, "quat_wxyz": [1, 0, 0, 0]}),
        "orientation",
        "'matrix' and 'quat_wxyz'",
    ),
    (
        "unknown orientation key",
        message(orientation={"quat": [1, 0, 0, 0]}),
        "orientation",
        "'quat'",
    ),
    (
        "zero quaternion",
        message(orientation={"quat_wxyz": [0, 0, 0, 0]}),
        "orientation.quat_wxyz",
        "zero",
    ),
    (
        "quaternion short",
        message(orientation={"quat_xyzw": [0, 0, 1]}),
        "orientation.quat_xyzw",
        "4 numbers",
    ),
    (
        "quaternion nan",
        message(orientation={"quat_xyzw": [0, 0, math.nan, 1]}),
        "orientation.quat_xyzw[2]",
        "not finite",
    ),
    ("matrix 2 rows", message(orientation={"matrix": R_Z90[:2]}), "orientation.matrix", "3 rows"),
    (
        "matrix short row",
        message(orientation={"matrix": [[1, 0], [0, 1, 0], [0, 0, 1]]}),
        "orientation.matrix[0]",
        "3 numbers",
    ),
    (
        "matrix not orthonormal",
        message(orientation={"matrix": NOT_ORTHONORMAL}),
        "orientation.matrix",
        "not a rotation",
    ),
    (
        "matrix reflection",
        message(orientation={"matrix": REFLECTION}),
        "orientation.matrix",
        "reflection",
    ),
    ("not an object", [1, 2, 3], "message", "JSON object"),
]


@pytest.mark.parametrize(
    ("obj", "field", "words"), [c[1:] for c in BAD_MESSAGES], ids=[c[0] for c in BAD_MESSAGES]
)
def test_bad_message_names_the_field(obj: object, field: str, words: str) -> None:
    with pytest.raises(MessageFieldError) as info:
        pose_from_message(obj)
    err = info.value
    assert isinstance(err, InputError)
    assert err.field == field
    assert str(err).startswith(f"{field}: ")
    assert words in str(err)
    assert "\n" not in str(err)


def test_an_exact_matrix_is_kept_and_a_nearly_exact_one_made_exact() -> None:
    np.testing.assert_array_equal(orientation_from_message({"matrix": R_Z90}), R_Z90)
    nearly = np.array(R_Z90) + 2e-4 * np.array([[1, 0, 0], [0, 0, 0], [0, 0, 0]])
    out = orientation_from_message({"matrix": nearly.tolist()})
    assert orthonormality_error(out) < 1e-12 and np.abs(out - nearly).max() < 2e-4


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('{"t": NaN, "position": [0,0,0], "orientation": {"quat_wxyz": [1,0,0,0]}}', "NaN"),
        (
            '{"t": 0, "position": [Infinity,0,0], "orientation": {"quat_wxyz": [1,0,0,0]}}',
            "Infinity",
        ),
        ('{"t": 0, "position": [0,0,0]', "not valid JSON"),
        (b"\xff\xfe", "UTF-8"),
    ],
    ids=["nan", "infinity", "truncated", "binary"],
)
def test_bad_json_text(text: str | bytes, words: str) -> None:
    with pytest.raises(InputError, match=words):
        pose_from_json(text)


def test_json_round_trip_through_message_from_pose() -> None:
    pose = pose_from_message(message(enabled=False))
    again = pose_from_json(json.dumps(message_from_pose(pose)))
    assert again.t_s == pose.t_s and again.enabled is False
    np.testing.assert_array_equal(again.position_m, pose.position_m)
    np.testing.assert_array_equal(again.R_body_hand, pose.R_body_hand)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"t_s": math.nan},
        {"position_m": [0.0, math.inf, 0.0]},
        {"position_m": [0.0, 0.0]},
        {"R_body_hand": np.diag([1.0, 1.0, -1.0])},
        {"R_body_hand": 2.0 * np.eye(3)},
        {"t_s": "0"},
        {"position_m": ["a", "b", "c"]},
    ],
    ids=[
        "nan-time",
        "inf-position",
        "short-position",
        "reflection",
        "scaled",
        "str-time",
        "str-pos",
    ],
)
def test_hand_pose_validates(kwargs: dict[str, object]) -> None:
    args: dict[str, object] = {"t_s": 0.0, "position_m": np.zeros(3), "R_body_hand": np.eye(3)}
    args.update(kwargs)
    with pytest.raises(InputError):
        HandPose(**args)  # type: ignore[arg-type]


def test_a_matrix_printed_with_six_decimals_is_made_a_rotation():
    exact = Rotation.from_euler("xyz", [0.3, -0.7, 1.1]).as_matrix()
    printed = np.round(exact, 6)
    assert orthonormality_error(printed) > 1e-6  # what the strict check used to refuse
    pose = pose_from_message(message(orientation={"matrix": printed.tolist()}))
    assert orthonormality_error(pose.R_body_hand) < 1e-12
    np.testing.assert_allclose(pose.R_body_hand, exact, atol=2e-6)


def test_extra_fields_are_ignored_but_read_where_armik_knows_them():
    obj = message(seq=17, gripper=0.4, elbow=[0.2, 0.1, -0.2], frame_id="tracker", confidence=0.9)
    pose = pose_from_message(obj)
    assert (pose.seq, pose.gripper) == (17, 0.4)
    np.testing.assert_allclose(pose.elbow_m, [0.2, 0.1, -0.2])
    assert unknown_fields(obj) == ("confidence", "frame_id")
    again = pose_from_message(message_from_pose(pose))  # recorded and replayed, all kept
    assert (again.seq, again.gripper) == (17, 0.4) and again.elbow_m is not None


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"gripper": 1.5}, "gripper"),
        ({"seq": "x"}, "seq"),
        ({"elbow": [0, 0]}, "elbow"),
        ({"elbow": [2000, 0, 0]}, "elbow"),  # 2 km: no device coordinate
    ],
)
def test_bad_optional_fields_name_themselves(extra, field):
    with pytest.raises(MessageFieldError) as info:
        pose_from_message(message(**extra))
    assert info.value.field == field


def test_json_nested_a_thousand_deep_is_a_dropped_message_not_a_crash():
    # A review: b"[" * 2000 as a datagram raised RecursionError through the loop and ended the
    # session ("internal error"); a garbled message must be dropped and counted.
    from armik.teleop.pose import MessageFieldError, load_json

    with pytest.raises(MessageFieldError, match="nested too deeply"):
        load_json(b"[" * 2000)


def test_an_elbow_far_from_the_device_origin_is_parsed_its_distance_checked_once_mapped():
    # A review: a Y-up tracker with the operator 2 m from its origin sent an elbow 2.39 m from
    # that origin; the shoulder check ran in the device frame and dropped the whole pose.
    pose = pose_from_message(message(elbow=[1.5, 1.1, -1.5]))
    np.testing.assert_allclose(pose.elbow_m, [1.5, 1.1, -1.5])


def test_a_line_with_a_byte_order_mark_is_read():
    # A review: a JSON line saved with a BOM (some Windows editors) was rejected, exit 2.
    from armik.teleop.pose import load_json

    assert load_json('\ufeff{"t": 1}') == {"t": 1}
    assert load_json(b'\xef\xbb\xbf{"t": 1}') == {"t": 1}


@pytest.mark.parametrize(
    "key", ["ENABLED", "isEnabled", "Is_Enabled", "deadman", "dead-man", "engaged"]
)
def test_other_spellings_of_the_dead_man_switch_drop_the_message(key):
    # A review: these parsed as enabled=True with one "ignoring fields" warning, so a device's
    # released switch kept the arm moving.
    with pytest.raises(MessageFieldError, match="did you mean 'enabled'"):
        pose_from_message(message(**{key: False}))


def test_extra_fields_that_are_no_spelling_of_a_known_one_are_still_ignored():
    pose = pose_from_message(message(confidence=0.9, frame_id="tracker", timestamp=3.0))
    assert pose.enabled


def test_a_key_given_twice_is_refused_not_taken_last_wins():
    # A review: {"enabled": false, "enabled": true} was taken as enabled (the last one).
    from armik.teleop.pose import load_json

    with pytest.raises(MessageFieldError, match="enabled: given twice"):
        load_json('{"t": 1, "enabled": false, "enabled": true}')
    with pytest.raises(MessageFieldError, match="w: given twice"):
        load_json('{"orientation": {"quat_wxyz": [1, 0, 0, 0]}, "x": {"w": 1, "w": 2}}')


@pytest.mark.parametrize(
    "extra",
    [{"position_m": [0.1, 0.2, 0.3]}, {"positions": 3}, {"orientation_deg": [0, 0, 0]},
     {"gripper_raw": 0}, {"elbow_m": [0, 0, 0]}, {"enabled_at": 12.5}],
)  # fmt: skip
def test_an_extra_field_like_one_armik_reads_is_ignored_not_a_dropped_pose(extra):
    # A review: these dropped the whole pose ("did you mean ..."), so a sender with such a
    # debug field never moved the arm; DESIGN: unknown fields are ignored and counted.
    pose = pose_from_message({**message(enabled=True), **extra})
    assert pose.enabled and pose.position_m.shape == (3,)


@pytest.mark.parametrize(
    ("fields", "meant"),
    [({"arms": "left"}, "arm"), ({"enabled": True, "enable": False}, "enabled"),
     ({"enabled": True, "enable": 0}, "enabled"), ({"enabled": True, "deadman": "off"}, "enabled"),
     ({"gripper": 0.5, "Enabled": False}, "enabled"), ({"positon": [0, 0.3, 0]}, "position")],
)  # fmt: skip
def test_a_misspelt_switch_arm_or_required_field_still_drops_the_pose(fields, meant):
    base = message()
    if "positon" in fields:
        del base["position"]
    with pytest.raises(MessageFieldError, match=f"did you mean {meant!r}"):
        pose_from_message({**base, **fields})


def test_the_ignored_fields_warning_names_the_field_each_may_misspell(tmp_path, caplog):
    import json as json_

    from armik.teleop.sources import FilePoseSource

    line = {**message(), "gripper_raw": 0, "confidence": 0.9}
    path = tmp_path / "p.jsonl"
    path.write_text(json_.dumps(line, default=list) + "\n")
    with FilePoseSource(path, lambda: 0.0) as source:
        assert source.poll() is not None
    assert "confidence, gripper_raw (not 'gripper'?) (further" in caplog.text


@pytest.mark.parametrize(("sent", "taken"), [(-1e-17, 0.0), (1.0000001, 1.0), (1.009, 1.0)])
def test_a_gripper_value_a_rounding_past_its_range_is_clamped_not_a_dropped_pose(sent, taken):
    # A review: 1.0000001 from a sender's float arithmetic dropped the whole arm pose.
    assert pose_from_message(message(gripper=sent)).gripper == taken
    with pytest.raises(MessageFieldError, match="gripper"):
        pose_from_message(message(gripper=1.02))
