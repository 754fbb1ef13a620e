"""The FMI 3.0 FMUs against the FMI 2.0 ones, which the rest of the suite checks against the numpy reference,
and against what FMI 3.0 adds: the same numbers through either interface (bit for bit), every paper scenario
run alike in both versions, and the FMI 3.0 API where it differs from FMI 2.0 (instantiation, value counts,
Int64 enumerations, the independent variable, event indicators as variables, what the FMUs refuse)."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3Float64, fmi3ValueReference
from fmu_support import Instance, fmus

from drrac_ctrl.master import Master
from drrac_ctrl.scenario import load_scenario, run_scenario

SCENARIOS = ["puma-exp1", "puma-exp2", "puma-exp3", "two-link-outside", "two-link-singular"]


class Fmu3:
    """One FMI 3.0 instance through FMPy's FMU3Slave or FMU3Model, values by name, its log kept."""

    def __init__(self, path, model_exchange: bool = False, name: str = "instance", **instantiate):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.type = {v.name: v.type for v in self.md.modelVariables}
        # A Co-Simulation-only FMU has no ModelExchange element, but its binary exports (and refuses)
        # fmi3InstantiateModelExchange: asked for Model Exchange, it is loaded by its Co-Simulation identifier.
        cls = FMU3Model if model_exchange else FMU3Slave
        interface = (self.md.modelExchange if model_exchange else None) or self.md.coSimulation
        self.fmu = cls(
            guid=instantiate.pop("token", self.md.guid),
            unzipDirectory=extract(str(path)),
            modelIdentifier=interface.modelIdentifier,
            instanceName=name,
        )
        self.log: list[tuple[int, str]] = []
        self.fmu.instantiate(
            logMessage=lambda env, status, category, message: self.log.append((status, message.decode())), **instantiate
        )

    def names(self, base: str) -> list[str]:
        return [f"{base}[{i}]" for i in range(1, 100) if f"{base}[{i}]" in self.vr] or [base]

    def set(self, **values) -> None:
        for base, value in values.items():
            names = self.names(base)
            vrs, vals = [self.vr[n] for n in names], list(np.atleast_1d(value))
            {"Float64": self.fmu.setFloat64, "Boolean": self.fmu.setBoolean, "Enumeration": self.fmu.setInt64}[
                self.type[names[0]]
            ](vrs, vals)

    def get(self, base: str) -> np.ndarray:
        vrs = [self.vr[n] for n in self.names(base)]
        return np.array(
            {"Float64": self.fmu.getFloat64, "Boolean": self.fmu.getBoolean, "Enumeration": self.fmu.getInt64}[
                self.type[self.names(base)[0]]
            ](vrs)
        )

    def errors(self) -> list[str]:
        return [m for status, m in self.log if status >= 3]


def _started(path, **values) -> Fmu3:
    inst = Fmu3(path)
    inst.fmu.enterInitializationMode(startTime=0.0)
    inst.set(**values)
    inst.fmu.exitInitializationMode()
    return inst


def _started2(path, **values) -> Instance:
    return Instance(path).start(**values)


# ---- the same numbers through either interface ----


def test_controller_through_fmi3_equals_fmi2_under_changing_inputs():
    """PUMA controller, pose task, DARAC: random inputs, steps of Ts/2, Ts and 2 Ts (held inputs into a
    later sample): every output of every step equal bit for bit."""
    rng = np.random.default_rng(3)
    params = dict(scheme=2, task=2, v_max=0.1, r_d=[0.3, 0.1, 0.5])
    a, b = _started2(fmus(2)["Puma560"]["controller"], **params), _started(fmus(3)["Puma560"]["controller"], **params)
    outputs = [v.name.split("[")[0] for v in b.md.modelVariables if v.causality == "output"]
    t = 0.0
    for h in rng.choice([0.0015, 0.003, 0.006], size=60):
        q, qd = rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6)
        a.set(q=q, qd=qd)
        b.set(q=q, qd=qd)
        a.fmu.doStep(t, h)
        b.fmu.doStep(t, h)
        t += h
        for name in dict.fromkeys(outputs):
            np.testing.assert_array_equal(b.get(name), a.get(name), err_msg=name)
    assert b.get("scheme")[0] == 2 and not b.errors()
    a.free()
    b.fmu.terminate()
    b.fmu.freeInstance()


def test_plant_model_exchange_through_fmi3_equals_fmi2():
    """PUMA plant in Model Exchange from a swinging start: the same states, derivatives and event indicators
    through both interfaces; fmi3 gives the counts, time and the indicators as variables z[k]."""
    md2 = read_model_description(str(fmus(2)["Puma560"]["plant"]))
    a = Instance(fmus(2)["Puma560"]["plant"], model_exchange=True).start(qd0=[0.0, 0.5, -0.3, 0.0, 0.0, 0.0])
    b = Fmu3(fmus(3)["Puma560"]["plant"], model_exchange=True)
    b.fmu.enterInitializationMode(startTime=0.0)
    b.set(qd0=[0.0, 0.5, -0.3, 0.0, 0.0, 0.0])
    b.fmu.exitInitializationMode()
    b.fmu.updateDiscreteStates()
    a.fmu.newDiscreteStates()
    a.fmu.enterContinuousTimeMode()
    b.fmu.enterContinuousTimeMode()
    nx, nz = b.fmu.getNumberOfContinuousStates(), b.fmu.getNumberOfEventIndicators()
    assert (nx, nz) == (len(md2.derivatives), md2.numberOfEventIndicators) == (12, 24)
    z_vrs = [b.vr[f"z[{k + 1}]"] for k in range(nz)]
    buf = (fmi3Float64 * max(nx, nz))()  # fmi2Real alike

    def values(call, n: int) -> np.ndarray:  # an FMU2Model or FMU3Model call filling buf
        call(buf, n)
        return np.array(buf[:n])

    x = values(a.fmu.getContinuousStates, nx)
    np.testing.assert_array_equal(values(b.fmu.getContinuousStates, nx), x)
    for k in range(1, 21):  # explicit Euler, the same states into both
        t = 1e-3 * k
        dx2 = values(a.fmu.getDerivatives, nx)
        np.testing.assert_array_equal(values(b.fmu.getContinuousStateDerivatives, nx), dx2)
        x = x + 1e-3 * dx2
        for inst in (a, b):
            inst.fmu.setTime(t)
            inst.fmu.setContinuousStates((fmi3Float64 * nx)(*x), nx)
        z2, z3 = values(a.fmu.getEventIndicators, nz), values(b.fmu.getEventIndicators, nz)
        np.testing.assert_array_equal(z3, z2)
        np.testing.assert_array_equal(b.fmu.getFloat64(z_vrs), z3)
        assert b.fmu.getFloat64([b.vr["time"]]) == [t]
        np.testing.assert_array_equal(b.get("r"), a.get("r"))
    a.free()
    b.fmu.freeInstance()


def test_event_indicators_are_1_in_co_simulation():
    """Co-Simulation integrates across friction and saturation itself: no indicator is in use."""
    b = _started(fmus(3)["TwoLinkArm"]["plant"])
    b.fmu.doStep(0.0, 0.01)
    assert b.fmu.getFloat64([b.vr[f"z[{k + 1}]"] for k in range(8)]) == [1.0] * 8
    b.fmu.freeInstance()


def test_fmu_states_serialize_between_fmi3_instances():
    """A state taken mid-run, serialized, restored into a second instance: both go on alike; the FMI 2.0
    FMU's serialized state is refused (another FMU)."""
    path = fmus(3)["TwoLinkArm"]["plant"]
    a, b = _started(path), _started(path)
    for k in range(5):
        a.fmu.doStep(0.005 * k, 0.005)
    blob = a.fmu.serializeFMUState(a.fmu.getFMUState())
    b.fmu.setFMUState(b.fmu.deserializeFMUState(blob))
    for inst in (a, b):
        inst.fmu.doStep(0.025, 0.005)
    np.testing.assert_array_equal(b.get("q"), a.get("q"))
    v2 = _started2(fmus(2)["TwoLinkArm"]["plant"])
    v2.fmu.doStep(0.0, 0.005)
    with pytest.raises(FMICallException):
        b.fmu.deserializeFMUState(v2.fmu.serializeFMUState(v2.fmu.getFMUState()))
    assert any("GUID" in m for m in b.errors()), b.log
    v2.free()
    a.fmu.freeInstance()
    b.fmu.freeInstance()


# ---- what the FMI 3.0 API adds, refused with a log line ----


@pytest.mark.parametrize(
    "kind, options, words",
    [
        ("controller", dict(eventModeUsed=True), "eventModeUsed must be false"),
        ("plant", dict(eventModeUsed=True), "hasEventMode"),
        ("controller", dict(token="{00000000-0000-0000-0000-000000000000}"), "instantiationToken does not match"),
    ],
)
def test_instantiation_refused_with_the_reason(kind, options, words):
    log = []
    md = read_model_description(str(fmus(3)["Puma560"][kind]))
    fmu = FMU3Slave(
        guid=options.pop("token", md.guid),
        unzipDirectory=extract(str(fmus(3)["Puma560"][kind])),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="x",
    )
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(logMessage=lambda env, status, category, message: log.append(message.decode()), **options)
    assert any(words in m for m in log), log


def test_the_controller_has_no_model_exchange():
    with pytest.raises(Exception, match="Failed to instantiate"):
        Fmu3(fmus(3)["TwoLinkArm"]["controller"], model_exchange=True)


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda b: b.fmu.setFloat64([b.vr["q[2]"]], [float("nan")]), "q[2] = nan is not a finite number"),
        (lambda b: b.fmu.setInt64([b.vr["ori_error"]], [2**40]), "ori_error = 1099511627776 must be <= 4"),
        (
            lambda b: b.fmu.fmi3GetFloat64(b.fmu.component, _vrs(b, "q[1]", "q[2]"), 2, (fmi3Float64 * 2)(), 1),
            "nValues = 1",
        ),
        (lambda b: b.fmu.setFloat64([b.vr["time"]], [1.0]), "time is the independent variable"),
        (lambda b: b.fmu.getInt32([b.vr["q[1]"]]), "no Int32 variables"),
        (lambda b: b.fmu.getFloat64([b.vr["scheme"]]), "scheme (value reference"),
        (lambda b: b.fmu.fmi3EnterEventMode(b.fmu.component), "not allowed in state StepMode"),
        (
            lambda b: b.fmu.fmi3SetIntervalDecimal(b.fmu.component, _vrs(b, "Ts"), 1, (fmi3Float64 * 1)(0.003)),
            "no Clock variables",
        ),
    ],
)
def test_refused_calls_say_why(call, words):
    """On a running controller (Step Mode), or, for the parameter, in Initialization Mode."""
    b = Fmu3(fmus(3)["TwoLinkArm"]["controller"])
    b.fmu.enterInitializationMode(startTime=0.0)
    if "ori_error" not in words:
        b.fmu.exitInitializationMode()
    with pytest.raises(FMICallException) as info:
        call(b)
    assert info.value.status == 3
    assert any(words in m for m in b.errors()), b.log
    b.fmu.freeInstance()


def _vrs(b: Fmu3, *names: str):
    return (fmi3ValueReference * len(names))(*[b.vr[n] for n in names])


# ---- the master and the scenarios on either version ----


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_every_paper_scenario_runs_alike_in_fmi2_and_fmi3(name):
    """`drrac run NAME --fmi 3` gives the rows of `drrac run NAME`, bit for bit, for each of the scenario's
    schemes and, for the two-link arm, with the plant FMU too (DARAC on two-link-outside diverges there:
    both stop at the same row)."""
    sc = load_scenario(name)
    plants = [None] if sc.default_plant() == "fmu" else [None, "fmu"]
    for plant in plants:
        for scheme in sc.schemes:
            r2, r3 = (run_scenario(sc, scheme, plant=plant, fmi=fmi) for fmi in (2, 3))
            assert r2.result.dtype == r3.result.dtype and len(r2.result) == len(r3.result)
            for column in r2.result.dtype.names:
                np.testing.assert_array_equal(r3.result[column], r2.result[column], err_msg=f"{scheme} {column}")
            assert r2.stopped == r3.stopped and r2.units == r3.units


def test_master_mixes_the_versions():
    """An FMI 2.0 controller with an FMI 3.0 plant runs the loop of two FMI 2.0 FMUs."""
    results = []
    for versions in ((2, 2), (2, 3), (3, 2)):
        m = Master()
        m.add_fmu("controller", fmus(versions[0])["TwoLinkArm"]["controller"])
        m.add_fmu("plant", fmus(versions[1])["TwoLinkArm"]["plant"])
        m.connect("plant.q", "controller.q")
        m.connect("plant.qd", "controller.qd")
        m.connect("controller.tau", "plant.tau")
        m.set("controller", scheme="DARAC", r_d=[0.0, 1.2])
        m.set("plant", q0=[0.3, 0.2])
        m.record("plant.q", "controller.tau", "controller.scheme", "plant.saturated")
        with m:
            results.append(m.run(0.5, 0.005))
    for r in results[1:]:
        assert r.dtype == results[0].dtype
        for column in r.dtype.names:
            np.testing.assert_array_equal(r[column], results[0][column], err_msg=column)
