"""How many measured postures the joint limits hold, and the wrist-ellipse fit behind the numbers.

Limits that reject people make a human-like IK answer with fallbacks where a person would simply
move; limits that admit everything stop steering it. ``fraction_inside`` is the measure the
report prints (per limit, and for every limit at once); ``smallest_wrist_ellipse`` is how the
shipped wrist ellipse was made from measured and clinical wrist angles (``config/body.toml``,
``docs/joint_limits.md``). Pure functions: postures in, numbers out; building postures from a
data set (and its landmark calibration) is the caller's business.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

from armik.kinematics.limits import LIMIT_NAMES, JointLimits, WristEllipse
from armik.kinematics.posture import AnatomicalAngles, ArmPosture, anatomical_from_posture

#: Key of ``fraction_inside`` for the postures inside every limit at once.
EVERY_LIMIT = "every_limit"

Posture = ArmPosture | AnatomicalAngles


def violation_rows(postures: Iterable[Posture], limits: JointLimits) -> NDArray[np.float64]:
    """Signed violations (``LIMIT_NAMES`` order, radians) of each posture, shape (N, 5)."""
    rows = [
        limits.violations(p if isinstance(p, AnatomicalAngles) else anatomical_from_posture(p))
        for p in postures
    ]
    return np.array(rows, dtype=float).reshape(-1, len(LIMIT_NAMES))


def fraction_inside(postures: Iterable[Posture], limits: JointLimits) -> dict[str, float]:
    """The fraction of ``postures`` inside each limit, and inside all of them.

    Args:
        postures: Postures or their anatomical angles.
        limits: The joint limits to test.

    Returns:
        ``{limit name: fraction}`` for every name of ``LIMIT_NAMES``, then ``EVERY_LIMIT``;
        NaN for each when there are no postures.
    """
    inside = violation_rows(postures, limits) <= 0.0
    if inside.shape[0] == 0:
        return {name: math.nan for name in (*LIMIT_NAMES, EVERY_LIMIT)}
    fractions = {name: float(inside[:, i].mean()) for i, name in enumerate(LIMIT_NAMES)}
    fractions[EVERY_LIMIT] = float(inside.all(axis=1).mean())
    return fractions


def fraction_table(groups: Mapping[str, Sequence[Posture]], limits: JointLimits) -> str:
    """A Markdown table: one row per limit, one column per group, "inside/total (percent)"."""
    counts = {label: violation_rows(postures, limits) <= 0.0 for label, postures in groups.items()}
    lines = [
        "| limit | " + " | ".join(groups) + " |",
        "|---|" + "---|" * len(groups),
    ]
    for i, name in enumerate((*LIMIT_NAMES, EVERY_LIMIT)):
        cells = []
        for inside in counts.values():
            hits = np.asarray(inside.all(axis=1) if name == EVERY_LIMIT else inside[:, i])
            total = hits.shape[0]
            share = f" ({100.0 * hits.mean():.1f} %)" if total else ""
            cells.append(f"{int(hits.sum())}/{total}{share}")
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _ellipse_values(x: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The limit's own ellipse function E (``WristEllipse.value``) of each point for ``x``."""
    centre_a, centre_f, a, b, alpha = (float(v) for v in x)
    if not (a > 0.0 and b > 0.0 and math.isfinite(alpha)):  # outside SLSQP's bounds: no ellipse
        return np.full(len(points), math.inf)
    ellipse = WristEllipse(a, b, alpha, centre_a, centre_f)
    return np.array([ellipse.value(t_a, t_f) for t_a, t_f in points.tolist()], dtype=float)


def smallest_wrist_ellipse(points_rad: NDArray[np.float64]) -> WristEllipse:
    """The least-area ellipse holding every (adduction, extension) point, radians.

    A local optimiser (SLSQP) from several starting orientations; the best one is kept. It is how
    the shipped wrist ellipse was made (``docs/joint_limits.md``), not a general-purpose fit.

    Args:
        points_rad: Wrist angles (t_a = adduction, t_f = extension), shape (N, 2), N ≥ 5.

    Raises:
        ValueError: Fewer than five points, or no start converged.
    """
    points = np.asarray(points_rad, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 5:
        raise ValueError("smallest_wrist_ellipse needs an (N, 2) array with N >= 5")
    hull = ConvexHull(points).vertices
    if len(hull) >= 5:  # an ellipse (convex) holds the points if it holds their hull's corners
        points = points[hull]
    centre = points.mean(axis=0)
    spread = float(np.max(np.abs(points - centre)))
    constraint = {"type": "ineq", "fun": lambda x: 1.0 - _ellipse_values(x, points)}
    best = None
    for alpha_deg in range(80, 130, 5):
        for ratio in (0.3, 0.45, 0.6):
            start = [*centre, 1.5 * spread, 1.5 * spread * ratio, math.radians(alpha_deg)]
            result = minimize(
                lambda x: x[2] * x[3],
                start,
                constraints=[constraint],
                bounds=[(None, None), (None, None), (1e-3, None), (1e-3, None), (None, None)],
                method="SLSQP",
                options={"maxiter": 1000, "ftol": 1e-12},
            )
            feasible = float(np.max(_ellipse_values(result.x, points))) <= 1.0 + 1e-7
            if result.success and feasible and (best is None or result.fun < best.fun):
                best = result
    if best is None:
        raise ValueError("smallest_wrist_ellipse: no start converged")
    centre_a, centre_f, a, b, alpha = (float(v) for v in best.x)
    if a < b:  # the same ellipse with the axes named the other way round
        a, b, alpha = b, a, alpha + math.pi / 2
    alpha %= math.pi  # an axis direction, defined modulo 180°
    return WristEllipse(a, b, alpha, centre_a, centre_f)
