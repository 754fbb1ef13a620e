"""An FMI 2.0 or FMI 3.0 co-simulation FMU as a component, driven through FMPy's low-level API
(FMU2Slave, FMU3Slave) with C arrays prepared once per port.

The controller FMUs say in their modelDescription.xml that their outputs are held samples (a
``ZeroOrderHold`` annotation written by :mod:`drrac_ctrl.fmu`: a vendor annotation in FMI 2.0, an
Annotation in FMI 3.0), so an FMU is taken as sampled exactly when it carries that annotation, unless told
otherwise. Of an FMI 3.0 FMU, the variables of the FMI 2.0 types are used (Float64 as Real; Int64
enumerations; Boolean), without the independent variable and the event indicators.

The calls of every communication step (get/set of the connected and recorded values, doStep) bypass
FMPy's wrappers, which log and check each call in Python: they are bare ctypes function pointers of the
FMU's library on C arrays prepared once (``_FMI2Calls``, ``_FMI3Calls``), returning the FMI status for the
caller to check.
"""

from __future__ import annotations

import collections
import ctypes
import os
import shutil
import threading
import zipfile
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Boolean,
    fmi3Float64,
    fmi3InstanceEnvironment,
    fmi3Int64,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
    fmi3ValueReference,
)

from ..interface import VENDOR_TOOL
from .contract import BOOLEAN, ENUMERATION, INTEGER, REAL, Component, ComponentError, FMUError, Port, Variable


def _parse_start(var_type: str, start: str | None) -> float | int | bool | None:
    if start is None:
        return None
    if var_type == REAL:
        return float(start)
    if var_type == BOOLEAN:
        return start.strip().lower() in ("true", "1")
    if var_type in (INTEGER, ENUMERATION):
        return int(start)
    return None


_LOGS: dict[int, collections.deque] = {}  # componentEnvironment -> the log of that FMU instance


def _dispatch_log(env, instance_name, status, category, message) -> None:
    """The one logger of all instances: FMPy's native proxy (which formats the printf arguments that
    ctypes cannot pass) keeps a single Python target, so messages are routed by componentEnvironment."""
    _dispatch_log3(env, status, category, message)


def _dispatch_log3(env, status, category, message) -> None:
    """FMI 3.0's logMessage (the message as it is): routed by instanceEnvironment."""
    log = _LOGS.get(env or 0)
    if log is None:
        return
    label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"][status] if 0 <= status <= 5 else str(status)
    text = message.decode("utf-8", "replace") if message else ""
    cat = category.decode("utf-8", "replace") if category else ""
    log.append(f"[{label}] {cat + ': ' if cat else ''}{text}")


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)
_LOG_MESSAGE = fmi3LogMessageCallback(_dispatch_log3)
_NO_INTERMEDIATE_UPDATE = fmi3IntermediateUpdateCallback()
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def _log_key(log: collections.deque) -> int:
    """The environment pointer that routes an instance's messages into ``log``."""
    _LOGS[id(log)] = log
    return id(log)


def _callbacks_for(log: collections.deque) -> fmi2CallbackFunctions:
    """A callback structure whose componentEnvironment routes the instance's messages into ``log``."""
    key = _log_key(log)
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER
    cb.allocateMemory = _ALLOCATE
    cb.freeMemory = _FREE
    cb.componentEnvironment = key
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    except (ImportError, OSError, AttributeError):  # no native proxy on this platform: raw format strings
        pass
    return cb


class _FMUPort(Port):
    """A port with its value-reference array and value pointer prepared once for the C calls.

    FMI 2.0 transports Integers and Booleans as int, as ``values`` holds them. FMI 3.0 transports
    enumerations as Int64 and Booleans as bool: those go through a buffer ``c_buffer`` of that type,
    copied from or to ``values`` around each call (Float64 uses ``values`` directly, as FMI 2.0's Real does).
    """

    def __init__(self, variables: Sequence[Variable], fmi: int):
        super().__init__(variables)
        self.c_vrs = (fmi2ValueReference * len(self))(*[v.vr for v in variables])  # fmi3ValueReference alike
        self.c_buffer = None
        if fmi == 3 and self.storage != REAL:
            self.c_buffer = np.zeros(len(self), dtype=np.int64 if self.storage == INTEGER else np.bool_)
            ctype = fmi3Int64 if self.storage == INTEGER else fmi3Boolean
            self.c_values = self.c_buffer.ctypes.data_as(ctypes.POINTER(ctype))
        else:
            ctype = fmi2Real if self.storage == REAL else fmi2Integer  # fmi2Boolean is an int as well
            self.c_values = self.values.ctypes.data_as(ctypes.POINTER(ctype))


class _FMI2Calls:
    """The FMI 2.0 functions of one instance that a communication step calls, as bare ctypes calls.

    Each comes from the FMU's library as a function pointer of its own (FMPy's carry argtypes, and its
    wrappers log and raise in Python), its arguments prepared once: the get/set calls take ctypes objects
    only (no conversion), doStep converts its two times. A call returns the fmi2Status; each carries the
    name of its FMI function (``fmi_function``) for the error message.
    """

    SET = {REAL: "fmi2SetReal", INTEGER: "fmi2SetInteger", BOOLEAN: "fmi2SetBoolean"}
    GET = {REAL: "fmi2GetReal", INTEGER: "fmi2GetInteger", BOOLEAN: "fmi2GetBoolean"}

    def __init__(self, comp: FMUComponent):
        self.dll, self.instance = comp.fmu.dll, ctypes.c_void_p(comp.fmu.component)

    def transfer(self, port: _FMUPort, write: bool) -> Callable[[], int]:
        """fmi2Set<Type> (``write``) or fmi2Get<Type> of the port's values."""
        name = (self.SET if write else self.GET)[port.storage]
        call = partial(self.dll[name], self.instance, port.c_vrs, ctypes.c_size_t(len(port)), port.c_values)
        call.fmi_function = name
        return call

    def step(self) -> Callable[[float, float], int]:
        """fmi2DoStep(t, h) without an FMU state set back before t."""
        do_step, instance = self.dll["fmi2DoStep"], self.instance  # dll[name]: a function pointer of its own
        do_step.argtypes = (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)

        def step(t: float, h: float) -> int:
            return do_step(instance, t, h, 1)

        step.fmi_function = "fmi2DoStep"
        return step


class _FMI3Calls:
    """The same for FMI 3.0 (see :class:`_FMI2Calls`): nValues after the values; enumerations and Booleans
    through the port's buffer of their C type, copied around the call; fmi3DoStep's outputs in the
    component's flags, a request to end the simulation raised as a ComponentError."""

    SET = {REAL: "fmi3SetFloat64", INTEGER: "fmi3SetInt64", BOOLEAN: "fmi3SetBoolean"}
    GET = {REAL: "fmi3GetFloat64", INTEGER: "fmi3GetInt64", BOOLEAN: "fmi3GetBoolean"}

    def __init__(self, comp: FMUComponent):
        self.comp, self.dll, self.instance = comp, comp.fmu.dll, ctypes.c_void_p(comp.fmu.component)

    def transfer(self, port: _FMUPort, write: bool) -> Callable[[], int]:
        name = (self.SET if write else self.GET)[port.storage]
        n = ctypes.c_size_t(len(port))
        call = partial(self.dll[name], self.instance, port.c_vrs, n, port.c_values, n)
        if port.c_buffer is not None:
            values, buffer, bare = port.values, port.c_buffer, call
            if write:

                def call() -> int:
                    buffer[:] = values
                    return bare()
            else:

                def call() -> int:
                    status = bare()
                    values[:] = buffer
                    return status

        call.fmi_function = name
        return call

    def step(self) -> Callable[[float, float], int]:
        """fmi3DoStep(t, h) without an FMU state set back before t."""
        do_step, instance, comp = self.dll["fmi3DoStep"], self.instance, self.comp
        do_step.argtypes = (
            ctypes.c_void_p,
            ctypes.c_double,
            ctypes.c_double,
            ctypes.c_bool,
            *[ctypes.POINTER(fmi3Boolean)] * 3,
            ctypes.POINTER(fmi3Float64),
        )
        outputs, terminate = comp._step_outputs, comp._step_flags[1]

        def step(t: float, h: float) -> int:
            status = do_step(instance, t, h, True, *outputs)
            if terminate and status <= 1:  # a failed step is reported by its status
                raise ComponentError(
                    f"FMU instance {comp.name!r} ({comp.path.name}): fmi3DoStep at t = {t:.9g} s "
                    "asked to end the simulation (terminateSimulation)"
                )
            return status

        step.fmi_function = "fmi3DoStep"
        return step


def _holds_samples(path: Path) -> bool:
    """True if the FMU's modelDescription.xml carries this project's ZeroOrderHold annotation."""
    from xml.etree import ElementTree as ET

    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return (
        root.find(f"VendorAnnotations/Tool[@name='{VENDOR_TOOL}']/ZeroOrderHold") is not None
        or root.find(f"Annotations/Annotation[@type='{VENDOR_TOOL}']/ZeroOrderHold") is not None
    )


_TYPES = {"Real": REAL, "Float64": REAL, INTEGER: INTEGER, BOOLEAN: BOOLEAN, ENUMERATION: ENUMERATION}
_Instance = tuple  # (FMU2Slave or FMU3Slave, its log, its FMI 2.0 callbacks or None): what a pool keeps


class FMUPool:
    """FMUs extracted once and their instances kept from one run to the next (many runs in one process).

    A component made with a pool (``FMUComponent(..., pool=pool)``) reads its FMU's description from the
    pool's one extraction and, when a run starts, takes an idle instance of that FMU and instance name if
    there is one: at the end of each run the instance was terminated and reset (fmi2Reset, fmi3Reset: back
    to the instantiated state, every variable at its start value) instead of freed. An instance that refuses
    to terminate or reset is freed. ``paths`` names the FMUs of one robot ({"controller": path, "plant":
    path}) for :func:`~drrac_ctrl.scenario.build_master`. :meth:`close` frees the idle instances and the
    extractions.
    """

    def __init__(self, paths: Mapping[str, str | Path] | None = None):
        self.paths = {role: Path(p) for role, p in (paths or {}).items()}
        self.instantiations = 0  # instances created for the pool's components
        self._extracted: dict[Path, tuple[bool, object, str]] = {}  # FMU -> (sampled, description, folder)
        self._idle: dict[tuple, list[_Instance]] = {}
        self._lock = threading.Lock()
        self._closed = False

    def extracted(self, path: Path) -> tuple[bool, object, str]:
        """(holds samples, model description, extraction folder) of the FMU file ``path``, extracted on first use
        and kept under its resolved path until :meth:`close`."""
        key = path.resolve()
        with self._lock:
            if key not in self._extracted:
                self._extracted[key] = (
                    _holds_samples(path),
                    read_model_description(str(path), validate=False),
                    extract(str(path)),
                )
            return self._extracted[key]

    def take(self, key: tuple) -> _Instance | None:
        """An idle instance given back under ``key`` (resolved FMU path, instance name, debug logging), removed
        from the pool; None if there is none and the caller instantiates afresh."""
        with self._lock:
            idle = self._idle.get(key)
            return idle.pop() if idle else None

    def give(self, key: tuple, instance: _Instance) -> bool:
        """Keep the terminated ``instance`` (FMU2Slave or FMU3Slave, its log, its FMI 2.0 callbacks or None) after
        resetting it, for the next :meth:`take` with the same ``key`` (resolved FMU path, instance name, debug
        logging); False if it was not kept (the reset failed or the pool is closed), and the caller frees it."""
        try:
            instance[0].reset()
        except Exception:  # refused (an instance in the error state): the caller frees it
            return False
        with self._lock:
            if self._closed:
                return False
            self._idle.setdefault(key, []).append(instance)
        return True

    def close(self) -> None:
        """Free the idle instances and remove the extractions; instances given back later are not kept."""
        with self._lock:
            self._closed = True
            idle, self._idle = self._idle, {}
            folders, self._extracted = [e[2] for e in self._extracted.values()], {}
        for instances in idle.values():
            for fmu, log, _ in instances:
                fmu.freeInstance()
                _LOGS.pop(id(log), None)
        for folder in folders:
            shutil.rmtree(folder, ignore_errors=True)


class FMUComponent(Component):
    """An FMI 2.0 or 3.0 co-simulation FMU instance, driven through FMPy's low-level FMU2Slave or FMU3Slave.

    The FMU is extracted once; each run loads and instantiates it afresh, unless the component comes
    from an :class:`FMUPool`, which keeps extraction and instances over many runs. FMU log messages are
    captured through the logger callback (the last ``log_lines`` of them) and reported with any error.
    """

    def __init__(
        self,
        name: str,
        path: str | Path,
        *,
        sampled: bool | None = None,
        debug_logging: bool = False,
        log_lines: int = 50,
        pool: FMUPool | None = None,
    ):
        self.name, self.path, self.debug_logging, self.pool = name, Path(path), debug_logging, pool
        if not self.path.is_file():
            raise FileNotFoundError(f"FMU file {self.path} does not exist (build it with `drrac build`)")
        if pool is None:
            held = _holds_samples(self.path) if sampled is None else None
            self.md, unzipdir = read_model_description(str(self.path), validate=False), None
        else:
            held, self.md, unzipdir = pool.extracted(self.path)
        self.sampled = held if sampled is None else sampled
        self.fmi = {"2.0": 2, "3.0": 3}.get(self.md.fmiVersion)
        if self.fmi is None or self.md.coSimulation is None:
            raise ValueError(
                f"{self.path} is not an FMI 2.0 or 3.0 co-simulation FMU (FMI version {self.md.fmiVersion})"
            )
        indicators = {u.variable.name for u in getattr(self.md, "eventIndicators", [])}
        self.variables = {}
        for v in self.md.modelVariables:
            kind = _TYPES.get(v.type)
            if kind is None or v.causality == "independent" or v.name in indicators:
                continue  # strings, binaries, clocks, other integer types; time; event indicators
            items = tuple((item.name, int(item.value)) for item in v.declaredType.items) if kind == ENUMERATION else ()
            unit = v.unit or getattr(v.declaredType, "unit", None) or ""
            self.variables[v.name] = Variable(
                v.name,
                kind,
                v.causality,
                int(v.valueReference),
                _parse_start(kind, v.start),
                items,
                v.description or "",
                unit,
                v.variability or "",
            )
        self.unzipdir: str | None = unzipdir or extract(str(self.path))
        self.log: collections.deque[str] = collections.deque(maxlen=log_lines)
        self.fmu = None
        self._time: float | None = None
        self._start_time = 0.0
        self._callbacks = None
        # fmi3DoStep's outputs, and their pointers, made once
        self._step_flags = [fmi3Boolean() for _ in range(3)]
        self._last_time = fmi3Float64()
        self._step_outputs = [ctypes.byref(b) for b in self._step_flags] + [ctypes.byref(self._last_time)]

    def describe(self) -> str:
        """What error messages call the component: its instance name and FMU file name."""
        return f"FMU {self.name!r} ({self.path.name})"

    def port(self, variables: Sequence[Variable]) -> Port:
        return _FMUPort(variables, self.fmi)

    def _call(self, call: str, fn, *args):
        try:
            return fn(*args)
        except FMICallException as e:
            raise FMUError(self.name, self.path.name, call, self._time, e.status, self.log) from None

    def instantiate(self, start_time: float) -> None:
        if self.unzipdir is None:
            raise ComponentError(f"{self.describe()} was closed")
        self._time = self._start_time = start_time
        reused = self.pool.take(self._pool_key) if self.pool is not None else None
        if reused is not None:
            self.fmu, self.log, self._callbacks = reused
            self.log.clear()
        else:
            self._instantiate()
        if self.fmi == 2:
            self._call("fmi2SetupExperiment", self.fmu.setupExperiment, None, start_time, None)

    @property
    def _pool_key(self) -> tuple:
        return self.path.resolve(), self.name, self.debug_logging

    def _instantiate(self) -> None:
        if self.pool is not None:  # a log of its own: the one of an instance given back stays with that instance
            self.log = collections.deque(maxlen=self.log.maxlen)
        self.log.clear()
        self._callbacks = None
        args = dict(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self.fmu = FMU2Slave(**args) if self.fmi == 2 else FMU3Slave(**args)
        if self.fmi == 2:
            call = "fmi2Instantiate"
            self._callbacks = _callbacks_for(self.log)
            try:
                self.fmu.instantiate(callbacks=self._callbacks, loggingOn=self.debug_logging)
                instance = self.fmu.component
            except Exception:  # FMPy raises a bare Exception when fmi2Instantiate returns NULL
                instance = None
        else:  # FMPy's instantiate passes no instanceEnvironment: called directly, to route the log
            call = "fmi3InstantiateCoSimulation"
            resources = str(Path(self.unzipdir) / "resources") + os.sep
            instance = self.fmu.component = self.fmu.fmi3InstantiateCoSimulation(
                self.name.encode(),
                self.md.guid.encode(),
                resources.encode(),
                False,
                self.debug_logging,
                False,
                False,
                (fmi3ValueReference * 0)(),
                0,
                fmi3InstanceEnvironment(_log_key(self.log)),
                _LOG_MESSAGE,
                _NO_INTERMEDIATE_UPDATE,
            )
        if not instance:
            self.fmu = None
            lines = "\n".join(f"  {line}" for line in self.log) or "  (the FMU logged nothing)"
            raise ComponentError(
                f"FMU instance {self.name!r} ({self.path.name}): {call} returned NULL\nFMU log:\n{lines}"
            )
        if self.pool is not None:
            self.pool.instantiations += 1

    def read(self, port: Port) -> None:
        self._transfer(port, write=False)

    def write(self, port: Port) -> None:
        self._transfer(port, write=True)

    def _transfer(self, port: Port, write: bool) -> None:
        if len(port):
            call = self.bind(port, write)
            self.failed(call, call(), self._time)

    def bind(self, port: Port, write: bool) -> Callable[[], int]:
        return (_FMI2Calls if self.fmi == 2 else _FMI3Calls)(self).transfer(port, write)

    def bind_step(self) -> Callable[[float, float], int]:
        return (_FMI2Calls if self.fmi == 2 else _FMI3Calls)(self).step()

    def failed(self, call: Callable, status: int, time: float | None) -> None:
        """Raise FMUError, naming the FMI function of the bound ``call``, the ``time`` [s] and the FMU's log, if
        ``status``, the FMI status it returned, is worse than a warning."""
        if status > 1:
            raise FMUError(self.name, self.path.name, call.fmi_function, time, status, self.log)

    def enter_initialization_mode(self) -> None:
        if self.fmi == 2:
            self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        else:  # FMI 3.0 sets up the experiment here
            self._call("fmi3EnterInitializationMode", self.fmu.enterInitializationMode, None, self._start_time)

    def exit_initialization_mode(self) -> None:
        self._call(f"fmi{self.fmi}ExitInitializationMode", self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        self._time = t
        step = self.bind_step()
        self.failed(step, step(t, h), t)
        self._time = t + h  # the communication point reached: where later get/set calls happen

    def terminate(self) -> None:
        if self.fmu is None:
            return
        fmu, self.fmu = self.fmu, None
        try:
            fmu.terminate()
            if self.pool is not None and self.pool.give(self._pool_key, (fmu, self.log, self._callbacks)):
                self.log = collections.deque(maxlen=self.log.maxlen)  # the pooled instance keeps its log
                return
        except Exception:  # an instance in the error state may refuse to terminate; freeing it is still right
            pass
        fmu.freeInstance()

    def close(self) -> None:
        self.terminate()
        _LOGS.pop(id(self.log), None)
        if self.unzipdir is not None:
            if self.pool is None:  # a pool's extraction is the pool's to remove
                shutil.rmtree(self.unzipdir, ignore_errors=True)
            self.unzipdir = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
