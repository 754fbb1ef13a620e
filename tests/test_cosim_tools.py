"""The closed loops (controller FMU + plant FMU, wired as ``drrac_ctrl.scenario`` wires them) run by
independent co-simulation tools, against our master with the ordering and initial inputs each tool uses.

* OSP libcosim (``libcosimpy``), fixed-step algorithm: Jacobi, every slave steps from t_k on the values
  its connections carried at t_k. In initialisation mode it runs one round per slave of setting every
  slave's inputs, reading its outputs and passing them along the connections, so the controller's first
  torque is computed from the plant's start: ``Master.run(ordering="jacobi", initial_inputs="iterated")``.
  Its clock counts integer nanoseconds and hands each step the difference of the two time points as
  doubles, h_k = t_(k+1) - t_k, which differs from our constant h in the last bit at some steps: the
  results agree to rounding, not bit for bit. It ignores FMI 2.0 enumerations, so ``scheme``, ``task``
  and ``ori_error`` keep their start values (DRRAC, position, theta): the runs below are DRRAC.
* fmu-manipulation-toolbox's FMU container, nesting both FMUs into one Co-Simulation FMU run with FMPy.
  By default ("parallel") it sets all inputs, steps all FMUs, then reads all outputs: Jacobi, with the
  inputs of the first step taken from the outputs read after initialisation, which the controller computed
  from its own input start values (q = q' = 0): ``initial_inputs="outputs"``. Its ``sequential`` mode steps
  the FMUs in the order given, each on the outputs as they are then: our default Gauss-Seidel ordering.
  It keeps its own time, t_k = start + k h with constant h as our master does, so it agrees bit for bit.
  With the FMI 3.0 FMUs it is an FMI 3.0 container.
* Ecos (``ecospy``, C++ on fmi4c), with the FMI 3.0 FMUs: Jacobi after one round of passing the outputs
  along the connections in initialisation, as libcosim, ``initial_inputs="iterated"``; it keeps t_k = k h
  and agrees bit for bit. It skips enumerations, as libcosim does.

Rows: our master's row k holds the plant at t_k and the controller's sample k (computed in the step from
t_k); after the k-th step (k >= 1) both tools show the plant at t_k and the controller's sample k - 1.

The Jacobi loop delays the torque by one step. On ``two-link-outside`` (DRRAC, plant FMU) this makes the
loop unstable once the tip reaches the workspace boundary (0.25 s): our master stops the run as diverged,
a joint faster than the scenario's 100 rad/s, at 0.315 s ("outputs") or 0.35 s ("iterated"). Run on
regardless, libcosim and our master differ by less than 1e-15 rad in q up to 0.25 s, 5e-11 rad at 0.5 s,
2e-5 rad at 0.7 s and 1 rad at 0.9 s, and the plant FMU itself refuses to go on about a second in, where the
state has diverged (when exactly depends on rounding). So the Jacobi runs of that scenario end at 0.6 s and are
compared up to where our master stops them, and the two-link loop is compared over more than a second on
``two-link-singular`` (Jacobi, stable) and, with the container's sequential mode, on ``two-link-outside`` itself
(Gauss-Seidel, as ``drrac run --plant fmu`` runs it).
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest

from drrac_ctrl.components import BOOLEAN, ENUMERATION, INTEGER, REAL
from drrac_ctrl.fmu import DEFAULT_OUT
from drrac_ctrl.master import Master, SimulationStopped
from drrac_ctrl.scenario import build_master, load_scenario

pytestmark = pytest.mark.slow  # whole experiments and external tools

TOL = 1e-9
SCHEME = "DRRAC"  # libcosim cannot set the scheme enumeration; DRRAC is its start value

# (tool, scenario, stop time, master ordering, master initial inputs, the master stops the run as diverged,
# FMI version of the FMUs)
LOOPS = [
    ("libcosim", "puma-exp2", 1.002, "jacobi", "iterated", False, 2),
    ("libcosim", "two-link-singular", 1.5, "jacobi", "iterated", False, 2),
    ("libcosim", "two-link-outside", 0.6, "jacobi", "iterated", True, 2),
    ("container", "puma-exp2", 1.002, "jacobi", "outputs", False, 2),
    ("container", "two-link-singular", 1.5, "jacobi", "outputs", False, 2),
    ("container", "two-link-outside", 0.6, "jacobi", "outputs", True, 2),
    ("container-sequential", "puma-exp2", 1.002, "gauss-seidel", "outputs", False, 2),
    ("container-sequential", "two-link-outside", 1.5, "gauss-seidel", "outputs", False, 2),
    ("container", "puma-exp2", 1.002, "jacobi", "outputs", False, 3),
    ("container-sequential", "two-link-outside", 1.5, "gauss-seidel", "outputs", False, 3),
    ("ecos", "puma-exp2", 1.002, "jacobi", "iterated", False, 3),
    ("ecos", "two-link-singular", 1.5, "jacobi", "iterated", False, 3),
    ("ecos", "two-link-outside", 0.6, "jacobi", "iterated", True, 3),
    # The UR5e and the Panda: pose tasks, which libcosim cannot select (it keeps the enumeration `task` at its
    # start value, the position task), so the FMU container alone.
    ("container", "ur5e-reach", 1.002, "jacobi", "outputs", False, 2),
    ("container", "panda-reach", 1.002, "jacobi", "outputs", False, 2),
]


def _master(name: str, fmi: int) -> Master:
    """The scenario's loop with the controller FMU and the plant FMU (``drrac run NAME --plant fmu --fmi N``)."""
    return build_master(load_scenario(name), SCHEME, plant="fmu", fmu_dir=DEFAULT_OUT, fmi=fmi)


def _joints(m: Master) -> int:
    return sum(1 for name in m.component("plant").variables if name.startswith("q0["))


def _ours(name: str, stop: float, ordering: str, initial_inputs: str, fmi: int) -> tuple[dict[str, np.ndarray], bool]:
    """Our master's q, q', tau rows; and whether it stopped the run at the scenario's joint speed limit."""
    sc = load_scenario(name)
    with _master(name, fmi) as m:
        n = _joints(m)
        try:
            r, stopped = (
                m.run(
                    stop,
                    sc.Ts,
                    ordering=ordering,
                    initial_inputs=initial_inputs,
                    limits={"plant.qd": sc.max_joint_speed},
                ),
                False,
            )
        except SimulationStopped as e:
            r, stopped = e.result, True
    return {
        b: np.column_stack([r[f"{c}.{b}[{i + 1}]"] for i in range(n)])
        for c, b in (("plant", "q"), ("plant", "qd"), ("controller", "tau"))
    }, stopped


def _libcosim(m: Master, stop: float, step: float) -> dict[str, np.ndarray]:
    """Rows after each step of libcosim's fixed-step execution (row k - 1: after the k-th step)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)  # its warning that enumerations are ignored is said above
    step_ns = round(step * 1e9)
    execution = CosimExecution.from_step_size(step_ns)
    slaves, index = [], {}
    setters = {
        REAL: execution.real_initial_value,
        INTEGER: execution.integer_initial_value,
        BOOLEAN: execution.boolean_initial_value,
    }
    for comp in m.components:
        slaves.append(CosimLocalSlave(fmu_path=str(comp.path), instance_name=comp.name))
        index[comp.name] = execution.add_local_slave(slaves[-1])
        for name, value in m.start_values(comp.name).items():
            var = comp.variables[name]
            if var.type == ENUMERATION:
                assert value == var.start, f"libcosim cannot set the enumeration {comp.name}.{name} = {value}"
            else:
                assert setters[var.type](index[comp.name], var.vr, value), f"{comp.name}.{name}"
    for s, sv, d, dv in m.connections:
        assert execution.connect_real_variables(index[s], sv.vr, index[d], dv.vr) == 0, f"{s}.{sv.name}"
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    n = _joints(m)
    refs = {
        b: (index[c], [m.component(c).variables[f"{b}[{i + 1}]"].vr for i in range(n)])
        for c, b in (("plant", "q"), ("plant", "qd"), ("controller", "tau"))
    }
    rows: dict[str, list] = {b: [] for b in refs}
    for _ in range(round(stop / step)):
        assert execution.step(), execution.status()
        for b, (slave, vrs) in refs.items():
            rows[b].append(observer.last_real_values(slave, vrs))
    del execution  # before the slaves it holds
    return {b: np.array(v) for b, v in rows.items()}


def _ecos(m: Master, stop: float, step: float) -> dict[str, np.ndarray]:
    """Rows after each step of Ecos's fixed-step run (row k - 1: after the k-th step)."""
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure

    structure = EcosSimulationStructure()
    for comp in m.components:
        structure.add_model(comp.name, str(comp.path))
    for s, sv, d, dv in m.connections:
        structure.make_real_connection(f"{s}::{sv.name}", f"{d}::{dv.name}")
    values = {}
    for comp in m.components:
        for name, value in m.start_values(comp.name).items():
            var = comp.variables[name]
            if var.type == ENUMERATION:
                assert value == var.start, f"Ecos cannot set the enumeration {comp.name}.{name} = {value}"
            else:
                values[f"{comp.name}::{name}"] = bool(value) if var.type == BOOLEAN else float(value)
    structure.add_parameter_set("start", values)
    n = _joints(m)
    names = {
        b: [f"{c}::{b}[{i + 1}]" for i in range(n)] for c, b in (("plant", "q"), ("plant", "qd"), ("controller", "tau"))
    }
    rows: dict[str, list] = {b: [] for b in names}
    with EcosSimulation(structure=structure, step_size=step) as sim:
        sim.init(parameter_set="start")
        for _ in range(round(stop / step)):
            sim.step()
            for b, ids in names.items():
                rows[b].append([sim.get_real(i) for i in ids])
    return {b: np.array(v) for b, v in rows.items()}


def _container(m: Master, stop: float, step: float, folder: Path, sequential: bool, fmi: int) -> dict[str, np.ndarray]:
    """Rows of FMPy's run of the container FMU holding both FMUs (row k: after the k-th step, k >= 1); an FMI
    3.0 container for FMI 3.0 FMUs."""
    from fmpy import simulate_fmu
    from fmu_manipulation_toolbox.assembly import Assembly

    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.WARNING)
    files = {c.name: c.path.name for c in m.components}
    for c in m.components:
        shutil.copy(c.path, folder / c.path.name)

    def text(var, value) -> str:
        return (
            ("true" if value else "false")
            if var.type == BOOLEAN
            else repr(float(value))
            if var.type == REAL
            else str(int(value))
        )

    outputs = [f"{s}.{sv.name}" for s, sv, _, _ in m.connections]
    description = {
        "name": "loop.fmu",
        "step_size": step,
        "sequential": sequential,
        "auto_link": False,
        "auto_input": False,
        "auto_output": False,
        "fmu": [files[c.name] for c in m.components],
        "link": [[files[s], sv.name, files[d], dv.name] for s, sv, d, dv in m.connections],
        "start": [
            [files[c.name], name, text(c.variables[name], value)]
            for c in m.components
            for name, value in m.start_values(c.name).items()
        ],
        "output": [[files[s], sv.name, f"{s}.{sv.name}"] for s, sv, _, _ in m.connections],
    }
    (folder / "loop.json").write_text(json.dumps(description, indent=1))
    Assembly("loop.json", fmu_directory=folder).make_fmu(fmi_version=fmi)
    result = simulate_fmu(
        str(folder / "loop.fmu"), stop_time=stop, step_size=step, output_interval=step, output=outputs
    )
    n = _joints(m)
    assert len(result) == round(stop / step) + 1 and result["time"][-1] == pytest.approx(stop)
    return {
        b: np.column_stack([result[f"{c}.{b}[{i + 1}]"] for i in range(n)])[1:]
        for c, b in (("plant", "q"), ("plant", "qd"), ("controller", "tau"))
    }


@pytest.mark.parametrize(
    "tool, name, stop, ordering, initial_inputs, diverges, fmi",
    LOOPS,
    ids=[f"{t}-fmi{loop[-1]}-{n}" for t, n, *loop in LOOPS],
)
def test_tool_runs_the_loop_as_our_master(tool, name, stop, ordering, initial_inputs, diverges, fmi, tmp_path):
    step = load_scenario(name).Ts
    ours, stopped = _ours(name, stop, ordering, initial_inputs, fmi)
    assert stopped == diverges
    with _master(name, fmi) as m:
        if tool == "libcosim":
            theirs = _libcosim(m, stop, step)
        elif tool == "ecos":
            theirs = _ecos(m, stop, step)
        else:
            theirs = _container(m, stop, step, tmp_path, sequential=tool == "container-sequential", fmi=fmi)
    # The tools' row k - 1 (after step k): plant at t_k, controller sample k - 1. Ours, row k: both at t_k.
    k = min(len(ours["q"]) - 1, len(theirs["q"]))
    assert k * step >= (0.3 if diverges else 1.0)
    for b in ("q", "qd"):
        np.testing.assert_allclose(theirs[b][:k], ours[b][1 : k + 1], rtol=0, atol=TOL, err_msg=f"plant.{b}")
    np.testing.assert_allclose(theirs["tau"][:k], ours["tau"][:k], rtol=TOL, atol=TOL, err_msg="controller.tau")
