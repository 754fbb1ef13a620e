"""Resolved-acceleration laws RAC, DARAC, DRRAC and VRRAC, all from one SVD of the task Jacobian.

J (m x n, m <= n) holds the task rows of the geometric Jacobian, J = U S V^T with V the full n x n
matrix (paper eq. 10); sigma_1 >= ... >= sigma_m, and v_{m+1}..v_n span the null space of J.

* RAC (eq. 6): q''* = J^+ a*, the pseudo-inverse truncated at tol = max(m, n) eps sigma_1, so that at an
  exact singularity the degenerate part is dropped instead of dividing by zero.
* DARAC (eqs. 9, 11, 12): q''* = sum_i sigma_i / (sigma_i^2 + rho^2) (u_i^T a*) v_i, the minimiser of
  eq. (13).
* DRRAC (eqs. 24-26): q''* = DARAC(rho_r) - (1/dt) sum_i c_i (v_i^T q') v_i with
  c_i = rho_r^2 / (sigma_i^2 + rho_r^2) for i <= m and c_i = 1 for the null-space directions i > m. This is
  the minimiser of eq. (20) with q'* = q' + dt q''* (eq. 23) substituted, when the weight on ||q'*||^2 is
  (rho_r/dt)^2 (the paper's "rho_r = rho dt" below eq. 24): its normal equations are
  (J^T J + rho_r^2 I) q''* = J^T a* - (rho_r^2/dt) q', i.e. eq. (25); along a null-space direction they
  read rho_r^2 x_i = -(rho_r^2/dt) v_i^T q', hence c_i = 1 there for any rho_r > 0.

The damping factor follows eq. (28), and a* the bracket of eq. (6) with the optional speed constraint of
eqs. (37)-(38).

Null space (m < n: a redundant arm, or a task with fewer rows than joints). RAC and DARAC command nothing
along v_{m+1}..v_n, so a null-space velocity (self-motion) is left as it is; DRRAC removes it within a
sample (c_i = 1 there). An optional posture task (:func:`posture_acceleration`, centring the joints) adds
its joint acceleration projected onto the null space, N q''_0 with N = sum_{i>m} v_i v_i^T (and the v_i that RAC
truncates at an exact singularity, :func:`null_directions`), to every scheme;
in DRRAC it takes the place of the null-space rate damping: with a term w ||N (q'' - q''_0)||^2 added to
eq. (20) the null-space components are (w q''_0 - (rho_r^2/dt) q')/(w + rho_r^2), q''_0 in the limit
rho_r -> 0+ used for the null space. The task rows are not affected: J N = 0.

* VRRAC (velocity-referenced damped-rate RAC; not in the paper: it extends eqs. 20-26). Eq. (20) damps
  the next joint velocity q'* = q' + dt q''* towards zero, which is what makes DRRAC slow near a singular
  target. VRRAC damps it towards a reference velocity q'_ref instead:
    q''* = argmin ||J q'' - a*||^2 + (beta/dt)^2 ||q' + dt q'' - q'_ref||^2
    <=> (J^T J + beta^2 I) q''* = J^T a* - (beta^2/dt) (q' - q'_ref),
  in SVD terms x_i = [sigma_i (u_i^T a*) - (beta^2/dt)(w_i - wref_i)] / (sigma_i^2 + beta^2) for i <= m and
  x_i = -w_i/dt on the null space (w = V^T q', wref = V^T q'_ref, q''* = V x), derived as eq. (25) is from
  eqs. (21)-(23); with q'_ref = 0 it is DRRAC with rho_r = beta. q'_ref
  (:func:`reference_rate`) resolves the task velocity xd_d + r V eps: r is the slow pole of the PD loop
  (:func:`slow_pole`), on whose slow mode x' = r eps the PD of eq. (6) and the reference agree, and V the
  speed constraint of eq. (38) with kp/kd replaced by r (:func:`feedback_velocity`). The desired velocity
  xd_d is resolved as in eq. (8) with the rho of eq. (28); the feedback r V eps by Levenberg-Marquardt with
  mu^2 = k_mu ||eps||^2 (:func:`lm_damping`, with a floor at rounding level), the damping proportional to the
  squared residual of Yamashita and Fukushima (2001) and Fan and Yuan (2005), which converges fast where J
  is singular at a zero-residual solution and stays > 0 where the residual cannot vanish. Along the most
  degenerate direction v_m both get the step damping kappa_m = 2 dt max(0, -x_ref^T h_m)
  (:func:`step_damping`; x_ref the reference task velocity, h_m = J'(q, v_m) v_m): one sample's step along
  v_m then goes at most half-way to the minimum of the quadratic model of ||eps||^2 along v_m (for
  xd_d = 0), so that the sampled reference does not carry the arm through the singular configuration to the
  other side (which, without kappa, it does for targets just beyond reach). On the null space VRRAC
  removes the velocity within a sample as DRRAC does, and a posture task takes its place there as in
  DRRAC.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from plant.parameters import Choices

SCHEMES = Choices(
    {
        "RAC": "resolved-acceleration control, truncated pseudo-inverse (eq. 6)",
        "DARAC": "damped-acceleration RAC, damped least squares (eq. 12)",
        "DRRAC": "damped-rate RAC (eqs. 24-26)",
        "VRRAC": "velocity-referenced damped-rate RAC: eq. (20) damped towards a Levenberg-Marquardt resolved rate",
    }
)


def damping(sigma_min: float, rho_max: float, sigma_0: float, width: float) -> float:
    """Damping factor rho(sigma_min) = rho_max exp(-width (sigma_min - sigma_0)^2) of eq. (28).

    Applied at every sigma_min (no clamping): it peaks at sigma_min = sigma_0 and is still
    rho_max exp(-width sigma_0^2) (0.0121 with the paper's values, the defaults of ControllerParams) at an
    exact singularity, as the Theorem of Section 4 requires (rho_r > 0 at the singular point).
    """
    return float(rho_max * np.exp(-width * (sigma_min - sigma_0) ** 2))


def speed_factor(eps_r: np.ndarray, kp: float, kd: float, v_max: float) -> float:
    """V = min(1, v_max / ((kp/kd) ||eps_r||)) of eq. (38); 1 when v_max <= 0 (no constraint) or eps_r = 0.

    Evaluated as kp ||eps_r|| <= v_max kd -> 1, else v_max kd / (kp ||eps_r||), which needs no division by
    kd or by a vanishing error.
    """
    e = float(np.linalg.norm(eps_r))
    if v_max <= 0.0 or kp * e <= v_max * kd:
        return 1.0
    return v_max * kd / (kp * e)


def reference_acceleration(
    J: np.ndarray,
    jdot_qd: np.ndarray,
    qd: np.ndarray,
    eps: np.ndarray,
    kp: np.ndarray | float,
    kd: np.ndarray | float,
    *,
    xdd_d: np.ndarray | None = None,
    xd_d: np.ndarray | None = None,
    v_max: float = 0.0,
    omega_max: float = 0.0,
    position: np.ndarray | None = None,
) -> np.ndarray:
    """Reference task acceleration a* (m,): the bracket of eq. (6), J'q' included.

    a* = xdd_d + K_D (xd_d - J q') + K_P V eps - J'q', everything restricted to the m task rows: J (m, n)
    and jdot_qd = J'q' (m,) are those rows, qd = q' (n,) the joint velocity [rad/s], eps (m,) the matching
    rows of [eps_r; eps_e] (eps_r [m], eps_e of :func:`drrac_ctrl.orientation.orientation_error`), kp [1/s^2]
    and kd [1/s] the diagonals of K_P and K_D (scalars or (m,)), xdd_d and xd_d the desired [r''; alpha] and
    [r'; omega] rows (zero when None). ``position`` (bool (m,), default all rows) marks the rows of eps_r; when
    v_max > 0 their K_P term is scaled by the speed factor V of eqs. (37)-(38), computed from ||eps_r|| and
    the (common) position gains kp, kd of those rows; likewise the other (orientation) rows with
    omega_max > 0, from ||eps_e|| and their gains; V = 1 where the limit is 0.
    """
    J = np.asarray(J, dtype=float)
    m = J.shape[0]
    kp_v = np.broadcast_to(np.asarray(kp, dtype=float), (m,))
    kd_v = np.broadcast_to(np.asarray(kd, dtype=float), (m,))
    eps = np.asarray(eps, dtype=float)
    xd = J @ np.asarray(qd, dtype=float)
    xd_d = np.zeros(m) if xd_d is None else np.asarray(xd_d, dtype=float)
    xdd_d = np.zeros(m) if xdd_d is None else np.asarray(xdd_d, dtype=float)
    scale = np.ones(m)
    pos = np.ones(m, dtype=bool) if position is None else np.asarray(position, dtype=bool)
    for rows, limit, what in ((pos, v_max, "position"), (~pos, omega_max, "orientation")):
        if limit > 0.0 and np.any(rows):
            kp_r, kd_r = kp_v[rows], kd_v[rows]
            if np.ptp(kp_r) != 0.0 or np.ptp(kd_r) != 0.0:
                raise ValueError(f"the speed constraint (eq. 38) needs equal {what} gains kp and kd on all {what} rows")
            scale[rows] = speed_factor(eps[rows], float(kp_r[0]), float(kd_r[0]), limit)
    return xdd_d + kd_v * (xd_d - xd) + kp_v * scale * eps - np.asarray(jdot_qd, dtype=float)


class JacobianSVD(NamedTuple):
    """J = U diag(s) Vt[:m] (eq. 10): U (m, m), s (m,) descending, Vt (n, n) with rows v_i^T."""

    U: np.ndarray
    s: np.ndarray
    Vt: np.ndarray

    @property
    def sigma_min(self) -> float:
        """Smallest of the m singular values (the argument of eq. 28)."""
        return float(self.s[-1])

    def components(self, x: np.ndarray) -> np.ndarray:
        """V^T x (n,): components along v_1..v_m, then along the null-space directions v_{m+1}..v_n."""
        return self.Vt @ x


def task_svd(J: np.ndarray) -> JacobianSVD:
    """The one SVD of the task Jacobian J (m x n, m <= n) that all laws use; of each of a stack (..., m, n)."""
    J = np.asarray(J, dtype=float)
    if J.ndim < 2 or J.shape[-2] > J.shape[-1] or J.shape[-2] == 0:
        raise ValueError(f"task Jacobian must be m x n with 1 <= m <= n, got shape {J.shape}")
    if not np.all(np.isfinite(J)):
        raise ValueError("task Jacobian has non-finite entries")
    U, s, Vt = np.linalg.svd(J, full_matrices=True)
    # A singular value at the rounding noise eps |J|_F is 0, as the C core returns it (drc_svd): laws whose
    # gain sigma / (sigma^2 + d^2) has a small d must not depend on which noise an SVD leaves there.
    s = np.where(s <= np.finfo(float).eps * np.linalg.norm(J, axis=(-2, -1))[..., None], 0.0, s)
    # Singular vectors are defined up to sign (and, for repeated sigma or the null space, up to rotation);
    # the laws do not depend on it, but the reported components V^T q' do. Fix the sign so that the
    # largest-magnitude entry of each v_i is positive, flipping u_i with v_i so that J = U S V^T still holds.
    m = J.shape[-2]
    sign = np.sign(np.take_along_axis(Vt, np.argmax(np.abs(Vt), axis=-1)[..., None], axis=-1)[..., 0])
    sign[sign == 0.0] = 1.0
    Vt = Vt * sign[..., :, None]
    U = U * sign[..., None, :m]
    return JacobianSVD(U, s, Vt)


def _check_rho(rho: float) -> float:
    rho = float(rho)
    if not np.isfinite(rho) or rho < 0.0:
        raise ValueError(f"damping factor rho must be finite and >= 0, got {rho}")
    return rho


def null_directions(svd: JacobianSVD) -> np.ndarray:
    """Which right singular vectors v_1..v_n of ``svd`` (:func:`task_svd` of J) span the null space of J, as
    bool (n,): v_{m+1}..v_n, and the v_i of a singular value sigma_i <= tol = max(m, n) eps sigma_1, rounding
    noise of an exact singularity (RAC drops them; there v_m is any direction of a larger null space, so only
    the whole of it is well defined)."""
    m, n = svd.U.shape[0], svd.Vt.shape[0]
    null = np.ones(n, dtype=bool)
    null[:m] = svd.s <= max(m, n) * np.finfo(float).eps * svd.s[0]
    return null


def rac(svd: JacobianSVD, a: np.ndarray) -> np.ndarray:
    """RAC, eq. (6) with J^-1 replaced by the truncated pseudo-inverse: sum_{sigma_i > tol} (u_i^T a)/sigma_i v_i,
    tol = max(m, n) eps sigma_1 (:func:`null_directions`); q''* (n,) from ``svd`` (:func:`task_svd` of J) and
    ``a`` = a* (m,) (:func:`reference_acceleration`)."""
    m = svd.U.shape[0]
    keep = ~null_directions(svd)[:m]
    inv = np.zeros(m)
    inv[keep] = 1.0 / svd.s[keep]
    return svd.Vt[:m].T @ (inv * (svd.U.T @ a))


def darac(svd: JacobianSVD, a: np.ndarray, rho: float) -> np.ndarray:
    """DARAC, eq. (12): sum_{i<=m} sigma_i / (sigma_i^2 + rho^2) (u_i^T a) v_i (the minimiser of eq. 13).

    q''* (n,) from ``svd`` (:func:`task_svd` of J), ``a`` = a* (m,) and the damping factor ``rho`` >= 0
    (:func:`damping`, eq. 28). With rho = 0 and sigma_i = 0 the 0/0 gain is taken as 0 (the degenerate part
    is dropped, as in RAC).
    """
    rho = _check_rho(rho)
    m = svd.U.shape[0]
    den = svd.s**2 + rho**2
    gain = np.divide(svd.s, den, out=np.zeros(m), where=den > 0.0)
    return svd.Vt[:m].T @ (gain * (svd.U.T @ a))


def rate_damping_factors(svd: JacobianSVD, rho_r: float, null_space: bool = True) -> np.ndarray:
    """c_i (n,) of eq. (26) for the singular values of ``svd`` (:func:`task_svd` of J) and the rate damping
    ``rho_r`` >= 0: rho_r^2 / (sigma_i^2 + rho_r^2) for i <= m, 1 for the null-space directions
    (0 on :func:`null_directions` with ``null_space=False``: a posture task steers them instead).

    The 0/0 case sigma_i = rho_r = 0 is given its limit rho_r -> 0+, c_i = 1.
    """
    rho_r = _check_rho(rho_r)
    m, n = svd.U.shape[0], svd.Vt.shape[0]
    c = np.ones(n)
    den = svd.s**2 + rho_r**2
    c[:m] = np.divide(rho_r**2, den, out=np.ones(m), where=den > 0.0)
    if not null_space:
        c[null_directions(svd)] = 0.0
    return c


def drrac(
    svd: JacobianSVD, a: np.ndarray, qd: np.ndarray, rho_r: float, dt: float, null_space: bool = True
) -> np.ndarray:
    """DRRAC, eqs. (24)-(26): DARAC(rho_r) a* - (1/dt) sum_i c_i (v_i^T q') v_i (see the module docstring).

    q''* (n,) from ``svd`` (:func:`task_svd` of J), ``a`` = a* (m,), the joint velocity ``qd`` = q' (n,)
    [rad/s], the rate damping ``rho_r`` >= 0 (c_i of :func:`rate_damping_factors`) and the sampling period
    ``dt`` > 0 [s]; ``null_space=False`` leaves the null-space directions undamped (c_i = 0 there) for a
    posture task.
    """
    if not (dt > 0.0 and np.isfinite(dt)):
        raise ValueError(f"DRRAC needs a sampling period dt > 0, got {dt}")
    c = rate_damping_factors(svd, rho_r, null_space)
    return darac(svd, a, rho_r) - svd.Vt.T @ (c * (svd.Vt @ np.asarray(qd, dtype=float))) / dt


def posture_acceleration(q: np.ndarray, qd: np.ndarray, centre: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """q''_0 = kp (q_c - q) - kd q' (n,): the joint-space PD of a posture task that centres the joints on q_c.

    ``q`` and ``qd`` = q' are the joint positions [rad] and velocities [rad/s] (n,), ``centre`` = q_c (n,)
    [rad] the posture to steer to (the middle of the joint ranges in the controller), ``kp`` [1/s^2] and
    ``kd`` [1/s] the PD gains.
    """
    return kp * (np.asarray(centre, dtype=float) - np.asarray(q, dtype=float)) - kd * np.asarray(qd, dtype=float)


def null_space_projection(svd: JacobianSVD, x: np.ndarray) -> np.ndarray:
    """N x = sum (v_i^T x) v_i over the :func:`null_directions` of ``svd`` (:func:`task_svd` of J): the part of
    the joint-space vector ``x`` (n,) that moves no task row."""
    null = svd.Vt[null_directions(svd)]
    return null.T @ (null @ np.asarray(x, dtype=float))


def slow_pole(kp: np.ndarray | float, kd: np.ndarray | float) -> np.ndarray:
    """r = kd/2 - sqrt(max(kd^2/4 - kp, 0)): the slower root of s^2 + kd s + kp, the PD loop of eq. (6) on a
    double integrator (its real part kd/2 when the roots are complex); wn for the critically damped kp = wn^2,
    kd = 2 wn. On the slow mode of the loop the task moves as x' = r eps."""
    kp, kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    return kd / 2.0 - np.sqrt(np.maximum(kd * kd / 4.0 - kp, 0.0))


def feedback_velocity(
    eps: np.ndarray,
    rate: np.ndarray | float,
    *,
    v_max: float = 0.0,
    omega_max: float = 0.0,
    position: np.ndarray | None = None,
) -> np.ndarray:
    """The feedback part r V eps (m,) of VRRAC's task velocity reference xd_ref = xd_d + r V eps.

    ``rate`` is r per task row (:func:`slow_pole`), ``position`` marks the rows of eps_r as in
    :func:`reference_acceleration`; V is the speed factor of eq. (38) with kp/kd replaced by r, so the
    reference speed r V |eps_r| is at most v_max (and r Vo |eps_e| at most omega_max); V = 1 where the limit is 0.
    """
    eps = np.asarray(eps, dtype=float)
    m = eps.size
    r = np.broadcast_to(np.asarray(rate, dtype=float), (m,))
    pos = np.ones(m, dtype=bool) if position is None else np.asarray(position, dtype=bool)
    scale = np.ones(m)
    for rows, limit, what in ((pos, v_max, "position"), (~pos, omega_max, "orientation")):
        if limit > 0.0 and np.any(rows):
            if np.ptp(r[rows]) != 0.0:
                raise ValueError(f"the speed constraint (eq. 38) needs one rate r on all {what} rows")
            scale[rows] = speed_factor(eps[rows], float(r[rows][0]), 1.0, limit)
    return r * scale * eps


def lm_damping(svd: JacobianSVD, eps: np.ndarray, k_mu: float) -> float:
    """VRRAC's Levenberg-Marquardt damping of the feedback, mu^2 = k_mu ||eps||^2 + eps_mach sigma_1^2.

    ``svd`` (:func:`task_svd` of J) gives sigma_1, ``eps`` (m,) is the task error [eps_r; eps_e] of
    :func:`reference_acceleration` and ``k_mu`` >= 0 the gain of the residual term.

    The first term is the damping proportional to the squared residual (Yamashita and Fukushima 2001). It
    vanishes at a zero-residual solution, where a singular value and the error both reach rounding level;
    the floor eps_mach sigma_1^2 (sigma_1 / 6.7e7) keeps the reference from dividing the one by the other
    there, which would turn rounding into a lasting self-motion.
    """
    eps = np.asarray(eps, dtype=float)
    return float(k_mu * (eps @ eps) + np.finfo(float).eps * svd.s[0] ** 2)


def step_damping(svd: JacobianSVD, x_ref: np.ndarray, h_m: np.ndarray, dt: float) -> np.ndarray:
    """VRRAC's damping kappa_i (m,) of the sampled step along the most degenerate direction: 0 for i < m and
    2 dt max(0, -x_ref^T h_m) for i = m.

    ``svd`` (:func:`task_svd` of J) gives m, ``dt`` is the sampling period [s],
    x_ref (m,) the task velocity the reference asks for, xd_d + r V eps, and h_m (m,) the task rows of
    J'(q, v_m) v_m = d^2x/dtau^2 along v_m. -(r V eps)^T h_m is r V times the residual part of the curvature of
    ||eps||^2 / 2 along v_m, the part Gauss-Newton leaves out, and -xd_d^T h_m the same for the desired motion:
    with kappa_m added to sigma_m^2 + mu^2, one sample's step dt q'_ref along v_m goes at most half-way to the
    minimum of the quadratic model of ||eps||^2 along v_m (module docstring). Where sigma_m = 0, v_m is not
    unique, but the reference has no component along it.
    """
    kappa = np.zeros(svd.U.shape[0])
    kappa[-1] = 2.0 * dt * max(0.0, -float(np.asarray(x_ref, dtype=float) @ np.asarray(h_m, dtype=float)))
    return kappa


def _damped_gain(s: np.ndarray, d2: np.ndarray | float) -> np.ndarray:
    """s / (s^2 + d2), 0 for the 0/0 case (the degenerate part is dropped, as in RAC)."""
    den = s**2 + d2
    return np.divide(s, den, out=np.zeros(s.shape), where=den > 0.0)


def reference_rate(
    svd: JacobianSVD, xd_d: np.ndarray, x_fb: np.ndarray, rho: float, mu2: float, kappa: np.ndarray | float = 0.0
) -> np.ndarray:
    """VRRAC's q'_ref (n,) = sum_i sigma_i [u_i^T xd_d / (sigma_i^2 + rho^2 + kappa_i)
    + u_i^T x_fb / (sigma_i^2 + mu^2 + kappa_i)] v_i, 0 on the null space.

    ``svd`` is :func:`task_svd` of J. The desired task velocity xd_d (m,) is damped as the resolved rate of
    eq. (8) with the rho of eq. (28); the feedback velocity x_fb (m,) (:func:`feedback_velocity`) by the
    Levenberg-Marquardt ``mu2`` = mu^2 >= 0 (:func:`lm_damping`), which vanishes with the error; kappa
    (scalar or (m,), >= 0; :func:`step_damping`) damps both along v_m.
    """
    rho = _check_rho(rho)
    if not (np.isfinite(mu2) and mu2 >= 0.0):
        raise ValueError(f"LM damping mu^2 must be finite and >= 0, got {mu2}")
    kappa = np.broadcast_to(np.asarray(kappa, dtype=float), svd.s.shape)
    if not np.all(np.isfinite(kappa) & (kappa >= 0.0)):
        raise ValueError(f"step damping kappa must be finite and >= 0, got {kappa}")
    wref = _damped_gain(svd.s, rho**2 + kappa) * (svd.U.T @ np.asarray(xd_d, dtype=float)) + _damped_gain(
        svd.s, mu2 + kappa
    ) * (svd.U.T @ np.asarray(x_fb, dtype=float))
    return svd.Vt[: svd.U.shape[0]].T @ wref


def vrrac(
    svd: JacobianSVD, a: np.ndarray, qd: np.ndarray, qd_ref: np.ndarray, beta: float, dt: float, null_space: bool = True
) -> np.ndarray:
    """VRRAC (module docstring): (J^T J + beta^2 I) q''* = J^T a* - (beta^2/dt)(q' - q'_ref), solved as q''* (n,).

    ``svd`` is :func:`task_svd` of J, ``a`` = a* (m,), ``qd`` = q' the joint velocity and ``qd_ref`` = q'_ref
    the reference rate of :func:`reference_rate` (both (n,) [rad/s]; q'_ref is 0 on the null space, so there
    q''* = -q'/dt), ``beta`` > 0 the damping weight and ``dt`` > 0 the sampling period [s];
    ``null_space=False`` leaves the :func:`null_directions` to a posture task (q''* = 0 there), as
    :func:`drrac` does.
    """
    if not (dt > 0.0 and np.isfinite(dt)):
        raise ValueError(f"VRRAC needs a sampling period dt > 0, got {dt}")
    if not (beta > 0.0 and np.isfinite(beta)):
        raise ValueError(f"VRRAC needs a damping weight beta > 0, got {beta}")
    m = svd.U.shape[0]
    s = svd.s
    w = svd.Vt @ (np.asarray(qd, dtype=float) - np.asarray(qd_ref, dtype=float))  # V^T (q' - q'_ref)
    x = -w / dt
    x[:m] = (s * (svd.U.T @ a) - (beta**2 / dt) * w[:m]) / (s**2 + beta**2)
    if not null_space:
        x[null_directions(svd)] = 0.0
    return svd.Vt.T @ x


class VelocityReference(NamedTuple):
    """What VRRAC takes beyond a*, q' and rho: the weight beta and its q'_ref, given as a function of the SVD
    and rho (:func:`reference_rate`; the step damping needs v_m)."""

    beta: float
    rate: Callable[[JacobianSVD, float], np.ndarray]


def solve(
    scheme: str,
    J: np.ndarray,
    a: np.ndarray,
    qd: np.ndarray,
    rho: float | Callable[[float], float],
    dt: float,
    posture: np.ndarray | None = None,
    *,
    vref: VelocityReference | None = None,
) -> tuple[np.ndarray, JacobianSVD, float]:
    """q''* of ``scheme`` in :data:`SCHEMES`, from one SVD of J; returns (qdd, svd, rho_used).

    ``J`` (m, n) holds the task rows of the Jacobian, ``a`` = a* (m,) (:func:`reference_acceleration`),
    ``qd`` = q' (n,) the joint velocity [rad/s] and ``dt`` > 0 the sampling period [s] (DRRAC and VRRAC).
    ``rho`` is the damping factor, or a function of sigma_min (e.g. :func:`damping`, eq. 28) evaluated on
    the same SVD. rho_used is the damping the law applied: 0 for RAC. ``posture``: the joint acceleration
    q''_0 of a posture task (:func:`posture_acceleration`), whose null-space part is added (module docstring).
    VRRAC needs ``vref`` and damps its feed-forward resolved rate with rho.
    """
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; choose one of {SCHEMES}")
    svd = task_svd(J)
    a = np.asarray(a, dtype=float)
    if a.shape != (svd.U.shape[0],):
        raise ValueError(f"a* must have one entry per task row ({svd.U.shape[0]}), got shape {a.shape}")
    null = np.zeros(svd.Vt.shape[0]) if posture is None else null_space_projection(svd, posture)
    if scheme == "RAC":
        return rac(svd, a) + null, svd, 0.0
    r = float(rho(svd.sigma_min)) if callable(rho) else float(rho)
    if scheme == "VRRAC":
        if vref is None:
            raise ValueError("VRRAC needs its velocity reference: give vref = VelocityReference(beta, rate)")
        return vrrac(svd, a, qd, vref.rate(svd, r), vref.beta, dt, null_space=posture is None) + null, svd, r
    if scheme == "DARAC":
        return darac(svd, a, r) + null, svd, r
    return drrac(svd, a, qd, r, dt, null_space=posture is None) + null, svd, r
