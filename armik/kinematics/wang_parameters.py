"""The parameters of Wang (1999)'s behavioural IK.

``WangParameters`` holds every tunable with the paper's values as defaults and refuses values that
would make the loop meaningless; ``_fast.settings.loop_settings`` turns it (and a strategy name)
into the plain numbers the compiled loop takes.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from armik.errors import ConfigError

#: Orientation strategies of step 4, by ``--method`` name (codes of ``LoopSettings.strategy``).
RULES, OPTIMIZATION = 0, 1
STRATEGIES: dict[str, int] = {"rules": RULES, "optimization": OPTIMIZATION}


@dataclass(frozen=True, slots=True)
class WangParameters:
    """Every tunable of the solver, with the values of Wang (1999) as defaults.

    Attributes:
        k_sw: Weight of shoulder pivoting in Eq. (3).
        k_ep: Weight of forearm pronation.
        k_wf: Weight of wrist flexion–extension.
        k_wa: Weight of wrist abduction–adduction.
        position_step_m: Δp, the wrist step per iteration.
        orientation_step_rad: Δo, the hand rotation step per iteration.
        pivot_step_rad: Δθ_sw of step 5.
        far_threshold_m: E_p above which the hand is "far from the object" (rules).
        position_tolerance_m: Converged when E_p is below this …
        orientation_tolerance_rad: … and E_o below this, with no limit violated.
        comfort_pronation_rad: The "semi-pronated" forearm of step 2 (mid-prone by default).
        impose_comfort: Do step 2 (off when continuing a path: the posture is already natural).
        adaptive_steps: Grow Δp and Δo with the error (paper §2.3.2's suggestion to save time).
        max_iterations: Bound on steps 3–5 repetitions.
        max_pivot_steps: Bound on the ±1° pivots of one step 5.
        stall_iterations: Iterations without progress after which the loop counts as stalled.
        swivel_fallback: When the loop stalls, finish with the swivel-range search.
    """

    k_sw: float = 1.5
    k_ep: float = 1.0
    k_wf: float = 2.0
    k_wa: float = 3.0
    position_step_m: float = 0.040
    orientation_step_rad: float = math.radians(5.0)
    pivot_step_rad: float = math.radians(1.0)
    far_threshold_m: float = 0.050
    position_tolerance_m: float = 0.001
    orientation_tolerance_rad: float = math.radians(0.5)
    comfort_pronation_rad: float = 0.0
    impose_comfort: bool = True
    adaptive_steps: bool = False
    max_iterations: int = 400
    max_pivot_steps: int = 180
    stall_iterations: int = 12
    swivel_fallback: bool = True

    def __post_init__(self) -> None:
        positive = (
            "k_sw",
            "k_ep",
            "k_wf",
            "k_wa",
            "position_step_m",
            "orientation_step_rad",
            "pivot_step_rad",
            "position_tolerance_m",
            "orientation_tolerance_rad",
        )
        for name in positive:
            value = getattr(self, name)
            if not _is_number(value) or not (math.isfinite(value) and value >= _SMALLEST):
                raise ConfigError(
                    f"solver parameter {name} = {value!r}: must be a finite number ≥ {_SMALLEST:g}"
                )
        for name in ("far_threshold_m", "comfort_pronation_rad"):
            value = getattr(self, name)
            if not _is_number(value) or not math.isfinite(value):
                raise ConfigError(f"solver parameter {name} = {value!r}: must be a finite number")
        if self.far_threshold_m < 0.0:
            raise ConfigError("solver parameter far_threshold_m must be ≥ 0")
        for name in ("orientation_step_rad", "pivot_step_rad", "orientation_tolerance_rad"):
            if getattr(self, name) > math.pi:  # no turn is larger: degrees given as radians?
                raise ConfigError(f"solver parameter {name} = {getattr(self, name)!r}: at most π")
        if abs(self.comfort_pronation_rad) > math.pi:
            raise ConfigError(
                f"solver parameter comfort_pronation_rad = {self.comfort_pronation_rad!r}: "
                "within ±π (radians: degrees given as radians?)"
            )
        for name in ("max_iterations", "max_pivot_steps", "stall_iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise ConfigError(f"solver parameter {name} = {value!r}: must be a whole number")
            if not 1 <= int(value) <= _MOST_STEPS:
                raise ConfigError(f"solver parameter {name} must be between 1 and {_MOST_STEPS}")
        for name in ("impose_comfort", "adaptive_steps", "swivel_fallback"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"solver parameter {name} must be true or false")


#: Bounds that keep every parameter meaningful (and the loop's arithmetic finite).
_SMALLEST = 1e-9
_MOST_STEPS = 1_000_000


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)
