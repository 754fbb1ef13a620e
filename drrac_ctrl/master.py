"""Fixed-step co-simulation master for FMUs (through FMPy) and the reference components.

    m = Master()
    m.add_fmu("controller", "DRRAC_Puma560.fmu")   # a sampled component: its FMU says so
    m.add_fmu("plant", "Puma560.fmu")
    m.connect("plant.q", "controller.q")           # arrays connect as a whole: q[1..n]
    m.connect("plant.qd", "controller.qd")
    m.connect("controller.tau", "plant.tau")
    m.set("controller", scheme="DARAC", Ts=0.003, r_d=[0.15, -0.15, 0.8])
    m.set("plant", q0=q0)
    m.record("controller.pos_err", "plant.q")
    result = m.run(stop_time=4.0, step_size=0.003)  # numpy structured array: time, controller.pos_err, plant.q[1], ...

Ordering. ``"gauss-seidel"`` (default) steps the components in the order they were added, each reading
the outputs its inputs are connected to as they are at that moment. With the order setpoint, controller,
plant this is the sampled-control semantics of the project: the plant's outputs at t_k feed the controller,
which computes sample k, whose torque drives the plant over [t_k, t_k + h). ``"jacobi"`` gives every
component the outputs of the previous communication point (what FMPy's SSP simulator does); connected
inputs then start from the outputs after initialisation (``initial_inputs="outputs"``), from zero
(``"zero"``, as FMPy's SSP simulator does), or from the outputs after initialisation once those have been
passed along every connection in initialisation mode, one round per component (``"iterated"``, as OSP
libcosim's fixed-step algorithm does): then the controller's first torque is computed from the plant's
start instead of from the controller's own input start values.

Recording. Row k belongs to t_k = start + k h. A sampled component's outputs are taken after its step at
t_k (the values it holds over [t_k, t_k + h)); a continuous component's outputs before it (its state at
t_k); recorded inputs and parameters as they are sent for the step at t_k. The last row, t_N, steps the
sampled components once more without advancing the continuous ones, so every row is complete.

Ending early. A run that leaves a limit (``limits``) raises :class:`SimulationStopped`, one interrupted
by Ctrl-C (SIGINT) :class:`SimulationInterrupted`; both are :class:`PartialRun` and carry the complete
rows computed until then, with their units. A run whose results would not fit in the available memory
is refused before it starts (:class:`~drrac_ctrl.results.ResultTooLarge`).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .components import (
    BOOLEAN,
    ENUMERATION,
    INTEGER,
    REAL,
    Component,
    ComponentError,
    FMUComponent,
    FMUPool,
    Port,
    Variable,
    base_names,
    expand,
)
from .results import ResultTooLarge, check_memory, size_text

ORDERINGS: tuple[str, ...] = ("gauss-seidel", "jacobi")
INITIAL_INPUTS: tuple[str, ...] = ("outputs", "zero", "iterated")
_DTYPES = {REAL: np.float64, INTEGER: np.int32, ENUMERATION: np.int32, BOOLEAN: np.bool_}


def _close(word: str, choices: Iterable[str]) -> str:
    choices = list(choices)
    close = difflib.get_close_matches(word, choices, n=5, cutoff=0.5)
    if close:
        return "close matches: " + ", ".join(close)
    shown = ", ".join(choices[:30]) + (", ..." if len(choices) > 30 else "")
    return f"available: {shown}"


class PartialRun:
    """What a run that ended early had computed: ``result``, its complete rows (a structured array as
    :meth:`Master.run` returns), ``units`` of its fields (:meth:`Master.units`) and ``time``, where it ended.

    Mixed into the exceptions that end a run early, so that each keeps what was computed the same way.
    """

    def __init__(self, message: str, result: np.ndarray, time: float, units: dict[str, str]):
        super().__init__(message)
        self.result, self.time, self.units = result, time, units


class SimulationStopped(PartialRun, ComponentError):
    """A recorded variable left its limit (see ``Master.run(limits=...)``)."""


class SimulationInterrupted(PartialRun, KeyboardInterrupt):
    """The run was interrupted (KeyboardInterrupt: Ctrl-C, SIGINT); a KeyboardInterrupt that keeps the rows."""


Slot = tuple[slice, np.ndarray]  # columns of a row of the result table, the view of port values that goes there


def _runs(pairs: Iterable[tuple[int, int]]) -> list[tuple[slice, slice]]:
    """(destination, source) index pairs as slices over runs consecutive on both sides, in order: a copy
    of a few numbers costs the same per slice whatever its length, and slices of numpy arrays are views."""
    runs: list[list[int]] = []
    for d, s in pairs:
        if runs and runs[-1][1] == d and runs[-1][3] == s:
            runs[-1][1], runs[-1][3] = d + 1, s + 1
        else:
            runs.append([d, d + 1, s, s + 1])
    return [(slice(d0, d1), slice(s0, s1)) for d0, d1, s0, s1 in runs]


class _Plan:
    """Per-component ports, routes and record slots for one run, and the moves a sweep makes with them.

    What a communication step does is prepared here: the routes as pairs of views (input port values,
    output port values), the record slots as (columns of a row, view of port values), and the component's
    calls bound once per run (:meth:`bind`), so that a step allocates nothing but the views of its row.
    """

    def __init__(self, comp: Component):
        self.comp = comp
        self.sampled = comp.sampled
        self.inputs: list[Port] = []  # connected inputs, one port per storage type
        self.outputs: list[Port] = []  # connected or recorded outputs
        self.routes: list[tuple[np.ndarray, np.ndarray]] = []  # views: input port values <- output port values
        self.out_capture: list[Slot] = []  # row columns <- output port values
        self.other_ports: list[Port] = []  # recorded inputs/parameters, read back after the inputs are written
        self.other_capture: list[Slot] = []
        self.writes: list[Callable] = []  # the component's calls, bound per run (bind)
        self.reads: list[Callable] = []
        self.other_reads: list[Callable] = []
        self.step: Callable = comp.do_step

    def bind(self) -> None:
        """Bind the component's step calls (after it is instantiated)."""
        c = self.comp
        self.writes = [c.bind(port, True) for port in self.inputs]
        self.reads = [c.bind(port, False) for port in self.outputs]
        self.other_reads = [c.bind(port, False) for port in self.other_ports]
        self.step = c.bind_step()

    def route(self, zero: bool = False) -> None:
        """Copy the connected outputs (or zeros) into the input ports."""
        for dst, src in self.routes:
            dst[...] = 0 if zero else src

    def write_inputs(self) -> None:
        for port in self.inputs:
            self.comp.write(port)

    def read_outputs(self) -> None:
        for port in self.outputs:
            self.comp.read(port)

    def send_inputs(self, row: np.ndarray, t: float) -> None:
        """Write the (routed) inputs; record the recorded inputs and parameters in the row."""
        comp = self.comp
        for call in self.writes:
            status = call()
            if status:
                comp.failed(call, status, t)
        if self.other_reads:
            for call in self.other_reads:
                status = call()
                if status:
                    comp.failed(call, status, t)
            for cols, values in self.other_capture:
                row[cols] = values

    def receive_outputs(self, row: np.ndarray, t: float) -> None:
        """Read the outputs at t after a step; a sampled component's go into the row."""
        comp = self.comp
        for call in self.reads:
            status = call()
            if status:
                comp.failed(call, status, t)
        if self.sampled:
            for cols, values in self.out_capture:
                row[cols] = values


class _Recorder:
    """The table a run fills, row k at t_k = start + k h: the time, then one column per recorded scalar;
    the limits that end a run early; the structured result of the complete rows."""

    def __init__(
        self,
        data: np.ndarray,
        recorded: list[tuple[str, Variable]],
        limit_cols: list[int],
        limit_vals: list[float],
        limits: Mapping[str, float] | None,
        units: Callable,
        before: set[int],
    ):
        self.data, self.recorded, self.limits, self.units = data, recorded, limits, units
        self.limit_cols, self.limit_vals = limit_cols, limit_vals
        # A row is checked twice: before the sweep in the columns filled before it (``before``: the
        # continuous components' outputs, which the sweep does not change), when the others still hold
        # the zeros of the table, and after the sweep in the others.
        pairs = list(zip(limit_cols, limit_vals))
        self.zero_fails = any(not 0.0 <= b for c, b in pairs if c not in before)
        self.before = self._checks([(c, b) for c, b in pairs if c in before])
        self.after = self._checks([(c, b) for c, b in pairs if c not in before])

    @staticmethod
    def _checks(pairs: list[tuple[int, float]]) -> list[tuple[slice, float, np.ndarray]]:
        """The limits over runs of consecutive columns: (columns, a squared bound below which their sum
        of squares proves every value within its bound, the bounds). The sum of squares, one call,
        propagates NaN and inf and is at least the square of any value beyond its bound, so the exact
        test runs only near a bound."""
        checks, start = [], 0
        for cols, _ in _runs((c, c) for c, _ in pairs):
            bounds = np.array([b for _, b in pairs[start : start + cols.stop - cols.start]], dtype=float)
            start += cols.stop - cols.start
            low = float(bounds.min())
            checks.append((cols, low * low * (1.0 - 1e-9) if low >= 0.0 else -1.0, bounds))
        return checks

    def exceeded(self, row: np.ndarray, before: bool) -> bool:
        """Whether the row has a value beyond its limit or not finite, before the sweep or after it."""
        if before and self.zero_fails:
            return True
        for cols, below, bounds in self.before if before else self.after:
            v = row[cols]
            if not v.dot(v) < below and not np.all(np.abs(v) <= bounds):
                return True
        return False

    def result(self, rows: int) -> np.ndarray:
        """The first ``rows`` rows as a structured array (``time``, ``instance.variable`` ...)."""
        data = self.data[:rows]
        dtype = [("time", np.float64)] + [(f"{inst}.{v.name}", _DTYPES[v.type]) for inst, v in self.recorded]
        result = np.empty(len(data), dtype=dtype)
        result["time"] = data[:, 0]
        for col, (inst, v) in enumerate(self.recorded, start=1):
            result[f"{inst}.{v.name}"] = data[:, col]
        return result

    def stopped(self, k: int, row_complete: bool) -> SimulationStopped:
        """The run left a limit in row k: at its start (only the state is in the row) or at its end."""
        result = self.result(k + 1 if row_complete else k)
        bad = [
            f"{self.recorded[c - 1][0]}.{self.recorded[c - 1][1].name} = {self.data[k, c]:.6g}"
            for c, b in zip(self.limit_cols, self.limit_vals)
            if not abs(self.data[k, c]) <= b
        ]
        return SimulationStopped(
            f"stopped at t = {self.data[k, 0]:.9g} s: {', '.join(bad)} beyond the limit "
            f"({', '.join(f'{r}: {b:g}' for r, b in self.limits.items())})",
            result,
            float(self.data[k, 0]),
            self.units(result.dtype.names),
        )

    def interrupted(self, done: int) -> SimulationInterrupted:
        """Ctrl-C with ``done`` rows complete (all of them when it came in the last progress call)."""
        result = self.result(done)
        t = float(self.data[min(done, len(self.data) - 1), 0])
        return SimulationInterrupted(
            f"interrupted at t = {t:.9g} s with {done} of {len(self.data)} rows complete",
            result,
            t,
            self.units(result.dtype.names),
        )


def _failure(p: _Plan, what: str, t: float, e: Exception) -> ComponentError:
    """What went wrong in a component's call, naming the component, the call and the time."""
    return ComponentError(f"{p.comp.describe()}: {what} failed at t = {t:.9g} s: {type(e).__name__}: {e}")


def _call(what: str, p: _Plan, t: float, fn: Callable, *args: Any) -> None:
    """fn(*args); what goes wrong in it becomes a ComponentError naming the component, the call and the time."""
    try:
        fn(*args)
    except ComponentError:
        raise
    except Exception as e:
        raise _failure(p, what, t, e) from e


# The sweeps. Each stage of a component's step runs under ``what`` (for the error message); a try block
# costs nothing until something is raised.


def _gauss_seidel(order: list[_Plan], row: np.ndarray, t: float, h: float, final: bool) -> None:
    """One sweep in order: each component's inputs from the outputs as they are now, its step, its outputs.
    The final sweep steps the sampled components only."""
    for p in order:
        what = "set inputs"
        try:
            for dst, src in p.routes:
                dst[...] = src
            p.send_inputs(row, t)
            if final and not p.sampled:
                continue
            what = "do_step"
            status = p.step(t, h)
            if status:
                p.comp.failed(p.step, status, t)
            what = "get outputs"
            p.receive_outputs(row, t + h)
        except ComponentError:
            raise
        except Exception as e:
            raise _failure(p, what, t, e) from e


def _jacobi(order: list[_Plan], row: np.ndarray, t: float, h: float, final: bool, zero: bool) -> None:
    """One sweep on the outputs of the previous communication point (zeros instead with ``zero``): all
    inputs first, then all steps, then all outputs. The final sweep steps the sampled components only."""
    for p in order:
        p.route(zero)
    for p in order:
        try:
            p.send_inputs(row, t)
        except ComponentError:
            raise
        except Exception as e:
            raise _failure(p, "set inputs", t, e) from e
    stepping = [p for p in order if p.sampled] if final else order
    for p in stepping:
        try:
            status = p.step(t, h)
            if status:
                p.comp.failed(p.step, status, t)
        except ComponentError:
            raise
        except Exception as e:
            raise _failure(p, "do_step", t, e) from e
    for p in stepping:
        try:
            p.receive_outputs(row, t + h)
        except ComponentError:
            raise
        except Exception as e:
            raise _failure(p, "get outputs", t, e) from e


def _ports_by_storage(comp: Component, variables: list[Variable]) -> tuple[list[Port], dict[str, tuple[Port, int]]]:
    """Ports for these variables (one per storage type) and where each variable sits in them."""
    groups: dict[str, list[Variable]] = {}
    for v in variables:
        groups.setdefault(v.storage, []).append(v)
    ports, where = [], {}
    for vs in groups.values():
        port = comp.port(vs)
        ports.append(port)
        for i, v in enumerate(vs):
            where[v.name] = (port, i)
    return ports, where


def write_values(comp: Component, values: Mapping[str, Any]) -> None:
    """Send ``values`` (scalar name -> value, already coerced, as :meth:`Master.set` keeps them) to ``comp``, an
    instantiated component, one write call per storage type."""
    ports, where = _ports_by_storage(comp, [comp.variables[name] for name in values])
    for name, value in values.items():
        port, i = where[name]
        port.values[i] = value
    for port in ports:
        comp.write(port)


class Master:
    """Connects components by variable name and runs them with a fixed communication step."""

    def __init__(self) -> None:
        self._components: dict[str, Component] = {}
        self._connections: list[tuple[str, Variable, str, Variable]] = []
        self._sources: dict[tuple[str, str], str] = {}  # (instance, input) -> "instance.output" feeding it
        self._values: dict[str, dict[str, Any]] = {}
        self._record: list[tuple[str, Variable]] = []

    # --- building the system -------------------------------------------------------------------------

    def add(self, component: Component) -> Component:
        """Add a component; components step in the order they were added."""
        name = component.name
        if not name or "." in name or name != name.strip():
            raise ValueError(f"instance name {name!r} must be non-empty without dots or surrounding spaces")
        if name in self._components:
            raise ValueError(f"an instance named {name!r} already exists; give each component its own name")
        self._components[name] = component
        self._values[name] = {}
        return component

    def add_fmu(
        self,
        name: str,
        path: str | Path,
        *,
        sampled: bool | None = None,
        debug_logging: bool = False,
        pool: FMUPool | None = None,
    ) -> FMUComponent:
        """Load the FMI 2.0 or FMI 3.0 co-simulation FMU file at ``path`` as instance ``name`` and add it.

        ``sampled`` (see :mod:`drrac_ctrl.components`): None takes it from the FMU's vendor annotation.
        ``debug_logging`` instantiates it with loggingOn, so that it logs every category (the samples computed,
        each FMI call), not only errors; its last 50 messages are reported with any error.
        ``pool``: take the extraction and an instance from an :class:`~drrac_ctrl.components.FMUPool`.
        """
        if name in self._components:
            raise ValueError(f"an instance named {name!r} already exists; give each component its own name")
        comp = FMUComponent(name, path, sampled=sampled, debug_logging=debug_logging, pool=pool)
        self.add(comp)
        return comp

    @property
    def components(self) -> list[Component]:
        return list(self._components.values())

    @property
    def connections(self) -> list[tuple[str, Variable, str, Variable]]:
        """(source instance, output, destination instance, input), one per connected scalar."""
        return list(self._connections)

    def start_values(self, instance: str) -> dict[str, Any]:
        """The values set on an instance with :meth:`set` (scalar name -> value; enumerations as numbers)."""
        self.component(instance)
        return dict(self._values[instance])

    @property
    def recorded(self) -> list[tuple[str, Variable]]:
        """The variables a run records (instance, variable)."""
        return list(self._recorded())

    def units(self, fields: Iterable[str]) -> dict[str, str]:
        """{field: unit} of result fields (``time``: "s", ``plant.q[1]``: the variable's unit, "" if none)."""
        out = {}
        for f in fields:
            if f == "time":
                out[f] = "s"
            else:
                _, variables = self.variables(f)
                out[f] = variables[0].unit if len(variables) == 1 else ""
        return out

    def component(self, name: str) -> Component:
        """The component added as instance ``name``; a ValueError naming close matches if there is none."""
        try:
            return self._components[name]
        except KeyError:
            raise ValueError(f"no instance named {name!r}; {_close(name, self._components)}") from None

    def variables(self, ref: str) -> tuple[Component, list[Variable]]:
        """Resolve ``ref``, written ``"instance.variable"``: the component and the scalars the variable name
        stands for (an array name stands for all its elements, in index order)."""
        inst, dot, name = ref.partition(".")
        if not dot or not name:
            raise ValueError(f"{ref!r} must be written instance.variable, e.g. 'controller.tau'")
        comp = self.component(inst)
        try:
            return comp, expand(comp.variables, name)
        except KeyError:
            raise ValueError(
                f"instance {inst!r} ({comp.describe()}) has no variable {name!r}; "
                f"{_close(name, base_names(comp.variables))}"
            ) from None

    def connect(self, source: str, destination: str) -> None:
        """Connect the output ``source`` to the input ``destination``, both written ``"instance.variable"``, e.g.
        ``connect("controller.tau", "plant.tau")``: arrays element by element, of equal size and matching types;
        an input takes one source."""
        src, svars = self.variables(source)
        dst, dvars = self.variables(destination)
        if len(svars) != len(dvars):
            raise ValueError(
                f"cannot connect {source} ({len(svars)} element{'s' * (len(svars) != 1)}) to {destination} "
                f"({len(dvars)} element{'s' * (len(dvars) != 1)}): sizes differ"
            )
        for sv, dv in zip(svars, dvars):
            if sv.causality != "output":
                raise ValueError(
                    f"{src.name}.{sv.name} has causality {sv.causality!r}: only an output can drive a connection"
                )
            if dv.causality != "input":
                raise ValueError(
                    f"{dst.name}.{dv.name} has causality {dv.causality!r}: only an input can be connected to"
                )
            if sv.storage != dv.storage or (ENUMERATION in (sv.type, dv.type) and sv.type != dv.type):
                raise ValueError(f"cannot connect {src.name}.{sv.name} ({sv.type}) to {dst.name}.{dv.name} ({dv.type})")
            key = (dst.name, dv.name)
            if key in self._sources:
                raise ValueError(
                    f"input {dst.name}.{dv.name} is already connected to {self._sources[key]}; "
                    "an input takes one source"
                )
        for sv, dv in zip(svars, dvars):
            self._sources[(dst.name, dv.name)] = f"{src.name}.{sv.name}"
            self._connections.append((src.name, sv, dst.name, dv))

    def set(self, instance: str, values: Mapping[str, Any] | None = None, **kw: Any) -> None:
        """Set parameters or start values of inputs of ``instance`` before the run, from ``values`` (name ->
        value) and the keyword arguments ``kw`` (which win over ``values``); arrays by their name with a sequence.

        Enumerations take an item name (``scheme="DARAC"``, case-insensitive) or its number, Booleans
        True/False. Values are checked here and applied after instantiation, before initialisation.
        """
        comp = self.component(instance)
        for name, value in {**(values or {}), **kw}.items():
            try:
                variables = expand(comp.variables, name)
            except KeyError:
                raise ValueError(
                    f"instance {instance!r} ({comp.describe()}) has no variable {name!r}; "
                    f"{_close(name, base_names(comp.variables))}"
                ) from None
            items = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value]
            if len(items) != len(variables):
                raise ValueError(f"{instance}.{name} has {len(variables)} element(s), got {len(items)} value(s)")
            for var, item in zip(variables, items):
                if var.causality not in ("parameter", "input"):
                    raise ValueError(
                        f"{instance}.{var.name} has causality {var.causality!r}: only parameters and inputs can be set"
                    )
                try:
                    self._values[instance][var.name] = var.coerce(item)
                except ValueError as e:
                    raise ValueError(f"{instance}.{e}") from None

    def record(self, *refs: str) -> None:
        """Record the variables named in ``refs`` (``"instance.variable"``, arrays by name; any causality), after
        those chosen before; without a call every output is recorded."""
        for ref in refs:
            comp, variables = self.variables(ref)
            for v in variables:
                if (comp.name, v) not in self._record:
                    self._record.append((comp.name, v))

    # --- running ---------------------------------------------------------------------------------------

    def _recorded(self) -> list[tuple[str, Variable]]:
        if self._record:
            return self._record
        return [(c.name, v) for c in self._components.values() for v in c.variables.values() if v.causality == "output"]

    def _plan(self, recorded: list[tuple[str, Variable]]) -> dict[str, _Plan]:
        plans = {name: _Plan(c) for name, c in self._components.items()}
        outs: dict[str, dict[str, Variable]] = {name: {} for name in plans}
        ins: dict[str, dict[str, Variable]] = {name: {} for name in plans}
        for s, sv, d, dv in self._connections:
            outs[s][sv.name] = sv
            ins[d][dv.name] = dv
        for inst, v in recorded:
            if v.causality == "output":
                outs[inst][v.name] = v
        where_out, where_in = {}, {}
        for name, plan in plans.items():
            plan.outputs, where_out[name] = _ports_by_storage(plan.comp, list(outs[name].values()))
            plan.inputs, where_in[name] = _ports_by_storage(plan.comp, list(ins[name].values()))
        routes: dict[tuple[str, int, int], tuple[list[int], list[int], Port, Port]] = {}
        for s, sv, d, dv in self._connections:
            sport, si = where_out[s][sv.name]
            dport, di = where_in[d][dv.name]
            entry = routes.setdefault((d, id(dport), id(sport)), ([], [], dport, sport))
            entry[0].append(di)
            entry[1].append(si)
        for (d, _, _), (di, si, dport, sport) in routes.items():
            plans[d].routes += [(dport.values[dst], sport.values[src]) for dst, src in _runs(zip(di, si))]
        # Record slots: outputs come out of the output ports, anything else out of extra ports read back.
        others: dict[str, list[tuple[Variable, int]]] = {name: [] for name in plans}
        out_slots: dict[tuple[str, int], tuple[np.ndarray, list[int], list[int]]] = {}
        for col, (inst, v) in enumerate(recorded, start=1):
            if v.causality == "output":
                port, i = where_out[inst][v.name]
                slot = out_slots.setdefault((inst, id(port)), (port.values, [], []))
                slot[1].append(i)
                slot[2].append(col)
            else:
                others[inst].append((v, col))
        for (inst, _), (values, idx, cols) in out_slots.items():
            plans[inst].out_capture += [(c, values[i]) for c, i in _runs(zip(cols, idx))]
        for inst, entries in others.items():
            if entries:
                ports, where = _ports_by_storage(plans[inst].comp, [v for v, _ in entries])
                plans[inst].other_ports = ports
                by_port: dict[int, tuple[np.ndarray, list[int], list[int]]] = {}
                for v, col in entries:
                    port, i = where[v.name]
                    slot = by_port.setdefault(id(port), (port.values, [], []))
                    slot[1].append(i)
                    slot[2].append(col)
                plans[inst].other_capture = [
                    (c, vals[i]) for vals, idx, cols in by_port.values() for c, i in _runs(zip(cols, idx))
                ]
        return plans

    def run(
        self,
        stop_time: float,
        step_size: float,
        *,
        start_time: float = 0.0,
        ordering: str = "gauss-seidel",
        initial_inputs: str = "outputs",
        progress: Callable[[int, int], None] | None = None,
        limits: Mapping[str, float] | None = None,
    ) -> np.ndarray:
        """Simulate from start_time to stop_time [s] with communication step step_size [s].

        ``ordering`` is "gauss-seidel" or "jacobi"; ``initial_inputs`` what the connected inputs start from:
        "outputs", "zero" (in effect with "jacobi" only) or "iterated" (see the module docstring for both).

        Returns a structured array with a ``time`` field and one field per recorded scalar, named
        ``instance.variable`` (``plant.q[1]``), one row per communication point t_0 .. t_N.
        ``progress(k, N)`` is called every N/200 steps. ``limits`` maps variables (arrays by name) to a
        bound on their magnitude: the run stops at the first row where one is exceeded or not finite,
        raising :class:`SimulationStopped` with the rows up to and including that one. A KeyboardInterrupt
        (Ctrl-C) during the run raises :class:`SimulationInterrupted` with the rows completed before it.
        A run whose results (:meth:`result_bytes`) exceed the available memory raises
        :class:`~drrac_ctrl.results.ResultTooLarge` before anything is instantiated.
        """
        if ordering not in ORDERINGS:
            raise ValueError(f"unknown ordering {ordering!r}; choose one of {ORDERINGS}")
        if initial_inputs not in INITIAL_INPUTS:
            raise ValueError(f"unknown initial_inputs {initial_inputs!r}; choose one of {INITIAL_INPUTS}")
        if not self._components:
            raise ValueError("the master has no components; add some with add() or add_fmu()")
        n_steps = self._steps(stop_time, step_size, start_time)
        recorded, limit_cols, limit_vals = self._record_with_limits(limits)
        data = self._table(n_steps, len(recorded), stop_time, step_size, start_time, limits)
        data[:, 0] = start_time + step_size * np.arange(n_steps + 1)
        plans = self._plan(recorded)
        order = [plans[name] for name in self._components]
        pre = [slot for p in order if not p.sampled for slot in p.out_capture]  # continuous outputs at t_k
        rec = _Recorder(
            data,
            recorded,
            limit_cols,
            limit_vals,
            limits,
            self.units,
            {c for cols, _ in pre for c in range(cols.start, cols.stop)},
        )
        limited_before, limited_after = bool(rec.before or rec.zero_fails), bool(rec.after)
        zero_start = ordering == "jacobi" and initial_inputs == "zero"
        every = max(1, n_steps // 200)
        stopped: tuple[int, bool] | None = None  # (row, whether it is complete) that left a limit
        done = 0  # rows complete so far: what an interrupted run keeps
        interrupted = False
        try:
            self._initialize(order, start_time, initial_inputs == "iterated")
            for k in range(n_steps + 1):
                t = start_time + step_size * k  # data[k, 0] (the same arithmetic), as a float
                row = data[k]
                for cols, values in pre:
                    row[cols] = values
                if limited_before and rec.exceeded(row, True):  # before the state reaches any other component
                    stopped = (k, False)
                    break
                if ordering == "jacobi":
                    _jacobi(order, row, t, step_size, k == n_steps, zero_start and k == 0)
                else:
                    _gauss_seidel(order, row, t, step_size, k == n_steps)
                if limited_after and rec.exceeded(row, False):
                    stopped = (k, True)
                    break
                done = k + 1
                if progress is not None and (k % every == 0 or k == n_steps):
                    progress(k, n_steps)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            for p in order:
                try:
                    p.comp.terminate()
                except Exception:  # a failing instance must not hide the original error
                    pass
        if interrupted:
            raise rec.interrupted(done)
        if stopped is not None:
            raise rec.stopped(*stopped)
        return rec.result(n_steps + 1)

    def _table(
        self,
        n_steps: int,
        n_recorded: int,
        stop_time: float,
        step_size: float,
        start_time: float,
        limits: Mapping[str, float] | None,
    ) -> np.ndarray:
        """The zeroed result table of a run, refused (ResultTooLarge) when it would not fit in memory."""
        what = f"the results of {n_steps + 1} rows x {n_recorded + 1} columns"

        def fix(fraction: float | None) -> str:
            shorter = (
                "a shorter time"
                if fraction is None
                else f"to {start_time + (stop_time - start_time) * fraction:.3g} s or less"
            )
            return f"run {shorter} (or in pieces, with start_time), or record fewer variables"

        needed = 2 * self.result_bytes(stop_time, step_size, start_time=start_time, limits=limits)
        check_memory(needed, what, fix)  # the float table and the structured array made from it
        try:
            return np.zeros((n_steps + 1, n_recorded + 1))
        except MemoryError:  # where the available memory is not known
            raise ResultTooLarge(
                f"{what} need {size_text(needed)} of memory, more than can be allocated: {fix(None)}"
            ) from None

    def _initialize(self, order: list[_Plan], start_time: float, iterated: bool) -> None:
        """Instantiate, set the start values, initialise; with ``iterated`` the outputs are passed along every
        connection in initialisation mode, one round per component."""
        t0 = start_time
        for p in order:
            _call("instantiate", p, t0, p.comp.instantiate, t0)
            _call("instantiate", p, t0, p.bind)
            _call("set start values", p, t0, write_values, p.comp, self._values[p.comp.name])
        for p in order:
            _call("enter_initialization_mode", p, t0, p.comp.enter_initialization_mode)
        for _ in range(len(order) if iterated else 0):
            for p in order:
                _call("get outputs in initialization mode", p, t0, p.read_outputs)
            for p in order:
                _call("set inputs in initialization mode", p, t0, p.route)
                _call("set inputs in initialization mode", p, t0, p.write_inputs)
        for p in order:
            _call("exit_initialization_mode", p, t0, p.comp.exit_initialization_mode)
            _call("exit_initialization_mode", p, t0, p.read_outputs)

    @staticmethod
    def _steps(stop_time: float, step_size: float, start_time: float) -> int:
        """The number of communication steps of a run (refused unless a whole number >= 1)."""
        if not (step_size > 0.0 and math.isfinite(step_size)):
            raise ValueError(f"step_size must be > 0 s, got {step_size}")
        span = stop_time - start_time
        n_steps = round(span / step_size) if math.isfinite(span) else 0
        if n_steps < 1 or abs(n_steps * step_size - span) > 1e-9 * max(1.0, abs(span)):
            raise ValueError(
                f"the run from {start_time} s to {stop_time} s must be a whole number (>= 1) of steps of {step_size} s"
            )
        return n_steps

    def _record_with_limits(
        self, limits: Mapping[str, float] | None
    ) -> tuple[list[tuple[str, Variable]], list[int], list[float]]:
        """The recorded variables plus those with a limit, and the result columns and bounds of the limits."""
        recorded = list(self._recorded())
        limit_cols: list[int] = []
        limit_vals: list[float] = []
        for ref, bound in (limits or {}).items():
            comp, variables = self.variables(ref)
            for v in variables:
                if (comp.name, v) not in recorded:
                    recorded.append((comp.name, v))
                limit_cols.append(recorded.index((comp.name, v)) + 1)
                limit_vals.append(float(bound))
        return recorded, limit_cols, limit_vals

    def result_bytes(
        self, stop_time: float, step_size: float, *, start_time: float = 0.0, limits: Mapping[str, float] | None = None
    ) -> int:
        """Bytes of the result of a :meth:`run` with these arguments (``stop_time``, ``step_size``, ``start_time``,
        ``limits`` as there): (steps + 1) rows x (recorded variables + 1) floats. The run takes twice that at its
        end, when the structured array is made from the table."""
        rows = self._steps(stop_time, step_size, start_time) + 1
        return rows * (len(self._record_with_limits(limits)[0]) + 1) * 8

    def close(self) -> None:
        """Release the components (extracted FMUs)."""
        for c in self._components.values():
            c.close()

    def __enter__(self) -> Master:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
