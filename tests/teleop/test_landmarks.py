"""MediaPipe world landmarks → body-frame arm, against skeletons built by hand.

Each skeleton is laid out in the body frame of docs/algorithm.md (X lateral right, Y anterior, Z up) with
numbers chosen so the expected answer can be written down, then placed in MediaPipe's camera
frame (x image right, y down, z away from the camera) by a known rotation and offset. The answers
below are those hand-written numbers, not the code's output.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armik.kinematics.body import ArmBody
from armik.kinematics.frames import mirror_hand_frame
from armik.teleop.landmarks import LandmarkError, arm_target, body_axes

BODY = ArmBody(upper_arm_m=0.30, forearm_m=0.27, hand_m=0.08)

#: The operator faces the camera: their right (body +X) is the image's left (−x), up (+Z) is the
#: image's up (−y), anterior (+Y) points at the camera (−z).
FACING_CAMERA = np.column_stack([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]])

# Trunk landmarks in the body frame, relative to the hip centre (metres).
TRUNK = {
    0: (0.0, 0.10, 0.72),  # nose
    11: (-0.18, 0.0, 0.50),  # left shoulder
    12: (0.18, 0.0, 0.50),  # right shoulder
    23: (-0.10, 0.0, 0.0),  # left hip
    24: (0.10, 0.0, 0.0),  # right hip
}
RIGHT = {"shoulder": 12, "elbow": 14, "wrist": 16, "pinky": 18, "index": 20}
LEFT = {"shoulder": 11, "elbow": 13, "wrist": 15, "pinky": 17, "index": 19}

# The zero posture (docs/algorithm.md) of an operator with a 0.28 m upper arm and a 0.25 m forearm:
# hanging, thumb forward. Offsets from the shoulder, body frame.
HANGING = {
    "elbow": (0.0, 0.0, -0.28),
    "wrist": (0.0, 0.0, -0.53),
    "index": (0.0, 0.03, -0.61),
    "pinky": (0.0, -0.03, -0.61),
}
# Upper arm forward and level, forearm straight up, palm facing forward: the index knuckle is
# medial (−X) of the pinky's.
REACH_UP = {
    "elbow": (0.0, 0.28, 0.0),
    "wrist": (0.0, 0.28, 0.25),
    "index": (-0.03, 0.28, 0.33),
    "pinky": (0.03, 0.28, 0.33),
}


def skeleton(
    right_arm: dict[str, tuple[float, float, float]],
    rotation: np.ndarray = FACING_CAMERA,
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    left_arm: dict[str, tuple[float, float, float]] | None = None,
) -> np.ndarray:
    """33 world landmarks: the trunk and the arms given in the body frame, placed by rotation."""
    body = np.zeros((33, 3))
    body[:] = (0.0, 0.0, 0.3)  # landmarks armik does not read: somewhere in the trunk
    for index, point in TRUNK.items():
        body[index] = point
    arms = [(RIGHT, right_arm)] + ([(LEFT, left_arm)] if left_arm else [])
    for names, arm in arms:
        shoulder = np.array(TRUNK[names["shoulder"]])
        for part, offset in arm.items():
            body[names[part]] = shoulder + np.array(offset)
    return np.asarray(origin) + body @ rotation.T


def test_body_axes_of_an_operator_facing_the_camera() -> None:
    axes = body_axes(skeleton(HANGING))
    # Body X (their right) is the camera's −x, Y (anterior, towards the camera) −z, Z (up) −y.
    assert np.allclose(axes, FACING_CAMERA, atol=1e-12)


def test_the_zero_posture_is_the_rig_zero_posture() -> None:
    target = arm_target(skeleton(HANGING), BODY)
    assert np.allclose(target.elbow_m, [0.0, 0.0, -0.30], atol=1e-12)
    assert np.allclose(target.wrist_m, [0.0, 0.0, -0.57], atol=1e-12)
    # docs/algorithm.md: zero posture u = −Z, v = +Y, w = +X.
    assert np.allclose(target.R_body_hand, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-12)


def test_a_bent_reach_keeps_the_elbow_angle_at_the_rigs_lengths() -> None:
    target = arm_target(skeleton(REACH_UP), BODY)
    assert np.allclose(target.elbow_m, [0.0, 0.30, 0.0], atol=1e-12)
    assert np.allclose(target.wrist_m, [0.0, 0.30, 0.27], atol=1e-12)
    # u = +Z (fingers up), v = pinky → index = −X, w = u × v = −Y (the back of the hand faces
    # the operator).
    u, v, w = target.R_body_hand.T
    assert np.allclose(u, [0, 0, 1]) and np.allclose(v, [-1, 0, 0]) and np.allclose(w, [0, -1, 0])


def test_segments_are_scaled_one_by_one() -> None:
    """Operator 0.25 m + 0.22 m; upper arm along (0, 0.6, −0.8), forearm along +Y."""
    arm = {
        "elbow": (0.0, 0.15, -0.20),
        "wrist": (0.0, 0.37, -0.20),
        "index": (0.0, 0.45, -0.17),
        "pinky": (0.0, 0.45, -0.23),
    }
    target = arm_target(skeleton(arm), BODY)
    assert np.allclose(target.elbow_m, [0.0, 0.18, -0.24], atol=1e-12)  # 0.30 · (0, 0.6, −0.8)
    assert np.allclose(target.wrist_m, [0.0, 0.45, -0.24], atol=1e-12)  # + 0.27 · (0, 1, 0)
    # The elbow hint lies on the rig's arm: |E| = upper arm, |W − E| = forearm.
    assert np.linalg.norm(target.elbow_m) == pytest.approx(0.30, abs=1e-12)
    assert np.linalg.norm(target.wrist_m - target.elbow_m) == pytest.approx(0.27, abs=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_where_the_camera_stands_changes_nothing(seed: int) -> None:
    """Any camera rotation and offset (a laptop webcam looking up, a camera at the side)."""
    rotation = Rotation.random(random_state=seed).as_matrix()
    origin = tuple(np.random.default_rng(seed).uniform(-1.0, 1.0, 3))
    target = arm_target(skeleton(REACH_UP, rotation, origin), BODY)
    assert np.allclose(target.wrist_m, [0.0, 0.30, 0.27], atol=1e-9)
    assert np.allclose(target.R_body_hand, [[0, -1, 0], [0, 0, -1], [1, 0, 0]], atol=1e-9)


def test_the_body_frame_follows_a_leaning_trunk() -> None:
    """The operator leans 30° forward, arm hanging from the trunk as in the zero posture."""
    lean = Rotation.from_euler("x", -30, degrees=True).as_matrix()  # Z tips towards +Y
    target = arm_target(skeleton(HANGING, FACING_CAMERA @ lean), BODY)
    assert np.allclose(target.wrist_m, [0.0, 0.0, -0.57], atol=1e-12)


def test_the_hand_frame_is_a_rotation_when_the_knuckles_are_skewed() -> None:
    """Index knuckle 2 cm lower than the pinky's: v is made ⟂ u, still pointing forward."""
    arm = dict(HANGING, index=(0.0, 0.03, -0.62), pinky=(0.0, -0.03, -0.60))
    R = arm_target(skeleton(arm), BODY).R_body_hand
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-12
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(R[:, 0], [0, 0, -1], atol=1e-12)  # u: wrist → knuckles' midpoint
    assert np.allclose(R[:, 1], [0, 1, 0], atol=1e-12)  # v: forward, ⟂ u


def test_a_left_arm_is_the_mirror_of_a_right_arm() -> None:
    """The left arm doing the mirror image of REACH_UP, read in the same (unmirrored) frame."""
    abducted = {
        "elbow": (0.20, 0.0, -0.196),
        "wrist": (0.20, 0.25, -0.196),
        "index": (0.17, 0.33, -0.196),
        "pinky": (0.23, 0.33, -0.196),
    }
    mirrored = {part: (-x, y, z) for part, (x, y, z) in abducted.items()}
    world = skeleton(abducted, left_arm=mirrored)
    right = arm_target(world, BODY, "right")
    left = arm_target(world, BODY, "left")
    assert np.allclose(left.wrist_m, right.wrist_m * [-1, 1, 1], atol=1e-12)
    assert np.allclose(left.elbow_m, right.elbow_m * [-1, 1, 1], atol=1e-12)
    # [operator] mirror = true maps the left hand's frame onto the right one's.
    assert np.allclose(mirror_hand_frame(left.R_body_hand), right.R_body_hand, atol=1e-12)


def test_a_landmark_out_of_view_refuses_the_frame() -> None:
    visibility = np.ones(33)
    visibility[16] = 0.3  # right wrist
    visibility[23] = visibility[24] = 0.0  # hips out of the picture: not needed
    with pytest.raises(LandmarkError, match=r"right wrist not visible enough \(0.300 < 0.5\)"):
        arm_target(skeleton(HANGING), BODY, visibility=visibility)
    visibility[16] = 0.9
    assert arm_target(skeleton(HANGING), BODY, visibility=visibility).wrist_m[2] < 0


@pytest.mark.parametrize(
    ("arm", "problem"),
    [
        (dict(HANGING, wrist=HANGING["elbow"]), "right forearm"),
        (dict(HANGING, elbow=(0.0, 0.0, 0.0)), "right upper arm"),
        (dict(HANGING, index=HANGING["pinky"]), "right palm"),
    ],
)
def test_collapsed_geometry_is_refused(arm: dict, problem: str) -> None:
    with pytest.raises(LandmarkError, match=problem):
        arm_target(skeleton(arm), BODY)


def test_bad_landmark_arrays_are_refused() -> None:
    world = skeleton(HANGING)
    world[11] = world[12]  # shoulders on top of each other
    with pytest.raises(LandmarkError, match="shoulder line"):
        arm_target(world, BODY)
    world = skeleton(HANGING)
    world[5, 1] = np.nan
    with pytest.raises(LandmarkError, match="finite"):
        arm_target(world, BODY)
    with pytest.raises(LandmarkError, match="33"):
        arm_target(world[:32], BODY)
