"""The component contract: named scalar variables, ports, and the FMI 2.0 co-simulation life cycle.

Every component exposes named scalar variables (arrays as ``q[1]`` .. ``q[n]``, the FMU convention) with
a type, a causality and a value reference, and the FMI 2.0 co-simulation life cycle
(instantiate -> set start values -> enter/exit initialisation -> do_step ... -> terminate). The master
moves values through :class:`Port` objects: a port is a fixed set of value references with a preallocated
value buffer, so a step costs one get/set call per port and no allocation.

``sampled`` says how a component's outputs relate to time: a sampled component (the controller, the
setpoint source) computes its outputs in ``do_step(t, h)`` from its inputs at t and holds them over
[t, t + h) - the outputs after the step belong to t; a continuous component (the plant) integrates
over [t, t + h) and its outputs after the step belong to t + h.
"""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from ..interface import BOOLEAN, ENUMERATION, INTEGER, REAL

__all__ = [
    "BOOLEAN",
    "ENUMERATION",
    "INTEGER",
    "REAL",
    "Component",
    "ComponentError",
    "FMUError",
    "Port",
    "Variable",
    "base_names",
    "expand",
]

_ARRAY_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")


class ComponentError(RuntimeError):
    """A component failed during the simulation; the message names the instance, the call and the time."""


class FMUError(ComponentError):
    """An FMU returned an error status; ``log`` holds the messages the FMU sent to the logger callback."""

    def __init__(self, instance: str, fmu: str, call: str, time: float | None, status: int, log: Sequence[str]):
        label = {1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}.get(status, "illegal status")
        when = f" at t = {time:.9g} s" if time is not None else ""
        lines = "\n".join(f"  {line}" for line in log) if log else "  (the FMU logged nothing)"
        super().__init__(
            f"FMU instance {instance!r} ({fmu}): {call} returned status {status} ({label}){when}\nFMU log:\n{lines}"
        )
        self.instance, self.fmu, self.call, self.time, self.status, self.log = (
            instance,
            fmu,
            call,
            time,
            status,
            list(log),
        )


@dataclass(frozen=True)
class Variable:
    """One scalar variable of a component."""

    name: str
    type: str  # REAL, INTEGER, BOOLEAN or ENUMERATION
    causality: str  # "parameter", "input", "output", "local", ...
    vr: int  # value reference
    start: float | int | bool | None = None
    items: tuple[tuple[str, int], ...] = ()  # enumeration items (name, value)
    description: str = ""
    unit: str = ""  # as in modelDescription.xml: "rad", "N.m", "rad/s2", "1" (dimensionless); "" for none
    variability: str = ""  # "continuous", "discrete", "fixed", ... as in modelDescription.xml

    @property
    def storage(self) -> str:
        """The FMI get/set family that transports this variable (enumerations travel as integers)."""
        return INTEGER if self.type == ENUMERATION else self.type

    def coerce(self, value: Any) -> float | int | bool:
        """``value`` as this variable's type; enumeration items may be given by name (case-insensitive)."""
        where = f"variable {self.name!r} ({self.type})"
        if self.type == BOOLEAN:
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            raise ValueError(f"{where} needs True or False, got {value!r}")
        if self.type == ENUMERATION:
            names = [name for name, _ in self.items]
            if isinstance(value, str):
                for name, v in self.items:
                    if name.lower() == value.lower():
                        return v
                raise ValueError(f"{where} has no item {value!r}; choose one of {names}")
            if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
                if int(value) in [v for _, v in self.items]:
                    return int(value)
            raise ValueError(f"{where} needs one of {names} (or its number), got {value!r}")
        if self.type == INTEGER:
            if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
                return int(value)
            raise ValueError(f"{where} needs an integer, got {value!r}")
        if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_)):
            return float(value)
        raise ValueError(f"{where} needs a number, got {value!r}")

    def item_name(self, value: int) -> str:
        """Name of an enumeration value."""
        for name, v in self.items:
            if v == value:
                return name
        raise ValueError(f"variable {self.name!r} has no item with value {value}")


def expand(variables: dict[str, Variable], name: str) -> list[Variable]:
    """The scalars ``name`` stands for among ``variables`` (a component's, scalar name -> Variable): itself,
    or ``name[1]`` .. ``name[n]`` in index order when ``name`` is an array.

    Raises KeyError when there is neither.
    """
    if name in variables:
        return [variables[name]]
    elements = []
    for var in variables.values():
        m = _ARRAY_ELEMENT.match(var.name)
        if m and m.group("base") == name:
            elements.append((int(m.group("index")), var))
    if not elements:
        raise KeyError(name)
    elements.sort(key=lambda e: e[0])
    return [var for _, var in elements]


def base_names(variables: dict[str, Variable]) -> list[str]:
    """The scalar names and array names (``q`` for ``q[1]`` ..) of ``variables`` (a component's, scalar name ->
    Variable), each once in the order of its first element, for listing and for close-match suggestions."""
    names: dict[str, None] = {}
    for var in variables.values():
        m = _ARRAY_ELEMENT.match(var.name)
        names[m.group("base") if m else var.name] = None
    return list(names)


class Port:
    """A fixed list of variables of one storage type with a preallocated value buffer (``values``)."""

    def __init__(self, variables: Sequence[Variable]):
        storages = {v.storage for v in variables}
        if len(storages) > 1:
            raise ValueError(f"a port holds one storage type, got {sorted(storages)}")
        self.variables = list(variables)
        self.storage = storages.pop() if storages else REAL
        self.values = np.zeros(len(variables), dtype=np.float64 if self.storage == REAL else np.int32)
        self.vrs = np.array([v.vr for v in variables], dtype=np.intp)

    def __len__(self) -> int:
        return len(self.variables)


class Component(ABC):
    """The FMI 2.0 co-simulation life cycle over named scalar variables."""

    name: str
    sampled: bool
    variables: dict[str, Variable]

    def port(self, variables: Sequence[Variable]) -> Port:
        """A port over these variables (an FMU prepares its C arrays here)."""
        return Port(variables)

    @abstractmethod
    def instantiate(self, start_time: float) -> None:
        """Create the instance and set up the experiment starting at start_time."""

    @abstractmethod
    def read(self, port: Port) -> None:
        """Fill port.values from the component."""

    @abstractmethod
    def write(self, port: Port) -> None:
        """Send port.values to the component."""

    def enter_initialization_mode(self) -> None:
        """FMI enterInitializationMode (start values have been set)."""

    def exit_initialization_mode(self) -> None:
        """FMI exitInitializationMode: the component is ready to step."""

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance over [t, t + h)."""

    # The calls of a communication step, bound once per run after instantiate. What a bound call returns,
    # if true, is passed to failed(), which raises if it means a failure: an FMU returns its FMI status,
    # checked by one comparison in the step, while a component in Python raises in the call itself.

    def bind(self, port: Port, write: bool) -> Callable[[], Any]:
        """A call without arguments that does write(port) (``write``) or read(port)."""
        return partial(self.write if write else self.read, port)

    def bind_step(self) -> Callable[[float, float], Any]:
        """A call (t, h) that does do_step(t, h)."""
        return self.do_step

    def failed(self, call: Callable, status: Any, time: float | None) -> None:
        """A bound ``call`` returned ``status`` (true) at ``time``: raise a ComponentError if that means a
        failure. Here it does not: read, write and do_step raise themselves, what they return is ignored."""

    def terminate(self) -> None:
        """End the run and release the instance."""

    def close(self) -> None:
        """Release what the component holds beyond a run (extracted files)."""

    def describe(self) -> str:
        """What error messages call the component: its class and instance name."""
        return f"{type(self).__name__} {self.name!r}"
