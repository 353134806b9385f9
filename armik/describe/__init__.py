"""The arm as robot descriptions for the tools of the field: URDF (ROS, Pinocchio) and MJCF.

``arm_model`` builds one kinematic tree from armik's body (segment lengths) and a rig (servo
ranges); ``urdf`` and ``mjcf`` write it out. The tree reproduces ``forward_kinematics`` exactly:
joint names and order are armik's, and the files carry the rig's per-joint ranges. The coupled
human limits (shoulder cone, elevation-dependent axial rotation, wrist ellipse) cannot be written
in either format; armik's IK enforces them.
"""

from __future__ import annotations

from armik.describe.arm_model import ArmDescription as ArmDescription
from armik.describe.arm_model import JointSpec as JointSpec
from armik.describe.arm_model import describe_arm as describe_arm
from armik.describe.mjcf import mjcf_from_description as mjcf_from_description
from armik.describe.urdf import urdf_from_description as urdf_from_description

__all__ = [
    "ArmDescription",
    "JointSpec",
    "describe_arm",
    "mjcf_from_description",
    "urdf_from_description",
]
