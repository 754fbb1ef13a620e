"""The paper's reference closed loop (Section 3.3): ideal computed torque, q'' = q''* (eq. 5).

Each sample k reads q, q' at t_k = k Ts, forms a* = K_P (r_d - r) - K_D J q' - J'q' (eq. 6 with a
constant target), applies RAC, DARAC or DRRAC with rho = rho(sigma_min) of eq. (28), and holds q''*
over the sample, so the joint motion over [t_k, t_k + Ts) is integrated exactly:
q += q' Ts + q''* Ts^2 / 2, q' += q''* Ts. No dynamics model is involved: eq. (4) is assumed to linearise
the arm perfectly, which is what the paper's two-link simulations (Figs. 3-5) do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drrac_ctrl.controller import ControllerParams
from drrac_ctrl.laws import damping, reference_acceleration, solve
from plant.kinematics import jacobian, jdot_qd, tool_pose
from plant.robot import Robot


@dataclass(frozen=True)
class IdealLoopResult:
    """Histories at the sample instants t_k, k = 0..N (row k: the state read and the command computed)."""

    t: np.ndarray  # (N+1,)
    q: np.ndarray  # (N+1, n)
    qd: np.ndarray  # (N+1, n)
    qdd: np.ndarray  # q''* (N+1, n)
    tip: np.ndarray  # controlled point (N+1, 3)
    pos_err: np.ndarray  # ||r_d - r|| (N+1,)
    sigma: np.ndarray  # singular values of the task Jacobian (N+1, m)
    rho: np.ndarray  # damping used (N+1,); 0 for RAC
    v_qd: np.ndarray  # v_m^T q' (N+1,), v_m the right singular vector of sigma_min (the paper's v2^T q')
    v_qdd: np.ndarray  # v_m^T q''* (N+1,) (the paper's v2^T q'')


def simulate(
    robot: Robot,
    scheme: str,
    q0: np.ndarray,
    target: np.ndarray,
    Kp: float,
    Kd: float,
    Ts: float,
    duration: float,
    *,
    qd0: np.ndarray | None = None,
    task: str = "position",
    rho_max: float = ControllerParams.rho_max,
    sigma_0: float = ControllerParams.sigma_0,
    rho_width: float = ControllerParams.rho_width,
) -> IdealLoopResult:
    """Run the ideal sampled loop from (q0, qd0) towards a fixed target position for ``duration`` seconds.

    ``target`` has one entry per position row of ``task`` (x, y for the planar arm); Kp, Kd are the
    scalar gains of K_P = Kp I, K_D = Kd I; Ts is both the sampling period and the dt of DRRAC.
    """
    rows = np.array(robot.task_rows(task), dtype=int)
    if np.any(rows >= 3):
        raise ValueError(f"the ideal loop drives position tasks only; task {task!r} has orientation rows")
    if not (Ts > 0.0 and duration >= 0.0):
        raise ValueError(f"need Ts > 0 and duration >= 0, got Ts={Ts}, duration={duration}")
    target = np.asarray(target, dtype=float)
    if target.shape != (rows.size,):
        raise ValueError(f"target must have {rows.size} entries (the task's position rows), got shape {target.shape}")
    n = robot.n
    q = np.array(q0, dtype=float).reshape(n)
    qd = np.zeros(n) if qd0 is None else np.array(qd0, dtype=float).reshape(n)
    steps = int(round(duration / Ts))
    shape = (steps + 1,)
    out = {
        k: np.empty(shape + s)
        for k, s in (("q", (n,)), ("qd", (n,)), ("qdd", (n,)), ("tip", (3,)), ("sigma", (rows.size,)))
    }
    pos_err, rho_h, v_qd, v_qdd = (np.empty(shape) for _ in range(4))

    def rho_of(s: float) -> float:
        return damping(s, rho_max, sigma_0, rho_width)

    for k in range(steps + 1):
        tip = tool_pose(robot, q)[:3, 3]
        J = jacobian(robot, q)[rows]
        eps = target - tip[rows]
        a_star = reference_acceleration(J, jdot_qd(robot, q, qd)[rows], qd, eps, Kp, Kd)
        qdd, svd, rho = solve(scheme, J, a_star, qd, rho_of, Ts)
        v_min = svd.Vt[rows.size - 1]
        out["q"][k], out["qd"][k], out["qdd"][k], out["tip"][k], out["sigma"][k] = q, qd, qdd, tip, svd.s
        pos_err[k], rho_h[k], v_qd[k], v_qdd[k] = np.linalg.norm(eps), rho, v_min @ qd, v_min @ qdd
        q = q + qd * Ts + 0.5 * qdd * Ts**2
        qd = qd + qdd * Ts
    return IdealLoopResult(t=np.arange(steps + 1) * Ts, pos_err=pos_err, rho=rho_h, v_qd=v_qd, v_qdd=v_qdd, **out)
