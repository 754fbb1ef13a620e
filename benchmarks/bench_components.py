"""Per-call cost of the PUMA 560 components: the numpy reference against the FMU driven through FMPy.

    python -m benchmarks.bench_components [--repeat R] [--quick] [--fmu-dir DIR]

Run from the project folder. Cases, each timed in every repeat (see benchmarks/README.md):

- one controller sample (DRRAC; position task from the start of puma-exp2, pose task from puma-exp3):
  numpy ``SampledController.sample`` (baseline) against the controller FMU: set the inputs, ``doStep``
  at a sample instant, get the outputs, once through FMPy's ``FMU2Slave.setReal/doStep/getReal`` and
  once through the calls the master binds once per run (``FMUComponent.bind``, ``bind_step``: the FMU's
  ``fmi2SetReal/fmi2DoStep/fmi2GetReal`` as bare ctypes calls on C arrays prepared once);
- one plant communication step of Ts = 3 ms: ``plant.simulate.rk4_step`` (baseline) against the plant FMU;
- the same controller round trip when the step computes nothing (a step between samples, outputs
  held): the floor of what a master written in Python can reach per component and step.
"""

from __future__ import annotations

import contextlib
import itertools
import sys
from collections.abc import Callable

import numpy as np

from benchmarks.common import (
    Options,
    Result,
    Section,
    measure,
    run_one,
    speedup,
    start,
)
from drrac_ctrl.components import REAL, FMUComponent, expand
from drrac_ctrl.controller import ControllerParams, SampledController
from drrac_ctrl.master import Master
from drrac_ctrl.scenario import Scenario, build_master, fmu_paths, load_scenario
from plant.dynamics import gravity_torque
from plant.simulate import PlantOptions, rk4_step

SCHEME = "DRRAC"
TASKS = {"position": "puma-exp2", "pose": "puma-exp3"}  # the paper's PUMA experiments with each task
QD = 0.1  # rad/s on every joint: a moving arm, so that the velocity terms are not zero
HELD_TS = 1e6  # s: a sampling period no timed step reaches, so every step after the first holds
Cases = dict[str, Callable[[], object]]  # case name -> one call


class RoundTrip:
    """Set inputs, doStep, get outputs on one FMU2Slave instance, value references resolved once.

    Each call steps the instance by h from its own time, so a controller with Ts = h samples in every call.
    """

    def __init__(self, comp: FMUComponent, inputs: list[str], values: np.ndarray, outputs: list[str], h: float):
        self.fmu, self.h, self.k = comp.fmu, h, itertools.count()
        self.inp = comp.port([v for name in inputs for v in expand(comp.variables, name)])
        self.out = comp.port([v for name in outputs for v in expand(comp.variables, name)])
        self.inp.values[:] = values
        self.in_vrs, self.in_values = [int(vr) for vr in self.inp.vrs], [float(x) for x in values]
        self.out_vrs = [int(vr) for vr in self.out.vrs]
        self.write, self.step, self.read = comp.bind(self.inp, True), comp.bind_step(), comp.bind(self.out, False)

    def fmpy_api(self) -> None:
        """FMU2Slave.setReal/doStep/getReal: Python lists, turned into C arrays in every call."""
        self.fmu.setReal(self.in_vrs, self.in_values)
        self.fmu.doStep(next(self.k) * self.h, self.h)
        self.fmu.getReal(self.out_vrs)

    def prepared(self) -> None:
        """The bound calls (the master's), their statuses checked as the master checks them."""
        if self.write() or self.step(next(self.k) * self.h, self.h) or self.read():
            raise RuntimeError("an FMU call failed")

    def output(self, name: str) -> np.ndarray:
        """The last values of output array ``name``."""
        return self.out.values[[v.name.partition("[")[0] == name for v in self.out.variables]]


def _rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _controller_inputs(sc: Scenario, task: str) -> dict[str, np.ndarray]:
    """The controller's inputs at the scenario's start, moving at QD: q, qd, r_d (and quat_d for a pose task)."""
    q0, _ = sc.initial_state()
    sp = sc.schedule(q0)
    inputs = {"q": q0, "qd": np.full(q0.size, QD), "r_d": sp.target}
    return {**inputs, "quat_d": sp.quat} if task == "pose" else inputs


def _real_outputs(comp: FMUComponent) -> list[str]:
    return [name for name, v in comp.variables.items() if v.causality == "output" and v.type == REAL]


def add_controller(cases: Cases, checks: dict[str, float], m: Master, sc: Scenario, task: str) -> None:
    """Cases '<task> numpy|fmpy|prepared': one controller sample."""
    x = _controller_inputs(sc, task)
    ctrl = SampledController(sc.robot, ControllerParams(scheme=SCHEME, **sc.controller))
    cases[f"{task} numpy"] = lambda: ctrl.sample(x["q"], x["qd"], x["r_d"], quat_d=x.get("quat_d"))
    comp = m.component("controller")
    start(comp, m.start_values("controller"))
    rt = RoundTrip(comp, list(x), np.concatenate(list(x.values())), _real_outputs(comp), sc.Ts)
    rt.prepared()
    checks[f"controller FMU, {task} task: tau against numpy"] = _rel_diff(
        rt.output("tau"), cases[f"{task} numpy"]().tau
    )
    cases[f"{task} fmpy"], cases[f"{task} prepared"] = rt.fmpy_api, rt.prepared


def add_plant(cases: Cases, checks: dict[str, float], m: Master, sc: Scenario) -> str:
    """Cases 'plant numpy|fmpy|prepared': one plant step of Ts from the scenario's start (at rest).

    The torque is the gravity torque there: the plant FMU stays near that state over the many timed
    steps instead of spinning up (argument reduction of sin/cos would get dearer with large angles).
    Returns what one step is.
    """
    robot = sc.robot
    q0, qd0 = sc.initial_state(robot)
    tau = gravity_torque(robot, q0)
    opts = PlantOptions(**{k: v for k, v in sc.plant_options.items() if k != "h_int"})
    h_int = sc.plant_options.get("h_int", 1e-3)
    cases["plant numpy"] = lambda: rk4_step(robot, q0, qd0, tau, sc.Ts, h_int, opts)
    comp = m.component("plant")
    start(comp, m.start_values("plant"))
    free_fall = RoundTrip(comp, ["tau"], np.zeros(robot.n), ["q", "qd"], sc.Ts)
    free_fall.prepared()
    _, qd1, _ = rk4_step(robot, q0, qd0, np.zeros(robot.n), sc.Ts, h_int, opts)
    checks["plant FMU: q' after one step without torque against rk4_step"] = _rel_diff(free_fall.output("qd"), qd1)
    comp.terminate()
    start(comp, m.start_values("plant"))  # a fresh instance at rest for the timing
    rt = RoundTrip(comp, ["tau"], tau, ["q", "qd"], sc.Ts)
    cases["plant fmpy"], cases["plant prepared"] = rt.fmpy_api, rt.prepared
    return f"H = Ts = {sc.Ts * 1e3:g} ms, RK4 with h_int = {h_int * 1e3:g} ms ({sc.name} start, at rest)"


def add_held(cases: Cases, stack: contextlib.ExitStack, m: Master, sc: Scenario, fmu_dir: str | None) -> None:
    """Cases 'held fmpy|prepared': the position-task round trip on a controller whose steps only hold."""
    comp = stack.enter_context(
        contextlib.closing(FMUComponent("held", fmu_paths(sc.robot, fmu_dir)["controller"], sampled=True))
    )
    start(comp, {**m.start_values("controller"), "Ts": HELD_TS})
    x = _controller_inputs(sc, "position")
    rt = RoundTrip(comp, list(x), np.concatenate(list(x.values())), _real_outputs(comp), sc.Ts)
    rt.prepared()  # the step at t = 0 computes sample 0; every later one holds it
    cases["held fmpy"], cases["held prepared"] = rt.fmpy_api, rt.prepared


def run(opts: Options) -> Result:
    """Measure every case; the checks and the three sections of rows."""
    cases: Cases = {}
    checks: dict[str, float] = {}
    with contextlib.ExitStack() as stack:
        for task, name in TASKS.items():
            sc = load_scenario(name)
            m = stack.enter_context(build_master(sc, SCHEME, fmu_dir=opts.fmu_dir))
            add_controller(cases, checks, m, sc, task)
            if task == "position":
                plant_step = add_plant(cases, checks, m, sc)
                add_held(cases, stack, m, sc, opts.fmu_dir)
        t = measure(cases, opts.repeat, opts.block)

    result = Result(checks=[f"{what}: max relative difference {diff:.1e}" for what, diff in checks.items()])
    for task, name in TASKS.items():
        s = Section(f"Controller sample, PUMA 560, {SCHEME}, {task} task ({name} start, q' = {QD} rad/s)", "us/sample")
        s.add("numpy SampledController.sample (baseline)", t[f"{task} numpy"])
        s.add(
            "controller FMU, fmpy setReal/doStep/getReal",
            t[f"{task} fmpy"],
            speedup(t[f"{task} fmpy"], t[f"{task} numpy"], "numpy"),
        )
        s.add(
            "controller FMU, the master's bound ctypes calls",
            t[f"{task} prepared"],
            speedup(t[f"{task} prepared"], t[f"{task} numpy"], "numpy"),
        )
        result.sections.append(s)
    s = Section(f"Plant communication step, PUMA 560, {plant_step}", "us/step")
    s.add("numpy rk4_step (baseline)", t["plant numpy"])
    s.add(
        "plant FMU, fmpy setReal/doStep/getReal", t["plant fmpy"], speedup(t["plant fmpy"], t["plant numpy"], "numpy")
    )
    s.add(
        "plant FMU, the master's bound ctypes calls",
        t["plant prepared"],
        speedup(t["plant prepared"], t["plant numpy"], "numpy"),
    )
    result.sections.append(s)
    s = Section("Controller round trip computing nothing (step between samples, outputs held)", "us/call")
    for style, label in (("fmpy", "fmpy setReal/doStep/getReal"), ("prepared", "the master's bound ctypes calls")):
        s.add(label, t[f"held {style}"], speedup(t[f"held {style}"], t[f"position {style}"], "its position sample"))
    for task in TASKS:
        sample, floor = np.median(t[f"{task} prepared"]) * 1e6, np.median(t["held prepared"]) * 1e6
        s.notes.append(
            f"of a {task}-task FMU sample ({sample:.1f} us), ~{sample - floor:.1f} us is the C computation, "
            f"the rest ({floor:.1f} us) the round trip itself"
        )
    result.sections.append(s)
    return result


def main(argv: list[str] | None = None) -> int:
    return run_one(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())
