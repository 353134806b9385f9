"""WebXR's reference space and grip/phone frames in armik's axes, with hand-derived answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armik.teleop.pose import HandPose, pose_from_message
from armik.teleop.webxr_frames import R_BODY_XR, body_pose_from_webxr

S = math.sqrt(0.5)


def xr_pose(position, quat_xyzw, **fields):
    message = {"t": 1.0, "position": position, "orientation": {"quat_xyzw": quat_xyzw}, **fields}
    return pose_from_message(message)


def test_the_reference_space_axes_become_the_body_axes():
    # WebXR: +X right, +Y up, -Z forward. armik: X right (lateral), Y forward, Z up.
    assert np.allclose(R_BODY_XR @ [1, 0, 0], [1, 0, 0])  # right stays right
    assert np.allclose(R_BODY_XR @ [0, 1, 0], [0, 0, 1])  # up is +Z
    assert np.allclose(R_BODY_XR @ [0, 0, -1], [0, 1, 0])  # forward is +Y
    assert np.isclose(np.linalg.det(R_BODY_XR), 1.0)


def test_an_identity_grip_is_the_hanging_hand_and_the_wrist_is_above_the_fist():
    pose = body_pose_from_webxr(xr_pose([0.1, 1.2, -0.3], [0, 0, 0, 1]))
    # Grip axes = reference axes: the rod (−Z, thumb) points forward, the back of the right hand
    # (+X) right, so the fingers (−Y) point down: armik's zero-posture hand.
    u, v, w = pose.R_body_hand.T
    assert np.allclose(u, [0, 0, -1]) and np.allclose(v, [0, 1, 0]) and np.allclose(w, [1, 0, 0])
    # (0.1, 1.2, −0.3) in WebXR is (0.1, 0.3, 1.2) in armik; the wrist is 8 cm up the hand.
    assert np.allclose(pose.position_m, [0.1, 0.3, 1.28])


def test_a_grip_pointing_forward_thumb_up():
    # Turned +90° about X: the grip's −Y (fingers) now points at WebXR −Z (forward), its −Z (thumb)
    # at +Y (up).
    pose = body_pose_from_webxr(xr_pose([0.0, 1.0, -0.5], [S, 0, 0, S]))
    u, v, w = pose.R_body_hand.T
    assert np.allclose(u, [0, 1, 0]) and np.allclose(v, [0, 0, 1]) and np.allclose(w, [1, 0, 0])
    assert np.allclose(pose.position_m, [0.0, 0.5 - 0.08, 1.0])


def test_a_phone_held_as_the_hand():
    # The phone's camera (−Z) points forward, its top edge (+Y) up: fingers forward, thumb up.
    pose = body_pose_from_webxr(xr_pose([0.2, 1.3, -0.4], [0, 0, 0, 1]), "viewer")
    u, v, w = pose.R_body_hand.T
    assert np.allclose(u, [0, 1, 0]) and np.allclose(v, [0, 0, 1]) and np.allclose(w, [1, 0, 0])
    assert np.allclose(pose.position_m, [0.2, 0.4, 1.3])  # the phone's own position


def test_other_fields_pass_and_an_elbow_turns_with_the_axes():
    pose = body_pose_from_webxr(
        xr_pose([0, 1, 0], [0, 0, 0, 1], elbow=[0.1, 1.0, -0.2], gripper=0.25, seq=7, enabled=False)
    )
    assert np.allclose(pose.elbow_m, [0.1, 0.2, 1.0])
    assert (pose.gripper, pose.seq, pose.enabled, pose.t_s) == (0.25, 7, False, 1.0)


@pytest.mark.parametrize("quat", [[0.3, -0.2, 0.9, 0.1], [0.5, 0.5, -0.5, 0.5]])
def test_the_result_is_a_right_handed_hand_frame(quat):
    pose = body_pose_from_webxr(xr_pose([0, 0, 0], quat))
    assert isinstance(pose, HandPose)
    u, v, w = pose.R_body_hand.T
    assert np.allclose(np.cross(u, v), w)


def test_without_websockets_the_command_says_what_to_install(monkeypatch, capsys):
    import sys

    from armik.cli import main
    from armik.config import shipped_config_path

    monkeypatch.setitem(sys.modules, "websockets.sync.server", None)  # as if not installed
    code = main(["teleop", "--rig", str(shipped_config_path("rig.toml")), "--source", "webxr"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "pip install 'armik[webxr]'" in err[0]
