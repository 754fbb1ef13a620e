"""A payload at the tool: a mass with its centre of mass and inertia, carried by the last link.

The plant is the robot description with the payload merged into its last link (:func:`with_payload`), so
that a controller whose model is the description alone does not know it, as with a real arm. The merge is
exact for a rigid payload: masses add, the centre of mass is the mass-weighted mean, and the inertias about
the new centre of mass add by the parallel-axis theorem (I + m (|d|^2 E - d d^T) for a body whose centre of
mass lies at d from it). The plant FMU does the same at initialisation (fmu_src/core/plant.c).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .robot import Robot


def inertia_matrix(inertia) -> np.ndarray:
    """The symmetric 3 x 3 tensor of ``inertia``, the six numbers [Ixx, Iyy, Izz, Ixy, Iyz, Ixz] (the order of the
    robot files), in their unit (kg m^2)."""
    ixx, iyy, izz, ixy, iyz, ixz = np.asarray(inertia, dtype=float)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def check_inertia(inertia) -> str | None:
    """None if [Ixx, Iyy, Izz, Ixy, Iyz, Ixz] is an inertia tensor (positive semi-definite), else what is wrong.

    The test is that of the plant FMU: every principal minor >= 0 (the three moments, the three 2 x 2 minors,
    the determinant), within a rounding tolerance of the tensor's size.
    """
    I = inertia_matrix(inertia)
    scale = float(np.max(np.abs(I)))
    minors = [
        I[0, 0],
        I[1, 1],
        I[2, 2],
        I[0, 0] * I[1, 1] - I[0, 1] ** 2,
        I[1, 1] * I[2, 2] - I[1, 2] ** 2,
        I[0, 0] * I[2, 2] - I[0, 2] ** 2,
        np.linalg.det(I),
    ]
    if any(x < -1e-12 * scale**degree for x, degree in zip(minors, (1, 1, 1, 2, 2, 2, 3))):
        return "not an inertia tensor (not positive semi-definite)"
    return None


def _spread(m: float, d: np.ndarray) -> np.ndarray:
    """The inertia of a point mass m at d about the origin: m (|d|^2 E - d d^T)."""
    return m * (float(d @ d) * np.eye(3) - np.outer(d, d))


def with_payload(robot: Robot, mass: float, com=(0.0, 0.0, 0.0), inertia=(0.0,) * 6) -> Robot:
    """``robot`` carrying a payload of ``mass`` [kg] whose centre of mass lies at ``com`` from the tool point
    (last link frame, m), with ``inertia`` [Ixx, Iyy, Izz, Ixy, Iyz, Ixz] about it (kg m^2, last link frame)."""
    last = robot.links[-1]
    c = robot.tool + np.asarray(com, dtype=float)
    total = last.m + mass
    r = (last.m * last.r + mass * c) / total if total > 0.0 else last.r.copy()
    I = last.I + _spread(last.m, last.r - r) + inertia_matrix(inertia) + _spread(mass, c - r)
    link = dataclasses.replace(last, m=total, r=r, I=I)
    return dataclasses.replace(robot, links=robot.links[:-1] + (link,))


def loaded(robot: Robot, opts) -> Robot:
    """The plant's robot for :class:`~plant.simulate.PlantOptions` ``opts``: with its payload, or as it is."""
    if opts.payload_mass == 0.0 and not np.any(np.asarray(opts.payload_inertia)):
        return robot
    return with_payload(robot, opts.payload_mass, opts.payload_com, opts.payload_inertia)
