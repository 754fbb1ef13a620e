"""Kinematics and dynamics of every built-in robot against Pinocchio, an independent rigid-body library.

The Pinocchio model is built here from the robot description with Pinocchio's own SE3 algebra: one revolute
joint about its local z per DH row, joint placements from the DH rows (standard: joint i+1 sits at
Tz(d_i) Tx(a_i) Rx(alpha_i) in joint i's frame; modified: at Tz(d_{i-1}) Rx(alpha_{i-1}) Tx(a_{i-1})), link
inertias at their centres of mass moved into the joint frames, the tool point as an operational frame. Then
forward kinematics, the geometric Jacobian, J'q', M(q), the gravity torque and inverse dynamics are compared
at random configurations.
"""

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from plant import builtin_robots, load_robot  # noqa: E402
from plant.dynamics import gravity_torque, mass_matrix, rnea  # noqa: E402
from plant.kinematics import jacobian, jdot_qd, tool_pose  # noqa: E402

CONFIGURATIONS = 12


def _rx(alpha: float) -> pin.SE3:
    return pin.SE3(pin.utils.rotate("x", alpha), np.zeros(3))


def _tz(d: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([0.0, 0.0, d]))


def _tx(a: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))


def pinocchio_model(robot):
    """(model, tool frame id) of the robot description, built with Pinocchio's SE3 (see the module docstring)."""
    model = pin.Model()
    model.gravity = pin.Motion(np.asarray(robot.gravity, dtype=float), np.zeros(3))
    parent, placement = 0, pin.SE3.Identity()
    for i, link in enumerate(robot.links):
        joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        if robot.convention == "modified":
            link_frame = _tz(link.d)  # frame i in joint i's rotating frame
            following = robot.links[i + 1] if i + 1 < robot.n else None
            placement = link_frame * _rx(following.alpha) * _tx(following.a) if following else None
        else:
            link_frame = _tz(link.d) * _tx(link.a) * _rx(link.alpha)
            placement = link_frame
        com = link_frame.act(np.asarray(link.r, dtype=float))
        rot = link_frame.rotation
        model.appendBodyToJoint(joint, pin.Inertia(link.m, com, rot @ link.I @ rot.T), pin.SE3.Identity())
        parent = joint
    model.armature = np.array([link.armature for link in robot.links])
    tool = link_frame * pin.SE3(np.eye(3), np.asarray(robot.tool, dtype=float))
    frame = model.addFrame(pin.Frame("tool", parent, 0, tool, pin.FrameType.OP_FRAME))
    return model, frame


@pytest.fixture(scope="module", params=builtin_robots())
def case(request):
    robot = load_robot(request.param)
    model, frame = pinocchio_model(robot)
    rng = np.random.default_rng(20261216)
    states = [
        (rng.uniform(-np.pi, np.pi, robot.n), rng.uniform(-2, 2, robot.n), rng.uniform(-5, 5, robot.n))
        for _ in range(CONFIGURATIONS)
    ]
    return robot, model, model.createData(), frame, states


def test_every_builtin_robot_is_compared():
    assert {"puma560", "two_link", "ur5e", "panda"} <= set(builtin_robots())


def test_forward_kinematics(case):
    robot, model, data, frame, states = case
    for q, _, _ in states:
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(tool_pose(robot, q), data.oMf[frame].homogeneous, rtol=0, atol=1e-14)


def test_geometric_jacobian(case):
    """Ours is [v; omega] of the tool point in base axes: Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian
    (LOCAL would give both in the tool frame's axes, WORLD the velocity of the point at the base origin)."""
    robot, model, data, frame, states = case
    for q, _, _ in states:
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jacobian(robot, q), J, rtol=0, atol=1e-14)


def test_jdot_qd_is_the_classical_acceleration_at_rest_acceleration(case):
    """J'q' = the tool point's classical (not spatial) acceleration and the angular acceleration at q'' = 0."""
    robot, model, data, frame, states = case
    for q, qd, _ in states:
        pin.forwardKinematics(model, data, q, qd, np.zeros(robot.n))
        pin.updateFramePlacements(model, data)
        acc = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jdot_qd(robot, q, qd), acc.vector, rtol=0, atol=1e-12)


def test_mass_matrix(case):
    """M(q) with the motor armature Jm G^2 on the diagonal (Pinocchio's model.armature)."""
    robot, model, data, _, states = case
    for q, _, _ in states:
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle
        np.testing.assert_allclose(mass_matrix(robot, q), M, rtol=0, atol=1e-13 * max(1.0, np.abs(M).max()))


def test_gravity_torque(case):
    robot, model, data, _, states = case
    for q, _, _ in states:
        g = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(gravity_torque(robot, q), g, rtol=0, atol=1e-12)


def test_inverse_dynamics(case):
    """tau = M q'' + C q' + g (no friction) against pin.rnea, which adds the armature term as crba does."""
    robot, model, data, _, states = case
    for q, qd, qdd in states:
        tau = pin.rnea(model, data, q, qd, qdd)
        np.testing.assert_allclose(rnea(robot, q, qd, qdd, friction=False), tau, rtol=0, atol=1e-11)
