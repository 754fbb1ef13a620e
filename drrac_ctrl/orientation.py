"""Orientation error eps_e = f(theta) u of the paper's eq. (6) and of the Theorem of Section 4.

R_e = R_d R^T is the rotation from the current orientation R to the desired one R_d (both base frame);
theta in [0, pi] and the unit axis u are its angle and axis. The four forms of f (Section 2.1):

=============  ==================  ==============================================
form           eps_e               name
=============  ==================  ==============================================
``theta``      theta u             angle-axis
``tan_half``   tan(theta/2) u      Rodrigues parameters (undefined at theta = pi)
``sin``        sin(theta) u        parameters of Luh et al.
``sin_half``   sin(theta/2) u      Euler parameters (vector part of the quaternion)
=============  ==================  ==============================================

Everything is computed from the unit quaternion (w, v) = (cos(theta/2), sin(theta/2) u) of R_e, taken
with w >= 0: the vector part v carries the axis without any division, which keeps every form accurate
near theta = 0 (where the axis is ill-defined but f(theta) u -> 0 smoothly) and near theta = pi (where
the skew-symmetric part of R_e vanishes and the usual (R_e - R_e^T) / (2 sin theta) formula fails).
"""

from __future__ import annotations

import math

import numpy as np

from plant.parameters import Choices

ORIENTATION_FORMS = Choices(
    {
        "theta": "eps_e = theta u",
        "tan_half": "eps_e = tan(theta/2) u",
        "sin": "eps_e = sin(theta) u",
        "sin_half": "eps_e = sin(theta/2) u",
    }
)

# tan(theta/2) = |v|/w: for w below this the Rodrigues vector exceeds 1e12, i.e. theta is pi to within the
# accuracy of any rotation matrix, where the Rodrigues parameters are undefined.
_TAN_HALF_MIN_W = 1e-12


def _as_rotation(R: np.ndarray, name: str) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"{name} must be a finite 3x3 rotation matrix, got shape {R.shape}")
    return R


def quat_to_rot(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Rotation matrix of the quaternion (w, x, y, z), normalised first (any non-zero scale is accepted)."""
    qv = np.array([w, x, y, z], dtype=float)
    norm = float(np.linalg.norm(qv))
    if not np.all(np.isfinite(qv)) or norm == 0.0:
        raise ValueError(f"quaternion (w, x, y, z) must be finite and non-zero, got {tuple(qv)}")
    w, x, y, z = qv / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) with w >= 0 of the rotation matrix ``R`` (3, 3) (Shepperd's method).

    The largest of 1 + trace and 1 + 2 R_ii - trace selects the component computed by a square root, so
    no division is by a small number at any angle, theta = pi included.
    """
    R = _as_rotation(R, "R")
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    k = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        w = 0.5 * math.sqrt(max(1.0 + tr, 0.0))
        f = 0.25 / w
        q = np.array([w, (R[2, 1] - R[1, 2]) * f, (R[0, 2] - R[2, 0]) * f, (R[1, 0] - R[0, 1]) * f])
    elif k == 1:
        x = 0.5 * math.sqrt(max(1.0 + 2 * R[0, 0] - tr, 0.0))
        f = 0.25 / x
        q = np.array([(R[2, 1] - R[1, 2]) * f, x, (R[0, 1] + R[1, 0]) * f, (R[0, 2] + R[2, 0]) * f])
    elif k == 2:
        y = 0.5 * math.sqrt(max(1.0 + 2 * R[1, 1] - tr, 0.0))
        f = 0.25 / y
        q = np.array([(R[0, 2] - R[2, 0]) * f, (R[0, 1] + R[1, 0]) * f, y, (R[1, 2] + R[2, 1]) * f])
    else:
        z = 0.5 * math.sqrt(max(1.0 + 2 * R[2, 2] - tr, 0.0))
        f = 0.25 / z
        q = np.array([(R[1, 0] - R[0, 1]) * f, (R[0, 2] + R[2, 0]) * f, (R[1, 2] + R[2, 1]) * f, z])
    if q[0] < 0.0:
        q = -q
    return q / np.linalg.norm(q)


def error_quaternion(R: np.ndarray, R_d: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z), w >= 0, of R_e = R_d R^T: from the current orientation to the desired one."""
    return rot_to_quat(_as_rotation(R_d, "R_d") @ _as_rotation(R, "R").T)


def rotation_angle(R: np.ndarray, R_d: np.ndarray) -> float:
    """Angle theta in [0, pi] of R_e = R_d R^T (the orientation error magnitude reported in rad)."""
    qe = error_quaternion(R, R_d)
    return 2.0 * math.atan2(float(np.linalg.norm(qe[1:])), float(qe[0]))


def orientation_error(R: np.ndarray, R_d: np.ndarray, form: str = "theta") -> np.ndarray:
    """eps_e = f(theta) u (3,) of R_e = R_d R^T in the base frame, for f in :data:`ORIENTATION_FORMS`.

    Eq. (6) and the Theorem of Section 4 (f = theta, tan(theta/2), sin(theta), sin(theta/2)); with the
    quaternion (w, v) of R_e these are theta/|v| v, v/w, 2 w v and v. ``R`` and ``R_d`` (3, 3) are the current
    and the desired orientation, ``form`` one of the keys of :data:`ORIENTATION_FORMS` (default "theta", the
    only form whose eps_e is in rad). Raises ValueError for "tan_half" at theta = pi, where the Rodrigues
    parameters do not exist.
    """
    if form not in ORIENTATION_FORMS:
        raise ValueError(f"unknown orientation error form {form!r}; choose one of {ORIENTATION_FORMS}")
    qe = error_quaternion(R, R_d)
    w, v = float(qe[0]), qe[1:]
    if form == "sin_half":
        return v.copy()
    if form == "sin":
        return 2.0 * w * v  # sin(theta) = 2 sin(theta/2) cos(theta/2)
    if form == "tan_half":
        if w <= _TAN_HALF_MIN_W:
            raise ValueError(
                "orientation error form 'tan_half' (Rodrigues parameters) is undefined at a rotation of pi; "
                "use 'theta', 'sin' or 'sin_half' for such errors"
            )
        return v / w
    # theta/|v| = 2 atan2(|v|, w)/|v| stays accurate as |v| -> 0 (atan2 returns |v|/w to full precision there).
    s = float(np.linalg.norm(v))
    return (2.0 * math.atan2(s, w) / s) * v if s > 0.0 else np.zeros(3)
