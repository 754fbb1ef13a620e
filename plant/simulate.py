"""Reference plant: q'' = M(q)^-1 (tau_applied - f(q, q')) (paper eq. 3) under fixed-step classical RK4.

This is the definition the plant FMU is tested against: the input torque is clipped at +-tau_max when
saturation is on and held constant over the communication step H, which is split into
ceil(H / h_int) equal RK4 substeps. A payload of the options is carried by the last link
(:func:`plant.payload.loaded`): the plant then differs from the robot description that a controller's model
is made from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dynamics import StateDiverged, forward_dynamics
from .parameters import parameter, validate
from .payload import check_inertia, loaded
from .robot import Robot


@dataclass(frozen=True)
class PlantOptions:
    """Which effects the plant model includes, the step of its integrator and a payload at the tool (the plant
    FMU's options)."""

    gravity: bool = parameter(True, "the plant includes gravity")
    friction: bool = parameter(True, "the plant includes friction")
    armature: bool = parameter(True, "the plant includes the motor armature")
    saturation: bool = parameter(True, "clip the torque at +-tau_max of the robot description")
    h_int: float = parameter(
        1e-3,
        "internal RK4 step (Co-Simulation); a communication step H takes ceil(H/h_int) equal substeps",
        unit="s",
        min=0.0,
        min_open=True,
    )
    payload_mass: float = parameter(0.0, "mass of a payload carried by the last link (0: none)", unit="kg", min=0.0)
    payload_com: tuple = parameter(
        (0.0, 0.0, 0.0), "centre of mass of the payload from the tool point, last link frame, {axis}", unit="m", size=3
    )
    payload_inertia: tuple = parameter(
        (0.0,) * 6,
        "inertia of the payload about its centre of mass, last link frame: "
        "Ixx, Iyy, Izz, Ixy, Iyz, Ixz, entry {i} (0: a point mass)",
        unit="kg.m2",
        size=6,
    )

    def __post_init__(self) -> None:
        validate(self)
        problem = check_inertia(self.payload_inertia)
        if problem:
            raise ValueError(f"PlantOptions.payload_inertia: {problem}, got {[float(x) for x in self.payload_inertia]}")


@dataclass(frozen=True)
class InitialState:
    """The plant's state at the start time: a number for every joint, or one per joint."""

    q0: float | np.ndarray = parameter(0.0, "initial angle of joint {i}", unit="rad", per_joint=True)
    qd0: float | np.ndarray = parameter(0.0, "initial velocity of joint {i}", unit="rad/s", per_joint=True)

    def __post_init__(self) -> None:
        validate(self)


def applied_torque(robot: Robot, tau: np.ndarray, opts: PlantOptions) -> tuple[np.ndarray, bool]:
    """The torque (n,) [N m] the actuators deliver for the commanded ``tau`` (n,) [N m], and whether any joint was
    clipped: at ``robot``'s tau_max when ``opts.saturation`` is on, else ``tau`` as it is."""
    tau = np.asarray(tau, dtype=float)
    if not opts.saturation:
        return tau, False
    limit = robot.tau_max
    clipped = np.clip(tau, -limit, limit)
    return clipped, bool(np.any(clipped != tau))


def substeps(H: float, h_int: float) -> int:
    """Number of equal RK4 substeps in a communication step H: ceil(H / h_int), robust to rounding of H/h_int."""
    if not (H > 0 and h_int > 0):
        raise ValueError(f"step sizes must be > 0, got H = {H}, h_int = {h_int}")
    return max(1, math.ceil(H / h_int - 1e-9))


def rk4_step(
    robot: Robot,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    H: float,
    h_int: float | None = None,
    opts: PlantOptions = PlantOptions(),
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Advance (q, q') of eq. (3) over one communication step with the torque held; returns (q, q', saturated)
    at its end, saturated True when the torque was clipped (:func:`applied_torque`).

    Parameters
    ----------
    robot
        The arm as described; the plant carries the payload of ``opts`` as well (:func:`~plant.payload.loaded`).
    q, qd
        Joint angles [rad] and velocities [rad/s] at the start of the step, each (n,).
    tau
        Commanded joint torques [N m], (n,).
    H
        The communication step [s], > 0.
    h_int
        Longest RK4 substep [s]: H is split into ceil(H / h_int) equal substeps (:func:`substeps`); None takes
        ``opts.h_int``.
    opts
        The effects the plant includes (gravity, friction, armature, torque saturation) and its payload.

    Raises :class:`~plant.dynamics.StateDiverged` when the state stops being finite within the step.
    """
    tau_a, saturated = applied_torque(robot, tau, opts)
    robot = loaded(robot, opts)
    steps = substeps(H, opts.h_int if h_int is None else h_int)
    h = H / steps

    def qdd(q_: np.ndarray, qd_: np.ndarray) -> np.ndarray:
        return forward_dynamics(
            robot, q_, qd_, tau_a, gravity=opts.gravity, friction=opts.friction, armature=opts.armature
        )

    q, qd = np.array(q, dtype=float), np.array(qd, dtype=float)
    for _ in range(steps):
        # A diverging state overflows on the way; the finiteness checks below report it, not numpy's warnings.
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                k1q, k1v = qd, qdd(q, qd)
                k2q, k2v = qd + 0.5 * h * k1v, qdd(q + 0.5 * h * k1q, qd + 0.5 * h * k1v)
                k3q, k3v = qd + 0.5 * h * k2v, qdd(q + 0.5 * h * k2q, qd + 0.5 * h * k2v)
                k4q, k4v = qd + h * k3v, qdd(q + h * k3q, qd + h * k3v)
                q_next = q + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
                qd_next = qd + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        except StateDiverged:  # a stage left the finite numbers
            raise StateDiverged(_diverged(q, qd, tau_a)) from None
        if not (np.all(np.isfinite(q_next)) and np.all(np.isfinite(qd_next))):
            raise StateDiverged(_diverged(q, qd, tau_a))
        q, qd = q_next, qd_next
    return q, qd, saturated


def _diverged(q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> str:
    return (
        f"the state diverged (max |qd| = {np.max(np.abs(qd)):.3g} rad/s, max |tau| = {np.max(np.abs(tau)):.3g} "
        "N m at the start of an RK4 substep, not finite after it): the torque input or the loop is unstable"
    )
