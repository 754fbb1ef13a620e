"""Rigid-body dynamics (paper eq. 3) against published numbers, energy identities and closed forms."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from plant import load_robot
from plant.dynamics import (
    bias,
    forward_dynamics,
    friction_torque,
    gravity_torque,
    kinetic_energy,
    mass_matrix,
    potential_energy,
    rnea,
)

PUMA = load_robot("puma560")
TWO = load_robot("two_link")
# A two-link arm with friction and armature, so those paths are exercised on a second chain.
TWO_MOTORS = dataclasses.replace(
    TWO, links=tuple(dataclasses.replace(l, Jm=1e-4, G=-30.0, B=2e-4, Tc=(0.01, -0.02)) for l in TWO.links)
)
ROBOTS = {
    "puma": PUMA,
    "two_link": TWO,
    "two_link_motors": TWO_MOTORS,
    "ur5e": load_robot("ur5e"),
    "panda": load_robot("panda"),
}  # the Panda: modified DH, seven joints, friction
QN = np.array([0, np.pi / 4, np.pi, 0, np.pi / 4, 0])

angles = st.floats(-np.pi, np.pi, allow_nan=False)
rates = st.floats(-2.0, 2.0, allow_nan=False)
robots = st.sampled_from(sorted(ROBOTS))


def vec(elements):
    return st.lists(elements, min_size=7, max_size=7).map(np.array)


def test_puma_gravity_load_published():
    """Robotics Toolbox p560.gravload(qn) = (0, 31.6399, 6.0351, 0, 0.0283, 0) N m."""
    np.testing.assert_allclose(gravity_torque(PUMA, QN), [0, 31.6399, 6.0351, 0, 0.0283, 0], atol=5e-5)


def test_puma_inertia_diagonal_published():
    """Robotics Toolbox diag(p560.inertia(qn)), armature Jm G^2 included."""
    expected = [3.6594, 4.4137, 0.9378, 0.1925, 0.1713, 0.1941]
    np.testing.assert_allclose(np.diag(mass_matrix(PUMA, QN)), expected, atol=5e-5)
    armature = [
        200e-6 * 62.6111**2,
        200e-6 * 107.815**2,
        200e-6 * 53.7063**2,
        33e-6 * 76.0364**2,
        33e-6 * 71.923**2,
        33e-6 * 76.686**2,
    ]
    np.testing.assert_allclose(
        mass_matrix(PUMA, QN) - mass_matrix(PUMA, QN, armature=False), np.diag(armature), atol=1e-15
    )


def _two_link_closed_form(q, qd, qdd):
    """Textbook planar two-link dynamics, gravity 9.81 along -y, links from plant/robots/two_link.toml."""
    m1, m2, l1, c1, c2 = 5.0, 3.0, 0.55, 0.275, 0.225
    I1, I2 = 5.0 * 0.55**2 / 12, 3.0 * 0.45**2 / 12
    cos2, sin2 = np.cos(q[1]), np.sin(q[1])
    M11 = m1 * c1**2 + I1 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2) + I2
    M12 = m2 * (c2**2 + l1 * c2 * cos2) + I2
    M22 = m2 * c2**2 + I2
    h = m2 * l1 * c2 * sin2
    g = 9.81
    g1 = (m1 * c1 + m2 * l1) * g * np.cos(q[0]) + m2 * c2 * g * np.cos(q[0] + q[1])
    g2 = m2 * c2 * g * np.cos(q[0] + q[1])
    return np.array(
        [
            M11 * qdd[0] + M12 * qdd[1] - h * (2 * qd[0] * qd[1] + qd[1] ** 2) + g1,
            M12 * qdd[0] + M22 * qdd[1] + h * qd[0] ** 2 + g2,
        ]
    )


@settings(max_examples=25, deadline=None)
@given(q=vec(angles), qd=vec(rates), qdd=vec(rates))
def test_two_link_matches_closed_form(q, qd, qdd):
    q, qd, qdd = q[:2], qd[:2], qdd[:2]
    np.testing.assert_allclose(rnea(TWO, q, qd, qdd), _two_link_closed_form(q, qd, qdd), atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(name=robots, q=vec(angles))
def test_mass_matrix_symmetric_positive_definite(name, q):
    robot = ROBOTS[name]
    M = mass_matrix(robot, q[: robot.n])
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0


@settings(max_examples=30, deadline=None)
@given(name=robots, q=vec(angles))
def test_mass_matrix_is_hessian_of_kinetic_energy(name, q):
    """T(q, q') is quadratic in q', so M_ij = T(e_i + e_j) - T(e_i) - T(e_j) exactly (polarisation)."""
    robot = ROBOTS[name]
    n, q = robot.n, q[: robot.n]
    E = np.eye(n)
    H = np.array(
        [
            [
                kinetic_energy(robot, q, E[i] + E[j]) - kinetic_energy(robot, q, E[i]) - kinetic_energy(robot, q, E[j])
                for j in range(n)
            ]
            for i in range(n)
        ]
    )
    np.testing.assert_allclose(mass_matrix(robot, q), H, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(name=robots, q=vec(angles))
def test_gravity_torque_is_gradient_of_potential(name, q):
    robot = ROBOTS[name]
    n, q, eps = robot.n, q[: robot.n], 1e-6
    grad = [
        (potential_energy(robot, q + eps * e) - potential_energy(robot, q - eps * e)) / (2 * eps) for e in np.eye(n)
    ]
    np.testing.assert_allclose(gravity_torque(robot, q), grad, atol=1e-7)
    np.testing.assert_allclose(bias(robot, q, np.zeros(n), friction=False), gravity_torque(robot, q), atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(name=robots, q=vec(angles), qd=vec(rates))
def test_mdot_minus_2c_is_skew(name, q, qd):
    """q'^T (M' - 2C) q' = 0 with M' = dM/dt along q' (finite differences), C q' = bias without g, friction."""
    robot = ROBOTS[name]
    q, qd, eps = q[: robot.n], qd[: robot.n], 1e-6
    Mdot = (mass_matrix(robot, q + eps * qd) - mass_matrix(robot, q - eps * qd)) / (2 * eps)
    Cqd = bias(robot, q, qd, gravity=False, friction=False)
    assert qd @ Mdot @ qd - 2 * qd @ Cqd == pytest.approx(0.0, abs=1e-7)


@settings(max_examples=30, deadline=None)
@given(name=robots, q=vec(angles), qd=vec(rates))
def test_velocity_terms_follow_lagrange(name, q, qd):
    """Lagrange's equations: C(q, q') q' = M' q' - dT/dq, from the kinetic energy alone (finite differences).

    Unlike the power balance above, this also sees the gyroscopic moments w × I w, which do no work.
    """
    robot = ROBOTS[name]
    n, q, qd, eps = robot.n, q[: robot.n], qd[: robot.n], 1e-6
    Mdot = (mass_matrix(robot, q + eps * qd) - mass_matrix(robot, q - eps * qd)) / (2 * eps)
    dTdq = [
        (kinetic_energy(robot, q + eps * e, qd) - kinetic_energy(robot, q - eps * e, qd)) / (2 * eps) for e in np.eye(n)
    ]
    np.testing.assert_allclose(bias(robot, q, qd, gravity=False, friction=False), Mdot @ qd - dTdq, atol=1e-7)


@settings(max_examples=30, deadline=None)
@given(name=robots, q=vec(angles), qd=vec(rates), qdd=vec(rates))
def test_rnea_is_m_qdd_plus_bias(name, q, qd, qdd):
    robot = ROBOTS[name]
    q, qd, qdd = q[: robot.n], qd[: robot.n], qdd[: robot.n]
    for opts in ({}, {"gravity": False}, {"friction": False}):
        np.testing.assert_allclose(
            rnea(robot, q, qd, qdd, **opts), mass_matrix(robot, q) @ qdd + bias(robot, q, qd, **opts), atol=1e-11
        )
    np.testing.assert_allclose(
        rnea(robot, q, qd, qdd, armature=False),
        mass_matrix(robot, q, armature=False) @ qdd + bias(robot, q, qd),
        atol=1e-11,
    )


@settings(max_examples=30, deadline=None)
@given(name=robots, q=vec(angles), qd=vec(rates), tau=vec(st.floats(-20, 20)))
def test_forward_dynamics_inverts_rnea(name, q, qd, tau):
    robot = ROBOTS[name]
    q, qd, tau = q[: robot.n], qd[: robot.n], tau[: robot.n]
    for opts in ({}, {"gravity": False, "friction": False}, {"armature": False}):
        qdd = forward_dynamics(robot, q, qd, tau, **opts)
        np.testing.assert_allclose(rnea(robot, q, qd, qdd, **opts), tau, atol=1e-10)


def test_friction_link_side():
    """B G^2 q' + |G| Tc[0] for q' > 0, |G| Tc[1] for q' < 0, nothing at q' = 0 (joint 1: G = -62.6111)."""
    G = 62.6111
    f = friction_torque(PUMA, np.array([0.5, 0, 0, 0, 0, 0]))
    assert f[0] == pytest.approx(1.48e-3 * G**2 * 0.5 + 0.395 * G)
    assert f[0] > 0 and np.all(f[1:] == 0.0)
    f = friction_torque(PUMA, np.array([-0.5, 0, 0, 0, 0, 0]))
    assert f[0] == pytest.approx(-1.48e-3 * G**2 * 0.5 - 0.435 * G)
    q, qd = QN, np.array([0.5, -0.2, 0.3, -0.1, 0.0, 0.4])
    np.testing.assert_allclose(
        rnea(PUMA, q, qd, np.zeros(6)) - rnea(PUMA, q, qd, np.zeros(6), friction=False),
        friction_torque(PUMA, qd),
        atol=1e-12,
    )


def test_free_motion_conserves_energy():
    """Without friction or torque, T + V stays constant over 2 s (DOP853 at tolerance 1e-12)."""
    n = PUMA.n
    q0 = np.array([0.3, 0.5, 2.5, 0.2, 0.8, -0.3])
    qd0 = np.array([0.5, -0.4, 0.6, 1.0, -1.2, 1.5])

    def f(_t, x):
        return np.concatenate([x[n:], forward_dynamics(PUMA, x[:n], x[n:], np.zeros(n), friction=False)])

    sol = solve_ivp(f, (0.0, 2.0), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success
    T = np.array([kinetic_energy(PUMA, x[:n], x[n:]) for x in sol.y.T])
    V = np.array([potential_energy(PUMA, x[:n]) for x in sol.y.T])
    assert np.ptp(V) > 1.0  # the arm really moves through the gravity field
    assert np.max(np.abs(T + V - T[0] - V[0])) < 1e-8 * np.max(T)
