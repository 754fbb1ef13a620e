"""RAC, DARAC, DRRAC, VRRAC and the damping/a* helpers against independent formulations of the paper's equations."""

import math

import numpy as np
import pytest

from drrac_ctrl.laws import (
    SCHEMES,
    VelocityReference,
    damping,
    darac,
    drrac,
    feedback_velocity,
    lm_damping,
    null_space_projection,
    posture_acceleration,
    rac,
    rate_damping_factors,
    reference_acceleration,
    reference_rate,
    slow_pole,
    solve,
    speed_factor,
    step_damping,
    task_svd,
    vrrac,
)
from plant import jacobian, jdot_qd, load_robot, tool_pose

SHAPES = [(2, 2), (3, 3), (6, 6), (2, 4), (3, 6), (5, 6)]
EQ28 = dict(rho_max=0.02, sigma_0=0.02, width=1250.0)  # the paper's damping (Section 5)


def random_case(rng, m, n, sigmas=None):
    """J = U S V^T with chosen singular values, plus a*, q'."""
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    s = rng.uniform(0.05, 2.0, m) if sigmas is None else np.asarray(sigmas, dtype=float)
    J = U @ np.diag(s) @ V[:, :m].T
    return J, rng.standard_normal(m) * 5.0, rng.standard_normal(n)


@pytest.mark.parametrize("m,n", SHAPES)
def test_drrac_is_the_minimiser_of_eq20_with_eq23(m, n):
    # min ||J x - a||^2 + (rho/dt)^2 ||q' + dt x||^2 as one stacked least-squares problem
    # [J; rho I] x ~ [a; -rho q'/dt].
    rng = np.random.default_rng(10 * m + n)
    for rho, dt in [(0.02, 0.005), (0.3, 0.003), (1e-3, 0.01)]:
        J, a, qd = random_case(rng, m, n, sigmas=np.r_[rng.uniform(0.5, 2.0, m - 1), 0.01])
        A = np.vstack([J, rho * np.eye(n)])
        b = np.concatenate([a, -(rho / dt) * qd])
        x_ref = np.linalg.lstsq(A, b, rcond=None)[0]
        x = drrac(task_svd(J), a, qd, rho, dt)
        np.testing.assert_allclose(x, x_ref, rtol=1e-9, atol=1e-9 * np.abs(x_ref).max())


@pytest.mark.parametrize("m,n", SHAPES)
def test_darac_is_the_damped_pseudo_inverse_eq9(m, n):
    rng = np.random.default_rng(m * n)
    J, a, _ = random_case(rng, m, n)
    rho = 0.07
    ref = np.linalg.inv(J.T @ J + rho**2 * np.eye(n)) @ J.T @ a
    np.testing.assert_allclose(darac(task_svd(J), a, rho), ref, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("m,n", SHAPES)
def test_eq24_equals_eq25_with_explicit_inverses(m, n):
    rng = np.random.default_rng(7 + m + n)
    J, a, qd = random_case(rng, m, n)
    rho, dt = 0.05, 0.004
    Minv = np.linalg.inv(J.T @ J + rho**2 * np.eye(n))
    eq24 = Minv @ J.T @ (a + J @ qd / dt) - qd / dt
    eq25 = Minv @ J.T @ a - (rho**2 / dt) * Minv @ qd
    np.testing.assert_allclose(eq24, eq25, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(drrac(task_svd(J), a, qd, rho, dt), eq25, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("m,n", SHAPES)
def test_rac_is_the_pseudo_inverse(m, n):
    rng = np.random.default_rng(3 * m + n)
    J, a, _ = random_case(rng, m, n)
    np.testing.assert_allclose(rac(task_svd(J), a), np.linalg.pinv(J) @ a, rtol=1e-10, atol=1e-12)
    if m == n:
        np.testing.assert_allclose(rac(task_svd(J), a), np.linalg.solve(J, a), rtol=1e-9)


def test_rac_drops_the_degenerate_part_at_an_exact_singularity():
    rng = np.random.default_rng(1)
    J, a, _ = random_case(rng, 3, 3, sigmas=[2.0, 1.0, 0.0])
    x = rac(task_svd(J), a)
    # numpy's pinv with the same relative cutoff, max(m, n) eps, is a second implementation of the truncation.
    np.testing.assert_allclose(x, np.linalg.pinv(J, rcond=3 * np.finfo(float).eps) @ a, rtol=1e-9, atol=1e-12)
    assert np.all(np.isfinite(x))


@pytest.mark.parametrize("m,n", [(3, 3), (6, 6), (2, 4), (3, 6)])
def test_far_from_singularities_all_laws_agree(m, n):
    # sigma_i in [1, 3] >> rho = 3e-5: DARAC differs from RAC by O(rho^2/sigma^2) ~ 1e-9 (eq. 11), DRRAC's
    # extra term (eq. 26) is (rho^2/sigma^2)/dt |q'| ~ 2e-7 for |q'| = 1 rad/s.
    rng = np.random.default_rng(42 + m + n)
    J, a, _ = random_case(rng, m, n, sigmas=rng.uniform(1.0, 3.0, m))
    qd = J.T @ rng.standard_normal(m)  # no null-space velocity, which DRRAC would remove when m < n
    qd /= np.linalg.norm(qd)
    svd, rho, dt = task_svd(J), 3e-5, 0.005
    ref = rac(svd, a)
    for x in (darac(svd, a, rho), drrac(svd, a, qd, rho, dt)):
        assert np.linalg.norm(x - ref) <= 1e-6 * np.linalg.norm(ref)


def test_drrac_removes_null_space_velocity_when_redundant():
    # m < n: along the null space the normal equations of eq. (20) give x = -q'/dt for any rho > 0.
    rng = np.random.default_rng(5)
    J, a, qd = random_case(rng, 3, 6, sigmas=[2.0, 1.5, 1.0])
    svd = task_svd(J)
    x = drrac(svd, a, qd, 1e-6, 0.003)
    N = svd.Vt[3:]  # null-space basis
    np.testing.assert_allclose(N @ (qd + 0.003 * x), 0.0, atol=1e-12)
    np.testing.assert_allclose(rate_damping_factors(svd, 0.02)[3:], 1.0)


def test_null_space_of_the_panda_pose_task_rac_and_darac_leave_drrac_removes():
    """The Panda's pose task: 6 rows, 7 joints, a one-dimensional null space (the elbow's self-motion). RAC and
    DARAC command no acceleration along it, so a self-motion velocity is left as it is; DRRAC's q''* stops it
    within one sample (q' + dt q''* has no null-space component), as eq. (26) with c = 1 there says."""
    robot = load_robot("panda")
    q = np.array([0.2, -0.4, 0.1, -2.0, 0.3, 1.8, 0.5])
    J = jacobian(robot, q)
    svd = task_svd(J)
    null = svd.Vt[6]
    np.testing.assert_allclose(J @ null, 0.0, atol=1e-14)
    rng = np.random.default_rng(8)
    a, qd, dt = rng.standard_normal(6), rng.standard_normal(7), 0.003
    assert abs(null @ qd) > 0.1  # a self-motion velocity to keep or remove
    assert abs(null @ rac(svd, a)) < 1e-12 and abs(null @ darac(svd, a, 0.02)) < 1e-12
    assert abs(null @ (qd + dt * drrac(svd, a, qd, 0.02, dt))) < 1e-12


@pytest.mark.parametrize("scheme", SCHEMES)
def test_posture_task_acts_in_the_null_space_only(scheme):
    """With a posture acceleration q''_0, every scheme's q''* gains exactly N q''_0 along the null space and keeps
    its task-space part; DRRAC's and VRRAC's null-space rate damping gives way to it (q''* = the row part +
    N q''_0)."""
    robot = load_robot("panda")
    q = np.array([0.2, -0.4, 0.1, -2.0, 0.3, 1.8, 0.5])
    J = jacobian(robot, q)
    rng = np.random.default_rng(9)
    a, qd, dt = rng.standard_normal(6), rng.standard_normal(7), 0.003
    x0 = posture_acceleration(q, qd, np.zeros(7), 16.0, 8.0)
    np.testing.assert_allclose(x0, -16.0 * q - 8.0 * qd)
    vref = VelocityReference(0.2, lambda svd, rho: reference_rate(svd, 0.1 * a, 0.2 * a, rho, 0.01))
    plain, svd, _ = solve(scheme, J, a, qd, 0.02, dt, vref=vref)
    with_posture, _, _ = solve(scheme, J, a, qd, 0.02, dt, posture=x0, vref=vref)
    null = svd.Vt[6]
    np.testing.assert_allclose(J @ with_posture, J @ plain, atol=1e-12)  # the task rows see nothing
    assert null @ with_posture == pytest.approx(null @ x0, abs=1e-12)
    if scheme in ("DRRAC", "VRRAC"):
        assert null @ plain == pytest.approx(-(null @ qd) / dt, rel=1e-10)
    else:
        assert null @ plain == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(null_space_projection(svd, x0), (null @ x0) * null, atol=1e-14)


def singular_two_link():
    robot = load_robot("two_link")
    J = jacobian(robot, np.array([0.3, 0.0]))[:2]  # arm stretched: both columns parallel, sigma_2 = 0
    return J


@pytest.mark.parametrize("case", ["two_link", "random_6x6", "random_3x6"])
def test_degenerate_direction_velocity_darac_keeps_drrac_removes(case):
    rng = np.random.default_rng(11)
    if case == "two_link":
        J, a, qd = singular_two_link(), np.array([0.3, -2.0]), np.array([1.5, -3.0])
    elif case == "random_6x6":
        J, a, qd = random_case(rng, 6, 6, sigmas=[2, 1.5, 1, 0.8, 0.5, 0.0])
    else:
        J, a, qd = random_case(rng, 3, 6, sigmas=[1.0, 0.5, 0.0])
    svd = task_svd(J)
    m = J.shape[0]
    assert svd.sigma_min < 1e-15
    v_k = svd.Vt[m - 1]  # the degenerate direction (sigma_k = 0)
    qd = qd + (1.0 - v_k @ qd) * v_k  # make v_k^T q' = 1 rad/s
    dt, rho = 0.005, damping(svd.sigma_min, **EQ28)
    # DARAC: gamma_k = sigma_k lambda_k / (sigma_k^2 + rho^2) = 0 (eq. 16), so v_k^T q' survives one ideal sample.
    qd_next = qd + dt * darac(svd, a, rho)
    assert abs(v_k @ qd_next - v_k @ qd) < 1e-12 * (1 + abs(v_k @ qd))
    # DRRAC: c_k = 1 at sigma_k = 0 (eqs. 26-27): the velocity along v_k is removed in one sample.
    qd_next = qd + dt * drrac(svd, a, qd, rho, dt)
    assert abs(v_k @ qd_next) < 1e-12


def test_damping_eq28():
    assert damping(0.02, **EQ28) == pytest.approx(0.02)
    assert damping(0.0, **EQ28) == pytest.approx(0.02 * math.exp(-1250 * 0.02**2))
    assert damping(0.04, **EQ28) == pytest.approx(damping(0.0, **EQ28))  # symmetric about sigma_0
    assert damping(0.1, **EQ28) == pytest.approx(0.02 * math.exp(-1250 * 0.08**2))
    assert damping(0.5, rho_max=0.1, sigma_0=0.5, width=10.0) == pytest.approx(0.1)


def test_reference_acceleration_eq6_by_hand():
    J = np.array([[1.0, 2.0], [0.0, 1.0]])
    qd = np.array([0.5, -1.0])  # J qd = (-1.5, -1)
    jdqd = np.array([0.2, -0.1])
    eps = np.array([0.1, -0.3])
    a = reference_acceleration(J, jdqd, qd, eps, 100.0, 20.0, xdd_d=np.array([1.0, 2.0]), xd_d=np.array([0.5, 0.0]))
    expected = np.array([1.0 + 20 * (0.5 + 1.5) + 100 * 0.1 - 0.2, 2.0 + 20 * (0.0 + 1.0) + 100 * -0.3 + 0.1])
    np.testing.assert_allclose(a, expected)


def test_speed_constraint_eqs37_38():
    J, qd, jdqd = np.eye(3), np.zeros(3), np.zeros(3)
    eps = np.array([0.3, -0.4, 0.0])  # |eps| = 0.5; (kp/kd)|eps| = 2 m/s > v_max = 0.1
    a = reference_acceleration(J, jdqd, qd, eps, 64.0, 16.0, v_max=0.1)
    # a* = kd (-r' + (kp/kd) V eps): the commanded approach speed (kp/kd) V |eps| is v_max.
    assert np.linalg.norm(a) / 16.0 == pytest.approx(0.1)
    np.testing.assert_allclose(a / np.linalg.norm(a), eps / 0.5)
    small = np.array([0.001, 0.0, 0.0])  # (kp/kd)|eps| = 0.004 < v_max: V = 1
    np.testing.assert_allclose(reference_acceleration(J, jdqd, qd, small, 64.0, 16.0, v_max=0.1), 64.0 * small)
    assert speed_factor(np.zeros(3), 64.0, 16.0, 0.1) == 1.0
    assert speed_factor(eps, 64.0, 16.0, 0.0) == 1.0  # v_max = 0: no constraint


def test_speed_constraint_only_on_position_rows():
    J = np.eye(6)
    eps = np.array([1.0, 0.0, 0.0, 0.5, 0.0, 0.0])
    kp = np.r_[np.full(3, 64.0), np.full(3, 25.0)]
    kd = np.r_[np.full(3, 16.0), np.full(3, 10.0)]
    a = reference_acceleration(J, np.zeros(6), np.zeros(6), eps, kp, kd, v_max=0.1, position=np.arange(6) < 3)
    assert a[0] == pytest.approx(0.1 * 16.0)
    assert a[3] == pytest.approx(25.0 * 0.5)


def test_angular_speed_constraint_on_the_orientation_rows():
    """omega_max bounds the commanded approach speed (kp/kd) Vo |eps_e| of the orientation rows as v_max does
    the position rows' (eqs. 37-38), and leaves the position rows alone."""
    J = np.eye(6)
    eps = np.array([0.01, 0.0, 0.0, 0.3, -0.4, 0.0])  # |eps_e| = 0.5 rad; (kp/kd)|eps_e| = 1.25 rad/s
    kp = np.r_[np.full(3, 64.0), np.full(3, 25.0)]
    kd = np.r_[np.full(3, 16.0), np.full(3, 10.0)]
    position = np.arange(6) < 3
    a = reference_acceleration(J, np.zeros(6), np.zeros(6), eps, kp, kd, omega_max=0.2, position=position)
    assert np.linalg.norm(a[3:]) / 10.0 == pytest.approx(0.2)  # at rest a* = kd (kp/kd) Vo eps_e
    np.testing.assert_allclose(a[3:] / np.linalg.norm(a[3:]), eps[3:] / 0.5)
    assert a[0] == pytest.approx(64.0 * 0.01)
    both = reference_acceleration(
        J, np.zeros(6), np.zeros(6), eps, kp, kd, v_max=0.01, omega_max=0.2, position=position
    )
    assert both[0] == pytest.approx(0.01 * 16.0) and np.allclose(both[3:], a[3:])
    slow = reference_acceleration(J, np.zeros(6), np.zeros(6), eps, kp, kd, omega_max=2.0, position=position)
    np.testing.assert_allclose(slow, kp * eps)  # 1.25 rad/s < omega_max: Vo = 1


def test_solve_dispatch():
    rng = np.random.default_rng(2)
    J, a, qd = random_case(rng, 3, 3, sigmas=[1.0, 0.5, 0.03])
    svd = task_svd(J)

    def rho_of(sigma_min):
        return damping(sigma_min, **EQ28)

    x, s, rho = solve("RAC", J, a, qd, rho_of, 0.003)
    np.testing.assert_allclose(x, rac(svd, a))
    assert rho == 0.0
    x, s, rho = solve("DARAC", J, a, qd, rho_of, 0.003)
    assert rho == pytest.approx(damping(0.03, **EQ28))
    np.testing.assert_allclose(x, darac(svd, a, damping(0.03, **EQ28)))
    x, s, rho = solve("DRRAC", J, a, qd, 0.01, 0.003)
    np.testing.assert_allclose(x, drrac(svd, a, qd, 0.01, 0.003))
    np.testing.assert_allclose(s.s, [1.0, 0.5, 0.03])
    assert s.sigma_min == pytest.approx(0.03)
    ref = VelocityReference(0.2, lambda svd, rho: reference_rate(svd, np.ones(3), -np.ones(3), rho, 0.01))
    x, s, rho = solve("VRRAC", J, a, qd, rho_of, 0.003, vref=ref)
    assert rho == pytest.approx(damping(0.03, **EQ28))  # the feed-forward's damping, reported as rho
    qd_ref = reference_rate(svd, np.ones(3), -np.ones(3), damping(0.03, **EQ28), 0.01)
    np.testing.assert_allclose(x, vrrac(svd, a, qd, qd_ref, 0.2, 0.003))
    assert list(SCHEMES) == ["RAC", "DARAC", "DRRAC", "VRRAC"]


def test_svd_diagnostics_reconstruct_J_and_are_sign_normalised():
    rng = np.random.default_rng(9)
    J, _, qd = random_case(rng, 3, 6)
    svd = task_svd(J)
    np.testing.assert_allclose(svd.U @ np.diag(svd.s) @ svd.Vt[:3], J, atol=1e-12)
    np.testing.assert_allclose(svd.Vt @ svd.Vt.T, np.eye(6), atol=1e-12)
    for v in svd.Vt:
        assert v[np.argmax(np.abs(v))] > 0
    dv = svd.components(qd)
    np.testing.assert_allclose(J @ qd, svd.U @ (svd.s * dv[:3]), atol=1e-12)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: solve("PID", np.eye(2), np.ones(2), np.ones(2), 0.01, 0.01), "scheme"),
        (lambda: task_svd(np.ones((3, 2))), "m x n"),
        (lambda: darac(task_svd(np.eye(2)), np.ones(2), -0.1), "rho"),
        (lambda: drrac(task_svd(np.eye(2)), np.ones(2), np.ones(2), 0.01, 0.0), "dt"),
        (lambda: solve("RAC", np.eye(2), np.ones(3), np.ones(2), 0.01, 0.01), "a\\*"),
        (lambda: solve("VRRAC", np.eye(2), np.ones(2), np.ones(2), 0.01, 0.01), "vref"),
        (lambda: vrrac(task_svd(np.eye(2)), np.ones(2), np.ones(2), np.ones(2), 0.0, 0.01), "beta"),
        (lambda: vrrac(task_svd(np.eye(2)), np.ones(2), np.ones(2), np.ones(2), 0.2, 0.0), "dt"),
        (lambda: reference_rate(task_svd(np.eye(2)), np.ones(2), np.ones(2), 0.01, -1.0), "mu"),
        (lambda: reference_rate(task_svd(np.eye(2)), np.ones(2), np.ones(2), 0.01, 0.0, -1.0), "kappa"),
    ],
)
def test_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ---- VRRAC ----


@pytest.mark.parametrize("m,n", SHAPES)
def test_vrrac_is_the_minimiser_of_its_objective(m, n):
    """min ||J x - a||^2 + (beta/dt)^2 ||q' + dt x - q'_ref||^2 as one stacked least-squares problem, with
    q'_ref = (J^T J + rho^2 I + K)^-1 J^T x_ff + (J^T J + mu^2 I + K)^-1 J^T x_fb solved directly; the step damping
    is K = kappa v_m v_m^T. The inverse is taken as J^T (J J^T + d^2 I + U K' U^T)^-1, which also holds for d = 0."""
    rng = np.random.default_rng(20 * m + n)
    for beta, rho, mu2, kappa, dt in [
        (0.2, 0.012, 0.004, 0.0, 0.005),
        (0.05, 0.02, 1e-6, 0.003, 0.003),
        (0.5, 0.0, 0.3, 0.1, 0.01),
    ]:
        J, a, qd = random_case(rng, m, n, sigmas=np.r_[rng.uniform(0.5, 2.0, m - 1), 0.01])
        svd = task_svd(J)
        x_ff, x_fb = rng.normal(size=m), rng.normal(size=m)
        um = svd.U[:, m - 1]
        Kt = kappa * np.outer(um, um)  # J v_m = sigma_m u_m: K on the joint side is U K' U^T on the task side

        def damped(d2: float, x: np.ndarray, J: np.ndarray = J, Kt: np.ndarray = Kt) -> np.ndarray:
            return J.T @ np.linalg.solve(J @ J.T + d2 * np.eye(m) + Kt, x)

        qd_ref = damped(rho**2, x_ff) + damped(mu2, x_fb)
        np.testing.assert_allclose(
            reference_rate(svd, x_ff, x_fb, rho, mu2, np.r_[np.zeros(m - 1), kappa]),
            qd_ref,
            rtol=1e-9,
            atol=1e-9 * np.abs(qd_ref).max(),
        )
        A = np.vstack([J, beta * np.eye(n)])
        b = np.concatenate([a, -(beta / dt) * (qd - qd_ref)])
        x_ref = np.linalg.lstsq(A, b, rcond=None)[0]
        np.testing.assert_allclose(
            vrrac(svd, a, qd, qd_ref, beta, dt), x_ref, rtol=1e-8, atol=1e-8 * np.abs(x_ref).max()
        )


def test_vrrac_with_a_zero_reference_is_drrac():
    """q'_ref = 0: eq. (20) damped towards zero, i.e. DRRAC (eqs. 24-26) with rho_r = beta."""
    rng = np.random.default_rng(21)
    for m, n in SHAPES:
        J, a, qd = random_case(rng, m, n)
        svd = task_svd(J)
        np.testing.assert_allclose(
            vrrac(svd, a, qd, np.zeros(n), 0.1, 0.004), drrac(svd, a, qd, 0.1, 0.004), rtol=1e-12, atol=1e-12
        )


@pytest.mark.parametrize("case", ["two_link", "random_6x6", "random_3x6"])
def test_vrrac_removes_the_degenerate_velocity_at_an_exact_singularity(case):
    """At sigma_k = 0 the reference has no component along v_k, so the velocity there is removed in one sample
    as by DRRAC (eq. 27), whatever the error and the desired velocity; so is a null-space velocity."""
    rng = np.random.default_rng(22)
    if case == "two_link":
        J = singular_two_link()
        a, qd = np.array([0.3, -2.0]), np.array([1.5, -3.0])
    elif case == "random_6x6":
        J, a, qd = random_case(rng, 6, 6, sigmas=[2, 1.5, 1, 0.8, 0.5, 0.0])
    else:
        J, a, qd = random_case(rng, 3, 6, sigmas=[1.0, 0.5, 0.0])
    svd, m, dt = task_svd(J), J.shape[0], 0.005
    assert svd.sigma_min == 0.0
    for rho, mu2 in ((0.0, 0.0), (0.0121, 1e-8), (0.02, 0.01)):
        qd_ref = reference_rate(svd, rng.normal(size=m), rng.normal(size=m), rho, mu2)
        qd_next = qd + dt * vrrac(svd, a, qd, qd_ref, 0.2, dt)
        np.testing.assert_allclose(svd.Vt[m - 1 :] @ qd_next, 0.0, atol=1e-12)


def test_slow_pole_is_the_slower_root_of_the_pd_loop():
    for kp, kd in ((100.0, 20.0), (64.0, 16.0), (10.0, 20.0), (1.0, 100.0)):
        roots = np.roots([1.0, kd, kp])
        assert slow_pole(kp, kd) == pytest.approx(-max(roots.real), rel=1e-6)  # real roots: the slower one
    assert slow_pole(100.0, 20.0) == 10.0 and slow_pole(64.0, 16.0) == 8.0  # critically damped: wn
    assert slow_pole(100.0, 4.0) == 2.0  # complex roots -2 +- 9.8i: their real part
    assert slow_pole(0.0, 16.0) == 0.0


def test_slow_mode_of_the_pd_loop_is_the_feedback_velocity():
    """On x' = r eps the PD acceleration kp eps - kd x' equals the derivative of that velocity, -r x': the
    reference and the PD of eq. (6) agree on the slow mode (which is why r is the slow pole)."""
    for kp, kd in ((100.0, 20.0), (64.0, 16.0), (10.0, 20.0)):
        r = float(slow_pole(kp, kd))
        eps = np.array([0.3, -0.1])
        xd = feedback_velocity(eps, r)
        np.testing.assert_allclose(kp * eps - kd * xd, -r * xd, rtol=1e-12, atol=1e-12)


def test_feedback_velocity_speed_constraint():
    eps = np.array([0.3, -0.4, 0.0, 0.2, 0.0, 0.0])  # |eps_r| = 0.5 m, |eps_e| = 0.2 rad
    position = np.arange(6) < 3
    x = feedback_velocity(eps, np.r_[np.full(3, 8.0), np.full(3, 5.0)], v_max=0.1, omega_max=2.0, position=position)
    assert np.linalg.norm(x[:3]) == pytest.approx(0.1)  # r |eps_r| = 4 m/s > v_max: limited to v_max
    np.testing.assert_allclose(x[:3] / 0.1, eps[:3] / 0.5)
    np.testing.assert_allclose(x[3:], 5.0 * eps[3:])  # r |eps_e| = 1 rad/s < omega_max: not limited
    np.testing.assert_allclose(feedback_velocity(eps, 8.0), 8.0 * eps)


def test_step_damping_uses_the_second_derivative_along_v_m():
    """h_m = J'(q, v) v is d^2 x / dtau^2 along q + tau v (central differences); the step damping is
    2 dt max(0, -x_ref^T h_m), on the most degenerate direction only."""
    robot = load_robot("two_link")
    q = np.array([0.4, 0.05])
    svd = task_svd(jacobian(robot, q)[:2])
    v = svd.Vt[1]
    h = 1e-4
    x = [tool_pose(robot, q + k * h * v)[:2, 3] for k in (-1, 0, 1)]
    h_m = jdot_qd(robot, q, v)[:2]
    np.testing.assert_allclose(h_m, (x[0] - 2 * x[1] + x[2]) / h**2, rtol=1e-5)
    outward = x[1] / np.linalg.norm(x[1])  # a reference velocity beyond the reach, radially
    assert -outward @ h_m > 0.0  # along v_m the tip moves inwards on both sides: a minimum of the distance
    np.testing.assert_allclose(step_damping(svd, outward, h_m, 0.005), [0.0, 2 * 0.005 * -(outward @ h_m)])
    np.testing.assert_allclose(step_damping(svd, -outward, h_m, 0.005), [0.0, 0.0])


@pytest.mark.parametrize("beyond", [0.001, 0.01, 0.05, 0.2, 0.6])
def test_the_reference_step_does_not_cross_the_boundary(beyond):
    """Two-link arm near the stretched configuration, target beyond reach: the sampled reference step
    dt q'_ref does not carry the elbow through q2 = 0 (the singular configuration), and with the step damping
    it goes at most about half-way there. Without it, as q2 -> 0 the step is -q2 dt r a / (k_mu e) with
    a = l1 l2 / (l1 + l2) the curvature of the reach, e the distance of the target beyond it: it crosses for
    e < dt r a / k_mu = 0.12 m (the fluctuation the step damping removes)."""
    robot = load_robot("two_link")
    dt, r = 0.005, 10.0
    crossed_without = False
    for q2 in (0.3, 0.1, 0.03, 0.01, 0.003):
        for sign in (1.0, -1.0):
            q = np.array([1.2, sign * q2])
            svd = task_svd(jacobian(robot, q)[:2])
            p = tool_pose(robot, q)[:2, 3]
            eps = p / np.linalg.norm(p) * (1.0 + beyond) - p  # the target radially beyond the reach l1 + l2 = 1 m
            mu2 = 0.1 * eps @ eps
            kappa = step_damping(svd, r * eps, jdot_qd(robot, q, svd.Vt[1])[:2], dt)
            q2_next = q[1] + dt * reference_rate(svd, np.zeros(2), r * eps, 0.0, mu2, kappa)[1]
            assert np.sign(q2_next) == sign and abs(q2_next - q[1]) <= 0.6 * q2, (q2, q2_next)
            crossed_without |= np.sign(q[1] + dt * reference_rate(svd, np.zeros(2), r * eps, 0.0, mu2)[1]) != sign
    assert crossed_without == (beyond < 0.12)


def test_lm_damping_keeps_rounding_from_becoming_a_self_motion():
    """At a zero-residual singular target reached to rounding, sigma_m and the error are both at rounding
    level: k_mu ||eps||^2 alone would let the reference divide the one by the other. The floor
    eps_mach sigma_1^2 bounds that gain by 1 / (2 sqrt(eps_mach) sigma_1)."""
    rng = np.random.default_rng(23)
    J, _, _ = random_case(rng, 6, 6, sigmas=[1.9, 1.7, 0.57, 0.017, 0.008, 6e-16])
    svd = task_svd(J)
    assert svd.sigma_min > 0.0  # above the noise threshold of task_svd: not dropped
    eps = 1e-14 * rng.normal(size=6)
    x_fb = 8.0 * eps
    mu2 = lm_damping(svd, eps, 0.1)
    assert mu2 == pytest.approx(0.1 * eps @ eps + np.finfo(float).eps * svd.s[0] ** 2)
    bound = np.linalg.norm(x_fb) / (2.0 * np.sqrt(np.finfo(float).eps) * svd.s[0])
    assert np.linalg.norm(reference_rate(svd, np.zeros(6), x_fb, 0.0, mu2)) <= bound  # ~1e-6 rad/s
    unfloored = reference_rate(svd, np.zeros(6), x_fb, 0.0, 0.1 * eps @ eps)
    assert np.linalg.norm(unfloored) > 100.0 * bound


def test_task_svd_of_a_stack_is_the_svd_of_each_matrix():
    rng = np.random.default_rng(7)
    J = np.stack([random_case(rng, 3, 6)[0] for _ in range(5)])
    stacked = task_svd(J)
    for k in range(len(J)):
        one = task_svd(J[k])
        for a, b in zip(stacked, one):
            np.testing.assert_array_equal(a[k], b)
        np.testing.assert_allclose(one.U @ np.diag(one.s) @ one.Vt[:3], J[k], atol=1e-14)
