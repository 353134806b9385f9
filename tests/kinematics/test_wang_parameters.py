"""WangParameters refuses values that would make the loop meaningless or its arithmetic fail."""

from __future__ import annotations

import math

import pytest

from armik.errors import ConfigError
from armik.kinematics._fast.wang1999 import WangParameters


@pytest.mark.parametrize(
    "field, value",
    [
        ("k_sw", 0.0),
        ("k_ep", -1.0),
        ("k_wa", math.nan),
        ("position_step_m", 1e-320),  # positive, but the adaptive steps would overflow
        ("orientation_step_rad", math.inf),
        ("pivot_step_rad", True),
        ("position_tolerance_m", "1 mm"),
        ("far_threshold_m", -0.01),
        ("comfort_pronation_rad", math.inf),
        ("comfort_pronation_rad", math.nan),
        ("max_iterations", 0),
        ("max_iterations", 5.0),  # a whole number of iterations, not a float
        ("max_pivot_steps", 10**19),  # beyond any machine integer the compiled loop takes
        ("stall_iterations", True),
        ("impose_comfort", 1),
        ("swivel_fallback", "yes"),
    ],
)
def test_bad_parameters_are_config_errors_naming_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        WangParameters(**{field: value})


def test_the_paper_defaults_and_plain_numbers_are_accepted():
    import numpy as np

    WangParameters()
    params = WangParameters(k_sw=2, k_wf=np.float64(2.5), max_iterations=np.int64(50))
    assert params.k_sw == 2 and params.max_iterations == 50
