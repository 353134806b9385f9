"""Hand paths shared by the stream tests: a ring whose targets lie a hair beyond the elbow's reach.

Loaded by the ``hand_rings`` fixture (``conftest.py``).
"""

from __future__ import annotations

import math

import numpy as np


def near_shell_ring(body, limits, n=72):
    """A ring 0.4 mm inside the elbow's nearest reach: the loop ends a hair beyond the shell."""
    from armik.kinematics.swivel import reach_range

    near, _ = reach_range(body.upper_arm_m, body.forearm_m, limits)
    R = np.array([[-0.0162222, 0.1030793, 0.9945408], [0.8214174, -0.5657599, 0.0720366],
                  [0.5700968, 0.8181017, -0.0754932]])  # fmt: skip
    U, _, Vt = np.linalg.svd(R)
    R = U @ Vt
    a = np.array([-0.15896, 0.09366, -0.03236])
    a /= np.linalg.norm(a)
    u = np.cross(a, [0, 0, 1])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    tilt = 0.12
    return [
        ((near - 0.0004) * (math.cos(tilt) * a + math.sin(tilt) * (math.cos(t) * u + math.sin(t) * v)),
         R)
        for t in np.linspace(0, 2 * math.pi, n, endpoint=False)
    ]  # fmt: skip
