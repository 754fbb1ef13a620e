"""Sampled controller: a* (eq. 6), the law, computed torque (eq. 4), zero-order hold, validation."""

import math
import warnings

import numpy as np
import pytest

from drrac_ctrl.controller import ControllerParams, SampledController
from drrac_ctrl.gains import GainWarning
from drrac_ctrl.orientation import rot_to_quat
from plant import jacobian, load_robot, tool_pose

TWO_LINK = load_robot("two_link")
PUMA = load_robot("puma560")
PAPER_2L = dict(Ts=0.005, kp_pos=100.0, kd_pos=20.0)


def two_link_dynamics(q, qd, qdd, g=9.81):
    """Closed-form M q'' + C(q, q') q' + G(q) of a planar two-link arm (links as uniform rods, y up)."""
    l1, l2 = TWO_LINK.links[0].a, TWO_LINK.links[1].a
    m1, m2 = TWO_LINK.links[0].m, TWO_LINK.links[1].m
    lc1, lc2 = l1 / 2, l2 / 2
    I1, I2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    M = np.array(
        [
            [I1 + m1 * lc1**2 + I2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2), I2 + m2 * (lc2**2 + l1 * lc2 * c2)],
            [I2 + m2 * (lc2**2 + l1 * lc2 * c2), I2 + m2 * lc2**2],
        ]
    )
    h = m2 * l1 * lc2 * s2
    C = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    G = np.array([(m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12, m2 * lc2 * g * c12])
    return M @ qdd + C + G


def tip(robot, q):
    return tool_pose(robot, q)[:3, 3]


def test_two_link_sample_against_first_principles():
    q, qd = np.array([0.7, 1.1]), np.array([0.8, -1.3])
    r_d, v_d, a_d = np.array([0.1, 0.9]), np.array([0.05, -0.02]), np.array([0.3, 0.1])
    ctl = SampledController(TWO_LINK, ControllerParams(scheme="DRRAC", **PAPER_2L))
    out = ctl.sample(q, qd, r_d, v_d=v_d, a_d=a_d)
    # Tip velocity and J'q' from finite differences of the forward kinematics along q + qd t.
    h = 1e-4
    p = [tip(TWO_LINK, q + qd * t)[:2] for t in (-h, 0.0, h)]
    xd = (p[2] - p[0]) / (2 * h)
    jdqd = (p[2] - 2 * p[1] + p[0]) / h**2
    a_star = a_d + 20.0 * (v_d - xd) + 100.0 * (r_d - p[1]) - jdqd
    np.testing.assert_allclose(out.a_star, a_star, rtol=1e-5, atol=1e-5)
    # DRRAC is the minimiser of eq. (20) with eq. (23), damping rho(sigma_min) of eq. (28).
    J = jacobian(TWO_LINK, q)[:2]
    s = np.linalg.svd(J, compute_uv=False)
    rho = 0.02 * math.exp(-1250 * (s[-1] - 0.02) ** 2)
    dt = 0.005
    x = np.linalg.lstsq(np.vstack([J, rho * np.eye(2)]), np.r_[out.a_star, -(rho / dt) * qd], rcond=None)[0]
    np.testing.assert_allclose(out.qdd_cmd, x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(out.tau, two_link_dynamics(q, qd, out.qdd_cmd), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(out.sigma, s, rtol=1e-12)
    assert out.sigma_min == pytest.approx(s[-1]) and out.rho == pytest.approx(rho)
    assert out.pos_err == pytest.approx(np.linalg.norm(r_d - p[1]))
    assert out.ori_err == 0.0
    np.testing.assert_allclose(out.r, p[1].tolist() + [0.0], atol=1e-15)
    # deg_velocity = V^T q': J q' = U S (V^T q').
    U = np.linalg.svd(J)[0]
    np.testing.assert_allclose(np.abs(U.T @ (J @ qd)), np.abs(s * out.deg_velocity), atol=1e-12)


@pytest.mark.parametrize("scheme", ["RAC", "DARAC"])
def test_two_link_other_schemes(scheme):
    q, qd = np.array([0.2, 0.9]), np.array([-0.4, 0.6])
    out = SampledController(TWO_LINK, ControllerParams(scheme=scheme, **PAPER_2L)).sample(q, qd, [0.5, 0.6])
    J = jacobian(TWO_LINK, q)[:2]
    if scheme == "RAC":
        np.testing.assert_allclose(out.qdd_cmd, np.linalg.solve(J, out.a_star), rtol=1e-10)
        assert out.rho == 0.0
    else:
        expected = np.linalg.solve(J.T @ J + out.rho**2 * np.eye(2), J.T @ out.a_star)
        np.testing.assert_allclose(out.qdd_cmd, expected, rtol=1e-10)
    np.testing.assert_allclose(out.tau, two_link_dynamics(q, qd, out.qdd_cmd), rtol=1e-9, atol=1e-9)


def test_model_options_on_the_puma():
    q = np.radians([10.0, -30.0, 40.0, 20.0, 50.0, -15.0])
    qd = np.array([0.3, -0.2, 0.4, -0.5, 0.1, 0.6])
    r_d = tip(PUMA, q) + np.array([0.05, -0.02, 0.03])
    full = SampledController(PUMA, ControllerParams()).sample(q, qd, r_d)
    no_fric = SampledController(PUMA, ControllerParams(friction=False)).sample(q, qd, r_d)
    no_arm = SampledController(PUMA, ControllerParams(armature=False)).sample(q, qd, r_d)
    np.testing.assert_allclose(full.qdd_cmd, no_fric.qdd_cmd)  # the law does not use the model
    # Friction and armature from the description: B G^2 q' + |G| Tc[q' > 0 ? 0 : 1], Jm G^2 q''.
    fric = np.array([l.B * l.G**2 * w + abs(l.G) * (l.Tc[0] if w > 0 else l.Tc[1]) for l, w in zip(PUMA.links, qd)])
    np.testing.assert_allclose(full.tau - no_fric.tau, fric, rtol=1e-9, atol=1e-12)
    arm = np.array([l.Jm * l.G**2 for l in PUMA.links]) * full.qdd_cmd
    np.testing.assert_allclose(full.tau - no_arm.tau, arm, rtol=1e-9, atol=1e-9)
    assert full.sigma.shape == (3,) and full.deg_velocity.shape == (6,)
    assert np.linalg.norm(full.deg_velocity) == pytest.approx(np.linalg.norm(qd))


def test_friction_sign_commanded_compensates_by_the_velocity_at_the_end_of_the_sample():
    """friction_sign = "commanded": the Coulomb torque of each joint by the sign of q' + Ts q''* (none where that
    is 0, as on the null space DRRAC stops within the sample), the viscous one by q'; where the law reverses a
    slow joint within the sample the torque differs from the measured sign's by |G| (Tc[0] - Tc[1])."""
    q = np.radians([10.0, -30.0, 40.0, 20.0, 50.0, -15.0])
    qd = np.array([0.3, -0.002, 0.001, -0.5, 0.1, 0.6])
    r_d = tip(PUMA, q) + np.array([0.05, -0.02, 0.03])
    ctl = {
        sign: SampledController(PUMA, ControllerParams(friction_sign=sign)).sample(q, qd, r_d)
        for sign in ("measured", "commanded")
    }
    no_fric = SampledController(PUMA, ControllerParams(friction=False)).sample(q, qd, r_d)
    qdd = ctl["commanded"].qdd_cmd
    np.testing.assert_allclose(qdd, no_fric.qdd_cmd)
    w = qd + 0.003 * qdd
    w[3:] = 0.0  # the wrist spans the position task's null space: DRRAC commands it to rest (eq. 27)
    assert np.allclose(qd[3:] + 0.003 * qdd[3:], 0.0, atol=1e-12)
    assert np.sign(w[1]) == -np.sign(qd[1]) and np.sign(w[2]) == -np.sign(qd[2]) and w[0] > 0  # 2, 3 reversed
    coulomb = [l.Tc[0] if u > 0 else (l.Tc[1] if u < 0 else 0.0) for l, u in zip(PUMA.links, w)]
    fric = np.array([l.B * l.G**2 * v + abs(l.G) * c for l, v, c in zip(PUMA.links, qd, coulomb)])
    np.testing.assert_allclose(ctl["commanded"].tau - no_fric.tau, fric, rtol=1e-9, atol=1e-12)
    jump = [abs(PUMA.links[i].G) * (PUMA.links[i].Tc[0] - PUMA.links[i].Tc[1]) * np.sign(w[i]) for i in (1, 2)]
    np.testing.assert_allclose((ctl["commanded"].tau - ctl["measured"].tau)[[0, 1, 2]], [0.0, *jump], atol=1e-9)
    # Without friction in the model the option changes nothing.
    off = SampledController(PUMA, ControllerParams(friction=False, friction_sign="commanded")).sample(q, qd, r_d)
    np.testing.assert_array_equal(off.tau, no_fric.tau)


def test_gravity_option_on_the_two_link():
    q, qd = np.array([0.4, 0.5]), np.zeros(2)
    on = SampledController(TWO_LINK, ControllerParams(**PAPER_2L)).sample(q, qd, [0.3, 0.6])
    off = SampledController(TWO_LINK, ControllerParams(gravity=False, **PAPER_2L)).sample(q, qd, [0.3, 0.6])
    np.testing.assert_allclose(on.tau - off.tau, two_link_dynamics(q, qd, np.zeros(2)), rtol=1e-9)


def test_pose_task_orientation_error():
    q = np.radians([20.0, -40.0, 30.0, 10.0, 60.0, 5.0])
    T = tool_pose(PUMA, q)
    Rz = np.array([[math.cos(0.2), -math.sin(0.2), 0], [math.sin(0.2), math.cos(0.2), 0], [0, 0, 1]])
    quat_d = rot_to_quat(Rz @ T[:3, :3])  # desired: 0.2 rad about the base z from the current orientation
    for form, f in [("theta", 0.2), ("sin_half", math.sin(0.1)), ("tan_half", math.tan(0.1)), ("sin", math.sin(0.2))]:
        p = ControllerParams(task="pose", ori_error=form, kp_ori=25.0, kd_ori=10.0)
        out = SampledController(PUMA, p).sample(q, np.zeros(6), T[:3, 3], quat_d=quat_d)
        # At rest J'q' = 0: a* = K_P [eps_r; eps_e] = [0; kp_ori f(theta) e_z].
        np.testing.assert_allclose(out.a_star, [0, 0, 0, 0, 0, 25.0 * f], atol=1e-12)
        assert out.ori_err == pytest.approx(0.2)
        assert out.pos_err == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(ValueError, match="quat_d"):
        SampledController(PUMA, ControllerParams(task="pose")).sample(q, np.zeros(6), T[:3, 3])
    with pytest.raises(ValueError, match="quaternion"):
        SampledController(PUMA, ControllerParams(task="pose")).sample(q, np.zeros(6), T[:3, 3], quat_d=[0, 0, 0, 0])


def test_speed_constraint_in_the_controller():
    q = np.radians([10.0, -30.0, 40.0, 20.0, 50.0, -15.0])
    r = tip(PUMA, q)
    out = SampledController(PUMA, ControllerParams(v_max=0.1)).sample(q, np.zeros(6), r + [0.3, 0.0, -0.4])
    # At rest: a* = kd (kp/kd) V eps_r with (kp/kd) V |eps_r| = v_max (eqs. 37-38).
    assert np.linalg.norm(out.a_star) == pytest.approx(16.0 * 0.1)


def test_zero_order_hold():
    ctl = SampledController(TWO_LINK, ControllerParams(**PAPER_2L))
    q, qd, r_d = np.array([0.5, 1.0]), np.zeros(2), np.array([0.2, 0.8])
    with pytest.raises(ValueError, match="sample instant"):
        ctl.step(0.001, q, qd, r_d)
    first = ctl.step(0.0, q, qd, r_d)
    for t in (0.001, 0.0025, 0.0049):
        assert ctl.step(t, q + 0.1, qd + 1.0, r_d) is first  # held, whatever the inputs
    Ts = 0.005
    moved = ctl.step(Ts * (1 + 5e-7), q + 0.1, qd, r_d)  # within 1e-6 Ts of t_1: a new sample
    assert moved is not first
    np.testing.assert_allclose(moved.qdd_cmd, ctl.sample(q + 0.1, qd, r_d).qdd_cmd)
    assert ctl.step(Ts * (1 + 2e-6), q, qd, r_d) is moved  # beyond the tolerance (the FMU's rule too): held
    t = 0.0
    for _ in range(5000):  # a master accumulating t += h drifts by ulps: still the sample instant 1000 Ts
        t += Ts / 5
    assert t != 1000 * Ts and ctl.step(t, q, qd, r_d) is not moved
    later = ctl.step(37 * Ts, q, qd, r_d)
    assert later is not moved and ctl.held is later
    ctl.reset()
    assert ctl.held is None


def test_setpoint_shapes():
    ctl = SampledController(TWO_LINK, ControllerParams(**PAPER_2L))
    with pytest.raises(ValueError, match="r_d"):
        ctl.sample(np.zeros(2), np.zeros(2), [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="qd"):
        ctl.sample(np.zeros(2), np.zeros(3), [0.1, 0.2])
    with pytest.raises(ValueError, match="v_d"):
        ctl.sample(np.zeros(2), np.zeros(2), [0.1, 0.2], v_d=[1.0])


def test_gain_check_at_construction():
    with warnings.catch_warnings():
        warnings.simplefilter("error", GainWarning)
        SampledController(TWO_LINK, ControllerParams(**PAPER_2L))
        SampledController(PUMA, ControllerParams(task="pose"))
    with pytest.warns(GainWarning, match="position"):
        SampledController(TWO_LINK, ControllerParams(Ts=0.005, kp_pos=160000.0, kd_pos=800.0))
    with pytest.warns(GainWarning, match="orientation"):
        SampledController(PUMA, ControllerParams(task="pose", kp_ori=64.0, kd_ori=0.5))


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("scheme", "PID", r"scheme.*'RAC', 'DARAC', 'DRRAC'"),
        ("task", "joint", r"task.*'position', 'pose'"),
        ("ori_error", "euler", r"ori_error.*'theta', 'tan_half', 'sin', 'sin_half'"),
        ("Ts", 0.0, "Ts"),
        ("Ts", -0.003, "Ts"),
        ("kp_pos", -1.0, "kp_pos"),
        ("kd_pos", -1.0, "kd_pos"),
        ("kp_ori", -1.0, "kp_ori"),
        ("kd_ori", -2.0, "kd_ori"),
        ("rho_max", -0.1, "rho_max"),
        ("rho_width", -1.0, "rho_width"),
        ("v_max", -0.1, "v_max"),
        ("omega_max", -0.1, "omega_max"),
        ("sigma_0", float("nan"), "sigma_0"),
        ("kp_pos", "64", "kp_pos"),
        ("gravity", 1, "gravity"),
        ("friction_sign", "desired", r"friction_sign.*'measured', 'commanded'"),
    ],
)
def test_params_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        ControllerParams(**{field: value})


def test_robot_without_the_task():
    with pytest.raises(ValueError, match="pose"):
        SampledController(TWO_LINK, ControllerParams(task="pose", **PAPER_2L))
