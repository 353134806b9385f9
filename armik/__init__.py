"""armik: human-like (Wang 1999) inverse kinematics and a teleoperation bridge for robot arms.

The front door is `armik.solve` (a hand pose in, a human-like posture out, shipped defaults);
`armik.Solver` follows a stream of poses; `armik.kinematics` has everything with every argument.

The public names are imported on first use (`__getattr__`, PEP 562), not by ``import armik``:
every ``armik`` command imports this package first, and its command line must be up, with its
Ctrl-C handling, before numpy and the solver load (a third of a second).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

if TYPE_CHECKING:
    from armik.api import solve as solve
    from armik.api import solve_path as solve_path
    from armik.kinematics.body import ArmBody as ArmBody
    from armik.kinematics.posture import ArmPoints as ArmPoints
    from armik.kinematics.posture import ArmPosture as ArmPosture
    from armik.kinematics.posture import rest_posture as rest_posture
    from armik.kinematics.solver import IKResult as IKResult
    from armik.kinematics.solver import Solver as Solver
    from armik.kinematics.target import HandTarget as HandTarget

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


#: Subpackages a user reaches as attributes (``armik.kinematics.Solver``, ``armik.errors``).
SUBPACKAGES = ("kinematics", "errors", "config")


def __getattr__(name: str) -> object:
    """A public name of `__all__`, imported (all of them at once) the first time one is read.

    A subpackage of `SUBPACKAGES` is imported when it is first read as an attribute.
    """
    if name == "kinematics":
        import armik.kinematics as kinematics

        return kinematics
    if name == "errors":
        import armik.errors as errors

        return errors
    if name == "config":
        import armik.config as config

        return config
    if name not in __all__:
        raise AttributeError(f"module 'armik' has no attribute {name!r}")
    from armik.api import solve, solve_path
    from armik.kinematics.body import ArmBody
    from armik.kinematics.posture import ArmPoints, ArmPosture, rest_posture
    from armik.kinematics.solver import IKResult, Solver
    from armik.kinematics.target import HandTarget

    public = {
        "solve": solve,
        "solve_path": solve_path,
        "Solver": Solver,
        "HandTarget": HandTarget,
        "IKResult": IKResult,
        "ArmBody": ArmBody,
        "ArmPosture": ArmPosture,
        "ArmPoints": ArmPoints,
        "rest_posture": rest_posture,
    }
    globals().update(public)
    return public[name]


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__, *SUBPACKAGES})
