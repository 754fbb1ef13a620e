"""Reference plant: torque saturation, substep count and classical RK4 against exact and tight solutions."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from plant import load_robot, parse_robot
from plant.dynamics import StateDiverged, forward_dynamics
from plant.simulate import PlantOptions, applied_torque, rk4_step, substeps

PUMA = load_robot("puma560")
TWO_LINK = load_robot("two_link")
QN = np.array([0, np.pi / 4, np.pi, 0, np.pi / 4, 0])

# One joint about the vertical axis: gravity does no work and q'' = (tau - b q' - c) / J exactly.
ONE = parse_robot(
    {
        "name": "OneJoint",
        "gravity": [0.0, 0.0, -9.81],
        "tasks": {"position": [0]},
        "links": [
            {
                "a": 0.2,
                "alpha_deg": 0.0,
                "d": 0.0,
                "m": 1.5,
                "r": [-0.1, 0.0, 0.0],
                "I": [0.005, 0.005, 0.01, 0.0, 0.0, 0.0],
                "Jm": 1e-5,
                "G": 20.0,
                "B": 1e-3,
                "Tc": [0.002, -0.003],
                "tau_max": 5.0,
            }
        ],
    }
)
J_ONE = 0.01 + 1.5 * 0.1**2 + 1e-5 * 20.0**2
B_ONE, C_ONE = 1e-3 * 20.0**2, 0.002 * 20.0


def test_options_default_to_everything_on():
    assert PlantOptions() == PlantOptions(gravity=True, friction=True, armature=True, saturation=True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        PlantOptions().gravity = False


def test_applied_torque_clips_at_tau_max():
    tau = np.array([100.0, -200.0, 10.0, 0.0, 25.0, -21.3])
    clipped, saturated = applied_torque(PUMA, tau, PlantOptions())
    np.testing.assert_array_equal(clipped, [97.6, -186.4, 10.0, 0.0, 20.1, -21.3])
    assert saturated
    clipped, saturated = applied_torque(PUMA, np.clip(tau, -PUMA.tau_max, PUMA.tau_max), PlantOptions())
    assert not saturated
    clipped, saturated = applied_torque(PUMA, tau, PlantOptions(saturation=False))
    np.testing.assert_array_equal(clipped, tau)
    assert not saturated


@pytest.mark.parametrize(
    "H, h_int, n",
    [(0.003, 0.001, 3), (0.001, 0.001, 1), (0.0035, 0.001, 4), (0.0005, 0.001, 1), (0.1, 0.01, 10), (0.3, 0.1, 3)],
)
def test_substep_count_is_ceil(H, h_int, n):
    assert substeps(H, h_int) == n


def test_substeps_rejects_nonpositive_steps():
    with pytest.raises(ValueError, match="step sizes must be > 0"):
        substeps(0.0, 1e-3)


def test_rk4_is_classical_rk4_on_a_linear_plant():
    """For x' = A x + u one classical RK4 step is x <- P(hA) x + h Q(hA) u, P, Q the degree-4/3 Taylor
    polynomials of exp and (exp(z) - 1)/z; 4 equal substeps of H = 0.0035 at h_int = 1e-3."""
    A = np.array([[0.0, 1.0], [0.0, -B_ONE / J_ONE]])
    tau = 0.3
    u = np.array([0.0, (tau - C_ONE) / J_ONE])
    H, h = 0.0035, 0.0035 / 4
    Z = h * A
    P = np.eye(2) + Z + Z @ Z / 2 + Z @ Z @ Z / 6 + Z @ Z @ Z @ Z / 24
    Q = np.eye(2) + Z / 2 + Z @ Z / 6 + Z @ Z @ Z / 24
    x = np.array([0.1, 2.0])  # q' stays > 0, so the Coulomb term is the constant C_ONE
    for _ in range(4):
        x = P @ x + h * Q @ u
    q, qd, saturated = rk4_step(ONE, [0.1], [2.0], [tau], H)
    np.testing.assert_allclose([q[0], qd[0]], x, rtol=1e-13)
    assert not saturated


def test_rk4_uses_the_saturated_torque():
    q1, qd1, sat1 = rk4_step(ONE, [0.1], [2.0], [50.0], 0.003)
    q2, qd2, sat2 = rk4_step(ONE, [0.1], [2.0], [5.0], 0.003)
    assert sat1 and not sat2
    np.testing.assert_array_equal(np.r_[q1, qd1], np.r_[q2, qd2])


def _reference(q, qd, tau, H, opts):
    n = PUMA.n

    def f(_t, x):
        return np.concatenate(
            [
                x[n:],
                forward_dynamics(
                    PUMA, x[:n], x[n:], tau, gravity=opts.gravity, friction=opts.friction, armature=opts.armature
                ),
            ]
        )

    sol = solve_ivp(f, (0.0, H), np.concatenate([q, qd]), method="DOP853", rtol=1e-13, atol=1e-13)
    return sol.y[:n, -1], sol.y[n:, -1]


@pytest.mark.parametrize("opts", [PlantOptions(), PlantOptions(gravity=False, friction=False, armature=False)])
def test_puma_step_matches_tight_integration(opts):
    """Over one 3 ms step (3 substeps) RK4 agrees with DOP853 (tolerance 1e-13) to 1e-11."""
    qd = np.array([0.8, -0.6, 0.9, 1.1, -0.7, 1.3])  # no joint velocity crosses zero in 3 ms
    tau = np.array([5.0, 40.0, 8.0, 0.5, -0.3, 0.2])
    q1, qd1, _ = rk4_step(PUMA, QN, qd, tau, 0.003, opts=opts)
    q_ref, qd_ref = _reference(QN, qd, tau, 0.003, opts)
    np.testing.assert_allclose(q1, q_ref, atol=1e-12)
    np.testing.assert_allclose(qd1, qd_ref, atol=1e-11)


def test_rk4_converges_at_fourth_order():
    qd = np.array([0.8, -0.6, 0.9, 1.1, -0.7, 1.3])
    tau = np.array([5.0, 40.0, 8.0, 0.5, -0.3, 0.2])
    opts = PlantOptions(friction=False)
    _, qd_ref = _reference(QN, qd, tau, 0.08, opts)
    errors = [np.linalg.norm(rk4_step(PUMA, QN, qd, tau, 0.08, h_int=h, opts=opts)[1] - qd_ref) for h in (0.02, 0.01)]
    assert 12 < errors[0] / errors[1] < 20  # 2^4 = 16


def test_a_diverged_state_is_reported_as_divergence():
    """|qd| = 1e154 rad/s makes the Coriolis terms overflow within the first RK4 stage."""
    with pytest.raises(StateDiverged, match=r"the state diverged \(max \|qd\| = 1e\+154 rad/s"):
        rk4_step(TWO_LINK, np.array([0.4, 0.9]), np.array([1e154, 0.0]), np.zeros(2), 0.005)
    with pytest.raises(StateDiverged, match="not all finite"):
        forward_dynamics(TWO_LINK, np.array([np.inf, 0.9]), np.zeros(2), np.zeros(2))


def test_a_mass_matrix_that_is_not_positive_definite_says_so():
    """A link without mass, inertia or motor has nothing for its joint torque to accelerate: M(q) = 0."""
    ghost = parse_robot(
        {
            "name": "Ghost",
            "gravity": [0.0, 0.0, -9.81],
            "tasks": {"position": [0]},
            "links": [{"a": 0.2, "alpha_deg": 0.0, "d": 0.0, "m": 0.0, "r": [0.0, 0.0, 0.0], "I": [0.0] * 6}],
        }
    )
    with pytest.raises(
        ValueError, match=r"mass matrix M\(q\) of robot 'Ghost' is not positive definite at q = \[0\.3\]"
    ):
        forward_dynamics(ghost, np.array([0.3]), np.zeros(1), np.ones(1))
