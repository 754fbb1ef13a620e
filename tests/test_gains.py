"""Sampled PD double-integrator loop against first principles (ZOH discretisation, Jury test, ZOH phase lag)."""

import math
import warnings

import control
import numpy as np
import pytest

from drrac_ctrl.gains import (
    GainWarning,
    analyse,
    check_gains,
    critically_damped,
    sampled_loop,
    vrrac_equivalent_gains,
    zoh_double_integrator,
)


def characteristic_roots(kp, kd, T, delay):
    """Roots of the closed-loop polynomial derived by hand from the ZOH model x+ = A x + B u, u = -[kp kd] x.

    ZOH double integrator: A = [[1, T], [0, 1]], B = [T^2/2, T]; with a one-sample delay the loop
    z (z - 1)^2 + kp T^2 (z + 1)/2 + kd T (z - 1) = 0 follows from L(z) = z^-1 [kp T^2 (z+1)/2 + kd T (z-1)] / (z-1)^2.
    """
    if delay == 0:
        return np.roots([1.0, -(2 - kd * T - kp * T**2 / 2), 1 - kd * T + kp * T**2 / 2])
    return np.roots([1.0, -2.0, 1.0 + kp * T**2 / 2 + kd * T, kp * T**2 / 2 - kd * T])


def sorted_c(z):
    return np.sort_complex(np.asarray(z, dtype=complex))


def test_critically_damped():
    assert critically_damped(10.0) == (100.0, 20.0)
    assert critically_damped(8.0) == (64.0, 16.0)
    with pytest.raises(ValueError, match="wn"):
        critically_damped(0.0)


@pytest.mark.parametrize("kp,kd,T", [(100, 20, 0.005), (64, 16, 0.003), (2500, 30, 0.002), (1e4, 20, 0.005)])
@pytest.mark.parametrize("delay", [0, 1])
def test_poles_match_the_hand_derived_polynomial(kp, kd, T, delay):
    a = analyse(kp, kd, T, delay)
    np.testing.assert_allclose(sorted_c(a.poles), sorted_c(characteristic_roots(kp, kd, T, delay)), atol=1e-9)
    assert a.spectral_radius == pytest.approx(np.abs(a.poles).max())


@pytest.mark.parametrize("kp,kd,T", [(100, 20, 0.005), (2500, 30, 0.002), (100, 2, 0.005), (1e4, 800, 0.005)])
@pytest.mark.parametrize("delay", [0, 1])
def test_poles_and_damping_match_python_control(kp, kd, T, delay):
    """The same loop built with python-control: c2d of the continuous double integrator, the PD (behind a
    delay z^-1) in the feedback path."""
    A, B = zoh_double_integrator(T)
    plant = control.c2d(control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2), np.zeros((2, 1))), T, "zoh")
    np.testing.assert_allclose(plant.A, A, rtol=1e-12)
    np.testing.assert_allclose(plant.B, B, rtol=1e-12)
    pd = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[kp, kd]], dt=T)
    if delay:
        pd = control.ss(control.tf([1.0], [1.0, 0.0], T)) * pd
    closed = control.feedback(plant, pd)
    a = analyse(kp, kd, T, delay)
    np.testing.assert_allclose(sorted_c(a.poles), sorted_c(control.poles(closed)), atol=1e-9)
    wn, zeta, poles = control.damp(closed, doprint=False)
    order, ours = np.argsort(np.round(poles, 9)), np.argsort(np.round(a.poles, 9))
    np.testing.assert_allclose(a.pole_wn[ours], wn[order], rtol=1e-6)
    np.testing.assert_allclose(a.pole_zeta[ours], zeta[order], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("T", [1e-3, 1e-4, 1e-5])
def test_continuous_limit(T):
    # Ts -> 0: both poles -> e^{-wn Ts} (the continuous double pole at -wn); the hand expansion of the
    # polynomial gives z = 1 - x - x^2/4 +- x^1.5/sqrt(2) + ..., x = wn Ts, so |z - e^{-x}| <= x^1.5.
    wn = 10.0
    a = analyse(*critically_damped(wn), T)
    x = wn * T
    assert np.all(np.abs(a.poles - math.exp(-x)) <= x**1.5)
    s = np.log(a.poles.astype(complex)) / T
    assert np.all(np.abs(s + wn) <= math.sqrt(x) * wn)
    np.testing.assert_allclose(a.pole_zeta, 1.0, atol=1e-9)  # real poles: critically damped in the limit


@pytest.mark.parametrize("kp,T", [(100.0, 0.005), (2500.0, 0.003), (1e4, 0.001)])
def test_stability_boundary_of_the_zoh_double_integrator(kp, T):
    # Jury: kp > 0 and kp T/2 < kd < 2/T.
    lo, hi = kp * T / 2, 2 / T
    assert analyse(kp, lo * 1.01, T).stable
    assert not analyse(kp, lo * 0.99, T).stable
    assert analyse(kp, hi * 0.99, T).stable
    assert not analyse(kp, hi * 1.01, T).stable
    assert not analyse(0.0, 0.5 * hi, T).stable  # kp = 0: a pole stays at z = 1


def test_critically_damped_design_is_stable_iff_wn_ts_below_one():
    T = 0.005
    assert analyse(*critically_damped(0.99 / T), T).stable
    assert not analyse(*critically_damped(1.01 / T), T).stable


def test_margins_without_delay():
    kp, kd, T = 100.0, 20.0, 0.005
    a = analyse(kp, kd, T)
    # L(-1) = -kd T / 2 at the Nyquist frequency, so the loop gain can grow by 2/(kd T) (= the Jury bound).
    assert a.gain_margin == pytest.approx(2 / (kd * T), rel=1e-6)
    # Phase margin: the continuous PD's atan(kd wc / kp) less the ZOH's half-sample lag wc T/2.
    wc = math.sqrt((kd**2 + math.sqrt(kd**4 + 4 * kp**2)) / 2)  # |(kd j w + kp) / (j w)^2| = 1
    pm = math.degrees(math.atan(kd * wc / kp) - wc * T / 2)
    assert a.phase_margin == pytest.approx(pm, abs=0.3)


def test_margins_with_one_sample_delay():
    kp, kd, T = 100.0, 20.0, 0.005
    a = analyse(kp, kd, T, 1)
    wc = math.sqrt((kd**2 + math.sqrt(kd**4 + 4 * kp**2)) / 2)
    pm = math.degrees(math.atan(kd * wc / kp) - 1.5 * wc * T)  # ZOH half sample + one sample
    assert a.phase_margin == pytest.approx(pm, abs=0.5)
    assert 1.0 < a.gain_margin < analyse(kp, kd, T, 0).gain_margin  # the delay costs gain margin


def test_sampled_loop_tracks_a_constant_setpoint():
    loop = sampled_loop(100.0, 20.0, 0.005)
    np.testing.assert_allclose(np.ravel(control.dcgain(loop)), [1.0, 0.0], atol=1e-9)
    loop1 = sampled_loop(100.0, 20.0, 0.005, delay_samples=1)
    np.testing.assert_allclose(np.ravel(control.dcgain(loop1)), [1.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("kp,kd,T", [(100.0, 20.0, 0.005), (64.0, 16.0, 0.003)])
@pytest.mark.parametrize("delay", [0, 1])
def test_paper_gains_pass(kp, kd, T, delay):
    with warnings.catch_warnings():
        warnings.simplefilter("error", GainWarning)
        a = check_gains(kp, kd, T, delay)
    assert a.stable and a.verdict == "ok"
    assert a.zeta >= 0.99  # the critically damped design stays (over)damped when sampled this fast


def test_wn_400_at_5ms_warns():
    with pytest.warns(GainWarning, match="unstable"):
        a = check_gains(*critically_damped(400.0), 0.005)
    assert not a.stable and a.spectral_radius > 1


def test_lightly_damped_gains_warn_although_stable():
    with pytest.warns(GainWarning, match="badly damped"):
        a = check_gains(100.0, 2.0, 0.005)  # continuous zeta = kd / (2 sqrt(kp)) = 0.1
    assert a.stable
    assert a.zeta == pytest.approx(0.1, abs=0.02)


def test_fast_design_warns():
    with pytest.warns(GainWarning, match="too fast"):
        check_gains(*critically_damped(80.0), 0.005)  # wn Ts = 0.4: stable, but coarsely sampled


@pytest.mark.parametrize(
    "args", [(-1.0, 20.0, 0.005), (100.0, -1.0, 0.005), (100.0, 20.0, 0.0), (100.0, 20.0, 0.005, 2)]
)
def test_invalid_arguments(args):
    with pytest.raises(ValueError):
        analyse(*args)


def test_vrrac_along_a_singular_direction_is_a_pd_with_the_equivalent_gains():
    """One task axis x = sigma q under VRRAC (laws.vrrac, reference_rate; ideal computed torque, frozen J) gives
    the acceleration of the PD with vrrac_equivalent_gains, at every state."""
    from drrac_ctrl.laws import feedback_velocity, reference_rate, slow_pole, task_svd, vrrac

    kp, kd, Ts, beta, rng = 64.0, 16.0, 0.003, 0.2, np.random.default_rng(3)
    for sigma in (1.0, 0.3, 0.05, 1e-3):
        svd = task_svd(np.array([[sigma]]))
        alpha = sigma**2 / (sigma**2 + beta**2)
        for mu2 in (0.0, 1e-4, 0.01):
            gamma = sigma**2 / (sigma**2 + mu2)
            kp_eq, kd_eq = vrrac_equivalent_gains(kp, kd, Ts, alpha, gamma)
            for _ in range(5):
                e, xd = rng.normal(size=2)
                qd = np.array([xd / sigma])
                x_fb = feedback_velocity(np.array([e]), slow_pole(kp, kd))
                qdd = vrrac(
                    svd, np.array([kp * e - kd * xd]), qd, reference_rate(svd, np.zeros(1), x_fb, 0.0, mu2), beta, Ts
                )
                assert sigma * qdd[0] == pytest.approx(kp_eq * e - kd_eq * xd, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("kp,kd,T", [(64, 16, 0.003), (100, 20, 0.005), (2500, 30, 0.002), (10, 20, 0.005)])
def test_vrrac_loop_is_stable_wherever_the_pd_loop_is(kp, kd, T):
    assert analyse(kp, kd, T).stable
    for alpha in np.linspace(0.0, 1.0, 11):
        for gamma in (0.0, 0.3, 1.0):
            a = analyse(*vrrac_equivalent_gains(kp, kd, T, alpha, gamma), T)
            assert a.stable == (alpha > 0 or gamma > 0), (alpha, gamma)
    # at an exact singularity: the velocity removed in one sample (a pole at 0), the position held (at 1)
    np.testing.assert_allclose(
        sorted_c(analyse(*vrrac_equivalent_gains(kp, kd, T, 0.0, 0.0), T).poles), [0.0, 1.0], atol=1e-12
    )
    # in the damped band: a deadbeat velocity servo on x' = r e, poles the roots of z^2 - (1 - r T/2) z + r T/2
    r = kd / 2 - math.sqrt(max(kd * kd / 4 - kp, 0.0))
    poles = analyse(*vrrac_equivalent_gains(kp, kd, T, 0.0), T).poles
    np.testing.assert_allclose(sorted_c(poles), sorted_c(np.roots([1.0, -(1 - r * T / 2), r * T / 2])), atol=1e-9)
    assert max(abs(poles)) == pytest.approx(1 - r * T, abs=(r * T) ** 2)
