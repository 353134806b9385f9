"""Arm model: zero posture, FK by hand-computed geometry, round trips, mirror, singular cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armik.kinematics.body import ArmBody
from armik.kinematics.frames import (
    MIRROR_X,
    mirror_hand_frame,
    orthonormality_error,
    rot_x,
    rot_y,
    rot_z,
)
from armik.kinematics.posture import (
    JOINT_NAMES,
    AnatomicalAngles,
    ArmPosture,
    anatomical_from_posture,
    forward_kinematics,
    joints_from_posture,
    posture_from_anatomical,
    posture_from_joints,
    posture_from_points,
    rest_posture,
)

BODY = ArmBody(0.30, 0.27, 0.08)
X, Y, Z = np.eye(3)


def deg(value: float) -> float:
    return math.radians(value)


def assert_close(a, b, tol=1e-9):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), atol=tol, rtol=0)


# --- the zero posture of docs/algorithm.md ----------------------------------------------------------


def test_zero_posture_hangs_with_thumb_forward():
    points = forward_kinematics(rest_posture(), BODY)
    assert_close(points.shoulder, [0, 0, 0])
    assert_close(points.elbow, [0, 0, -0.30])
    assert_close(points.wrist, [0, 0, -0.57])
    u, v, w = points.R_shoulder_hand.T
    assert_close(u, -Z)  # hand long axis down
    assert_close(v, Y)  # thumb forward
    assert_close(w, X)
    assert_close(points.grip, [0, 0, -0.65])


def test_zero_posture_is_all_joints_zero():
    joints = joints_from_posture(posture_from_joints({}))
    assert list(joints) == list(JOINT_NAMES)
    assert all(abs(value) < 1e-15 for value in joints.values())


# --- FK of known postures, geometry computed by hand --------------------------------------------


def test_shoulder_flexion_90_points_the_arm_forward():
    points = forward_kinematics(posture_from_joints({"shoulder_flexion": deg(90)}), BODY)
    assert_close(points.elbow, [0, 0.30, 0])
    assert_close(points.wrist, [0, 0.57, 0])
    assert_close(points.R_shoulder_hand[:, 0], Y)  # fingers forward
    assert_close(points.R_shoulder_hand[:, 1], Z)  # thumb up


def test_shoulder_abduction_90_points_the_arm_sideways():
    points = forward_kinematics(posture_from_joints({"shoulder_abduction": deg(90)}), BODY)
    assert_close(points.elbow, [0.30, 0, 0])
    assert_close(points.wrist, [0.57, 0, 0])
    assert_close(points.R_shoulder_hand[:, 1], Y)  # thumb still forward


def test_elbow_flexion_90_brings_the_forearm_forward():
    points = forward_kinematics(posture_from_joints({"elbow_flexion": deg(90)}), BODY)
    assert_close(points.elbow, [0, 0, -0.30])
    assert_close(points.wrist, [0, 0.27, -0.30])
    assert_close(points.R_shoulder_hand[:, 0], Y)  # fingers forward
    assert_close(points.R_shoulder_hand[:, 1], Z)  # thumb up: mid-prone forearm


def test_internal_rotation_swings_the_forearm_to_the_belly():
    joints = {"elbow_flexion": deg(90), "shoulder_rotation": deg(90)}
    points = forward_kinematics(posture_from_joints(joints), BODY)
    assert_close(points.wrist, [-0.27, 0, -0.30])  # medial = −X for a right arm


def test_pronation_90_turns_the_palm_down():
    joints = {"elbow_flexion": deg(90), "forearm_pronation": deg(90)}
    points = forward_kinematics(posture_from_joints(joints), BODY)
    u, v, w = points.R_shoulder_hand.T
    assert_close(u, Y)
    assert_close(v, -X)  # thumb turns inwards
    assert_close(w, Z)  # back of the hand up: palm down


def test_wrist_flexion_moves_the_fingers_to_the_palm_side():
    # Forearm forward and mid-prone: the palm faces medially (−X); flexion bends the fingers there.
    joints = {"elbow_flexion": deg(90), "wrist_flexion": deg(30)}
    u = forward_kinematics(posture_from_joints(joints), BODY).R_shoulder_hand[:, 0]
    assert_close(u, [-math.sin(deg(30)), math.cos(deg(30)), 0])


def test_wrist_abduction_tilts_the_hand_towards_the_thumb():
    joints = {"elbow_flexion": deg(90), "wrist_abduction": deg(20)}
    u = forward_kinematics(posture_from_joints(joints), BODY).R_shoulder_hand[:, 0]
    assert_close(u, [0, math.cos(deg(20)), math.sin(deg(20))])  # thumb is up: tilt up


def test_segment_lengths_are_kept(rng):
    for _ in range(200):
        joints = dict(zip(JOINT_NAMES, rng.uniform(-math.pi, math.pi, 7), strict=True))
        points = forward_kinematics(posture_from_joints(joints), BODY)
        assert np.linalg.norm(points.elbow) == pytest.approx(0.30, abs=1e-12)
        assert np.linalg.norm(points.wrist - points.elbow) == pytest.approx(0.27, abs=1e-12)
        assert orthonormality_error(points.R_shoulder_hand) < 1e-12


# --- round trips on random postures -------------------------------------------------------------

angle = st.floats(-math.pi, math.pi, allow_nan=False)


@st.composite
def joint_angles(draw):
    joints = {name: draw(angle) for name in JOINT_NAMES}
    joints["shoulder_abduction"] = draw(st.floats(-deg(89), deg(89)))  # rig gimbal lock at ±90
    joints["elbow_flexion"] = draw(st.floats(deg(0.5), deg(175)))  # defined by points
    joints["wrist_flexion"] = draw(st.floats(-deg(85), deg(85)))  # wrist singular at ±90
    return joints


def points_of(posture):
    p = forward_kinematics(posture, BODY)
    return np.concatenate([p.elbow, p.wrist, p.R_shoulder_hand.ravel()])


@settings(max_examples=400, deadline=None)
@given(joint_angles())
def test_joints_posture_joints_round_trip(joints):
    posture = posture_from_joints(joints)
    back = joints_from_posture(posture)
    for name in JOINT_NAMES:
        diff = math.remainder(back[name] - joints[name], 2 * math.pi)
        assert abs(diff) < 1e-9, name
    assert_close(points_of(posture_from_joints(back)), points_of(posture))


@settings(max_examples=400, deadline=None)
@given(joint_angles())
def test_posture_anatomical_posture_round_trip(joints):
    posture = posture_from_joints(joints)
    again = posture_from_anatomical(anatomical_from_posture(posture))
    assert_close(again.R_shoulder_humerus, posture.R_shoulder_humerus)
    assert_close(points_of(again), points_of(posture))


@settings(max_examples=400, deadline=None)
@given(
    st.tuples(
        angle,
        st.floats(deg(0.5), deg(179.5)),  # the plane of elevation is undefined at 0 and 180
        angle,
        st.floats(0, math.pi),
        angle,
        st.floats(-deg(85), deg(85)),
        angle,
    )
)
def test_anatomical_posture_anatomical_round_trip(values):
    angles = AnatomicalAngles(*values)
    back = anatomical_from_posture(posture_from_anatomical(angles))
    for name, value in zip(angles.__dataclass_fields__, values, strict=True):
        assert math.remainder(getattr(back, name) - value, 2 * math.pi) == pytest.approx(
            0, abs=1e-9
        ), name


@settings(max_examples=400, deadline=None)
@given(joint_angles())
def test_points_round_trip(joints):
    posture = posture_from_joints(joints)
    p = forward_kinematics(posture, BODY)
    again = posture_from_points(p.elbow, p.wrist, p.R_shoulder_hand)
    assert_close(points_of(again), points_of(posture))
    assert_close(again.R_shoulder_humerus, posture.R_shoulder_humerus)
    diff = again.forearm_pronation_rad - posture.forearm_pronation_rad
    assert math.remainder(diff, 2 * math.pi) == pytest.approx(0, abs=1e-9)


def test_anatomical_angles_of_known_postures():
    # Flexed forward 90°: plane +90, elevation 90, no axial rotation by swing–twist.
    forward = anatomical_from_posture(posture_from_joints({"shoulder_flexion": deg(90)}))
    assert forward.plane_of_elevation_rad == pytest.approx(deg(90))
    assert forward.elevation_rad == pytest.approx(deg(90))
    assert forward.axial_rotation_rad == pytest.approx(0, abs=1e-12)
    # Abducted 90° with the forearm pointing forward: the clinical zero of rotation.
    side = posture_from_joints({"shoulder_abduction": deg(90), "elbow_flexion": deg(90)})
    angles = anatomical_from_posture(side)
    assert angles.plane_of_elevation_rad == pytest.approx(0, abs=1e-12)
    assert angles.elevation_rad == pytest.approx(deg(90))
    assert angles.axial_rotation_rad == pytest.approx(0, abs=1e-12)
    assert_close(forward_kinematics(side, BODY).wrist, [0.30, 0.27, 0])
    # The same with the forearm pointing up is 90° external rotation (τ = −90°).
    up = posture_from_anatomical(AnatomicalAngles(0, deg(90), deg(-90), deg(90), 0, 0, 0))
    assert_close(forward_kinematics(up, BODY).wrist, [0.30, 0, 0.27])
    # Wrist signs: t_f > 0 is extension, t_a > 0 is adduction.
    bent = anatomical_from_posture(
        posture_from_joints({"wrist_flexion": 0.3, "wrist_abduction": 0.2})
    )
    assert bent.wrist_extension_rad == pytest.approx(-0.3)
    assert bent.wrist_adduction_rad == pytest.approx(-0.2)


# --- mirror symmetry ----------------------------------------------------------------------------


def test_mirror_hand_frame_is_an_involution_and_stays_right_handed(rng):
    for _ in range(100):
        joints = dict(zip(JOINT_NAMES, rng.uniform(-2, 2, 7), strict=True))
        H = forward_kinematics(posture_from_joints(joints), BODY).R_shoulder_hand
        M = mirror_hand_frame(H)
        assert np.linalg.det(M) == pytest.approx(1.0)
        assert_close(M[:, 0], MIRROR_X @ H[:, 0])  # u mirrored as a direction
        assert_close(M[:, 1], MIRROR_X @ H[:, 1])  # v mirrored as a direction
        assert_close(M[:, 2], np.cross(M[:, 0], M[:, 1]))
        assert_close(mirror_hand_frame(M), H)


def test_mirrored_points_give_the_same_joint_angles(rng):
    """A left arm given mirrored reads as the right arm: same elbow, same joints."""
    for _ in range(100):
        joints = dict(zip(JOINT_NAMES, rng.uniform(-1.5, 1.5, 7), strict=True))
        joints["elbow_flexion"] = abs(joints["elbow_flexion"]) + 0.1
        p = forward_kinematics(posture_from_joints(joints), BODY)
        left = (MIRROR_X @ p.elbow, MIRROR_X @ p.wrist, mirror_hand_frame(p.R_shoulder_hand))
        as_right = posture_from_points(
            MIRROR_X @ left[0], MIRROR_X @ left[1], mirror_hand_frame(left[2])
        )
        back = joints_from_posture(as_right)
        for name in JOINT_NAMES:
            assert math.remainder(back[name] - joints[name], 2 * math.pi) == pytest.approx(
                0, abs=1e-9
            )


# --- singular postures: no NaN, no flipped frame -------------------------------------------------


SINGULAR = {
    "straight_arm_hanging": {},
    "straight_arm_forward": {"shoulder_flexion": deg(90)},
    "straight_arm_overhead": {"shoulder_flexion": deg(180)},
    "overhead_nearly": {"shoulder_flexion": deg(179.9999), "elbow_flexion": deg(60)},
    "overhead_bent": {"shoulder_flexion": deg(180), "elbow_flexion": deg(90)},
    "rig_gimbal_lock": {"shoulder_abduction": deg(90), "shoulder_rotation": deg(30)},
    "elbow_folded": {"elbow_flexion": deg(180)},
}


@pytest.mark.parametrize("joints", SINGULAR.values(), ids=SINGULAR.keys())
def test_singular_postures_convert_without_nan(joints):
    posture = posture_from_joints(joints)
    p = forward_kinematics(posture, BODY)
    reps = [
        posture_from_joints(joints_from_posture(posture)),
        posture_from_anatomical(anatomical_from_posture(posture)),
        posture_from_points(p.elbow, p.wrist, p.R_shoulder_hand),
    ]
    for again in reps:
        values = [*joints_from_posture(again).values(), *vars_of(anatomical_from_posture(again))]
        assert all(math.isfinite(v) for v in values)
        q = forward_kinematics(again, BODY)
        assert_close(q.elbow, p.elbow, 1e-9)
        assert_close(q.wrist, p.wrist, 1e-9)
        assert_close(q.R_shoulder_hand, p.R_shoulder_hand, 1e-9)  # no flipped frame
        assert np.linalg.det(again.R_shoulder_humerus) == pytest.approx(1.0)


def vars_of(angles):
    return [getattr(angles, name) for name in angles.__dataclass_fields__]


def test_straight_arm_from_points_keeps_pronation_zero():
    H = rot_z(0.4) @ np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])  # hand turned about the arm
    posture = posture_from_points(np.array([0, 0, -0.3]), np.array([0, 0, -0.57]), H)
    assert posture.elbow_flexion_rad == 0
    assert posture.forearm_pronation_rad == pytest.approx(0, abs=1e-12)
    assert_close(posture.R_shoulder_hand(), H)


def test_bad_postures_are_rejected():
    from armik.errors import InputError

    with pytest.raises(InputError, match="unknown joint"):
        posture_from_joints({"elbow": 1.0})
    with pytest.raises(InputError, match="not finite"):
        posture_from_joints({"elbow_flexion": float("nan")})
    with pytest.raises(InputError, match="finite"):
        ArmPosture(elbow_flexion_rad=float("inf"))
    with pytest.raises(InputError, match="distinct"):
        posture_from_points(np.zeros(3), np.array([0, 0, -0.5]), np.eye(3))


@pytest.mark.parametrize("given", ["1", True, None, [1.0]], ids=["str", "bool", "None", "list"])
def test_a_joint_angle_that_is_no_number_is_refused_not_read_as_one(given):
    # A user's trial: {"elbow_flexion": "1"} was taken as 1 rad without a word.
    from armik.errors import InputError

    with pytest.raises(InputError, match=r"joint elbow_flexion must be a number \(radians\)"):
        posture_from_joints({"elbow_flexion": given})
    with pytest.raises(InputError, match="posture elbow_flexion_rad must be a number"):
        ArmPosture(np.eye(3), given)


def test_a_joint_angle_of_any_numeric_type_is_taken():
    posture = posture_from_joints({"elbow_flexion": np.array(0.5), "wrist_flexion": 1,
                                   "forearm_pronation": np.float32(0.25)})  # fmt: skip
    assert (posture.elbow_flexion_rad, posture.wrist_flexion_rad) == (0.5, 1.0)
    assert posture.forearm_pronation_rad == 0.25


@pytest.mark.parametrize(
    ("points", "words"),
    [
        (([0, 0, float("nan")], [0, 0.3, -0.3], np.eye(3)), "elbow must be 3 finite numbers"),
        (([0, 0, -0.3], [0, 0.3], np.eye(3)), "wrist must be 3 finite numbers"),
        (([0, 0, -0.3], [0, 0.3, -0.3], np.eye(3) * 2.0), "hand frame is not a rotation"),
    ],
)
def test_points_that_make_no_arm_are_refused_naming_the_point(points, words):
    # A user's trial: a NaN elbow was blamed on "R_shoulder_humerus", which the user never gave.
    from armik.errors import InputError

    with pytest.raises(InputError, match=words):
        posture_from_points(*points)


def test_rotation_helpers_agree_with_hand_values():
    assert_close(rot_x(deg(90)) @ Y, Z)
    assert_close(rot_y(deg(90)) @ Z, X)
    assert_close(rot_z(deg(90)) @ X, Y)
    assert_close(rot_x(0.3) @ rot_x(-0.3), np.eye(3))


@pytest.mark.parametrize(
    ("args", "words"),
    [
        ((np.eye(3) * 2.0,), "not a rotation"),  # a scale: the elbow 0.6 m from the shoulder
        ((np.diag([1.0, 1.0, -1.0]),), "not a rotation"),  # a mirror
        ((np.array([[1.0, 0.2, 0], [0, 1, 0], [0, 0, 1]]),), "not a rotation"),  # a shear
        ((np.eye(3), 500.0), "within ±720°"),  # degrees given as radians
    ],
)
def test_a_posture_that_no_arm_can_hold_is_refused(args, words):
    # A review: ArmPosture(np.eye(3) * 2) was taken, and a solve started from it "converged".
    from armik.errors import InputError

    with pytest.raises(InputError, match=words):
        ArmPosture(*args)
