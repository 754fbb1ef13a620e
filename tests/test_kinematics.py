"""Forward kinematics against closed forms; J and J'q' (paper eqs. 1-2) against finite differences."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plant import jacobian, jdot_qd, link_frames, load_robot, tool_pose

PUMA = load_robot("puma560")
TWO = load_robot("two_link")
# PUMA with a tool point off the wrist centre, so the Jacobian's lever arms are exercised.
PUMA_TOOL = dataclasses.replace(PUMA, tool=np.array([0.02, -0.03, 0.1]))
PANDA = load_robot("panda")  # modified DH, seven joints
ROBOTS = {"puma": PUMA, "puma_tool": PUMA_TOOL, "two_link": TWO, "ur5e": load_robot("ur5e"), "panda": PANDA}

angles = st.floats(-np.pi, np.pi, allow_nan=False)
rates = st.floats(-2.0, 2.0, allow_nan=False)


def vec(n, elements):
    return st.lists(elements, min_size=n, max_size=n).map(np.array)


def test_two_link_tip_closed_form():
    q = np.array([0.7, -1.1])
    x = 0.55 * np.cos(q[0]) + 0.45 * np.cos(q[0] + q[1])
    y = 0.55 * np.sin(q[0]) + 0.45 * np.sin(q[0] + q[1])
    np.testing.assert_allclose(tool_pose(TWO, q)[:3, 3], [x, y, 0.0], atol=1e-15)


def test_puma_reference_poses():
    a2, a3, d3, d4 = 0.4318, 0.0203, 0.15005, 0.4318
    upright = np.radians([180, 90, -90, 0, 0, 0])
    np.testing.assert_allclose(tool_pose(PUMA, upright)[:3, 3], [-a3, d3, a2 + d4], atol=1e-14)
    np.testing.assert_allclose(tool_pose(PUMA, upright)[:3, 2], [0, 0, 1], atol=1e-14)  # tool z up
    np.testing.assert_allclose(tool_pose(PUMA, np.zeros(6))[:3, 3], [a2 + a3, -d3, d4], atol=1e-14)


def test_panda_reference_pose():
    """Franka's DH table at q = 0: the flange 0.088 m ahead of the base axis at 0.333 + 0.316 + 0.384 - 0.107 m,
    pointing down (frames 1-7 of the modified convention stack along z, then a7 = 0.088 and the flange)."""
    T = tool_pose(PANDA, np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0.088, 0.0, 0.926], atol=1e-15)
    np.testing.assert_allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-15)


def test_panda_maximum_extension_at_published_elbow_angle():
    """Franka's FCI documentation: the arm reaches its maximum extension at q4 = -0.467002423653011 rad. The
    distance from the shoulder (joint 2's point) to the wrist (joint 6's) is largest there."""

    def extension(q4):
        T = link_frames(PANDA, np.array([0.3, -0.4, 0.5, q4, 0.2, 1.0, 0.1]))
        return np.linalg.norm(T[6, :3, 3] - T[2, :3, 3])

    q4 = -0.467002423653011
    assert extension(q4) > max(extension(q4 - 1e-4), extension(q4 + 1e-4))
    assert abs(extension(q4 + 1e-6) - extension(q4 - 1e-6)) < 1e-15  # stationary at q4 to ~1e-9 rad


def test_frames_are_rigid_transforms():
    T = link_frames(PUMA, np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]))
    assert T.shape == (7, 4, 4)
    for Ti in T:
        np.testing.assert_allclose(Ti[:3, :3] @ Ti[:3, :3].T, np.eye(3), atol=1e-14)
        assert np.linalg.det(Ti[:3, :3]) == pytest.approx(1.0)


def _fd_jacobian(robot, q, eps=1e-6):
    """[dp/dq; omega columns] by central differences: omega from the skew part of dR R^T."""
    J = np.zeros((6, robot.n))
    for i in range(robot.n):
        dq = np.zeros(robot.n)
        dq[i] = eps
        Tp, Tm = tool_pose(robot, q + dq), tool_pose(robot, q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * eps) @ tool_pose(robot, q)[:3, :3].T
        J[3:, i] = [W[2, 1], W[0, 2], W[1, 0]]
    return J


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(sorted(ROBOTS)), q=vec(7, angles))
def test_jacobian_matches_finite_differences(name, q):
    robot = ROBOTS[name]
    q = q[: robot.n]
    np.testing.assert_allclose(jacobian(robot, q), _fd_jacobian(robot, q), atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(sorted(ROBOTS)), q=vec(7, angles), qd=vec(7, rates))
def test_jdot_qd_matches_finite_differences(name, q, qd):
    """J'q' = d/dt (J(q(t)) q') along q' = const, i.e. the directional derivative of J along q'."""
    robot = ROBOTS[name]
    q, qd = q[: robot.n], qd[: robot.n]
    eps = 1e-6
    expected = (jacobian(robot, q + eps * qd) - jacobian(robot, q - eps * qd)) @ qd / (2 * eps)
    np.testing.assert_allclose(jdot_qd(robot, q, qd), expected, atol=1e-7)


def test_jdot_qd_two_link_closed_form():
    """Tip acceleration at q'' = 0: centripetal terms of the planar arm."""
    q, qd = np.array([0.3, 0.9]), np.array([1.2, -0.7])
    l1, l2, s12 = 0.55, 0.45, q[0] + q[1]
    w12 = qd[0] + qd[1]
    ax = -l1 * np.cos(q[0]) * qd[0] ** 2 - l2 * np.cos(s12) * w12**2
    ay = -l1 * np.sin(q[0]) * qd[0] ** 2 - l2 * np.sin(s12) * w12**2
    np.testing.assert_allclose(jdot_qd(TWO, q, qd), [ax, ay, 0, 0, 0, 0], atol=1e-14)


TILTED = dataclasses.replace(PANDA, links=(dataclasses.replace(PANDA.links[0], a=0.05, alpha=0.4),) + PANDA.links[1:])


@settings(max_examples=30, deadline=None)
@given(robot=st.sampled_from([PANDA, TILTED]), q=vec(7, angles), qd=vec(7, rates))
def test_standard_equivalent_of_a_modified_chain(robot, q, qd):
    """The regrouped standard-DH chain (plant.robot.standard_equivalent) behind its base pose B is the same arm:
    tool pose, Jacobian and J'q' (rotated by B), mass matrix and joint torques with gravity (a base whose first
    row tilts it, a0 = 0.05 m, alpha0 = 0.4 rad, too)."""
    from plant.dynamics import gravity_torque, mass_matrix, rnea
    from plant.robot import standard_equivalent

    std, B = standard_equivalent(robot)
    assert std.convention == "standard" and std.n == robot.n
    np.testing.assert_allclose(B @ tool_pose(std, q), tool_pose(robot, q), atol=1e-14)
    R = np.kron(np.eye(2), B[:3, :3])
    np.testing.assert_allclose(R @ jacobian(std, q), jacobian(robot, q), atol=1e-14)
    np.testing.assert_allclose(R @ jdot_qd(std, q, qd), jdot_qd(robot, q, qd), atol=1e-13)
    np.testing.assert_allclose(mass_matrix(std, q), mass_matrix(robot, q), atol=1e-14)
    np.testing.assert_allclose(gravity_torque(std, q), gravity_torque(robot, q), atol=1e-13)
    np.testing.assert_allclose(rnea(std, q, qd, qd), rnea(robot, q, qd, qd), atol=1e-13)
    assert standard_equivalent(PUMA)[0] is PUMA


@pytest.mark.parametrize("shape_a,shape_b", [((3,), (3,)), ((6, 3), (6, 3)), ((6, 3), (3,)), ((4, 6, 3), (4, 1, 3))])
def test_cross_is_numpys(shape_a, shape_b):
    from plant.kinematics import cross

    rng = np.random.default_rng(3)
    a, b = rng.normal(size=shape_a) * 1e3, rng.normal(size=shape_b)
    np.testing.assert_array_equal(cross(a, b), np.cross(a, b))
