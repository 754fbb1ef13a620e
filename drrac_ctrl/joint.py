"""The joint-space layer: from the commanded joint acceleration q''* to the joint torque.

* computed torque (eq. 4): tau = M(q) q''* + f(q, q'), with the controller's model of the robot;
* robust independent joint control (Hsia, Lasky and Guo, "Robust independent joint controller design for
  industrial robot manipulators", IEEE Trans. Industrial Electronics 38(1), 1991; the laboratory controller
  of the paper's Section 5): each joint i is a constant inertia j_i plus a disturbance torque d_i that
  stands for everything else (the rest of M(q), Coriolis, gravity, friction, a payload). The disturbance is
  estimated from the previous sample, d_i(k) ~ tau_i(k-1) - j_i q''_i(k-1), the time-delay estimate of
  Youcef-Toumi and Ito ("A time delay controller for systems with unknown dynamics", ASME J. Dyn. Sys. Meas.
  Control 112(1), 1990), and rejected, so that joint i follows q''*_i:

      tau_i(k) = j_i q''*_i(k) + d_i(k) = tau_i(k-1) + j_i (q''*_i(k) - q''_i(k-1))

  Implemented here in its sampled form: q''_i(k-1), the acceleration over the last sampling period (the one
  tau(k-1) was held over), is the backward difference of the measured velocities (q'_i(k) - q'_i(k-1)) / Ts,
  and tau(k-1) is the torque the previous sample commanded, limited to +-tau_max of the robot description
  as the actuators limit it (otherwise the estimate winds up while a joint saturates). The first sample
  has no previous one: it starts from tau(-1) = 0 and q''(-1) = 0. No model of the robot's dynamics is used,
  also no gravity or friction compensation: j_i are parameters, by default :func:`default_joint_inertia`.

With a constant true inertia m_i and no disturbance the torque obeys tau(k) = (1 - j/m) tau(k-1) + j q''*(k):
a lag with its pole at 1 - j/m, stable for 0 < j/m < 2 alone, the classic time-delay-control condition;
the sampled loop with the Cartesian law around it is analysed in :mod:`drrac_ctrl.gains`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant.dynamics import mass_matrix
from plant.parameters import Choices
from plant.robot import Robot

JOINT_CONTROLS = Choices(
    {
        "computed_torque": "computed torque tau = M(q) q''* + f(q, q') from the controller's model (eq. 4)",
        "robust_independent": "robust independent joint control (Hsia, Lasky and Guo 1991): tau(k) = tau(k-1) + "
        "j (q''*(k) - q''(k-1)), no dynamic model",
    }
)
# Configurations over which the default inertias are taken: the first points of the (unscrambled, so
# reproducible) Sobol sequence in the joint ranges.
WORKSPACE_SAMPLES = 256
_WORKSPACE: dict[tuple, np.ndarray] = {}  # robot data -> M at the workspace samples


def workspace_samples(robot: Robot, count: int = WORKSPACE_SAMPLES) -> np.ndarray:
    """(count, n) configurations [rad] spread over the joint ranges qlim of ``robot``'s links: the first
    ``count`` points of the Sobol sequence, not scrambled, so reproducible (a power of two keeps its balance)."""
    from scipy.stats import qmc

    lo = np.array([link.qlim[0] for link in robot.links])
    hi = np.array([link.qlim[1] for link in robot.links])
    return qmc.scale(qmc.Sobol(robot.n, scramble=False).random(count), lo, hi)


def _robot_key(robot: Robot) -> tuple:
    return tuple(
        (link.a, link.alpha, link.d, link.m, *link.r, *link.I.ravel(), link.Jm, link.G, *link.qlim)
        for link in robot.links
    ) + (tuple(robot.gravity),)


def workspace_mass_matrices(robot: Robot) -> np.ndarray:
    """M(q) (armature included) at each of :func:`workspace_samples`, (WORKSPACE_SAMPLES, n, n); kept per robot."""
    key = _robot_key(robot)
    if key not in _WORKSPACE:
        _WORKSPACE[key] = np.array([mass_matrix(robot, q) for q in workspace_samples(robot)])
    return _WORKSPACE[key]


def default_joint_inertia(robot: Robot) -> np.ndarray:
    """j_i (n,) [kg m^2]: the smallest M_ii(q) of ``robot``, armature included, over the joint ranges
    (:func:`workspace_samples`).

    On the safe side of the sampled stability range (:func:`drrac_ctrl.gains.robust_ratio_range`), whose
    upper end is below 2 (4/3 along directions that DRRAC damps fully): j_i / M_ii(q) <= 1 everywhere.
    """
    return np.diagonal(workspace_mass_matrices(robot), axis1=1, axis2=2).min(axis=0)


@dataclass(frozen=True)
class JointMemory:
    """What the robust joint controller keeps from one sample to the next."""

    tau: np.ndarray  # the torque of the previous sample (as limited), (n,)
    qd: np.ndarray  # the velocity measured at the previous sample, (n,)
    started: bool  # False before the first sample

    @classmethod
    def fresh(cls, n: int) -> JointMemory:
        return cls(np.zeros(n), np.zeros(n), False)


def robust_torque(
    j: np.ndarray, Ts: float, tau_max: np.ndarray, memory: JointMemory, qd: np.ndarray, qdd_cmd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, JointMemory]:
    """(tau(k), the acceleration estimate q''(k-1), the memory for sample k+1) of the robust joint controller.

    tau(k) = clip(tau(k-1) + j (q''*(k) - (q'(k) - q'(k-1)) / Ts), -tau_max, tau_max); see the module docstring.
    ``j`` (n,) [kg m^2] are the constant joint inertias, ``Ts`` [s] the sampling period, ``tau_max`` (n,) [N m]
    the actuator limits, ``memory`` the :class:`JointMemory` the previous sample returned
    (``JointMemory.fresh(n)`` before the first), ``qd`` = q'(k) (n,) [rad/s] the measured joint velocity and
    ``qdd_cmd`` = q''*(k) (n,) [rad/s^2] the commanded joint acceleration of the Cartesian law.
    """
    qd = np.asarray(qd, dtype=float)
    qdd_est = (qd - memory.qd) / Ts if memory.started else np.zeros_like(qd)
    tau = np.clip(memory.tau + j * (np.asarray(qdd_cmd, dtype=float) - qdd_est), -tau_max, tau_max)
    return tau, qdd_est, JointMemory(tau.copy(), qd.copy(), True)
