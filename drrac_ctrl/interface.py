"""The FMUs' interfaces as data: one table per FMU kind, :data:`CONTROLLER` and :data:`PLANT`.

A table is a list of :class:`Row`, a scalar or an array variable: type, causality, variability, size
(symbolic: joints, position rows, the largest task's rows, or a number), unit, description, start,
range, enumeration items, and where the value lives in the C instance struct ``drm_model``
(fmu_src/model/controller.h, plant.h). The parameters are not typed here but read from their
declarations: the controller's from :class:`~drrac_ctrl.controller.ControllerParams`, the plant's from
:class:`~plant.simulate.InitialState` and :class:`~plant.simulate.PlantOptions`.

Everything else is made from these tables for a robot (:func:`variables`): each FMU's
modelDescription.xml, its C variable table and the C parameter structs of the core (``drrac_ctrl.fmu``),
the variables of the reference components (``drrac_ctrl.components``) and the README's interface
section (``python -m drrac_ctrl.fmu.readme``). Value reference = position in the expanded list.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from plant.parameters import Choices, declared
from plant.robot import Robot
from plant.simulate import InitialState, PlantOptions

from .controller import ControllerParams

REAL, INTEGER, BOOLEAN, ENUMERATION = "Real", "Integer", "Boolean", "Enumeration"
# Symbolic sizes of array variables.
JOINTS = "n"  # one per joint
POSITION = "k"  # the position rows x, y, z up to the highest one a task uses (2 for the planar arm)
ROWS = "m"  # the rows of the robot's largest task
# The members of the C type drc_model_opts (core/dynamics.h), the model terms of the computed torque and
# of the plant: in the C parameter structs they form its member `model`.
MODEL_OPTIONS: tuple[str, ...] = ("gravity", "friction", "armature")
VENDOR_TOOL = "drrac"  # the Tool name of this project's VendorAnnotations in modelDescription.xml

UNITS: dict[str, dict[str, int]] = {  # unit -> SI base-unit exponents (modelDescription.xml UnitDefinitions)
    "1": {},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
}


def position_size(robot: Robot) -> int:
    """Size of r_d, v_d and a_d for ``robot``: entry k is task row k (x, y, z), up to the highest position row
    any of its tasks uses (0 if none has position rows)."""
    rows = [r for rows in robot.tasks.values() for r in rows if r < 3]
    return max(rows) + 1 if rows else 0


def has_orientation(robot: Robot) -> bool:
    """Whether some task of ``robot`` controls orientation rows (then the controller takes quat_d)."""
    return any(r >= 3 for rows in robot.tasks.values() for r in rows)


def sigma_size(robot: Robot) -> int:
    """Number of singular values reported: the rows of the robot's largest task."""
    return max(len(rows) for rows in robot.tasks.values())


def robot_tasks(robot: Robot) -> Choices:
    """The controller's Task enumeration: the robot description's [tasks] in order."""
    return Choices({name: f"Jacobian rows {list(rows)} of [v; omega]" for name, rows in robot.tasks.items()})


def size_of(size: int | str | None, robot: Robot) -> int | None:
    """The number of elements of a symbolic size for ``robot`` (None: a scalar)."""
    if size is None or isinstance(size, int):
        return size
    return {JOINTS: robot.n, POSITION: position_size(robot), ROWS: sigma_size(robot)}[size]


@dataclass(frozen=True)
class Row:
    """One variable of an FMU interface, a scalar or an array ``name[1..size]``."""

    name: str
    type: str  # REAL, INTEGER, BOOLEAN or ENUMERATION
    causality: str  # "input", "output", "parameter" or "local"
    variability: str  # "continuous", "discrete" or "fixed"
    description: str  # of an array element: "{i}" its number, "{axis}" its axis (x, y, z; w, x, y, z)
    c_field: str  # member designator in struct drm_model (of the array for an array)
    size: int | str | None = None  # None: scalar; a number or JOINTS, POSITION, ROWS
    unit: str = ""
    start: float | int | bool | str | tuple | Callable[[Robot], Sequence[float]] | None = None  # a tuple: one
    # per element; an item name; a function: the elements for the robot
    min: float | None = None  # valid range, enforced by the FMU's setters
    min_open: bool = False
    max: float | None = None
    items: Choices | Callable[[Robot], Choices] | None = None  # of an enumeration (or per robot)
    derivative_of: str | None = None  # the row this one is the time derivative of, element by element
    depends: tuple[str, ...] | None = None  # ModelStructure: rows ("q") or the same element ("q[i]")
    present: Callable[[Robot], bool] | None = None  # only for robots where this holds
    element: str | None = None  # name of element i if not "name[i]", e.g. "der(qd[{i}])"

    @property
    def declared_type(self) -> str | None:
        """The FMI type of an enumeration: the name in CamelCase (ori_error -> OriError)."""
        return "".join(w.capitalize() for w in self.name.split("_")) if self.type == ENUMERATION else None

    def element_name(self, i: int) -> str:
        """The FMI name of element i (from 0)."""
        return (self.element or "{name}[{i}]").format(name=self.name, i=i + 1)


@dataclass(frozen=True)
class Scalar:
    """One FMI ScalarVariable: a row's element for a robot (value reference = position in its list)."""

    name: str
    row: str  # the name of its row
    type: str
    causality: str
    variability: str
    description: str
    c_field: str  # member designator in struct drm_model, e.g. "in.q[0]"
    unit: str
    start: float | int | bool | None
    min: float | None
    min_open: bool
    max: float | None
    declared_type: str | None
    items: tuple[tuple[str, int, str], ...]  # enumeration items (name, value, description)
    derivative_of: str | None  # the name of the state this is the derivative of
    depends: tuple[str, ...] | None  # names of the variables an output depends on (None: all)


def parameter_rows(
    cls: type, c_field: Callable[[str], str], *, items: dict[str, Callable[[Robot], Choices]] | None = None
) -> list[Row]:
    """The rows of the parameters the dataclass ``cls`` declares (:func:`plant.parameters.parameter`), in order.

    ``c_field`` maps a parameter's name to its member designator in struct drm_model (e.g. "p.kp_pos").

    The kind follows the default: str an Enumeration of the declared items (or of ``items[name]``, per
    robot), bool a Boolean, a number a Real (one per joint, or an array of the declared size, if declared
    so); a default None takes its start values from the declared ``robot_default``.
    """
    rows = []
    for f, spec in declared(cls):
        kind = ENUMERATION if isinstance(f.default, str) else BOOLEAN if isinstance(f.default, bool) else REAL
        start = (
            spec.robot_default if f.default is None else tuple(f.default) if isinstance(f.default, tuple) else f.default
        )
        rows.append(
            Row(
                f.name,
                kind,
                "parameter",
                "fixed",
                spec.description,
                c_field(f.name),
                size=JOINTS if spec.per_joint else spec.size,
                unit=spec.unit,
                start=start,
                min=spec.min,
                min_open=spec.min_open,
                max=spec.max,
                items=(items or {}).get(f.name, spec.items),
            )
        )
    return rows


def _in(name: str, description: str, size: int | str, unit: str, start: float | tuple = 0.0, **kw) -> Row:
    return Row(name, REAL, "input", "continuous", description, f"in.{name}", size, unit, start, **kw)


def _out(name: str, description: str, unit: str, size: int | str | None = None) -> Row:
    return Row(name, REAL, "output", "discrete", description, f"out.{name}", size, unit, depends=())


def _controller_field(name: str) -> str:
    if name == "task":  # the FMI value; the core's p.task (an index into the robot's tasks) follows from it
        return "task"
    return f"p.model.{name}" if name in MODEL_OPTIONS else f"p.{name}"


_CONTROLLER_PARAMETERS = parameter_rows(ControllerParams, _controller_field, items={"task": robot_tasks})
_STRICT_SAMPLING = Row(
    "strict_sampling",
    BOOLEAN,
    "parameter",
    "fixed",
    "refuse a communication step that does not start at the "
    "sample instant it contains (steps must then divide Ts); off: a step holds its inputs into every sample "
    "instant it contains",
    "strict_sampling",
    start=False,
)

#: The controller FMU (DRRAC_<Robot>.fmu), a sampled Co-Simulation FMU.
CONTROLLER: list[Row] = [
    _in("q", "measured angle of joint {i}", JOINTS, "rad"),
    _in("qd", "measured velocity of joint {i}", JOINTS, "rad/s"),
    _in("r_d", "desired position of the controlled point, base {axis}", POSITION, "m"),
    _in(
        "quat_d",
        "desired orientation, unit quaternion (w, x, y, z), entry {axis}; used by tasks with orientation rows",
        4,
        "1",
        (1.0, 0.0, 0.0, 0.0),
        present=has_orientation,
    ),
    _in("v_d", "desired velocity of the controlled point, base {axis}", POSITION, "m/s"),
    _in("a_d", "desired acceleration of the controlled point, base {axis}", POSITION, "m/s2"),
    _in("omega_d", "desired angular velocity, base {axis} (orientation rows only)", 3, "rad/s"),
    _in("alpha_d", "desired angular acceleration, base {axis} (orientation rows only)", 3, "rad/s2"),
    *[row for row in _CONTROLLER_PARAMETERS if row.name not in MODEL_OPTIONS],
    _STRICT_SAMPLING,
    *[row for row in _CONTROLLER_PARAMETERS if row.name in MODEL_OPTIONS],
    _out("tau", "torque command of joint {i} (computed torque, eq. 4, or robust joint control)", "N.m", JOINTS),
    _out("qdd_cmd", "commanded acceleration q''* of joint {i}", "rad/s2", JOINTS),
    _out(
        "qdd_est",
        "robust joint control: the acceleration of joint {i} over the last sampling period, "
        "(q'(k) - q'(k-1))/Ts (0 at the first sample and with computed torque)",
        "rad/s2",
        JOINTS,
    ),
    _out("r", "controlled point at the last sample, base {axis}", "m", 3),
    _out("pos_err", "|r_d - r| over the task's position rows", "m"),
    _out("ori_err", "rotation angle theta of R_d R^T (0 without orientation rows)", "rad"),
    _out("sigma_min", "smallest singular value of the task Jacobian", "1"),
    _out("rho", "damping the law used, rho(sigma_min) of eq. (28); 0 for RAC", "1"),
    _out("sigma", "singular value {i} of the task Jacobian, descending (0 beyond the task's rows)", "1", ROWS),
]


def _plant_field(name: str) -> str:
    if name in ("q0", "qd0"):
        return name
    return f"p.model.{name}" if name in MODEL_OPTIONS else f"p.{name}"


_STATE = dict(causality="output", variability="continuous", type=REAL)
#: The plant FMU (<Robot>.fmu): Co-Simulation (the core's RK4) and Model Exchange with states q, qd.
PLANT: list[Row] = [
    Row("tau", REAL, "input", "continuous", "torque command of joint {i}, held over a step", "tau", JOINTS, "N.m", 0.0),
    Row("q", description="angle of joint {i}", c_field="q", size=JOINTS, unit="rad", depends=("q[i]",), **_STATE),
    Row(
        "qd",
        description="velocity of joint {i}",
        c_field="qd",
        size=JOINTS,
        unit="rad/s",
        derivative_of="q",
        depends=("qd[i]",),
        **_STATE,
    ),
    Row(
        "r", description="controlled point (tool), base {axis}", c_field="r", size=3, unit="m", depends=("q",), **_STATE
    ),
    Row(
        "saturated",
        BOOLEAN,
        "output",
        "discrete",
        "torque saturation was active (Co-Simulation: in the last "
        "step; Model Exchange: the saturation mode, which changes at events only)",
        "saturated",
        depends=("tau",),
    ),
    *parameter_rows(InitialState, _plant_field),
    *parameter_rows(PlantOptions, _plant_field),
    Row(
        "der(qd)",
        REAL,
        "local",
        "continuous",
        "acceleration of joint {i}",
        "qdd",
        JOINTS,
        "rad/s2",
        derivative_of="qd",
        element="der(qd[{i}])",
    ),
]

TABLES: dict[str, list[Row]] = {"controller": CONTROLLER, "plant": PLANT}


def _axis(i: int, size: int) -> str:
    return ("wxyz" if size == 4 else "xyz")[i] if i < (4 if size == 4 else 3) else str(i + 1)


def expand(rows: Sequence[Row], robot: Robot, *, starts: bool = True) -> list[Scalar]:
    """The scalar variables of ``rows`` for ``robot``, in order. With ``starts`` False the start values a row
    computes from the robot (a ``robot_default``: the joint inertias take half a second) are NaN, for counting
    variables."""
    present = [row for row in rows if row.present is None or row.present(robot)]
    by_name = {row.name: row for row in present}

    def elements(row: Row) -> list[int | None]:
        size = size_of(row.size, robot)
        return [None] if size is None else list(range(size))

    def name(row: Row, i: int | None) -> str:
        return row.name if i is None else row.element_name(i)

    def depends(row: Row, i: int | None) -> tuple[str, ...] | None:
        if row.depends is None:
            return None
        names: list[str] = []
        for d in row.depends:
            if d.endswith("[i]"):  # the same element of another row
                names.append(name(by_name[d[:-3]], i))
            else:
                names += [name(by_name[d], j) for j in elements(by_name[d])]
        return tuple(names)

    out = []
    for row in present:
        items = row.items(robot) if callable(row.items) else row.items
        size = size_of(row.size, robot)
        if callable(row.start):
            values = tuple(float(x) for x in row.start(robot)) if starts else (math.nan,) * (size or 1)
        else:
            values = row.start
        for i in elements(row):
            start = values[i] if isinstance(values, tuple) else values
            lo, hi = row.min, row.max
            if items is not None:  # values 1..len(items); a default item the robot lacks starts at 1
                start = items.index(start) + 1 if start in items else 1
                lo, hi = 1, len(items)
            out.append(
                Scalar(
                    name=name(row, i),
                    row=row.name,
                    type=row.type,
                    causality=row.causality,
                    variability=row.variability,
                    description=row.description if i is None else row.description.format(i=i + 1, axis=_axis(i, size)),
                    c_field=row.c_field if i is None else f"{row.c_field}[{i}]",
                    unit=row.unit,
                    start=start,
                    min=lo,
                    min_open=row.min_open,
                    max=hi,
                    declared_type=row.declared_type,
                    items=tuple(
                        (n, k + 1, getattr(items, "descriptions", {}).get(n, "")) for k, n in enumerate(items or ())
                    ),
                    derivative_of=None if row.derivative_of is None else name(by_name[row.derivative_of], i),
                    depends=depends(row, i),
                )
            )
    return out


def variables(kind: str, robot: Robot, *, starts: bool = True) -> list[Scalar]:
    """The interface of the ``kind`` ("controller" or "plant") FMU of ``robot``; ``starts`` as in :func:`expand`."""
    return expand(TABLES[kind], robot, starts=starts)
