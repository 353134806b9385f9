"""The loop's settings on plain numbers: ``WangParameters`` and a strategy, as numba reads them.

``loop_settings`` turns the public parameters (``kinematics.wang_parameters``) into the
``LoopSettings`` named tuple the Python loop reads; ``packed_settings`` flattens it into one
array for the compiled loop, and ``unpack_settings`` reads it back there.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from armik.errors import ConfigError
from armik.kinematics._fast.jit import jitable
from armik.kinematics.wang_parameters import STRATEGIES

if TYPE_CHECKING:
    from armik.kinematics.wang_parameters import WangParameters


class LoopSettings(NamedTuple):
    """``WangParameters`` plus the strategy, as plain numbers for the (compilable) loop."""

    k_sw: float
    k_ep: float
    k_wf: float
    k_wa: float
    position_step_m: float
    orientation_step_rad: float
    pivot_step_rad: float
    far_threshold_m: float
    position_tolerance_m: float
    orientation_tolerance_rad: float
    comfort_pronation_rad: float
    impose_comfort: bool
    adaptive_steps: bool
    max_iterations: int
    max_pivot_steps: int
    stall_iterations: int
    strategy: int


@lru_cache(maxsize=64)
def loop_settings(params: WangParameters, strategy: str) -> LoopSettings:
    """The loop's settings for ``params`` and a strategy name (``STRATEGIES``).

    Raises:
        ConfigError: Unknown strategy.
    """
    if strategy not in STRATEGIES:
        raise ConfigError(f"unknown orientation strategy {strategy!r}")
    return LoopSettings(
        float(params.k_sw),
        float(params.k_ep),
        float(params.k_wf),
        float(params.k_wa),
        float(params.position_step_m),
        float(params.orientation_step_rad),
        float(params.pivot_step_rad),
        float(params.far_threshold_m),
        float(params.position_tolerance_m),
        float(params.orientation_tolerance_rad),
        float(params.comfort_pronation_rad),
        bool(params.impose_comfort),
        bool(params.adaptive_steps),
        int(params.max_iterations),
        int(params.max_pivot_steps),
        int(params.stall_iterations),
        STRATEGIES[strategy],
    )


def packed_settings(settings: LoopSettings) -> NDArray[np.float64]:
    """``settings`` as a flat read-only array, for the compiled loop (``unpack_settings``)."""
    packed = np.array([float(value) for value in settings], dtype=np.float64)
    packed.flags.writeable = False
    return packed


@jitable
def unpack_settings(packed: NDArray[np.float64]) -> LoopSettings:
    """The ``LoopSettings`` of a ``packed_settings`` array."""
    return LoopSettings(
        packed[0], packed[1], packed[2], packed[3], packed[4], packed[5], packed[6], packed[7],
        packed[8], packed[9], packed[10], packed[11] != 0.0, packed[12] != 0.0, int(packed[13]),
        int(packed[14]), int(packed[15]), int(packed[16]),
    )  # fmt: skip
