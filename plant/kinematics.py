"""Forward kinematics, geometric Jacobian and J'(q, qd) qd for a serial chain of revolute DH joints.

Conventions (plant/robot.py): standard DH, A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i), joint i turning about
z_{i-1}; or modified DH (Craig), A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i) Tz(d_i), joint i turning about z_i.
Frame i moves with link i in both. Twists and Jacobians are ordered [v; omega] and expressed in the base
frame, v being the velocity of the controlled point (the robot's tool point); this is x' = J q' of the
paper's eq. (1).
"""

from __future__ import annotations

import numpy as np

from .robot import Robot

_NEXT, _PREV = np.array([1, 2, 0]), np.array([2, 0, 1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis, broadcasting: the numbers of np.cross without its large per-call overhead.

    Its result is stored in Fortran order, np.cross's in C order: a matrix product over it may round
    differently, which is why jdot_qd keeps np.cross.
    """
    return a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT]


def dh_transform(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Homogeneous transform (4, 4) of one standard-DH row, Rz(theta) Tz(d) Tx(a) Rx(alpha): link length ``a`` [m],
    twist ``alpha`` [rad], offset ``d`` [m] and joint angle ``theta`` [rad]."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
    )


def modified_dh_transform(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Homogeneous transform (4, 4) of one modified-DH (Craig) row: Rx(alpha) Tx(a) Rz(theta) Tz(d), the arguments
    as in :func:`dh_transform` (``a`` and ``alpha`` being the row's a_{i-1} and alpha_{i-1})."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [[ct, -st, 0.0, a], [st * ca, ct * ca, -sa, -sa * d], [st * sa, ct * sa, ca, ca * d], [0.0, 0.0, 0.0, 1.0]]
    )


def link_frames(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Base-frame poses of frames 0..n of ``robot`` at joint angles ``q`` (n,) [rad], shape (n+1, 4, 4); frame 0 is
    the base, frame i moves with link i."""
    transform = modified_dh_transform if robot.convention == "modified" else dh_transform
    T = np.empty((robot.n + 1, 4, 4))
    T[0] = np.eye(4)
    for i, link in enumerate(robot.links):
        T[i + 1] = T[i] @ transform(link.a, link.alpha, link.d, q[i])
    return T


def joint_axes(robot: Robot, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint axes z (n, 3) and a point on each o (n, 3), in the base frame, from the frames T of :func:`link_frames`.

    Standard DH: joint i turns about z of frame i-1, through its origin; modified DH: about z of frame i; which
    one is ``robot``'s convention.
    """
    joint = T[1:] if robot.convention == "modified" else T[:-1]
    return joint[:, :3, 2], joint[:, :3, 3]


def tool_pose(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Base-frame pose (4, 4) of the controlled point of ``robot`` at joint angles ``q`` (n,) [rad]: rotation of the
    last frame, origin moved by the tool offset."""
    T = link_frames(robot, q)[-1].copy()
    T[:3, 3] += T[:3, :3] @ robot.tool
    return T


def _axes_and_origins(robot: Robot, q: np.ndarray):
    T = link_frames(robot, q)
    z, o = joint_axes(robot, T)  # joint axes and points on them
    p = T[-1, :3, 3] + T[-1, :3, :3] @ robot.tool
    return z, o, p


def jacobian(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Geometric Jacobian (6, n) of the tool point of ``robot`` in the base frame at joint angles ``q`` (n,) [rad]:
    column i = [z × (p − o); z], the J of eq. (1)."""
    z, o, p = _axes_and_origins(robot, q)
    return np.vstack([cross(z, p - o).T, z.T])


def jdot_qd(robot: Robot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """J'(q, qd) qd (6,): the tool's acceleration [r''; alpha] when q'' = 0, the term of the paper's eq. (2).

    ``robot`` is the arm, ``q`` (n,) its joint angles [rad] and ``qd`` (n,) its joint velocities [rad/s].

    From the time derivative of each column: d/dt z_j = w_j × z_j, d/dt (p − o_j) = p' − o_j', with w_j
    the angular velocity of the link that carries axis j (link j-1, the base for j = 0) and o_j' the
    velocity of the point o_j on that axis.
    """
    z, o, p = _axes_and_origins(robot, q)
    n = robot.n
    w = np.zeros((n, 3))  # w[j]: angular velocity of the link carrying axis z_j
    od = np.zeros((n, 3))  # od[j]: velocity of o_j
    for j in range(1, n):
        w[j] = w[j - 1] + z[j - 1] * qd[j - 1]
        od[j] = od[j - 1] + np.cross(w[j], o[j] - o[j - 1])
    pd = np.cross(w[n - 1] + z[n - 1] * qd[n - 1], p - o[n - 1]) + od[n - 1]
    zd = np.cross(w, z)
    lin = np.cross(zd, p - o) + np.cross(z, pd - od)
    return np.concatenate([lin.T @ qd, zd.T @ qd])
