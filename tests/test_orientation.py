"""Orientation error forms (paper Section 2.1, Theorem of Section 4) against hand-computed rotations."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from drrac_ctrl.orientation import ORIENTATION_FORMS, orientation_error, quat_to_rot, rot_to_quat, rotation_angle

F = {
    "theta": lambda t: t,
    "tan_half": lambda t: math.tan(t / 2),
    "sin": math.sin,
    "sin_half": lambda t: math.sin(t / 2),
}


def Rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def axis_angle(u, theta):
    """Rotation by theta about unit u, by the matrix exponential (independent of the code under test)."""
    return expm(skew(np.asarray(u, dtype=float) * theta))


@pytest.mark.parametrize("form", ORIENTATION_FORMS)
def test_rotation_about_z(form):
    e = orientation_error(np.eye(3), Rz(0.3), form)
    np.testing.assert_allclose(e, [0, 0, F[form](0.3)], atol=1e-15)
    # From Rz(0.5) to Rz(0.2): theta = 0.3 about -z.
    e = orientation_error(Rz(0.5), Rz(0.2), form)
    np.testing.assert_allclose(e, [0, 0, -F[form](0.3)], atol=1e-15)


@pytest.mark.parametrize("form", ORIENTATION_FORMS)
def test_error_is_from_current_to_desired_in_the_base_frame(form):
    # R_d = Rx(0.4) Ry(0.7): R_e = R_d R^T = Rx(0.4) Ry(0.7) Rx(0.4)^T, a rotation of 0.7 about Rx(0.4) e_y.
    R, R_d = Rx(0.4), Rx(0.4) @ Ry(0.7)
    u = np.array([0.0, math.cos(0.4), math.sin(0.4)])
    np.testing.assert_allclose(orientation_error(R, R_d, form), F[form](0.7) * u, atol=1e-14)
    assert rotation_angle(R, R_d) == pytest.approx(0.7)


@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-9, 3e-7, 2e-6, 1e-3])
def test_small_angles(theta):
    u = np.array([1.0, -2.0, 2.0]) / 3.0
    R = Ry(0.3)
    R_d = axis_angle(u, theta) @ R
    for form in ORIENTATION_FORMS:
        np.testing.assert_allclose(orientation_error(R, R_d, form), F[form](theta) * u, rtol=1e-6, atol=1e-16)


@pytest.mark.parametrize("delta", [1e-3, 1e-6, 1e-9])
def test_near_pi(delta):
    u = np.array([2.0, 3.0, 6.0]) / 7.0
    theta = math.pi - delta
    R_d = axis_angle(u, theta)
    for form in ("theta", "sin", "sin_half"):
        np.testing.assert_allclose(orientation_error(np.eye(3), R_d, form), F[form](theta) * u, rtol=1e-6, atol=1e-14)
    e = orientation_error(np.eye(3), R_d, "tan_half")
    np.testing.assert_allclose(e / np.linalg.norm(e), u, atol=1e-6)
    assert np.linalg.norm(e) == pytest.approx(math.tan(theta / 2), rel=1e-5)


def test_exactly_pi():
    R_d = Rx(math.pi)
    e = orientation_error(np.eye(3), R_d, "theta")
    np.testing.assert_allclose(np.abs(e), [math.pi, 0, 0], atol=1e-12)
    np.testing.assert_allclose(np.abs(orientation_error(np.eye(3), R_d, "sin_half")), [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(orientation_error(np.eye(3), R_d, "sin"), 0.0, atol=1e-15)
    assert rotation_angle(np.eye(3), R_d) == pytest.approx(math.pi)
    with pytest.raises(ValueError, match="tan_half"):
        orientation_error(np.eye(3), R_d, "tan_half")


def test_quaternion_conversions_by_hand():
    a = 0.8
    np.testing.assert_allclose(quat_to_rot(math.cos(a / 2), 0, 0, math.sin(a / 2)), Rz(a), atol=1e-15)
    np.testing.assert_allclose(quat_to_rot(3 * math.cos(a / 2), 3 * math.sin(a / 2), 0, 0), Rx(a), atol=1e-15)
    np.testing.assert_allclose(quat_to_rot(-1, 0, 0, 0), np.eye(3))  # q and -q are the same rotation
    np.testing.assert_allclose(rot_to_quat(Ry(a)), [math.cos(a / 2), 0, math.sin(a / 2), 0], atol=1e-15)
    np.testing.assert_allclose(rot_to_quat(Rz(-a)), [math.cos(a / 2), 0, 0, -math.sin(a / 2)], atol=1e-15)
    np.testing.assert_allclose(np.abs(rot_to_quat(Ry(math.pi))), [0, 0, 1, 0], atol=1e-15)


@pytest.mark.parametrize("q", [(0, 0, 0, 0), (1, 0, float("nan"), 0), (float("inf"), 0, 0, 0)])
def test_bad_quaternions(q):
    with pytest.raises(ValueError, match="quaternion"):
        quat_to_rot(*q)


def test_bad_arguments():
    with pytest.raises(ValueError, match="choose one of"):
        orientation_error(np.eye(3), np.eye(3), "euler")
    with pytest.raises(ValueError, match="3x3"):
        orientation_error(np.eye(4), np.eye(3))


quaternions = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1)


@settings(max_examples=60, deadline=None)
@given(quaternions, quaternions)
def test_random_rotations(qa, qb):
    R, R_d = quat_to_rot(*qa), quat_to_rot(*qb)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    R_e = R_d @ R.T
    # angle from the trace and the skew part, axis and angle checked through the matrix exponential.
    theta = math.atan2(
        np.linalg.norm([R_e[2, 1] - R_e[1, 2], R_e[0, 2] - R_e[2, 0], R_e[1, 0] - R_e[0, 1]]) / 2,
        (np.trace(R_e) - 1) / 2,
    )
    e_theta = orientation_error(R, R_d, "theta")
    np.testing.assert_allclose(expm(skew(e_theta)), R_e, atol=1e-9)
    assert np.linalg.norm(e_theta) == pytest.approx(theta, abs=1e-7)
    assert rotation_angle(R, R_d) == pytest.approx(theta, abs=1e-7)
    u = e_theta / theta if theta > 1e-6 else None
    for form in ("tan_half", "sin", "sin_half"):
        if form == "tan_half" and theta > math.pi - 1e-3:
            continue
        e = orientation_error(R, R_d, form)
        if u is not None:
            np.testing.assert_allclose(e, F[form](theta) * u, rtol=1e-6, atol=1e-8)
    q = rot_to_quat(R_e)
    assert q[0] >= 0.0
    np.testing.assert_allclose(quat_to_rot(*q), R_e, atol=1e-12)
