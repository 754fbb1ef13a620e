"""Setpoint schedules: step commands (as in all of the paper's experiments, Section 5) and Cartesian paths.

A schedule gives the desired position r_d(t) of the controlled point with its derivatives v_d(t) and
a_d(t) (the feed-forward terms of eq. 6), and a constant desired orientation (quaternion w, x, y, z,
omega_d = alpha_d = 0). Paths run from ``start`` to ``target`` between t0 and t0 + duration:

* ``step``: r_d jumps from start to target at t0 (v_d = a_d = 0);
* ``line``: a straight line at constant speed (v_d constant, a_d = 0; the speed jumps at both ends);
* ``min_jerk``: the same line with the minimum-jerk timing s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,
  which starts and ends at rest with zero acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

KINDS: tuple[str, ...] = ("step", "line", "min_jerk")


@dataclass(frozen=True)
class Setpoint:
    """The desired motion at one instant."""

    r: np.ndarray
    v: np.ndarray
    a: np.ndarray
    quat: np.ndarray  # (w, x, y, z)


@dataclass(frozen=True)
class Schedule:
    """A setpoint history r_d(t), v_d(t), a_d(t) with a constant desired orientation."""

    kind: str
    target: np.ndarray
    start: np.ndarray | None = None  # needed by "line" and "min_jerk"; the value before t0 for "step"
    t0: float = 0.0
    duration: float = 0.0
    quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown setpoint kind {self.kind!r}; choose one of {KINDS}")
        target = np.asarray(self.target, dtype=float).reshape(-1)
        if not np.all(np.isfinite(target)):
            raise ValueError(f"setpoint target must be finite numbers, got {self.target!r}")
        object.__setattr__(self, "target", target)
        if self.start is not None:
            start = np.asarray(self.start, dtype=float).reshape(-1)
            if start.shape != target.shape or not np.all(np.isfinite(start)):
                raise ValueError(f"setpoint start {self.start!r} must be {target.size} finite numbers like the target")
            object.__setattr__(self, "start", start)
        if self.kind != "step":
            if self.start is None:
                raise ValueError(f"a {self.kind!r} setpoint needs a start position")
            if not self.duration > 0.0:
                raise ValueError(f"a {self.kind!r} setpoint needs a duration > 0 s, got {self.duration}")
        quat = np.asarray(self.quat, dtype=float).reshape(-1)
        if quat.shape != (4,) or not np.isfinite(quat).all() or np.linalg.norm(quat) == 0.0:
            raise ValueError(f"desired orientation must be a non-zero quaternion (w, x, y, z), got {self.quat!r}")
        object.__setattr__(self, "quat", quat / np.linalg.norm(quat))

    @property
    def size(self) -> int:
        """Number of position components (2 for the planar arm, 3 for the PUMA)."""
        return self.target.size

    @property
    def is_constant(self) -> bool:
        """True for a step at t0 <= 0: the setpoint is the target over the whole run."""
        return self.kind == "step" and self.t0 <= 0.0

    def at(self, t: float) -> Setpoint:
        """The setpoint at time t."""
        zero = np.zeros(self.size)
        if self.kind == "step":
            before = t < self.t0 and self.start is not None
            return Setpoint((self.start if before else self.target).copy(), zero, zero.copy(), self.quat.copy())
        tau = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        inside = 0.0 < tau < 1.0
        if self.kind == "line":
            s, sd, sdd = tau, (1.0 / self.duration if inside else 0.0), 0.0
        else:
            s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
            sd = 30.0 * tau**2 * (1.0 - tau) ** 2 / self.duration
            sdd = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / self.duration**2
        d = self.target - self.start
        return Setpoint(self.start + s * d, sd * d, sdd * d, self.quat.copy())
