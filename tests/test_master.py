"""The co-simulation master: ordering, recording, connections, parameters, errors.

Small Python components whose closed loop has a closed-form recursion are the independent expectation
for the ordering semantics; the FMU tests check the low-level FMPy path and its error reports.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from drrac_ctrl import results
from drrac_ctrl.components import BOOLEAN, ENUMERATION, ComponentError, FMUError, PythonComponent
from drrac_ctrl.master import Master, PartialRun, SimulationInterrupted, SimulationStopped
from drrac_ctrl.results import ResultTooLarge, columns, csv_units, read_csv, write_csv


class Integrator(PythonComponent):
    """Continuous: x' = u over each step, x += u h (exact for u held)."""

    sampled = False

    def __init__(self, name: str, n: int = 1):
        super().__init__(name)
        self._x0 = self._declare("x0", "parameter", size=n, unit="m")
        self._u = self._declare("u", "input", size=n, unit="m/s")
        self._x = self._declare("x", "output", size=n, unit="m")
        self._flag = self._declare("positive", "output", False, type=BOOLEAN)

    def exit_initialization_mode(self) -> None:
        self._v[self._x] = self._v[self._x0]

    def do_step(self, t: float, h: float) -> None:
        self._v[self._x] = self._v[self._x] + h * self._v[self._u]
        self._v[self._flag] = float(self._v[self._x][0] > 0)


class Gain(PythonComponent):
    """Sampled: y = k x, computed in the step from the input at its start."""

    sampled = True

    def __init__(self, name: str, n: int = 1):
        super().__init__(name)
        self._k = self._declare("k", "parameter", -1.0)
        self._mode = self._declare("mode", "parameter", 1, type=ENUMERATION, items=(("plain", 1), ("double", 2)))
        self._x = self._declare("x", "input", size=n, unit="m")
        self._y = self._declare("y", "output", size=n, unit="m/s")
        self.steps: list[float] = []

    def do_step(self, t: float, h: float) -> None:
        self.steps.append(t)
        factor = 2.0 if self._v[self._mode][0] == 2 else 1.0
        self._v[self._y] = factor * self._v[self._k][0] * self._v[self._x]


def loop(order=("gain", "plant"), n=1) -> Master:
    m = Master()
    comps = {"gain": Gain("gain", n), "plant": Integrator("plant", n)}
    for name in order:
        m.add(comps[name])
    m.connect("plant.x", "gain.x")
    m.connect("gain.y", "plant.u")
    m.set("plant", x0=[1.0] * n)
    m.set("gain", k=-2.0)
    return m


H, N = 0.1, 10


def test_gauss_seidel_is_sampled_feedback_without_delay():
    res = loop().run(N * H, H)
    # x_{k+1} = x_k + h k x_k: the torque of sample k (here y_k = k x_k) acts over [t_k, t_k + h).
    x = [1.0]
    for _ in range(N):
        x.append(x[-1] * (1.0 + H * -2.0))
    np.testing.assert_allclose(res["plant.x[1]"], x, rtol=1e-15)
    np.testing.assert_allclose(res["gain.y[1]"], -2.0 * np.array(x), rtol=1e-15)  # row k: sample k from x_k
    np.testing.assert_allclose(res["time"], H * np.arange(N + 1), rtol=0, atol=1e-15)


def test_jacobi_delays_the_loop_by_one_step():
    res = loop().run(N * H, H, ordering="jacobi")
    # Both read the previous point: u_k = y_{k-1} = k x_{k-1}, with y_{-1} the output after initialisation (0).
    x, y_prev = [1.0], 0.0
    for _ in range(N):
        x_k = x[-1]
        x.append(x_k + H * y_prev)
        y_prev = -2.0 * x_k
    np.testing.assert_allclose(res["plant.x[1]"], x, rtol=1e-15)


def test_jacobi_zero_start_feeds_zeros_first():
    res = loop().run(N * H, H, ordering="jacobi", initial_inputs="zero")
    # The first gain sample sees x = 0 instead of x0, so y_0 = 0 and the plant only moves from step 2 on.
    assert res["gain.y[1]"][0] == 0.0
    x, y_prev = [1.0], 0.0
    for k in range(N):
        x_k = x[-1]
        x.append(x_k + H * y_prev)
        y_prev = -2.0 * (x_k if k > 0 else 0.0)
    np.testing.assert_allclose(res["plant.x[1]"], x, rtol=1e-15)


def test_gauss_seidel_order_matters():
    # Plant first: its first step sees the gain's output after initialisation (0); from then on the gain
    # samples the state the plant has just reached, so x_{k+1} = (1 - 2h) x_k from k = 1.
    res = loop(("plant", "gain")).run(N * H, H)
    x = [1.0, 1.0]
    for _ in range(N - 1):
        x.append(x[-1] * (1.0 + H * -2.0))
    np.testing.assert_allclose(res["plant.x[1]"], x, rtol=1e-15)


def test_last_row_is_complete_and_sampled_components_step_once_more():
    m = loop()
    gain = m.component("gain")
    res = m.run(N * H, H)
    assert gain.steps == pytest.approx(list(H * np.arange(N + 1)))
    assert res["gain.y[1]"][-1] == pytest.approx(-2.0 * res["plant.x[1]"][-1], rel=1e-15)


def test_arrays_connect_as_a_whole_and_record_with_types():
    m = loop(n=3)
    m.set("plant", x0=[1.0, 2.0, -3.0])
    m.record("plant.x", "plant.positive", "gain.mode", "gain.k")
    res = m.run(2 * H, H)
    assert res.dtype.names == (
        "time",
        "plant.x[1]",
        "plant.x[2]",
        "plant.x[3]",
        "plant.positive",
        "gain.mode",
        "gain.k",
    )
    assert res.dtype["plant.positive"] == np.bool_ and res.dtype["gain.mode"] == np.int32
    np.testing.assert_allclose(columns(res, "plant.x")[1], np.array([1.0, 2.0, -3.0]) * (1 - 2 * H))
    assert list(res["gain.k"]) == [-2.0] * 3


def test_enumeration_by_name_and_number():
    m = loop()
    m.set("gain", mode="DOUBLE")  # case-insensitive item name
    res = m.run(H, H)
    assert res["gain.y[1]"][0] == -4.0
    m.set("gain", mode=1)
    assert m.start_values("gain")["mode"] == 1


@pytest.mark.parametrize(
    "action, message",
    [
        (lambda m: m.connect("plant.xx", "gain.x"), "no variable 'xx'; close matches: x"),
        (
            lambda m: m.connect("plant.x", "gain.y"),
            "gain.y[1] has causality 'output': only an input can be connected to",
        ),
        (
            lambda m: m.connect("gain.x", "plant.u"),
            "gain.x[1] has causality 'input': only an output can drive a connection",
        ),
        (lambda m: m.connect("plant.x", "gain.x"), "already connected to plant.x[1]"),
        (lambda m: m.connect("plant.positive", "gain.k"), "gain.k has causality 'parameter'"),
        (lambda m: m.connect("plant", "gain.x"), "must be written instance.variable"),
        (lambda m: m.connect("plnt.x", "gain.x"), "no instance named 'plnt'; close matches: plant"),
        (lambda m: m.set("gain", mode="triple"), "has no item 'triple'; choose one of ['plain', 'double']"),
        (lambda m: m.set("gain", k="fast"), "needs a number"),
        (lambda m: m.set("plant", x0=[1.0, 2.0]), "plant.x0 has 1 element(s), got 2 value(s)"),
        (lambda m: m.set("plant", x=[1.0]), "plant.x[1] has causality 'output': only parameters and inputs can be set"),
        (lambda m: m.add(Gain("gain")), "already exists"),
        (lambda m: m.run(1.0, 0.3), "whole number"),
        (lambda m: m.run(1.0, 0.1, ordering="random"), "unknown ordering"),
    ],
)
def test_clear_errors(action, message):
    with pytest.raises(ValueError) as info:
        action(loop())
    assert message in str(info.value)


def test_size_and_type_mismatch():
    m = Master()
    m.add(Integrator("a", 2))
    m.add(Gain("b", 3))
    with pytest.raises(ValueError, match=r"cannot connect a.x \(2 elements\) to b.x \(3 elements\): sizes differ"):
        m.connect("a.x", "b.x")
    m.add(Integrator("c", 1))
    with pytest.raises(ValueError, match=r"cannot connect a.positive \(Boolean\) to c.u\[1\] \(Real\)"):
        m.connect("a.positive", "c.u")


def test_limits_stop_the_run_with_the_rows_so_far():
    m = loop()
    m.set("gain", k=20.0)  # x grows by 3x per step
    with pytest.raises(SimulationStopped) as info:
        m.run(N * H, H, limits={"plant.x": 50.0})
    e = info.value
    assert e.time == pytest.approx(4 * H)  # 1, 3, 9, 27, 81
    np.testing.assert_allclose(e.result["plant.x[1]"], [1.0, 3.0, 9.0, 27.0])
    assert "plant.x[1] = 81" in str(e)


def test_stopped_runs_carry_their_units():
    m = loop()
    m.set("gain", k=20.0)
    with pytest.raises(SimulationStopped) as info:
        m.run(N * H, H, limits={"plant.x": 50.0})
    assert isinstance(info.value, PartialRun)
    assert info.value.units == {"time": "s", "plant.x[1]": "m", "gain.y[1]": "m/s", "plant.positive": ""}


def _interrupt_at(k_stop: int):
    def progress(k: int, n: int) -> None:
        if k == k_stop:
            raise KeyboardInterrupt

    return progress


@pytest.mark.parametrize("at", [3, N])
def test_ctrl_c_keeps_the_complete_rows(at):
    m = loop()
    with pytest.raises(SimulationInterrupted) as info:
        m.run(N * H, H, progress=_interrupt_at(at))  # progress(k) is called once row k is complete
    e = info.value
    assert isinstance(e, KeyboardInterrupt) and isinstance(e, PartialRun)  # code that knows only Ctrl-C stops
    k = np.arange(at + 1)
    np.testing.assert_allclose(e.result["plant.x[1]"], (1.0 - 2.0 * H) ** k)  # x_k = (1 - 2h)^k x_0
    assert e.time == pytest.approx(min(at + 1, N) * H) and e.units["plant.x[1]"] == "m"


def test_ctrl_c_inside_a_step_keeps_the_rows_before_it():
    m = loop()

    def interrupted(t, h):
        raise KeyboardInterrupt

    plant = m.component("plant")
    steps = plant.do_step
    plant.do_step = lambda t, h: interrupted(t, h) if t > 5.5 * H else steps(t, h)
    with pytest.raises(SimulationInterrupted) as info:
        m.run(N * H, H)
    # The plant steps last in sweep k = 6; row 6 is not complete then, rows 0..5 are.
    np.testing.assert_allclose(info.value.result["time"], H * np.arange(6))
    np.testing.assert_allclose(info.value.result["gain.y[1]"], -2.0 * (1.0 - 2.0 * H) ** np.arange(6))


def test_results_beyond_the_available_memory_are_refused_before_the_run(monkeypatch):
    m = loop()
    table = (N + 1) * 4 * 8  # rows t_0..t_N x (time, gain.y[1], plant.x[1], plant.positive) floats
    assert m.result_bytes(N * H, H) == table
    # The run holds its table twice at its end (the float table and the structured array).
    monkeypatch.setattr(results, "available_memory", lambda: 2 * table - 1)
    message = (
        f"the results of {N + 1} rows x 4 columns need {2 * table} B of memory, {2 * table - 1} B is "
        f"available: run to {N * H * (2 * table - 1) / (2 * table):.3g} s or less"
    )
    with pytest.raises(ResultTooLarge, match=re.escape(message)):
        m.run(N * H, H)
    assert m.component("gain").steps == []  # refused before anything ran
    monkeypatch.setattr(results, "available_memory", lambda: 2 * table)
    assert len(m.run(N * H, H)) == N + 1


def test_an_allocation_that_fails_is_refused_with_what_to_do(monkeypatch):
    monkeypatch.setattr(results, "available_memory", lambda: None)  # a platform that does not say
    with pytest.raises(ResultTooLarge, match="more than can be allocated: run a shorter time"):
        loop().run(1e16 * H, H)  # 1e16 rows: beyond any address space


def test_python_component_failure_names_instance_call_and_time():
    m = loop()
    m.set("gain", k=float("nan"))

    def failing(t, h):
        raise ArithmeticError("overflow in gain")

    m.component("gain").do_step = failing
    with pytest.raises(ComponentError, match=r"Gain 'gain': do_step failed at t = 0 s: ArithmeticError: overflow"):
        m.run(N * H, H)


def test_csv_round_trip(tmp_path):
    m = loop()
    m.record("plant.x", "plant.positive", "gain.mode")
    res = m.run(N * H, H)
    units = m.units(res.dtype.names)
    path = write_csv(res, tmp_path / "run.csv", units)
    assert path.read_text().splitlines()[0] == "time [s],plant.x[1] [m],plant.positive,gain.mode"
    back = read_csv(path)
    assert back.dtype.names == res.dtype.names
    for name in res.dtype.names:
        np.testing.assert_array_equal(back[name], res[name].astype(float))
    assert csv_units(path) == {"time": "s", "plant.x[1]": "m"}
    assert read_csv(write_csv(res, tmp_path / "plain.csv")).dtype.names == res.dtype.names  # without units


# --- FMUs ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def fmi(request) -> int:
    """The FMI version of the FMUs."""
    return request.param


@pytest.fixture(scope="module")
def two_link_fmus(fmi):
    from drrac_ctrl.fmu import ensure_fmus

    return ensure_fmus("two_link", fmi)


def test_fmu_variables_enumerations_and_defaults(two_link_fmus):
    m = Master()
    ctrl = m.add_fmu("controller", two_link_fmus["controller"])
    # The controller FMU declares that its outputs are held samples; the plant FMU does not.
    assert ctrl.sampled and not m.add_fmu("plant", two_link_fmus["plant"]).sampled
    assert not m.add_fmu("forced", two_link_fmus["controller"], sampled=False).sampled
    assert [n for n, _ in ctrl.variables["scheme"].items] == ["RAC", "DARAC", "DRRAC", "VRRAC"]
    assert ctrl.variables["Ts"].causality == "parameter"
    with pytest.raises(ValueError, match="no variable 'quat_d'"):
        m.set("controller", quat_d=[1, 0, 0, 0])  # the planar arm has no orientation rows
    m.close()


@pytest.mark.parametrize("instance, values", [("controller", {"Ts": -1.0}), ("plant", {"h_int": -1.0})])
def test_fmu_error_reports_instance_call_time_and_log(two_link_fmus, fmi, instance, values):
    m = Master()
    m.add_fmu("controller", two_link_fmus["controller"], sampled=True)
    m.add_fmu("plant", two_link_fmus["plant"])
    m.connect("plant.q", "controller.q")
    m.connect("controller.tau", "plant.tau")
    m.set(instance, values)
    with pytest.raises(FMUError) as info:
        m.run(0.1, 0.005)
    e = info.value
    assert e.instance == instance and e.status >= 3
    assert e.call.startswith(f"fmi{fmi}") and e.time == 0.0
    assert e.log, "the FMU's own message should be captured through the logger callback"
    assert f"FMU instance {instance!r}" in str(e) and e.log[-1] in str(e)
    m.close()


class NanAfter(PythonComponent):
    """Sampled source: tau = 0, then NaN from t_bad on."""

    sampled = True

    def __init__(self, name: str, t_bad: float):
        super().__init__(name)
        self.t_bad = t_bad
        self._tau = self._declare("tau", "output", size=2)

    def do_step(self, t: float, h: float) -> None:
        self._v[self._tau] = np.nan if t >= self.t_bad - 1e-12 else 0.0


def test_fmu_error_during_the_run_reports_the_time(two_link_fmus, fmi):
    m = Master()
    m.add(NanAfter("source", 0.015))
    m.add_fmu("plant", two_link_fmus["plant"])
    m.add_fmu("other", two_link_fmus["plant"])  # instantiated later: its log must stay its own
    m.connect("source.tau", "plant.tau")
    with pytest.raises(FMUError) as info:
        m.run(0.1, 0.005)
    e = info.value
    assert (e.instance, e.call, e.time) == (
        "plant",
        "fmi2SetReal" if fmi == 2 else "fmi3SetFloat64",
        pytest.approx(0.015),
    )
    assert "at t = 0.015 s" in str(e) and any("tau[1] = nan" in line for line in e.log)
    assert not any("nan" in line for line in m.component("other").log)
    m.close()


def test_fmu_and_reference_components_interchange(two_link_fmus):
    """The same loop with the FMU plant and with the numpy plant, open loop under a constant torque."""
    from drrac_ctrl.components import ReferencePlant
    from plant.robot import load_robot
    from plant.simulate import PlantOptions, rk4_step

    robot = load_robot("two_link")
    q0, tau = np.array([0.3, 1.2]), np.array([5.0, -2.0])
    results = []
    for comp in ("fmu", "reference"):
        m = Master()
        if comp == "fmu":
            m.add_fmu("plant", two_link_fmus["plant"])
        else:
            m.add(ReferencePlant("plant", robot))
        m.set("plant", q0=q0, tau=tau)
        m.record("plant.q", "plant.qd")
        results.append(m.run(0.05, 0.005))
        m.close()
    q, qd = q0, np.zeros(2)
    for _ in range(10):  # an independent loop over the reference integrator
        q, qd, _ = rk4_step(robot, q, qd, tau, 0.005, 1e-3, PlantOptions())
    for res in results:
        np.testing.assert_allclose(columns(res, "plant.q")[-1], q, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(columns(res, "plant.qd")[-1], qd, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("robot_name", ["two_link", "puma560"])
def test_reference_components_carry_the_units_of_the_fmus(robot_name):
    """Every variable the numpy components share with the FMUs by name has the FMU's unit."""
    from drrac_ctrl.components import FMUComponent, IdealPlant, ReferenceController, ReferencePlant, SetpointSource
    from drrac_ctrl.fmu import ensure_fmus
    from drrac_ctrl.schedule import Schedule
    from plant.robot import load_robot

    robot = load_robot(robot_name)
    paths = ensure_fmus(robot)
    ctrl, plant = FMUComponent("c", paths["controller"]), FMUComponent("p", paths["plant"])
    k = 2 if robot_name == "two_link" else 3
    setpoint = SetpointSource("s", Schedule(kind="step", target=np.zeros(k), start=np.zeros(k)), robot)
    pairs = [
        (ReferenceController("c", robot), ctrl),
        (ReferencePlant("p", robot), plant),
        (IdealPlant("p", robot), plant),
        (setpoint, ctrl),
    ]
    for ref, fmu in pairs:
        shared = set(ref.variables) & set(fmu.variables)
        assert len(shared) >= 6
        for name in shared:
            assert ref.variables[name].unit == fmu.variables[name].unit, (type(ref).__name__, name)
    assert IdealPlant("p", robot).variables["qdd[1]"].unit == plant.variables["der(qd[1])"].unit == "rad/s2"
    assert ctrl.variables["tau[1]"].unit == "N.m" and plant.variables["q[1]"].unit == "rad"
    ctrl.close()
    plant.close()
