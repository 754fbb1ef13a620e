"""Driving the built FMUs through FMPy's low-level FMI 2.0 API, by variable name, with the log and the FMU's
memory blocks (allocateMemory/freeMemory) tracked."""

from __future__ import annotations

import functools
from ctypes import byref
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

from drrac_ctrl.fmu import DEFAULT_OUT, build_fmus

__all__ = ["FMICallException", "Instance", "fmus"]


@functools.cache
def fmus(fmi: int = 2) -> dict[str, dict[str, Path]]:
    """The eight FMUs of the built-in robots in FMI version ``fmi``, built (or found unchanged) in the
    generator's default folder (FMI 3.0: its fmi3/)."""
    return build_fmus(["puma560", "two_link", "ur5e", "panda"], DEFAULT_OUT, fmi=fmi)


@functools.cache
def _unpacked(path: Path):
    return read_model_description(str(path)), extract(str(path))


class Instance:
    """One FMU instance: FMU2Slave (Co-Simulation) or FMU2Model (Model Exchange), values by name."""

    def __init__(self, path: Path, name: str = "instance", model_exchange: bool = False, logging: bool = False):
        self.md, unzipdir = _unpacked(Path(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.var = {v.name: v for v in self.md.modelVariables}
        cls = FMU2Model if model_exchange else FMU2Slave
        ident = (self.md.modelExchange if model_exchange else self.md.coSimulation).modelIdentifier
        self.fmu = cls(guid=self.md.guid, unzipDirectory=unzipdir, modelIdentifier=ident, instanceName=name)
        self.log: list[tuple[int, str, str]] = []  # (status, category, message)
        self.allocations: dict[int, int] = {}  # address -> bytes of each block the FMU holds from allocateMemory
        self.bad_frees: list[int] = []  # addresses passed to freeMemory that allocateMemory did not return

        def logger(env, instance, status, category, message):
            self.log.append((status, category.decode(), message.decode()))

        def allocate(count, size):
            p = calloc(count, size)
            if p:
                self.allocations[p] = count * size
            return p

        def release(p):
            if p and self.allocations.pop(p, None) is None:
                self.bad_frees.append(p)  # not freed: it is not ours
            elif p:
                free(p)

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(allocate)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(release)
        addLoggerProxy(byref(self._callbacks))  # formats the printf-style message before the Python logger sees it
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging)

    # ---- values by name; arrays as name -> sequence (name[1], name[2], ...) ----

    def names(self, base: str) -> list[str]:
        out, i = [], 1
        while f"{base}[{i}]" in self.vr:
            out.append(f"{base}[{i}]")
            i += 1
        return out if out else [base]

    def set(self, **values) -> None:
        for base, value in values.items():
            names = self.names(base)
            vals = np.atleast_1d(np.asarray(value, dtype=object)).tolist()
            assert len(vals) == len(names), (base, vals)
            vrs = [self.vr[n] for n in names]
            kind = self.var[names[0]].type
            if kind == "Real":
                self.fmu.setReal(vrs, [float(v) for v in vals])
            elif kind == "Boolean":
                self.fmu.setBoolean(vrs, [bool(v) for v in vals])
            else:
                self.fmu.setInteger(vrs, [int(v) for v in vals])

    def get(self, base: str):
        names = self.names(base)
        vrs = [self.vr[n] for n in names]
        kind = self.var[names[0]].type
        if kind == "Real":
            vals = self.fmu.getReal(vrs)
        elif kind == "Boolean":
            vals = [bool(v) for v in self.fmu.getBoolean(vrs)]
        else:
            vals = self.fmu.getInteger(vrs)
        return np.array(vals) if f"{base}[1]" in self.vr else vals[0]

    def start(self, start_time: float = 0.0, **values) -> Instance:
        """setupExperiment, set values, initialize."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        return self

    def errors(self) -> list[str]:
        return [m for status, _, m in self.log if status >= 3]

    def free(self) -> None:
        self.fmu.freeInstance()
