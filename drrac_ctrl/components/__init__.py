"""Co-simulation components with one interface: FMUs loaded with FMPy, and the numpy reference parts.

- :mod:`.contract`: variables, ports, the component life cycle and its errors
- :mod:`.fmu_component`: an FMI 2.0 or 3.0 co-simulation FMU (:class:`FMUComponent`); :class:`FMUPool`
  keeps extractions and instances over many runs
- :mod:`.reference`: components in Python; :class:`ReferenceController` (wrapping
  :class:`~drrac_ctrl.controller.SampledController`) and :class:`ReferencePlant` (wrapping
  :func:`plant.simulate.rk4_step`) declare the variables of the FMUs from the same interface tables
  (:mod:`drrac_ctrl.interface`), so one flag switches a part between FMU and reference; :class:`IdealPlant`
  and :class:`SetpointSource`
"""

from ..interface import has_orientation, position_size, sigma_size
from .contract import (
    BOOLEAN,
    ENUMERATION,
    INTEGER,
    REAL,
    Component,
    ComponentError,
    FMUError,
    Port,
    Variable,
    base_names,
    expand,
)
from .fmu_component import FMUComponent, FMUPool
from .reference import IdealPlant, PythonComponent, ReferenceController, ReferencePlant, SetpointSource

__all__ = [
    "BOOLEAN",
    "ENUMERATION",
    "INTEGER",
    "REAL",
    "Component",
    "ComponentError",
    "FMUComponent",
    "FMUError",
    "FMUPool",
    "IdealPlant",
    "Port",
    "PythonComponent",
    "ReferenceController",
    "ReferencePlant",
    "SetpointSource",
    "Variable",
    "base_names",
    "expand",
    "has_orientation",
    "position_size",
    "sigma_size",
]
