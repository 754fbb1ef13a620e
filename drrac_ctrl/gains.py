"""Gain design and analysis of the sampled computed-torque loop.

With ideal computed torque (eqs. 4-5) and far from singularities, every task axis of the resolved-
acceleration loop (eq. 6) is a double integrator x'' = a* driven by the PD law a* = kp (r_d - x) - kd x'.
The continuous loop s^2 + kd s + kp is critically damped for kp = wn^2, kd = 2 wn (the paper's 100/20
and 64/16 are wn = 10 and 8 rad/s). The controller samples at Ts and holds a* (zero-order hold), so the
loop actually analysed here is the ZOH discretisation of 1/s^2 with PD feedback of the sampled position
and velocity, optionally with one sample of computation delay (a* of sample k applied over sample k+1).

Without delay the closed-loop characteristic polynomial is
z^2 - (2 - kd Ts - kp Ts^2/2) z + (1 - kd Ts + kp Ts^2/2), stable (Jury) iff kp > 0 and
kp Ts / 2 < kd < 2 / Ts; for the critically damped design that is wn Ts < 1.

VRRAC (drrac_ctrl/laws.py) changes the loop along a singular direction of J: with a frozen J = U S V^T, ideal
computed torque and no delay, the task coordinate x_i = u_i^T x of singular value sigma obeys
  x_i'' = alpha (kp e_i - kd x_i') + (1 - alpha) (gamma r e_i - x_i') / Ts,
alpha = sigma^2 / (sigma^2 + beta^2), gamma = sigma^2 / (sigma^2 + mu^2 + kappa) (1 where the error's damping
vanishes), r the slow pole of the PD: a PD again, with the gains of :func:`vrrac_equivalent_gains`. Far from
singularities (alpha -> 1) it is the PD above; in the damped band (alpha -> 0) a deadbeat velocity servo
(kd' = 1/Ts) on the first-order reference x' = gamma r e, with poles near 1 - gamma r Ts and gamma r Ts / 2.
The Jury conditions for kp' = alpha kp + (1 - alpha) gamma r / Ts and kd' = alpha kd + (1 - alpha) / Ts
hold for every alpha, gamma in [0, 1] with kp' > 0 whenever they hold for the PD (kd' < 2/Ts since
kd Ts < 2; kp' Ts/2 < kd' since kp Ts/2 < kd and gamma r Ts / 2 < 1 with r <= kd/2): the frozen loop of
VRRAC is stable where the paper's is. At an exact singularity (alpha = gamma = 0) kp' = 0: the velocity is
removed in one sample and the position held, as DRRAC's eq. (27) does. This is a frozen-Jacobian argument;
it says nothing about J changing along the motion.

The ZOH model of a double integrator is exact in closed form (``zoh_double_integrator``), so the analysis
is a few lines of numpy: ``drrac run`` checks the gains of every run without importing python-control
(with scipy.signal and matplotlib behind it, about a second). :func:`sampled_loop` gives the same loop as a
python-control system for further analysis.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import control

# Warning thresholds of check_gains:
# - zeta < 0.5: the equivalent damping of the worst closed-loop pole; below 0.5 a second-order response
#   overshoots by more than 16 % (exp(-pi zeta / sqrt(1 - zeta^2))), far from the critically damped
#   design the paper assumes, and a negative real pole (ringing at the Nyquist frequency) counts here too.
# - sqrt(kp) Ts > 0.3: the design natural frequency against the sampling rate. The usual rule of thumb
#   samples at 20 or more times the closed-loop bandwidth, 2 pi / (wn Ts) >= 20, i.e. wn Ts <= 0.31;
#   beyond it the sampled loop no longer behaves like the continuous design (and at wn Ts = 1 the
#   critically damped design is unstable).
ZETA_MIN = 0.5
WN_TS_MAX = 0.3


class GainWarning(UserWarning):
    """The sampled PD loop with these gains is unstable or badly damped at this sampling period."""


@dataclass(frozen=True)
class LoopAnalysis:
    """Closed-loop properties of one sampled PD double-integrator axis (see :func:`analyse`)."""

    kp: float
    kd: float
    Ts: float
    delay_samples: int
    poles: np.ndarray  # closed-loop poles in the z-plane
    spectral_radius: float  # max |pole|; < 1 for asymptotic stability
    pole_wn: np.ndarray  # equivalent natural frequency of each pole, s = ln(z)/Ts [rad/s] (as control.damp)
    pole_zeta: np.ndarray  # equivalent damping ratio of each pole (as control.damp)
    zeta: float  # the worst (smallest) damping ratio over the poles
    wn: float  # natural frequency of the dominant (largest-modulus) pole [rad/s]
    gain_margin: float  # factor on the loop gain to the stability limit (inf if none); < 1: unstable
    phase_margin: float  # [deg] at the gain crossover (inf if |L| never crosses 1)
    stable: bool
    verdict: str  # "ok", or what is wrong


def critically_damped(wn: float) -> tuple[float, float]:
    """(kp, kd) = (wn^2, 2 wn): the critically damped continuous PD of a double integrator."""
    if not (wn > 0.0 and math.isfinite(wn)):
        raise ValueError(f"natural frequency wn must be finite and > 0, got {wn}")
    return wn * wn, 2.0 * wn


def vrrac_equivalent_gains(kp: float, kd: float, Ts: float, alpha: float, gamma: float = 1.0) -> tuple[float, float]:
    """(kp', kd') of VRRAC's loop along a singular direction (module docstring): alpha kp + (1 - alpha) gamma r / Ts
    and alpha kd + (1 - alpha) / Ts, r = kd/2 - sqrt(max(kd^2/4 - kp, 0)) the PD's slow pole."""
    _check(kp, kd, Ts, 0)
    if not (0.0 <= alpha <= 1.0 and 0.0 <= gamma <= 1.0):
        raise ValueError(f"alpha and gamma must be in [0, 1], got alpha={alpha}, gamma={gamma}")
    r = kd / 2.0 - math.sqrt(max(kd * kd / 4.0 - kp, 0.0))
    return alpha * kp + (1.0 - alpha) * gamma * r / Ts, alpha * kd + (1.0 - alpha) / Ts


def _check(kp: float, kd: float, Ts: float, delay_samples: int) -> None:
    if not (math.isfinite(kp) and kp >= 0.0 and math.isfinite(kd) and kd >= 0.0):
        raise ValueError(f"gains kp, kd must be finite and >= 0, got kp={kp}, kd={kd}")
    if not (Ts > 0.0 and math.isfinite(Ts)):
        raise ValueError(f"sampling period Ts must be finite and > 0, got {Ts}")
    if delay_samples not in (0, 1):
        raise ValueError(f"delay_samples must be 0 or 1, got {delay_samples!r}")


def zoh_double_integrator(Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of x = (position, velocity) under a force held over each sample of ``Ts`` [s]: x+ = A x + B u,
    exactly."""
    return np.array([[1.0, Ts], [0.0, 1.0]]), np.array([[Ts * Ts / 2.0], [Ts]])


def _loop(kp: float, kd: float, Ts: float, delay_samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, K) of the sampled loop broken where the PD's output e = K x enters: x+ = A x + B e, and e = -K x
    closes it. The states are those of the ZOH plant, with a delay one more, the command held over the
    next sample (u_k = e_{k-1})."""
    A, B = zoh_double_integrator(Ts)
    K = np.array([[kp, kd]])
    if delay_samples:
        A, B, K = np.block([[A, B], [np.zeros((1, 3))]]), np.array([[0.0], [0.0], [1.0]]), np.hstack([K, [[0.0]]])
    return A, B, K


def sampled_loop(kp: float, kd: float, Ts: float, delay_samples: int = 0) -> control.StateSpace:
    """Discrete closed loop as a python-control system, input r_d, outputs (position, velocity):
    u = kp r_d - [kp, kd] x (delayed).

    ``kp`` [1/s^2] and ``kd`` [1/s] are the PD gains, ``Ts`` [s] the sampling period (the system's dt), and
    ``delay_samples`` 0 or 1: with 1, u of sample k is applied over sample k+1 (a third state holds it).
    """
    import control

    _check(kp, kd, Ts, delay_samples)
    A, B, K = _loop(kp, kd, Ts, delay_samples)
    n = len(A)
    B_ref = np.vstack([zoh_double_integrator(Ts)[1], np.zeros((n - 2, 1))])  # r_d enters at the plant, undelayed
    return control.ss(A - B @ K, B_ref * kp, np.eye(2, n), np.zeros((2, 1)), Ts)


def _bisect(f, a: float, b: float) -> float:
    """A root of f in [a, b], where f changes sign, to a few units in the last place of the frequency."""
    fa = f(a)
    while b - a > 4.0 * np.spacing(b):
        mid = 0.5 * (a + b)
        fm = f(mid)
        if (fm < 0.0) == (fa < 0.0):
            a, fa = mid, fm
        else:
            b = mid
    return 0.5 * (a + b)


def _margins(A: np.ndarray, B: np.ndarray, K: np.ndarray, Ts: float) -> tuple[float, float]:
    """(gain margin, phase margin [deg]) of the loop L(z) = K (zI - A)^-1 B, broken at the plant input.

    From the frequency response on (0, pi/Ts], refined by root finding (a crossing exactly at the Nyquist
    frequency, where the undelayed loop crosses, is taken from the end of the grid).
    """
    eye = np.eye(len(A))

    def L(w: float | np.ndarray) -> np.ndarray:
        z = np.exp(1j * np.atleast_1d(w) * Ts)
        x = np.linalg.solve(z[:, None, None] * eye - A, np.broadcast_to(B, (len(z), *B.shape)))
        return (K @ x)[:, 0, 0].reshape(np.shape(w))

    w_ny = math.pi / Ts
    w = np.geomspace(1e-4 * w_ny, w_ny, 2000)
    resp = L(w)
    gms: list[float] = []
    for i in np.nonzero(np.diff(np.sign(resp.imag)) != 0)[0]:
        wc = _bisect(lambda x: float(L(x).imag), w[i], w[i + 1])
        if L(wc).real < 0.0:
            gms.append(1.0 / abs(complex(L(wc))))
    if resp[-1].real < 0.0 and abs(resp[-1].imag) <= 1e-9 * abs(resp[-1]):
        gms.append(1.0 / abs(resp[-1]))  # L is real at z = -1: a phase crossover at the Nyquist frequency
    pms: list[float] = []
    mag = np.abs(resp) - 1.0
    for i in np.nonzero(np.diff(np.sign(mag)) != 0)[0]:
        wc = _bisect(lambda x: float(abs(L(x))) - 1.0, w[i], w[i + 1])
        pms.append((math.degrees(np.angle(complex(L(wc)))) + 360.0) % 360.0 - 180.0)  # in [-180, 180)
    return (min(gms) if gms else math.inf), (min(pms) if pms else math.inf)


def analyse(kp: float, kd: float, Ts: float, delay_samples: int = 0) -> LoopAnalysis:
    """Poles, spectral radius, equivalent damping, margins and a verdict of one axis.

    ``kp`` [1/s^2] and ``kd`` [1/s] (both >= 0) are the PD gains of a* = kp (r_d - x) - kd x', ``Ts`` [s] the
    sampling period and ``delay_samples`` 0 (a* applied at once) or 1 (a* of sample k applied over sample k+1).

    The equivalent natural frequency and damping of a pole z are those of s = ln(z) / Ts, as python-control's
    ``damp`` defines them: wn = |s|, zeta = -Re(s) / |s|.
    """
    _check(kp, kd, Ts, delay_samples)
    A, B, K = _loop(kp, kd, Ts, delay_samples)
    poles = np.linalg.eigvals(A - B @ K).astype(complex)
    with warnings.catch_warnings():  # a pole at z = 0 (deadbeat) has ln(z) = -inf
        warnings.simplefilter("ignore", RuntimeWarning)
        s = np.log(poles) / Ts
        wn = np.abs(s)
        zeta = -s.real / wn
    zeta = np.where(np.abs(poles) == 0.0, 1.0, zeta)  # deadbeat poles are perfectly damped
    zeta = np.where(np.isnan(zeta), 0.0, zeta)  # a pole at z = 1 (s = 0, an undamped integrator)
    radius = float(np.max(np.abs(poles)))
    stable = radius < 1.0
    gm, pm = _margins(A, B, K, Ts)
    dominant = int(np.argmax(np.abs(poles)))
    zeta_min = float(np.min(zeta))
    problems = []
    if not stable:
        problems.append(f"unstable (spectral radius {radius:.4g} >= 1)")
    elif zeta_min < ZETA_MIN:
        problems.append(f"badly damped (zeta = {zeta_min:.3g} < {ZETA_MIN})")
    if math.sqrt(kp) * Ts > WN_TS_MAX:
        problems.append(f"too fast for the sampling (sqrt(kp) Ts = {math.sqrt(kp) * Ts:.3g} > {WN_TS_MAX})")
    return LoopAnalysis(
        kp=float(kp),
        kd=float(kd),
        Ts=float(Ts),
        delay_samples=int(delay_samples),
        poles=poles,
        spectral_radius=radius,
        pole_wn=wn,
        pole_zeta=zeta,
        zeta=zeta_min,
        wn=float(wn[dominant]),
        gain_margin=float(gm),
        phase_margin=float(pm),
        stable=stable,
        verdict="ok" if not problems else "; ".join(problems),
    )


def check_gains(kp: float, kd: float, Ts: float, delay_samples: int = 0, *, what: str = "") -> LoopAnalysis:
    """:func:`analyse` of one axis, emitting a :class:`GainWarning` when it is unstable or badly damped.

    ``kp``, ``kd``, ``Ts`` and ``delay_samples`` are those of :func:`analyse`; ``what`` (e.g. "position")
    names the gain set at the start of the warning.
    """
    result = analyse(kp, kd, Ts, delay_samples)
    if result.verdict != "ok":
        label = f"{what} " if what else ""
        warnings.warn(
            f"{label}gains kp={kp:g}, kd={kd:g} at Ts={Ts:g} s: {result.verdict}; a critically damped design "
            f"kp = wn^2, kd = 2 wn with wn Ts <= {WN_TS_MAX} is well behaved",
            GainWarning,
            stacklevel=2,
        )
    return result


# ---- robust independent joint control (drrac_ctrl.joint) ----
#
# Per joint, the sampled loop of the robust joint controller: the joint is a true inertia m under the
# zero-order-held torque tau (m q'' = tau, the disturbance-free case), the controller assumes the inertia j
# and commands tau(k) = tau(k-1) + j (u(k) - (q'(k) - q'(k-1)) / Ts), its memory (tau(k-1), q'(k-1)) two
# more states, and u = q''* is the outer law on the sampled joint state. Everything scales with m, so the
# loop depends on the ratio j/m alone. With u given (open outer loop) the torque is the lag
# tau(k) = (1 - j/m) tau(k-1) + j u(k), stable for 0 < j/m < 2; closing the outer loop narrows the range:
# - a PD axis u = -kp q - kd q' (every scheme, far from singularities): the lag must be faster than the PD,
#   which puts a lower end near Ts kp / kd, and the upper end falls slightly below 2;
# - DRRAC's rate damping u = -(c/Ts) q' (eq. 26; c = 1 on the null space, and along the degenerate direction at
#   a singularity): the characteristic polynomial z^2 - (2 - r - r c) z + (1 - r), r = j/m, is stable (Jury)
#   for 0 < r < min(2, 4 / (2 + c)): 4/3 where DRRAC damps fully.

RATE = "rate"  # the label of DRRAC's rate-damping channel


@dataclass(frozen=True)
class RobustJointAnalysis:
    """The robust joint controller of a robot against its sampled stability range (:func:`analyse_robust_joint`)."""

    Ts: float
    j: np.ndarray  # the controller's joint inertias (n,)
    m_min: np.ndarray  # smallest and largest M_ii(q) over the joint ranges (n,) (joint.workspace_samples)
    m_max: np.ndarray
    ratio_min: np.ndarray  # j_i / m_max, j_i / m_min (n,)
    ratio_max: np.ndarray
    channels: tuple[tuple[str, float, float, float, float], ...]  # (label, kp, kv, lowest, highest stable j/m)
    low: float  # the stable range of j/m common to every channel
    high: float
    coupled: tuple[float, float]  # smallest and largest eigenvalue of M(q)^-1 diag(j) over the joint ranges
    stable: bool  # every joint's ratio range within (low, high)
    verdict: str


def _zoh_joint(kp: float, Ts: float):
    """The ZOH discretisation of the joint m q'' = tau (m = 1): outputs q, q' (q' alone when kp = 0)."""
    import control

    if kp == 0.0:
        return control.c2d(control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]]), Ts, "zoh")
    return control.c2d(control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2), np.zeros((2, 1))), Ts, "zoh")


def _robust_controller(ratio: float, kp: float, kv: float, Ts: float, ny: int):
    """(A, B, C, D) of the robust joint controller with the outer law u = -kp q - kv q' on the outputs y of
    :func:`_zoh_joint`: memory x = [tau(k-1); q'(k-1)], output tau(k)."""
    j = float(ratio)
    D = np.array([[-j * kp, -j * (kv + 1.0 / Ts)]])[:, 2 - ny :]
    B = np.zeros((2, ny))
    B[0], B[1, ny - 1] = D[0], 1.0
    return np.array([[1.0, j / Ts], [0.0, 0.0]]), B, np.array([[1.0, j / Ts]]), D


def robust_joint_loop(ratio: float, kp: float, kv: float, Ts: float) -> control.StateSpace:
    """The closed sampled loop of one joint under robust joint control, u = -kp q - kv q' (m = 1, j = ratio).

    ``ratio`` = j/m is the controller's inertia over the true one, ``kp`` [1/s^2] and ``kv`` [1/s] the outer
    law's gains and ``Ts`` [s] the sampling period. States: the ZOH plant's q, q' (only q' when kp = 0: the
    velocity loop alone), the controller's tau(k-1) and q'(k-1).
    """
    import control

    if not (Ts > 0.0 and math.isfinite(Ts)):
        raise ValueError(f"sampling period Ts must be finite and > 0, got {Ts}")
    plant = _zoh_joint(kp, Ts)
    ctrl = control.ss(*_robust_controller(ratio, kp, kv, Ts, plant.noutputs), dt=Ts)
    return control.feedback(plant, ctrl, sign=1)


@functools.cache
def _plant_matrices(kp: float, Ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    plant = _zoh_joint(kp, Ts)
    return np.asarray(plant.A), np.asarray(plant.B), np.asarray(plant.C)


def _radius(ratio: float, kp: float, kv: float, Ts: float) -> float:
    """Spectral radius of :func:`robust_joint_loop`, from the same matrices composed here (a scan evaluates it
    hundreds of times; control.feedback forms the same positive-feedback matrix, D_plant = 0)."""
    Ap, Bp, Cp = _plant_matrices(kp, Ts)
    Ac, Bc, Cc, Dc = _robust_controller(ratio, kp, kv, Ts, Cp.shape[0])
    A = np.block([[Ap + Bp @ Dc @ Cp, Bp @ Cc], [Bc @ Cp, Ac]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


@functools.cache
def robust_ratio_range(kp: float, kv: float, Ts: float) -> tuple[float, float]:
    """(lowest, highest) j/m for which :func:`robust_joint_loop` is stable (spectral radius < 1).

    The ratio is scanned on (0, 2.5] (beyond 2 the torque lag alone is unstable) and both ends refined by
    root finding; the lowest is 0 when the loop is stable for every small ratio.
    """
    from scipy.optimize import brentq

    grid = np.linspace(1e-4, 2.5, 501)
    stable = np.array([_radius(r, kp, kv, Ts) < 1.0 for r in grid])
    if not stable.any():
        return (math.nan, math.nan)
    first, last = int(np.argmax(stable)), len(grid) - 1 - int(np.argmax(stable[::-1]))

    def edge(a: float, b: float) -> float:
        return brentq(lambda r: _radius(r, kp, kv, Ts) - 1.0, a, b, xtol=1e-9)

    low = 0.0 if first == 0 else edge(grid[first - 1], grid[first])
    high = grid[-1] if last == len(grid) - 1 else edge(grid[last], grid[last + 1])
    return low, high


def analyse_robust_joint(
    robot, j: np.ndarray, gains: list[tuple[float, float]], Ts: float, scheme: str = "DRRAC"
) -> RobustJointAnalysis:
    """The ratios j_i / M_ii(q) over the joint ranges against the stable range of each outer channel.

    ``robot`` gives M(q) over its joint ranges (:func:`drrac_ctrl.joint.workspace_mass_matrices`), ``j`` (n,)
    [kg m^2] are the controller's joint inertias, ``gains`` the (kp [1/s^2], kd [1/s]) of the task's PD axes
    (repeats count once) and ``Ts`` [s] the sampling period; with ``scheme`` "DRRAC" (the default) the
    rate-damping channel u = -q'/Ts is checked too, with any other name of :data:`drrac_ctrl.laws.SCHEMES`
    the PD channels alone.
    """
    from .joint import workspace_mass_matrices

    M = workspace_mass_matrices(robot)
    diag = np.diagonal(M, axis1=1, axis2=2)
    j = np.asarray(j, dtype=float)
    channels = [(f"PD kp={kp:g} kd={kd:g}", kp, kd, *robust_ratio_range(kp, kd, Ts)) for kp, kd in dict.fromkeys(gains)]
    if scheme == "DRRAC":
        channels.append((RATE, 0.0, 1.0 / Ts, *robust_ratio_range(0.0, 1.0 / Ts, Ts)))
    low, high = max(c[3] for c in channels), min(c[4] for c in channels)
    m_min, m_max = diag.min(axis=0), diag.max(axis=0)
    r_min, r_max = j / m_max, j / m_min
    eig = np.array([np.linalg.eigvals(np.linalg.solve(Mk, np.diag(j))).real for Mk in M])
    bad = [i for i in range(robot.n) if not (r_min[i] > low and r_max[i] < high)]
    verdict = (
        "ok"
        if not bad
        else "; ".join(
            f"joint {i + 1}: j/m in [{r_min[i]:.3g}, {r_max[i]:.3g}] leaves the stable range ({low:.4g}, {high:.4g})"
            for i in bad
        )
    )
    return RobustJointAnalysis(
        Ts=float(Ts),
        j=j,
        m_min=m_min,
        m_max=m_max,
        ratio_min=r_min,
        ratio_max=r_max,
        channels=tuple(channels),
        low=low,
        high=high,
        coupled=(float(eig.min()), float(eig.max())),
        stable=not bad,
        verdict=verdict,
    )


def check_robust_joint(
    robot, j: np.ndarray, gains: list[tuple[float, float]], Ts: float, scheme: str = "DRRAC"
) -> RobustJointAnalysis:
    """:func:`analyse_robust_joint` of ``robot``, ``j``, ``gains``, ``Ts`` and ``scheme`` (the same arguments),
    emitting a :class:`GainWarning` when a joint leaves the stable range."""
    result = analyse_robust_joint(robot, j, gains, Ts, scheme)
    if not result.stable:
        warnings.warn(
            f"robust joint control at Ts={Ts:g} s: {result.verdict}; choose joint_inertia j_i with "
            f"{result.low:.3g} < j_i / M_ii(q) < {result.high:.3g} over the workspace",
            GainWarning,
            stacklevel=2,
        )
    return result
