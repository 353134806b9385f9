"""armik's 7-joint arm as the IK peers see it: an ikpy ``Chain``, a roboticstoolbox ``ETS`` and a
Pinocchio ``Model``, all built from one joint list.

The joints are those of ``armik.kinematics.posture`` in ``JOINT_NAMES`` order, each angle in
the rig's convention (``joints_from_posture``): the humerus frame is ``Rx(q0) Ry(-q1) Rz(q2)``,
the elbow sits ``upper_arm_m`` along −z of the humerus frame and turns about its x, the wrist sits
``forearm_m`` along −z of the forearm frame, then ``Rz(q4) Ry(q5) Rx(q6)``. Every chain ends at
the wrist centre with the hand frame in the joint chain's column order [dorsal, radial, proximal]
(armik's ``R_shoulder_hand @ HAND_FROM_CHAIN.T``). Each chain's bounds are ``DLS_JOINT_BOXES``, the
axis-aligned hull of the human limits in these joint angles; a generic solver cannot express the
shoulder cone, the coupled axial-rotation range or the wrist ellipse.

``tests/test_bench_chains.py`` checks each chain's forward kinematics against armik's on random
joint vectors (to 1e-9), so the peers are known to solve the very arm armik solves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from armik.kinematics.body import ArmBody
from armik.kinematics.dls import DLS_JOINT_BOXES
from armik.kinematics.posture import JOINT_NAMES

FloatArray = NDArray[np.float64]

X_AXIS, Y_AXIS, Z_AXIS = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
MINUS_Y_AXIS = (0.0, -1.0, 0.0)


def joint_spec(
    body: ArmBody,
) -> tuple[tuple[str, tuple[float, float, float], tuple[float, ...]], ...]:
    """(joint, origin translation in the parent frame before the joint turns, rotation axis).

    shoulder_abduction turns about −Y′; the elbow sits at −z of the humerus frame, the wrist at −z
    of the forearm frame.
    """
    return (
        ("shoulder_flexion", (0.0, 0.0, 0.0), X_AXIS),
        ("shoulder_abduction", (0.0, 0.0, 0.0), MINUS_Y_AXIS),
        ("shoulder_rotation", (0.0, 0.0, 0.0), Z_AXIS),
        ("elbow_flexion", (0.0, 0.0, -body.upper_arm_m), X_AXIS),
        ("forearm_pronation", (0.0, 0.0, -body.forearm_m), Z_AXIS),
        ("wrist_flexion", (0.0, 0.0, 0.0), Y_AXIS),
        ("wrist_abduction", (0.0, 0.0, 0.0), X_AXIS),
    )


LOW = np.array([DLS_JOINT_BOXES[name][0] for name in JOINT_NAMES])
HIGH = np.array([DLS_JOINT_BOXES[name][1] for name in JOINT_NAMES])


# --- ikpy ----------------------------------------------------------------------------------------


def ikpy_chain(body: ArmBody) -> Any:
    """The arm as an ikpy ``Chain`` (origin link + 7 joints + fixed hand link)."""
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    links = [OriginLink()]
    links += [
        URDFLink(
            name, list(origin), [0.0, 0.0, 0.0], rotation=list(axis), bounds=DLS_JOINT_BOXES[name]
        )
        for name, origin, axis in joint_spec(body)
    ]
    links.append(URDFLink("hand", [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], joint_type="fixed"))
    return Chain(links, active_links_mask=[False] + [True] * 7 + [False], name="armik_arm")


def ikpy_pose(chain: Any, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Wrist (3,) and hand frame (3, 3), joint-chain column order, of joint vector q (7,)."""
    frame = chain.forward_kinematics([0.0, *np.asarray(q, dtype=float), 0.0])
    return frame[:3, 3], frame[:3, :3]


# --- roboticstoolbox -----------------------------------------------------------------------------


def rtb_ets(body: ArmBody) -> Any:
    """The arm as a roboticstoolbox ``ETS``, joint limits ``DLS_JOINT_BOXES`` (``qlim``).

    Elementary transforms only (no offsets, no symbols), so the C++ solvers (``ik_LM``) take it.
    """
    from roboticstoolbox import ET

    rotation = {X_AXIS: ET.Rx, Y_AXIS: ET.Ry, Z_AXIS: ET.Rz}
    ets = None
    for _name, origin, axis in joint_spec(body):
        parts = []
        if origin[2] != 0.0:
            parts.append(ET.tz(origin[2]))
        if axis == MINUS_Y_AXIS:
            parts.append(ET.Ry(flip=True))
        else:
            parts.append(rotation[axis]())
        for part in parts:
            ets = part if ets is None else ets * part
    ets.qlim = np.array([LOW, HIGH])
    return ets


def rtb_pose(ets: Any, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Wrist (3,) and hand frame (3, 3), joint-chain column order, of joint vector q (7,)."""
    frame = ets.eval(np.asarray(q, dtype=float))
    return frame[:3, 3], frame[:3, :3]


# --- Pinocchio -----------------------------------------------------------------------------------


def pinocchio_model(body: ArmBody) -> Any:
    """The arm as a Pinocchio ``Model`` of 7 revolute joints; joint 7's frame is the hand frame.

    Position limits are ``DLS_JOINT_BOXES`` (the docs' IK loop does not use them).
    """
    import pinocchio as pin

    model = pin.Model()
    model.name = "armik_arm"
    parent = 0
    for name, origin, axis in joint_spec(body):
        placement = pin.SE3(np.eye(3), np.array(origin))
        parent = model.addJoint(
            parent, pin.JointModelRevoluteUnaligned(np.array(axis)), placement, name
        )
    model.lowerPositionLimit = LOW.copy()
    model.upperPositionLimit = HIGH.copy()
    return model


HAND_JOINT_ID = 7  # Pinocchio joint 0 is the universe


def pinocchio_pose(model: Any, data: Any, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Wrist (3,) and hand frame (3, 3), joint-chain column order, of joint vector q (7,)."""
    import pinocchio as pin

    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    frame = data.oMi[HAND_JOINT_ID]
    return np.array(frame.translation), np.array(frame.rotation)
