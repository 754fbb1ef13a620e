"""Components in Python: the numpy reference controller and plant, which declare the variables of the
FMUs from the same interface tables (:mod:`drrac_ctrl.interface`), so one flag switches a part between
FMU and reference; and the other parts of a scenario, ideal computed torque and the setpoint source.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from plant.dynamics import forward_dynamics
from plant.kinematics import tool_pose
from plant.parameters import declared
from plant.payload import loaded
from plant.robot import Robot
from plant.simulate import InitialState, PlantOptions, applied_torque, rk4_step

from .. import interface
from ..controller import MAX_STEP_SAMPLES, ControllerParams, SampledController, sample_instants, sample_tolerance
from ..interface import BOOLEAN, ENUMERATION, JOINTS, REAL, Row, Scalar, position_size
from ..schedule import Schedule
from .contract import Component, Port, Variable


class PythonComponent(Component):
    """A component implemented in Python: all values in one float array indexed by value reference."""

    sampled = False

    def __init__(self, name: str):
        self.name = name
        self.variables: dict[str, Variable] = {}
        self._start: list[float] = []
        self._v = np.zeros(0)

    def _declare(
        self,
        name: str,
        causality: str,
        start: float | int | bool | Sequence = 0.0,
        *,
        type: str = REAL,
        size: int | None = None,
        items: tuple[tuple[str, int], ...] = (),
        description: str = "",
        unit: str = "",
    ) -> slice:
        """Declare a scalar (size None) or an array name[1..size]; returns its slice of the value array.

        ``unit`` is spelt as the FMUs spell it ("rad/s2", "N.m", "1").
        """
        first = len(self._start)
        names = [name] if size is None else [f"{name}[{i + 1}]" for i in range(size)]
        starts = list(start) if isinstance(start, (list, tuple, np.ndarray)) else [start] * len(names)
        if len(starts) != len(names):
            raise ValueError(f"{name}: {len(names)} start values needed, got {len(starts)}")
        for n, s in zip(names, starts):
            self.variables[n] = Variable(n, type, causality, len(self._start), s, items, description, unit)
            self._start.append(float(s))
        return slice(first, len(self._start))

    def _declare_interface(self, scalars: Sequence[Scalar]) -> dict[str, slice]:
        """Declare the variables of an interface (:func:`drrac_ctrl.interface.expand`); returns the slice
        of the value array of each row."""
        slots: dict[str, slice] = {}
        for s in scalars:
            vr = len(self._start)
            self.variables[s.name] = Variable(
                s.name,
                s.type,
                s.causality,
                vr,
                s.start,
                tuple((name, value) for name, value, _ in s.items),
                s.description,
                s.unit,
                s.variability,
            )
            self._start.append(0.0 if s.start is None else float(s.start))
            slots[s.row] = slice(slots[s.row].start if s.row in slots else vr, vr + 1)
        return slots

    def _parameters(self, cls: type, slots: dict[str, slice]):
        """An instance of the parameter dataclass ``cls`` from the values of its declared parameters."""
        values = {}
        for f, _ in declared(cls):
            var, value = self.variables.get(f.name), self._v[slots[f.name]]
            if var is None:  # an array
                values[f.name] = value.copy()
            elif var.type == ENUMERATION:
                values[f.name] = var.item_name(int(value[0]))
            else:
                values[f.name] = bool(value[0]) if var.type == BOOLEAN else float(value[0])
        return cls(**values)

    def instantiate(self, start_time: float) -> None:
        self._v = np.array(self._start, dtype=float)

    def read(self, port: Port) -> None:
        port.values[:] = self._v[port.vrs]

    def write(self, port: Port) -> None:
        self._v[port.vrs] = port.values


class ReferenceController(PythonComponent):
    """The numpy :class:`~drrac_ctrl.controller.SampledController` with the controller FMU's variables.

    Its parameters are :class:`~drrac_ctrl.controller.ControllerParams`; each output is the field of that
    name of :class:`~drrac_ctrl.controller.ControllerOutput` (an array padded with zeros).
    """

    sampled = True

    def __init__(self, name: str, robot: Robot, *, starts: bool = True):
        """``name`` of the instance, ``robot`` the robot it is made for; with ``starts`` False the start values
        computed from the robot are NaN (:func:`drrac_ctrl.interface.expand`): a part to count, not to run."""
        super().__init__(name)
        self.robot = robot
        self._at = self._declare_interface(interface.variables("controller", robot, starts=starts))
        self._outputs = [row.name for row in interface.CONTROLLER if row.causality == "output"]
        self.controller: SampledController | None = None

    def exit_initialization_mode(self) -> None:
        self.controller = SampledController(self.robot, self._parameters(ControllerParams, self._at))
        self._publish(advance=False)  # sample 0 from the initial inputs, previewed, as the FMU does

    def instantiate(self, start_time: float) -> None:
        super().instantiate(start_time)
        self._t0 = start_time

    def do_step(self, t: float, h: float) -> None:
        """The FMU's contract: the samples in [t, t + h) from the inputs held since t, the last one shown; each in
        turn when the controller remembers the previous one (robust joint control), else only the last."""
        Ts = self.controller.params.Ts
        ks = sample_instants(t, h, Ts, self._t0)
        if not ks:
            return
        strict = self._v[self._at["strict_sampling"]][0]
        if strict and (len(ks) > 1 or abs(t - (self._t0 + ks[0] * Ts)) > sample_tolerance(t, Ts)):
            raise ValueError(
                f"the step from t = {t:.12g} to {t + h:.12g} holds its inputs into the sample instant "
                f"{self._t0 + ks[-1] * Ts:.12g} (strict_sampling = true); use steps that divide Ts = {Ts:g}"
            )
        if not self.controller.stateful:
            self._publish()
            return
        if len(ks) > MAX_STEP_SAMPLES:
            raise ValueError(
                f"the step from t = {t:.12g} to {t + h:.12g} holds its inputs into {len(ks)} sample "
                f"instants; robust joint control computes each in turn, at most {MAX_STEP_SAMPLES} in one "
                f"step: use steps of at most {MAX_STEP_SAMPLES * Ts:.12g} s"
            )
        for _ in ks:
            self._publish()

    def _publish(self, advance: bool = True) -> None:
        """One sample from the current inputs into the outputs (see SampledController.sample for ``advance``)."""
        v, at, ctrl = self._v, self._at, self.controller
        pos, ori = ctrl.pos_axes, ctrl.ori_axes
        out = ctrl.sample(
            v[at["q"]],
            v[at["qd"]],
            v[at["r_d"]][pos],
            v_d=v[at["v_d"]][pos],
            a_d=v[at["a_d"]][pos],
            quat_d=v[at["quat_d"]] if "quat_d" in at else None,
            omega_d=v[at["omega_d"]][ori],
            alpha_d=v[at["alpha_d"]][ori],
            advance=advance,
        )
        for name in self._outputs:
            value = np.atleast_1d(getattr(out, name))
            slot = v[at[name]]
            slot[: value.size] = value
            slot[value.size :] = 0.0


class ReferencePlant(PythonComponent):
    """The numpy plant, eq. (3) under fixed-step RK4 (:func:`plant.simulate.rk4_step`), with the plant FMU's
    variables; its parameters are :class:`~plant.simulate.InitialState` and :class:`~plant.simulate.PlantOptions`.
    ``der(qd)`` is computed when read, as the FMU's is: from the state and the torque input held then."""

    sampled = False

    def __init__(self, name: str, robot: Robot, *, starts: bool = True):
        """``name`` of the instance, ``robot`` the robot it is made for; with ``starts`` False the start values
        computed from the robot are NaN (:func:`drrac_ctrl.interface.expand`): a part to count, not to run."""
        super().__init__(name)
        self.robot = robot
        self._at = self._declare_interface(interface.variables("plant", robot, starts=starts))
        derivative = self._at["der(qd)"]
        self._derivative_vrs = set(range(derivative.start, derivative.stop))
        self.opts: PlantOptions | None = None

    def port(self, variables: Sequence[Variable]) -> Port:
        port = super().port(variables)
        port.reads_derivative = any(v.vr in self._derivative_vrs for v in variables)
        return port

    def instantiate(self, start_time: float) -> None:
        super().instantiate(start_time)
        self.opts = None

    def exit_initialization_mode(self) -> None:
        try:
            self.opts = self._parameters(PlantOptions, self._at)
            start = self._parameters(InitialState, self._at)
        except ValueError as e:
            raise ValueError(f"plant {self.name!r}: {e}") from None
        self.q, self.qd = np.array(start.q0, dtype=float), np.array(start.qd0, dtype=float)
        self._publish(False)

    def _publish(self, saturated: bool) -> None:
        v, at = self._v, self._at
        v[at["q"]] = self.q
        v[at["qd"]] = self.qd
        v[at["r"]] = tool_pose(self.robot, self.q)[:3, 3]
        v[at["saturated"]] = float(saturated)

    def read(self, port: Port) -> None:
        if getattr(port, "reads_derivative", False) and self.opts is not None:
            o = self.opts
            tau, _ = applied_torque(self.robot, self._v[self._at["tau"]], o)
            self._v[self._at["der(qd)"]] = forward_dynamics(
                loaded(self.robot, o), self.q, self.qd, tau, gravity=o.gravity, friction=o.friction, armature=o.armature
            )
        super().read(port)

    def do_step(self, t: float, h: float) -> None:
        self.q, self.qd, saturated = rk4_step(self.robot, self.q, self.qd, self._v[self._at["tau"]], h, opts=self.opts)
        self._publish(saturated)


_IDEAL = ("q0", "qd0", "q", "qd", "r")  # the plant FMU's variables the ideal plant has too
_COMMAND = Row(
    "qdd",
    REAL,
    "input",
    "continuous",
    "commanded acceleration q''* of joint {i}, held over a step",
    "",
    JOINTS,
    "rad/s2",
    0.0,
)


class IdealPlant(PythonComponent):
    """Ideal computed torque, eq. (5): q'' = q''* of the controller, held over each step and integrated exactly.

    The assumption of the paper's two-link simulations (Section 3.3): q += q' h + q''* h^2 / 2,
    q' += q''* h. It takes the controller's ``qdd_cmd`` (input ``qdd``) instead of a torque.
    """

    sampled = False

    def __init__(self, name: str, robot: Robot):
        super().__init__(name)
        self.robot = robot
        rows = [row for row in interface.PLANT if row.name in _IDEAL]
        self._at = self._declare_interface(interface.expand([*rows, _COMMAND], robot))

    def exit_initialization_mode(self) -> None:
        v, at = self._v, self._at
        v[at["q"]], v[at["qd"]] = v[at["q0"]], v[at["qd0"]]
        v[at["r"]] = tool_pose(self.robot, v[at["q"]])[:3, 3]

    def do_step(self, t: float, h: float) -> None:
        v, at = self._v, self._at
        qdd = v[at["qdd"]]
        v[at["q"]] = v[at["q"]] + v[at["qd"]] * h + 0.5 * h * h * qdd
        v[at["qd"]] = v[at["qd"]] + h * qdd
        v[at["r"]] = tool_pose(self.robot, v[at["q"]])[:3, 3]


_SETPOINTS = ("r_d", "v_d", "a_d", "quat_d", "omega_d", "alpha_d")  # the controller inputs a Schedule gives


class SetpointSource(PythonComponent):
    """A :class:`~drrac_ctrl.schedule.Schedule` as a sampled component whose outputs are the controller's
    setpoint inputs."""

    sampled = True

    def __init__(self, name: str, schedule: Schedule, robot: Robot):
        super().__init__(name)
        self.schedule = schedule
        k = position_size(robot)
        if schedule.size != k:
            raise ValueError(f"setpoint has {schedule.size} position components, robot {robot.name!r} needs {k}")
        rows = [
            dataclasses.replace(row, causality="output", variability="discrete")
            for row in interface.CONTROLLER
            if row.name in _SETPOINTS
        ]
        self._at = self._declare_interface(interface.expand(rows, robot))

    def do_step(self, t: float, h: float) -> None:
        sp = self.schedule.at(t)
        v, at = self._v, self._at
        v[at["r_d"]], v[at["v_d"]], v[at["a_d"]] = sp.r, sp.v, sp.a
        if "quat_d" in at:
            v[at["quat_d"]] = sp.quat
