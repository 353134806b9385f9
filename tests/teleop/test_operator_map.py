from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from armik.errors import ConfigError
from armik.teleop.motions import H_REST
from armik.teleop.operator_map import Clutch, OperatorMap
from armik.teleop.pose import HandPose

from .conftest import some


def some_update(clutch: Clutch, p: HandPose) -> HandPose:
    return some(clutch.update(p))


Y_UP_TO_Z_UP = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]


def pose(
    p: list[float], R: np.ndarray | None = None, t: float = 0.0, enabled: bool = True
) -> HandPose:
    return HandPose(t, np.array(p, dtype=float), np.eye(3) if R is None else R, enabled)


def test_default_is_identity() -> None:
    m = OperatorMap.from_table({})
    R = Rotation.from_euler("xyz", [0.1, 0.2, 0.3]).as_matrix()
    out = m.apply(pose([0.1, 0.2, 0.3], R, t=4.0, enabled=False))
    np.testing.assert_array_equal(out.position_m, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(out.R_body_hand, R)
    assert out.t_s == 4.0 and out.enabled is False


def test_full_mapping_against_hand_computed_values() -> None:
    m = OperatorMap.from_table(
        {
            "rotation_matrix": Y_UP_TO_Z_UP,
            "offset_m": [0.0, 0.3, -0.1],
            "scale": 2.0,
            "mirror": False,
        }
    )
    # Operator (Y up): hand 0.1 m up and 0.05 m right  ->  body: Z up.
    out = m.apply(pose([0.05, 0.1, 0.0]))
    np.testing.assert_allclose(out.position_m, [0.0 + 2 * 0.05, 0.3 + 0.0, -0.1 + 2 * 0.1])
    np.testing.assert_allclose(out.R_body_hand, np.array(Y_UP_TO_Z_UP, dtype=float))


def test_scale_applies_to_translation_only() -> None:
    m = OperatorMap(scale=1.5)
    R = Rotation.from_rotvec([0.0, 0.0, 1.0]).as_matrix()
    out = m.apply(pose([0.2, -0.1, 0.4], R))
    np.testing.assert_allclose(out.position_m, [0.3, -0.15, 0.6])
    np.testing.assert_allclose(out.R_body_hand, R)


def test_mirror_turns_a_hanging_left_hand_into_the_right_rest_pose() -> None:
    # A left arm hanging, thumb forward, seen in the operator frame: u = −Z, v = +Y, w = u × v = +X.
    left = pose([-0.0, 0.0, -0.57], np.column_stack([[0, 0, -1], [0, 1, 0], [1, 0, 0]]))
    out = OperatorMap(mirror=True).apply(pose([0.1, 0.2, -0.5], left.R_body_hand))
    np.testing.assert_allclose(out.position_m, [-0.1, 0.2, -0.5])
    np.testing.assert_allclose(out.R_body_hand, H_REST)


def test_mirror_keeps_u_and_v_as_mirrored_directions(rng: np.random.Generator) -> None:
    M = np.diag([-1.0, 1.0, 1.0])
    for R in Rotation.random(20, random_state=2).as_matrix():
        out = OperatorMap(mirror=True).apply(pose([0.0, 0.0, 0.0], R)).R_body_hand
        np.testing.assert_allclose(out[:, 0], M @ R[:, 0], atol=1e-12)
        np.testing.assert_allclose(out[:, 1], M @ R[:, 1], atol=1e-12)
        assert np.linalg.det(out) == pytest.approx(1.0)
        twice = OperatorMap(mirror=True).apply(pose([0.0, 0.0, 0.0], out)).R_body_hand
        np.testing.assert_allclose(twice, R, atol=1e-12)


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"ofset_m": [0, 0, 0]}, "unknown key 'ofset_m'"),
        ({"scale": 0.0}, "scale"),
        ({"scale": -1.0}, "scale"),
        ({"scale": "2"}, "scale"),
        ({"scale": True}, "scale"),
        ({"mirror": "yes"}, "mirror"),
        ({"offset_m": [0, 0]}, "offset_m"),
        ({"offset_m": [0, math.nan, 0]}, "offset_m[1]"),
        ({"rotation_matrix": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}, "rotation_matrix"),
        ({"rotation_matrix": [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]}, "rotation_matrix"),
    ],
    ids=[
        "unknown",
        "zero-scale",
        "neg-scale",
        "str-scale",
        "bool-scale",
        "str-mirror",
        "short-offset",
        "nan-offset",
        "reflection",
        "skewed",
    ],
)
def test_from_table_rejects_bad_tables(table: dict[str, object], words: str) -> None:
    with pytest.raises(ConfigError) as info:
        OperatorMap.from_table(table)
    assert words in str(info.value)
    assert "[operator]" in str(info.value)


def test_clutch_holds_while_released_and_reanchors() -> None:
    clutch = Clutch(held=pose([0.0, 0.3, 0.0]))
    assert some_update(clutch, pose([1.0, 1.0, 1.0], enabled=False)).position_m.tolist() == [
        0.0,
        0.3,
        0.0,
    ]
    # Engage at operator (1, 1, 1): no jump; then move +0.1 in X.
    np.testing.assert_allclose(
        some_update(clutch, pose([1.0, 1.0, 1.0])).position_m, [0.0, 0.3, 0.0]
    )
    np.testing.assert_allclose(
        some_update(clutch, pose([1.1, 1.0, 1.0])).position_m, [0.1, 0.3, 0.0]
    )
    assert clutch.engaged
    # Release, move the hand far away, re-engage: the target stays put.
    held = some_update(clutch, pose([1.1, 1.0, 1.0], enabled=False))
    assert held.enabled is False and not clutch.engaged
    np.testing.assert_allclose(
        some_update(clutch, pose([5.0, -3.0, 2.0], enabled=False)).position_m, [0.1, 0.3, 0.0]
    )
    np.testing.assert_allclose(
        some_update(clutch, pose([5.0, -3.0, 2.0])).position_m, [0.1, 0.3, 0.0]
    )
    np.testing.assert_allclose(
        some_update(clutch, pose([5.0, -2.9, 2.0])).position_m, [0.1, 0.4, 0.0]
    )


def test_clutch_without_initial_target_is_absolute_first() -> None:
    clutch = Clutch()
    assert clutch.update(pose([0.2, 0.2, 0.2], enabled=False)) is None
    np.testing.assert_allclose(
        some_update(clutch, pose([0.2, 0.2, 0.2])).position_m, [0.2, 0.2, 0.2]
    )


def test_clutch_rotation_delta_is_in_the_body_frame() -> None:
    held = Rotation.from_rotvec([0.0, 0.0, 0.7]).as_matrix()
    clutch = Clutch(held=pose([0.0, 0.0, 0.0], held))
    engage = Rotation.from_rotvec([0.5, 0.0, 0.0]).as_matrix()
    some_update(clutch, pose([0.0, 0.0, 0.0], engage))
    turn = Rotation.from_rotvec([0.0, 0.3, 0.0]).as_matrix()  # operator turns about body Y
    out = some_update(clutch, pose([0.0, 0.0, 0.0], turn @ engage))
    np.testing.assert_allclose(out.R_body_hand, turn @ held, atol=1e-12)


vectors = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)
rotvecs = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)
steps = st.lists(st.tuples(vectors, rotvecs, st.booleans()), min_size=1, max_size=12)


@settings(max_examples=60, deadline=None)
@given(steps=steps, start=st.tuples(vectors, rotvecs))
def test_clutch_never_jumps_on_engage_or_release(
    steps: list[tuple[list[float], list[float], bool]], start: tuple[list[float], list[float]]
) -> None:
    held = pose(start[0], Rotation.from_rotvec(start[1]).as_matrix())
    clutch = Clutch(held=held)
    previous = held
    was_enabled = False
    for i, (p, rv, enabled) in enumerate(steps):
        out = some_update(
            clutch, pose(p, Rotation.from_rotvec(rv).as_matrix(), t=float(i), enabled=enabled)
        )
        assert out is not None
        if enabled != was_enabled:  # the transition sample itself must not move the target
            np.testing.assert_allclose(out.position_m, previous.position_m, atol=1e-9)
            np.testing.assert_allclose(out.R_body_hand, previous.R_body_hand, atol=1e-9)
        if not enabled:
            np.testing.assert_allclose(out.position_m, previous.position_m, atol=1e-9)
        previous, was_enabled = out, enabled


@pytest.mark.parametrize("offset", [[0.05, 0.0, 0.0], [0.0, 0.1, -0.1], [-0.15, 0.1, 0.1]])
def test_a_clutch_offset_carries_the_elbow_hint_at_the_operators_swivel(offset):
    # A review: the hint passed through unchanged while the clutch moved the hand target, so on
    # the target's circle it named another swivel (8.6° median, 141° at worst, for 5-20 cm).
    from armik.kinematics.swivel_prior import swivel_out_of

    wrist, elbow = np.array([0.1, 0.35, -0.2]), np.array([0.22, 0.1, -0.22])
    clutch = Clutch(held=HandPose(0.0, wrist + np.array(offset), np.eye(3)))
    clutch.update(HandPose(0.0, wrist, np.eye(3), elbow_m=elbow))  # engage: target = held
    moved = np.array([0.02, -0.03, 0.01])
    out = clutch.update(HandPose(0.1, wrist + moved, np.eye(3), elbow_m=elbow + moved))
    assert out is not None and out.elbow_m is not None
    assert np.allclose(out.position_m, wrist + np.array(offset) + moved)
    want = swivel_out_of(elbow + moved, wrist + moved)
    assert want is not None
    assert swivel_out_of(out.elbow_m, out.position_m) == pytest.approx(want, abs=1e-9)


def test_without_an_offset_the_elbow_hint_is_the_operators():
    wrist, elbow = np.array([0.1, 0.35, -0.2]), np.array([0.22, 0.1, -0.22])
    clutch = Clutch()
    out = clutch.update(HandPose(0.0, wrist, np.eye(3), elbow_m=elbow))
    assert out is not None and np.allclose(out.elbow_m, elbow, atol=1e-12)
