"""Sampled resolved-acceleration controller: kinematics, a* (eq. 6), RAC/DARAC/DRRAC/VRRAC, computed torque (eq. 4).

One sample reads q, q' and the setpoints, and computes
  a*   = [a_d; alpha_d] + K_D([v_d; omega_d] - J q') + K_P V [eps_r; eps_e] - J'q'   (eqs. 6, 37-38)
  q''* = RAC / DARAC / DRRAC / VRRAC of a* from one SVD of the task Jacobian   (eqs. 6, 12, 24-26)
  tau  = M(q) q''* + f(q, q')                                                  (eq. 4)
(Coulomb friction in f by the sign of q'(k), or with friction_sign = "commanded" of q'(k) + Ts q''*(k))
or, with joint_control = "robust_independent", tau of the robust independent joint controller
(:mod:`drrac_ctrl.joint`), which needs no dynamic model but remembers the previous sample;
with rho = rho(sigma_min) of eq. (28). The task rows of [v; omega] come from the robot description
(``robot.tasks``): rows 0-2 are position rows (eps_r = r_d - r), rows 3-5 orientation rows
(eps_e = f(theta) u of R_d R^T). The output is held between samples (zero-order hold, period Ts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.dynamics import bias, friction_torque, mass_matrix
from plant.ik import joint_limit_centre
from plant.kinematics import jacobian, jdot_qd, tool_pose
from plant.parameters import Choices, parameter, robot_value, validate
from plant.robot import Robot

from .gains import LoopAnalysis, check_gains, check_robust_joint
from .joint import JOINT_CONTROLS, JointMemory, default_joint_inertia, robust_torque
from .laws import (
    SCHEMES,
    VelocityReference,
    damping,
    feedback_velocity,
    lm_damping,
    posture_acceleration,
    reference_acceleration,
    reference_rate,
    slow_pole,
    solve,
    step_damping,
)
from .orientation import ORIENTATION_FORMS, orientation_error, quat_to_rot, rotation_angle

TASKS: tuple[str, ...] = ("position", "pose")
FRICTION_SIGNS = Choices(
    {
        "measured": "Coulomb friction compensated by the sign of the measured velocity q'(k)",
        "commanded": "Coulomb friction compensated by the sign of the commanded velocity q'(k) + Ts q''*(k)",
    }
)
# At most this many sample instants in one communication step of a controller with memory (robust joint
# control), which computes each of them in turn; the controller FMU's DRC_MAX_STEP_SAMPLES.
MAX_STEP_SAMPLES = 100000


def sample_tolerance(t: float, Ts: float) -> float:
    """How far t may lie from k Ts and still be that sample instant: masters accumulate t += h, which
    drifts by a few ulps per step. The same rule as the controller FMU (fmu_src/model/controller.c)."""
    return 1e-6 * Ts + 1e-12 * abs(t)


def commanded_velocity(qd: np.ndarray, qdd: np.ndarray, Ts: float) -> np.ndarray:
    """The joint velocities q' + Ts q''* (n,) [rad/s] the law commands for the end of the sample, from ``qd``
    [rad/s], ``qdd`` [rad/s^2] and the period ``Ts`` [s]; exactly 0 where it is 0 to within rounding (below
    1e-9 (max |q'| + Ts max |q''*|)), as where DRRAC removes a velocity within one sample (eq. 27), so that
    rounding does not pick a Coulomb torque. The same rule as the controller FMU (fmu_src/core/control.c)."""
    w = qd + Ts * qdd
    return np.where(np.abs(w) <= 1e-9 * (np.max(np.abs(qd)) + Ts * np.max(np.abs(qdd))), 0.0, w)


def sample_instants(t: float, h: float, Ts: float, t0: float = 0.0) -> range:
    """Indices k of the sample instants t0 + k Ts inside the communication step [t, t + h).

    The controller FMU's contract: co-simulation holds the inputs over a step, so the step computes each of
    these samples from the inputs set before it and shows the outputs of the last one.
    """
    tol = sample_tolerance(t, Ts)
    return range(max(math.ceil((t - tol - t0) / Ts), 0), math.ceil((t + h - tol - t0) / Ts))


@dataclass
class ControllerParams:
    """Controller settings; the defaults are the paper's PUMA 560 experiments (Section 5, eq. 28).

    Each field declares its default, unit, description and valid range (:func:`plant.parameters.parameter`):
    the validation here, the controller FMU's parameters (``drrac_ctrl.interface``) and the C struct
    ``drc_ctrl_params`` of its core are made from these declarations. gravity, friction and armature are
    the computed-torque model options (eq. 4); joint_inertia is used by robust joint control only (None:
    :func:`~drrac_ctrl.joint.default_joint_inertia` of the robot); posture switches the null-space posture task
    on (:mod:`drrac_ctrl.laws`), which moves only a redundant arm (more joints than task rows).
    """

    scheme: str = parameter(
        "DRRAC",
        "resolution scheme of q''* (RAC eq. 6, DARAC eq. 12, DRRAC eqs. 24-26, "
        "VRRAC: eq. 20 damped towards a resolved rate)",
        items=SCHEMES,
    )
    Ts: float = parameter(
        0.003, "sampling period; also the dt of DRRAC (eq. 23) and VRRAC", unit="s", min=0.0, min_open=True
    )
    task: str = parameter("position", "controlled task: rows of [v; omega] (robot description)", items=TASKS)
    kp_pos: float = parameter(64.0, "proportional gain K_P of the position rows (eq. 6)", unit="1/s2", min=0.0)
    kd_pos: float = parameter(16.0, "derivative gain K_D of the position rows (eq. 6)", unit="1/s", min=0.0)
    kp_ori: float = parameter(64.0, "proportional gain K_P of the orientation rows (eq. 6)", unit="1/s2", min=0.0)
    kd_ori: float = parameter(16.0, "derivative gain K_D of the orientation rows (eq. 6)", unit="1/s", min=0.0)
    rho_max: float = parameter(
        0.02, "damping peak rho_max of eq. (28), in the unit of the singular values", unit="1", min=0.0
    )
    sigma_0: float = parameter(0.02, "singular value sigma_0 of eq. (28) where the damping peaks", unit="1")
    rho_width: float = parameter(
        1250.0, "width factor of eq. (28): rho = rho_max exp(-rho_width (sigma_min - sigma_0)^2)", unit="1", min=0.0
    )
    beta: float = parameter(
        0.2,
        "VRRAC: weight beta/dt of |q' + dt q''* - q'_ref| in its eq. (20), the damping of the acceleration solve",
        unit="1",
        min=0.0,
        min_open=True,
    )
    k_mu: float = parameter(
        0.1,
        "VRRAC: Levenberg-Marquardt damping of the feedback in q'_ref, mu^2 = k_mu |eps|^2",
        unit="1",
        min=0.0,
        min_open=True,
    )
    v_max: float = parameter(0.0, "speed limit of the position rows (eqs. 37-38); 0 = off", unit="m/s", min=0.0)
    omega_max: float = parameter(
        0.0, "angular speed limit of the orientation rows (eqs. 37-38 on eps_e); 0 = off", unit="rad/s", min=0.0
    )
    ori_error: str = parameter(
        "theta", "orientation error form f(theta) of eps_e = f(theta) u", items=ORIENTATION_FORMS
    )
    posture: bool = parameter(
        False,
        "posture task in the null space of the task: q''_0 = kp_posture (q_c - q) - "
        "kd_posture q' centring the joints (q_c the middle of their ranges), projected",
    )
    kp_posture: float = parameter(16.0, "proportional gain of the posture task", unit="1/s2", min=0.0)
    kd_posture: float = parameter(8.0, "derivative gain of the posture task", unit="1/s", min=0.0)
    joint_control: str = parameter("computed_torque", "joint-space layer from q''* to the torque", items=JOINT_CONTROLS)
    joint_inertia: np.ndarray | None = parameter(
        None,
        "inertia j_{i} of joint {i} in robust joint control (default: the smallest M_ii(q) over the joint "
        "ranges, armature included)",
        unit="kg.m2",
        min=0.0,
        min_open=True,
        per_joint=True,
        robot_default=default_joint_inertia,
    )
    gravity: bool = parameter(True, "computed torque (eq. 4) includes gravity")
    friction: bool = parameter(True, "computed torque (eq. 4) includes friction")
    armature: bool = parameter(True, "computed torque (eq. 4) includes the motor armature in M")
    friction_sign: str = parameter(
        "measured",
        "computed torque (eq. 4) with friction: Coulomb friction by the sign of the measured velocity q'(k), or "
        "of the commanded one q'(k) + Ts q''*(k) at the end of the sample; viscous friction by q'(k)",
        items=FRICTION_SIGNS,
    )

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class ControllerOutput:
    """Everything one sample computed."""

    tau: np.ndarray  # joint torque command, eq. (4) or robust joint control (n,)
    qdd_cmd: np.ndarray  # q''* of the law (n,)
    r: np.ndarray  # controlled point in the base frame (3,) [m]
    R: np.ndarray  # tool orientation (3, 3)
    pos_err: float  # ||eps_r|| over the task's position rows [m]
    ori_err: float  # rotation angle theta of R_d R^T [rad]; 0 for position tasks
    sigma: np.ndarray  # singular values of the task Jacobian, descending (m,)
    sigma_min: float
    rho: float  # damping factor the law used (eq. 28); 0 for RAC
    deg_velocity: np.ndarray  # V^T q' (n,): along v_1..v_m (order of sigma), then the null space
    a_star: np.ndarray  # reference task acceleration (m,)
    qdd_est: np.ndarray  # robust joint control: the acceleration estimate (q'(k) - q'(k-1)) / Ts (n,); else 0


def check_controller_gains(robot: Robot, params: ControllerParams) -> dict[str, LoopAnalysis]:
    """Analyse the sampled loop of each gain set the task uses, warning (GainWarning) about bad ones.

    ``params`` gives the task, gains, Ts and joint control; ``robot`` the task's rows and, for robust joint
    control, its M(q). Returns the analyses by gain set ("position", "orientation", "joints"). Per axis the
    ideal computed-torque loop is a sampled PD double integrator (gains.py); the position gains matter when
    the task has position rows, the orientation gains when it has orientation rows.
    With robust joint control the ratios j_i / M_ii(q) over the joint ranges are checked against the
    sampled loop's stability range too (:func:`~drrac_ctrl.gains.check_robust_joint`, key "joints").
    """
    rows = robot.task_rows(params.task)
    analysis: dict[str, LoopAnalysis] = {}
    gains = []
    if any(r < 3 for r in rows):
        gains.append((params.kp_pos, params.kd_pos))
        analysis["position"] = check_gains(params.kp_pos, params.kd_pos, params.Ts, what="position")
    if any(r >= 3 for r in rows):
        gains.append((params.kp_ori, params.kd_ori))
        analysis["orientation"] = check_gains(params.kp_ori, params.kd_ori, params.Ts, what="orientation")
    if params.joint_control == "robust_independent":
        analysis["joints"] = check_robust_joint(robot, joint_inertia(robot, params), gains, params.Ts, params.scheme)
    return analysis


def joint_inertia(robot: Robot, params: ControllerParams) -> np.ndarray:
    """The j_i of robust joint control, (n,) [kg m^2]: ``params.joint_inertia`` (one number is taken for every
    joint), or when it is None the default of ``robot`` (:func:`~drrac_ctrl.joint.default_joint_inertia`)."""
    j = np.broadcast_to(np.asarray(robot_value(params, "joint_inertia", robot), dtype=float), (robot.n,))
    return j.copy()


def _vector(value, size: int, name: str, required: bool = False) -> np.ndarray:
    """A finite (size,) input; None means zeros unless required."""
    if value is None:
        if required:
            raise ValueError(f"{name} is required")
        return np.zeros(size)
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be {size} finite numbers, got {value!r}")
    return v


class SampledController:
    """The resolved-acceleration controller of one robot, sampled with zero-order hold."""

    def __init__(self, robot: Robot, params: ControllerParams | None = None) -> None:
        self.robot = robot
        self.params = params if params is not None else ControllerParams()
        p = self.params
        rows = robot.task_rows(p.task)
        if p.task == "pose" and not any(r >= 3 for r in rows):
            raise ValueError(f"robot {robot.name!r}: task 'pose' has no orientation rows")
        self.rows = np.array(rows, dtype=int)
        self.position = self.rows < 3  # which task rows are position rows
        self.pos_axes = self.rows[self.position]  # components of r they control
        self.ori_axes = self.rows[~self.position] - 3  # components of omega they control
        self.kp = np.where(self.position, p.kp_pos, p.kp_ori)
        self.kd = np.where(self.position, p.kd_pos, p.kd_ori)
        if p.joint_inertia is not None and np.size(p.joint_inertia) not in (1, robot.n):
            raise ValueError(f"joint_inertia needs one number per joint ({robot.n}), got {np.size(p.joint_inertia)}")
        self.j = joint_inertia(robot, p)
        self.q_centre = joint_limit_centre(robot)  # the posture task's q_c
        self.gain_analysis = check_controller_gains(robot, p)
        self._held: ControllerOutput | None = None
        self._memory = JointMemory.fresh(robot.n)

    @property
    def stateful(self) -> bool:
        """Whether a sample depends on the previous one (robust joint control keeps tau and q')."""
        return self.params.joint_control == "robust_independent"

    def _rho(self, sigma_min: float) -> float:
        p = self.params
        return damping(sigma_min, p.rho_max, p.sigma_0, p.rho_width)

    def sample(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        r_d: np.ndarray,
        quat_d: np.ndarray | None = None,
        v_d: np.ndarray | None = None,
        a_d: np.ndarray | None = None,
        omega_d: np.ndarray | None = None,
        alpha_d: np.ndarray | None = None,
        advance: bool = True,
    ) -> ControllerOutput:
        """Compute one sample from the joint state and the setpoints.

        With robust joint control the sample uses the memory of the previous one and, if ``advance``,
        replaces it with its own (``advance=False`` previews the sample, as during initialization).

        ``q`` [rad] and ``qd`` [rad/s] (n,) are the measured joint angles and velocities. r_d [m], v_d [m/s]
        and a_d [m/s^2] have one entry per position row of the task (2 for the planar arm: x, y; 3 for the
        PUMA); quat_d (w, x, y, z) is the desired orientation, required when the task has orientation
        rows (ignored otherwise), and omega_d [rad/s], alpha_d [rad/s^2] have one entry per orientation row.
        Missing velocity/acceleration setpoints are zero (the step commands of the paper).
        """
        n, p = self.robot.n, self.params
        q = _vector(q, n, "q", required=True)
        qd = _vector(qd, n, "qd", required=True)
        npos, nori = self.pos_axes.size, self.ori_axes.size
        r_d = _vector(r_d, npos, "r_d", required=True)
        T = tool_pose(self.robot, q)
        r, R = T[:3, 3].copy(), T[:3, :3].copy()
        J = jacobian(self.robot, q)[self.rows]
        jdqd = jdot_qd(self.robot, q, qd)[self.rows]

        eps = np.empty(self.rows.size)
        xd_d = np.empty(self.rows.size)
        xdd_d = np.empty(self.rows.size)
        eps_r = r_d - r[self.pos_axes]
        eps[self.position] = eps_r
        xd_d[self.position] = _vector(v_d, npos, "v_d")
        xdd_d[self.position] = _vector(a_d, npos, "a_d")
        ori_err = 0.0
        if nori:
            if quat_d is None:
                raise ValueError(f"task {p.task!r} controls orientation: give quat_d = (w, x, y, z)")
            R_d = quat_to_rot(*_vector(quat_d, 4, "quat_d"))
            eps[~self.position] = orientation_error(R, R_d, p.ori_error)[self.ori_axes]
            xd_d[~self.position] = _vector(omega_d, nori, "omega_d")
            xdd_d[~self.position] = _vector(alpha_d, nori, "alpha_d")
            ori_err = rotation_angle(R, R_d)

        a_star = reference_acceleration(
            J,
            jdqd,
            qd,
            eps,
            self.kp,
            self.kd,
            xdd_d=xdd_d,
            xd_d=xd_d,
            v_max=p.v_max,
            omega_max=p.omega_max,
            position=self.position,
        )
        posture = posture_acceleration(q, qd, self.q_centre, p.kp_posture, p.kd_posture) if p.posture else None
        vref = self._velocity_reference(q, eps, xd_d) if p.scheme == "VRRAC" else None
        qdd, svd, rho = solve(p.scheme, J, a_star, qd, self._rho, p.Ts, posture=posture, vref=vref)
        if self.stateful:
            tau, qdd_est, memory = robust_torque(self.j, p.Ts, self.robot.tau_max, self._memory, qd, qdd)
            if advance:
                self._memory = memory
        else:
            commanded = p.friction and p.friction_sign == "commanded"
            tau = mass_matrix(self.robot, q, armature=p.armature) @ qdd + bias(
                self.robot, q, qd, gravity=p.gravity, friction=p.friction and not commanded
            )
            if commanded:  # a joint the law reverses within the sample is compensated in its new direction
                tau = tau + friction_torque(self.robot, qd, direction=commanded_velocity(qd, qdd, p.Ts))
            qdd_est = np.zeros(n)
        return ControllerOutput(
            tau=tau,
            qdd_cmd=qdd,
            r=r,
            R=R,
            pos_err=float(np.linalg.norm(eps_r)),
            ori_err=ori_err,
            sigma=svd.s.copy(),
            sigma_min=svd.sigma_min,
            rho=rho,
            deg_velocity=svd.components(qd),
            a_star=a_star,
            qdd_est=qdd_est,
        )

    def _velocity_reference(self, q: np.ndarray, eps: np.ndarray, xd_d: np.ndarray) -> VelocityReference:
        """VRRAC's beta and q'_ref (laws.feedback_velocity, lm_damping, step_damping, reference_rate)."""
        p = self.params
        x_fb = feedback_velocity(
            eps, slow_pole(self.kp, self.kd), v_max=p.v_max, omega_max=p.omega_max, position=self.position
        )

        def rate(svd, rho: float) -> np.ndarray:
            h_m = jdot_qd(self.robot, q, svd.Vt[self.rows.size - 1])[self.rows]
            return reference_rate(
                svd, xd_d, x_fb, rho, lm_damping(svd, eps, p.k_mu), step_damping(svd, xd_d + x_fb, h_m, p.Ts)
            )

        return VelocityReference(p.beta, rate)

    @staticmethod
    def sample_index(t: float, Ts: float) -> int | None:
        """k if t = k Ts within :func:`sample_tolerance`, else None."""
        k = round(t / Ts)
        return int(k) if abs(t - k * Ts) <= sample_tolerance(t, Ts) else None

    def step(self, t: float, q: np.ndarray, qd: np.ndarray, r_d: np.ndarray, **setpoints) -> ControllerOutput:
        """Zero-order hold: compute a new sample at t = k Ts, otherwise return the held one.

        ``t`` [s] is the current time; ``q``, ``qd``, ``r_d`` and ``setpoints`` (the keyword arguments) are
        those of :meth:`sample`. Raises ValueError when no sample has been computed yet and t is not a sample
        instant.
        """
        if self.sample_index(t, self.params.Ts) is not None:
            self._held = self.sample(q, qd, r_d, **setpoints)
        elif self._held is None:
            raise ValueError(f"t = {t} is not a sample instant k*Ts (Ts = {self.params.Ts}) and nothing is held yet")
        return self._held

    @property
    def held(self) -> ControllerOutput | None:
        """The output currently held (None before the first sample)."""
        return self._held

    def reset(self) -> None:
        """Forget the held output and the memory (a new run starts with a sample)."""
        self._held = None
        self._memory = JointMemory.fresh(self.robot.n)
