"""Rotation and frame helpers shared by the arm model, the limits and the solver.

Naming rule (stated once, here): ``R_<to>_<from>`` is a 3×3 rotation matrix whose columns are the
axes of frame ``<from>`` expressed in frame ``<to>``, and ``T_<to>_<from>`` the 4×4 homogeneous
equivalent, so compositions cancel the inner index: ``R_shoulder_hand = R_shoulder_humerus @
R_humerus_hand``. The frame ``"shoulder"`` is the body frame (docs/algorithm.md): origin at the
shoulder centre S, X lateral, Y anterior, Z superior (the frame of Wang 1999, Fig. 2).

All angles are radians; all lengths metres.
"""

from __future__ import annotations

import math

import numpy as np

from armik.errors import InputError
from armik.kinematics._fast.frames import add as _add
from armik.kinematics._fast.frames import mat_from_array, rotvec
from armik.kinematics._fast.frames import mat_from_array as _mat
from armik.kinematics._fast.frames import matmul as _matmul
from armik.kinematics._fast.frames import matmul_nt as _matmul_nt
from armik.kinematics._fast.frames import norm as _norm
from armik.kinematics._fast.frames import rotation_about as _rotation_about
from armik.kinematics._fast.frames import scale as _scale
from armik.kinematics._fast.frames import sub as _sub
from armik.kinematics._fast.frames import wrap_angle as wrap_angle  # one formula, both faces
from armik.kinematics.arrays import FloatArray as FloatArray

#: Tolerance on ``R.T @ R - I`` and ``det(R) - 1`` for accepting a user-supplied rotation matrix.
ORTHONORMAL_TOLERANCE = 1e-6

#: A measured rotation (a tracker printing 3 decimals or more, a float32 quaternion turned into a
#: matrix) this close to orthonormal is rounding, and is made exact; farther is a wrong convention
#: (3 decimals reach about 1.7e-3; a matrix 1 % too large, 2e-2).
NEAR_ROTATION_TOLERANCE = 1e-2

#: The mirror that turns a left arm into a right arm: X (lateral) negated.
MIRROR_X: FloatArray = np.diag([-1.0, 1.0, 1.0])

#: Right-multiplied after MIRROR_X on a hand frame, so the mirrored frame stays right-handed with
#: ``w = u × v`` (a mirrored ``w`` would otherwise point the wrong way).
_FLIP_W: FloatArray = np.diag([1.0, 1.0, -1.0])


def rot_x(angle: float) -> FloatArray:
    """Rotation by ``angle`` (rad) about the X axis, shape (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> FloatArray:
    """Rotation by ``angle`` (rad) about the Y axis, shape (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> FloatArray:
    """Rotation by ``angle`` (rad) about the Z axis, shape (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_about(axis: FloatArray, angle: float) -> FloatArray:
    """Rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues), shape (3, 3)."""
    x, y, z = float(axis[0]), float(axis[1]), float(axis[2])
    c, s = math.cos(angle), math.sin(angle)
    k = 1.0 - c
    return np.array(
        [
            [c + x * x * k, x * y * k - z * s, x * z * k + y * s],
            [y * x * k + z * s, c + y * y * k, y * z * k - x * s],
            [z * x * k - y * s, z * y * k + x * s, c + z * z * k],
        ]
    )


def unit(vector: FloatArray) -> FloatArray:
    """``vector`` scaled to length 1; the zero vector stays zero (callers guard degeneracy)."""
    norm = math.sqrt(float(vector @ vector))
    return vector / norm if norm > 0.0 else vector * 0.0


def rotvec_from_matrix(R: FloatArray) -> FloatArray:
    """Axis × angle of a rotation matrix (the log map), shape (3,), robust up to 180°."""
    # One log map for the whole project: the solver's scalar one.
    axis, angle = rotvec(mat_from_array(np.asarray(R, dtype=float)))
    return np.array(axis) * angle


def pose_step_towards(
    position_m: FloatArray,
    R: FloatArray,
    wanted_position_m: FloatArray,
    wanted_R: FloatArray,
    max_distance_m: float,
    max_angle_rad: float,
) -> tuple[FloatArray, FloatArray, bool]:
    """One bounded step of a pose towards a wanted pose; True if either bound cut it short.

    The position moves at most ``max_distance_m`` along the straight line, the frame at most
    ``max_angle_rad`` along the geodesic. A speed limit on a moving target, once per control
    cycle: on plain floats, because numpy costs microseconds per 3×3 call.
    """
    now = position_m.tolist()
    delta = _sub(wanted_position_m.tolist(), now)
    distance = _norm(delta)
    limited = distance > max_distance_m
    if limited:
        delta = _scale(delta, max_distance_m / distance)
    R_now = _mat(R)
    axis, angle = rotvec(_matmul_nt(_mat(wanted_R), R_now))
    if angle > max_angle_rad:
        R_next = np.array(_matmul(_rotation_about(axis, max_angle_rad), R_now)).reshape(3, 3)
        limited = True
    else:
        R_next = np.array(wanted_R, dtype=float)
    return np.array(_add(now, delta)), R_next, limited


def rotation_angle(R: FloatArray) -> float:
    """The angle (rad, in [0, π]) of a rotation matrix."""
    return math.acos(max(-1.0, min(1.0, (float(np.trace(R)) - 1.0) / 2.0)))


def angle_between_rotations(R_a: FloatArray, R_b: FloatArray) -> float:
    """Geodesic distance (rad) between two rotation matrices."""
    return rotation_angle(R_a.T @ R_b)


def orthonormality_error_of(values: list[float]) -> float:
    """``orthonormality_error`` of a row-major 3×3 given as 9 floats."""
    a, b, c, d, e, f, g, h, i = values
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return max(
        abs(a * a + d * d + g * g - 1.0),
        abs(b * b + e * e + h * h - 1.0),
        abs(c * c + f * f + i * i - 1.0),
        abs(a * b + d * e + g * h),
        abs(a * c + d * f + g * i),
        abs(b * c + e * f + h * i),
        abs(det - 1.0),
    )


def orthonormality_error(R: FloatArray) -> float:
    """Largest deviation of ``R`` from a proper rotation: ``max(|RᵀR − I|, |det R − 1|)``."""
    # Scalar arithmetic: this guards every target, and numpy costs ~30 µs on a 3×3.
    return orthonormality_error_of(np.asarray(R, dtype=float).ravel().tolist())


def nearest_rotation(R: FloatArray) -> FloatArray:
    """The rotation nearest ``R`` (polar decomposition, ``U Vᵀ`` of its SVD), shape (3, 3).

    Meant for a matrix that is a rotation up to rounding (``orthonormality_error`` ≤
    `NEAR_ROTATION_TOLERANCE`); a reflection stays a reflection, so check ``det`` first.
    """
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=float))
    nearest: FloatArray = U @ Vt
    return nearest


#: A matrix orthonormal to this is kept as given; a less exact one near a rotation is made exact.
EXACT_ENOUGH = 1e-12


def exact_if_near_rotation(R: FloatArray) -> FloatArray:
    """``R`` made its nearest rotation when it is one up to rounding, else ``R`` as it is.

    Up to rounding: a proper (det > 0) matrix within `NEAR_ROTATION_TOLERANCE` of orthonormal and
    less exact than `EXACT_ENOUGH` (a tracker printing a few decimals). Anything else is returned
    unchanged, for the caller's own check to refuse or keep.
    """
    if not np.isfinite(R).all() or np.linalg.det(R) <= 0.0:
        return R
    if EXACT_ENOUGH < orthonormality_error(R) <= NEAR_ROTATION_TOLERANCE:
        return nearest_rotation(R)
    return R


def numeric_array(value: object, what: str) -> FloatArray:
    """``value`` as a float array if it holds plain numbers (ints or floats), else raise.

    Strings, booleans, None and integers beyond any float are refused rather than converted.

    Raises:
        InputError: Not an array of numbers.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        return value  # the common case, every control cycle: nothing to convert
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":
            raise TypeError(f"{raw.dtype} values")
        return raw.astype(float, copy=False)
    except (TypeError, ValueError, OverflowError) as err:
        raise InputError(f"{what} must be an array of numbers ({err})") from None


def finite_point(value: object, what: str) -> FloatArray:
    """A point given as 3 finite numbers (metres), as a (3,) float array.

    Raises:
        InputError: Not an array of 3 finite numbers; the message names ``what``.
    """
    point = numeric_array(value, what)
    if point.shape != (3,) or not np.isfinite(point).all():
        raise InputError(f"{what} must be 3 finite numbers (metres)")
    return point


def check_rotation_matrix(R: object, what: str = "rotation matrix") -> FloatArray:
    """Return ``R`` as a float (3, 3) array if it is a proper rotation, else raise.

    A matrix that is a rotation up to rounding (within `NEAR_ROTATION_TOLERANCE`: a tracker's
    3 decimals) is made its nearest rotation, as ``armik.solve``, ``armik solve`` and the pose
    stream make it; before, ``HandTarget`` and the ``Solver`` refused it.

    Raises:
        InputError: ``R`` is not 3×3, not finite, or farther than `NEAR_ROTATION_TOLERANCE`
            from a rotation (a reflection, a scaled matrix, another convention): never "fixed".
    """
    return checked_rotation(R, what)[0]


def checked_rotation(R: object, what: str = "rotation matrix") -> tuple[FloatArray, list[float]]:
    """``check_rotation_matrix``, also returning the 9 values row-major as Python floats.

    Raises:
        InputError: As ``check_rotation_matrix``.
    """
    array = numeric_array(R, what)
    if array.shape != (3, 3):
        raise InputError(f"{what} must be 3×3, got shape {array.shape}")
    values = array.ravel().tolist()
    if not all(map(math.isfinite, values)):
        raise InputError(f"{what} contains NaN or infinity")
    error = orthonormality_error_of(values)
    if error <= ORTHONORMAL_TOLERANCE:
        return array, values
    if error > NEAR_ROTATION_TOLERANCE or np.linalg.det(array) <= 0.0:
        raise InputError(
            f"{what} is not a rotation (orthonormality/determinant error {error:.2g} > "
            f"{NEAR_ROTATION_TOLERANCE:g}); give orthonormal columns u, v, w = u × v"
        )
    exact = nearest_rotation(array)  # rounding: the rotation it rounds
    return exact, exact.ravel().tolist()


def mirror_point(point: FloatArray) -> FloatArray:
    """Mirror a point or direction across the sagittal plane (X negated); an involution."""
    return MIRROR_X @ point


def mirror_hand_frame(R: FloatArray) -> FloatArray:
    """Mirror a hand frame ``[u, v, w]`` across the sagittal plane, keeping ``w = u × v``.

    ``u`` and ``v`` are mirrored as directions; ``w`` follows from them. An involution.
    """
    return MIRROR_X @ R @ _FLIP_W
