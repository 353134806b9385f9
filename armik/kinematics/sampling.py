"""Random postures inside the human joint limits, for tests, benchmarks and studies."""

from __future__ import annotations

import math

import numpy as np

from armik.kinematics.limits import JointLimits
from armik.kinematics.posture import AnatomicalAngles, ArmPosture, posture_from_anatomical


def random_inlimit_postures(
    limits: JointLimits, rng: np.random.Generator, count: int
) -> list[ArmPosture]:
    """``count`` postures drawn uniformly over a box of anatomical angles, kept if in limits.

    The box spans the limit tables (elbow kept 5° off straight so the elbow axis is defined by
    the points); rejection sampling keeps only postures every limit accepts.
    """
    rad = math.radians
    postures: list[ArmPosture] = []
    while len(postures) < count:
        angles = AnatomicalAngles(
            rng.uniform(-math.pi, math.pi),
            rng.uniform(0.0, rad(170)),
            rng.uniform(rad(-95), rad(80)),
            rng.uniform(rad(5), rad(140)),
            rng.uniform(rad(-90), rad(80)),
            rng.uniform(rad(-70), rad(53)),
            rng.uniform(rad(-20), rad(31)),
        )
        posture = posture_from_anatomical(angles)
        if limits.check(posture).ok:
            postures.append(posture)
    return postures
