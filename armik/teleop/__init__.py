"""Teleoperation: pose sources, operator mapping and clutch, filters, built-in motions, recording.

Data flow (docs/teleop.md): a ``PoseSource`` yields operator ``HandPose``s → ``OperatorMap.apply``
puts them in the body frame → ``PoseFilter`` smooths them → ``Clutch`` makes the motion relative
to the pose at engagement → the IK. ``RecordingWriter`` logs each cycle as JSON Lines.
"""

from __future__ import annotations

from .filters import OneEuroParams as OneEuroParams
from .filters import OneEuroRotation as OneEuroRotation
from .filters import OneEuroVector as OneEuroVector
from .filters import PoseFilter as PoseFilter
from .filters import PoseFilterParams as PoseFilterParams
from .motions import MOTIONS as MOTIONS
from .motions import Motion as Motion
from .motions import cylinder_reach as cylinder_reach
from .motions import figure_eight as figure_eight
from .motions import rest_pose as rest_pose
from .motions import steering_wheel as steering_wheel
from .operator_map import Clutch as Clutch
from .operator_map import OperatorMap as OperatorMap
from .pose import HandPose as HandPose
from .pose import MessageFieldError as MessageFieldError
from .pose import message_from_pose as message_from_pose
from .pose import orientation_from_message as orientation_from_message
from .pose import pose_from_json as pose_from_json
from .pose import pose_from_message as pose_from_message
from .pose import position_from_message as position_from_message
from .recording import RecordingError as RecordingError
from .recording import RecordingHeader as RecordingHeader
from .recording import RecordingWriter as RecordingWriter
from .recording import config_hash as config_hash
from .recording import read_recording as read_recording
from .sources import Clock as Clock
from .sources import FilePoseSource as FilePoseSource
from .sources import MotionSource as MotionSource
from .sources import PoseSource as PoseSource
from .sources import SourceStats as SourceStats
from .sources import UdpPoseSource as UdpPoseSource
from .sources import source_from_spec as source_from_spec

__all__ = [
    "Clock",
    "Clutch",
    "FilePoseSource",
    "HandPose",
    "MOTIONS",
    "MessageFieldError",
    "Motion",
    "MotionSource",
    "OneEuroParams",
    "OneEuroRotation",
    "OneEuroVector",
    "OperatorMap",
    "PoseFilter",
    "PoseFilterParams",
    "PoseSource",
    "RecordingError",
    "RecordingHeader",
    "RecordingWriter",
    "SourceStats",
    "UdpPoseSource",
    "config_hash",
    "cylinder_reach",
    "figure_eight",
    "message_from_pose",
    "orientation_from_message",
    "pose_from_json",
    "pose_from_message",
    "position_from_message",
    "read_recording",
    "rest_pose",
    "source_from_spec",
    "steering_wheel",
]
