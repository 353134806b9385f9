"""armik: human-like (Wang 1999) inverse kinematics and a teleoperation bridge for robot arms.

The front door is `armik.solve` (a hand pose in, a human-like posture out, shipped defaults);
`armik.Solver` follows a stream of poses; `armik.kinematics` has everything with every argument.
"""

from __future__ import annotations

__version__ = "0.1.0"

from armik.api import solve as solve  # noqa: E402 -- after __version__, which others read
from armik.api import solve_path as solve_path  # noqa: E402
from armik.kinematics.body import ArmBody as ArmBody  # noqa: E402
from armik.kinematics.posture import ArmPoints as ArmPoints  # noqa: E402
from armik.kinematics.posture import ArmPosture as ArmPosture  # noqa: E402
from armik.kinematics.posture import rest_posture as rest_posture  # noqa: E402
from armik.kinematics.solver import IKResult as IKResult  # noqa: E402
from armik.kinematics.solver import Solver as Solver  # noqa: E402
from armik.kinematics.target import HandTarget as HandTarget  # noqa: E402

__all__ = [
    "__version__",
    "solve",
    "solve_path",
    "Solver",
    "HandTarget",
    "IKResult",
    "ArmBody",
    "ArmPosture",
    "ArmPoints",
    "rest_posture",
]
