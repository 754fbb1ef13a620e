"""Rigid-body dynamics of a serial chain of revolute DH joints (either convention): M(q) q'' + f(q, q') = tau (eq. 3).

f(q, q') = C(q, q') q' + g(q) + friction(q') collects the Coriolis/centrifugal, gravity and friction
torques. Motor inertia enters as a link-side armature Jm G^2 on the diagonal of M, friction as viscous
B G^2 q' plus Coulomb |G| Tc (Tc[0] when q' > 0, Tc[1] when q' < 0, none at q' = 0), all link side.

Everything is computed by one recursive Newton-Euler pass (:func:`rnea`) in base-frame coordinates;
:func:`kinetic_energy` and :func:`potential_energy` are independent implementations from the link
velocities and centre-of-mass heights, used to check the Newton-Euler results.
"""

from __future__ import annotations

import numpy as np

from .kinematics import cross as _cross
from .kinematics import joint_axes, link_frames
from .robot import Robot


class StateDiverged(ArithmeticError):
    """The state of a simulated plant is no longer finite: it diverged (an unstable torque input or loop)."""


def _newton_euler(robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, a0: np.ndarray) -> np.ndarray:
    """Rigid-body joint torques (no armature, no friction) for k independent rows sharing one q.

    qd, qdd: (k, n); a0: (k, 3) acceleration of the base (-gravity to include gravity). Returns (k, n).
    Newton-Euler with both recursions written as prefix sums over the links, in base coordinates, from the
    joint axes z_i through points o_i (:func:`~plant.kinematics.joint_axes`, either DH convention): outward,
    w_i = sum_{j<=i} z_j q'_j, w'_i = sum_{j<=i} (z_j q''_j + w_{j-1} × z_j q'_j), and the acceleration of o_{i+1}
    (a point of link i, as o_i is: on its joint axis) accumulates w'_j × p_j + w_j × (w_j × p_j) with
    p_j = o_{j+1} - o_j; inward, the force through joint i is the sum of m_j a_cj over the links j >= i and its
    moment about o_i is sum_{j>=i} (N_j + c_j × F_j) - o_i × f_i. Batching the rows gives M (n unit
    accelerations) and the bias from one evaluation.
    """
    T = link_frames(robot, q)
    R = T[1:, :3, :3]  # frame i+1 moves with link i (0-based) and holds its r and I
    z, o_joint = joint_axes(robot, T)
    o = np.vstack([o_joint, o_joint[-1:]])  # o[n]: a point of the last link, for the prefix sums
    p = np.diff(o, axis=0)  # p[i] = o[i+1] - o[i], both points of link i
    c = T[1:, :3, 3] + np.einsum("iab,ib->ia", R, np.array([link.r for link in robot.links]))  # centres of mass
    rc = c - o[1:]  # o[i+1] -> c_i
    I0 = np.einsum("iab,ibc,idc->iad", R, np.array([link.I for link in robot.links]), R)
    mass = np.array([link.m for link in robot.links])

    w = np.cumsum(qd[:, :, None] * z, axis=1)  # (k, n, 3)
    w_prev = np.zeros_like(w)
    w_prev[:, 1:] = w[:, :-1]
    wd = np.cumsum(qdd[:, :, None] * z + qd[:, :, None] * _cross(w_prev, z), axis=1)
    ww = np.sum(w * w, axis=2, keepdims=True)
    a = a0[:, None, :] + np.cumsum(
        _cross(wd, p) + w * np.sum(w * p, axis=2, keepdims=True) - ww * p, axis=1
    )  # acceleration of o[i+1]
    ac = a + _cross(wd, rc) + w * np.sum(w * rc, axis=2, keepdims=True) - ww * rc
    F = mass[:, None] * ac
    N = np.einsum("iab,kib->kia", I0, wd) + _cross(w, np.einsum("iab,kib->kia", I0, w))

    f = np.cumsum(F[:, ::-1], axis=1)[:, ::-1]  # force through each joint
    L = np.cumsum((N + _cross(c, F))[:, ::-1], axis=1)[:, ::-1]  # its moment about the base origin
    return np.sum((L - _cross(o_joint, f)) * z, axis=2)


def _base_acceleration(robot: Robot, gravity: bool) -> np.ndarray:
    # Gravity is modelled as an upward acceleration of the base (the standard Newton-Euler trick).
    return -robot.gravity if gravity else np.zeros(3)


def _armature(robot: Robot) -> np.ndarray:
    return np.array([link.armature for link in robot.links])


def friction_torque(robot: Robot, qd: np.ndarray, direction: np.ndarray | None = None) -> np.ndarray:
    """Link-side joint friction torques (n,) [N m]: viscous B G^2 q' + Coulomb |G| Tc[0] (q' > 0) or |G| Tc[1]
    (q' < 0), none at q' = 0.

    ``robot`` gives each joint's B, Tc and G; ``qd`` (n,) are the joint velocities [rad/s]. ``direction`` (n,),
    if given, is the velocity whose sign picks the Coulomb torque instead of q' (a controller compensating
    friction by the velocity it commands); the viscous term stays on q'.
    """
    qd = np.asarray(qd, dtype=float)
    v = qd if direction is None else np.asarray(direction, dtype=float)
    viscous = np.array([link.viscous for link in robot.links])
    c_pos = np.array([link.coulomb[0] for link in robot.links])
    c_neg = np.array([link.coulomb[1] for link in robot.links])
    return viscous * qd + np.where(v > 0, c_pos, np.where(v < 0, c_neg, 0.0))


def rnea(
    robot: Robot,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    *,
    gravity: bool = True,
    friction: bool = True,
    armature: bool = True,
) -> np.ndarray:
    """Inverse dynamics tau = M(q) q'' + f(q, q') of eq. (3), by recursive Newton-Euler: joint torques (n,) [N m].

    Parameters
    ----------
    robot
        The arm: its links, and its gravity vector in the base frame.
    q, qd, qdd
        Joint angles [rad], velocities [rad/s] and accelerations [rad/s^2], each (n,).
    gravity
        Include the gravity torque g(q), from the robot's gravity vector.
    friction
        Include the joint friction of :func:`friction_torque`.
    armature
        Include the motor inertia Jm G^2 q'' of each joint (the diagonal of M beyond the links').
    """
    qd, qdd = np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float)
    tau = _newton_euler(robot, q, qd[None], qdd[None], _base_acceleration(robot, gravity)[None])[0]
    if armature:
        tau = tau + _armature(robot) * qdd
    if friction:
        tau = tau + friction_torque(robot, qd)
    return tau


def mass_matrix(robot: Robot, q: np.ndarray, *, armature: bool = True) -> np.ndarray:
    """Joint-space inertia M(q) (n, n) [kg m^2] of eq. (3): column j is the torque for q'' = e_j at rest, no gravity.

    ``robot`` is the arm, ``q`` (n,) its joint angles [rad]; ``armature`` False leaves out the motor inertias
    Jm G^2 on the diagonal (the links' inertia alone).
    """
    n = robot.n
    M = _newton_euler(robot, q, np.zeros((n, n)), np.eye(n), np.zeros((n, 3))).T
    M = 0.5 * (M + M.T)  # exact up to rounding; symmetrise so Cholesky sees a symmetric matrix
    if armature:
        M = M + np.diag(_armature(robot))
    return M


def bias(robot: Robot, q: np.ndarray, qd: np.ndarray, *, gravity: bool = True, friction: bool = True) -> np.ndarray:
    """f(q, q') of eq. (3): Coriolis/centrifugal + gravity + friction torques (n,) [N m] (rnea with q'' = 0).

    ``robot`` is the arm, ``q`` (n,) its joint angles [rad] and ``qd`` (n,) its joint velocities [rad/s];
    ``gravity`` and ``friction`` False leave those terms out, as in :func:`rnea`.
    """
    return rnea(robot, q, qd, np.zeros(robot.n), gravity=gravity, friction=friction, armature=False)


def gravity_torque(robot: Robot, q: np.ndarray) -> np.ndarray:
    """g(q) (n,) [N m]: the joint torque that holds ``robot`` still at joint angles ``q`` [rad] against its gravity
    (= dV/dq, V = potential energy)."""
    n = robot.n
    return _newton_euler(robot, q, np.zeros((1, n)), np.zeros((1, n)), _base_acceleration(robot, True)[None])[0]


def forward_dynamics(
    robot: Robot,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    *,
    gravity: bool = True,
    friction: bool = True,
    armature: bool = True,
) -> np.ndarray:
    """Joint accelerations q'' = M(q)^-1 (tau - f(q, q')) (n,) [rad/s^2] from eq. (3), by Cholesky factorisation of M.

    Parameters
    ----------
    robot
        The arm: its links, and its gravity vector in the base frame.
    q, qd
        Joint angles [rad] and velocities [rad/s], each (n,).
    tau
        Joint torques applied [N m], (n,).
    gravity, friction, armature
        Include gravity, joint friction and the motor inertias in M and f, as in :func:`rnea`.

    Raises :class:`StateDiverged` for a state that is not finite, and ValueError when M(q) is not positive
    definite at a finite q (a robot description without mass or inertia where a joint needs it).
    """
    n = robot.n
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise StateDiverged(f"the state diverged (q = {q}, qd = {qd} are not all finite)")
    # One batched pass: row 0 gives the rigid-body bias, rows 1..n the columns of M.
    rows_qd = np.vstack([qd, np.zeros((n, n))])
    rows_qdd = np.vstack([np.zeros(n), np.eye(n)])
    rows_a0 = np.zeros((n + 1, 3))
    rows_a0[0] = _base_acceleration(robot, gravity)
    out = _newton_euler(robot, q, rows_qd, rows_qdd, rows_a0)
    f, M = out[0], out[1:].T
    M = 0.5 * (M + M.T)
    if armature:
        M = M + np.diag(_armature(robot))
    if friction:
        f = f + friction_torque(robot, qd)
    from scipy.linalg import LinAlgError, cho_factor, cho_solve  # on first use: runs of the FMUs need no scipy

    try:
        factor = cho_factor(M, check_finite=False)
    except LinAlgError:
        raise ValueError(
            f"the mass matrix M(q) of robot {robot.name!r} is not positive definite at q = {q} rad: "
            "give every joint something to move (link masses and inertias, or motor inertia Jm)"
        ) from None
    return cho_solve(factor, np.asarray(tau, dtype=float) - f, check_finite=False)


def kinetic_energy(robot: Robot, q: np.ndarray, qd: np.ndarray) -> float:
    """T = sum_i 1/2 m_i |v_ci|^2 + 1/2 w_i^T (R_i I_i R_i^T) w_i + 1/2 Jm_i G_i^2 q'_i^2 (= 1/2 q'^T M q') [J].

    The kinetic energy of ``robot`` at joint angles ``q`` [rad] and velocities ``qd`` [rad/s], each (n,), motors
    included. Independent of :func:`rnea`: each link's velocities are summed joint by joint,
    w_i = sum_{j<=i} z_j q'_j, v_ci = sum_{j<=i} z_j × (c_i - o_j) q'_j.
    """
    qd = np.asarray(qd, dtype=float)
    T = link_frames(robot, q)
    z, o = joint_axes(robot, T)
    energy = 0.5 * float(np.sum(_armature(robot) * qd**2))
    for i, link in enumerate(robot.links):
        R = T[i + 1, :3, :3]
        c = T[i + 1, :3, 3] + R @ link.r
        w = z[: i + 1].T @ qd[: i + 1]
        v = np.cross(z[: i + 1], c - o[: i + 1]).T @ qd[: i + 1]
        energy += 0.5 * link.m * float(v @ v) + 0.5 * float(w @ R @ link.I @ R.T @ w)
    return energy


def potential_energy(robot: Robot, q: np.ndarray) -> float:
    """V = -sum_i m_i gravity · c_i [J] (zero at the base origin), c_i the centre of mass of link i.

    The potential energy of ``robot`` in its gravity at joint angles ``q`` (n,) [rad].
    """
    T = link_frames(robot, q)
    return -sum(
        link.m * float(robot.gravity @ (T[i + 1, :3, 3] + T[i + 1, :3, :3] @ link.r))
        for i, link in enumerate(robot.links)
    )
