"""The FMUs loaded the way other toolchains load them, on their default settings and on the paper's step.

Importers: FMPy's command line (``fmpy simulate``), the Modelica Association's ``fmusim`` (Co-Simulation, and
Model Exchange with CVODE) and the FMU Compliance Checker (Co-Simulation, and Model Exchange with explicit
Euler), each run to 10 s with nothing set but the stop time (and the step where it says so); the FMI 3.0
FMUs in FMPy and fmusim (the checker reads FMI 1.0 and 2.0 only). Besides exit
code, a finite CSV and its last time, each run is checked against what the numpy reference expects:

* controller: its inputs keep their start values (q = q' = 0, ...), so every row holds the outputs of the
  reference controller (``SampledController.sample``) on those values, whatever the step;
* plant: released at rest under gravity with zero torque. The two-link arm has no friction, so its energy
  stays constant (to the integrator's accuracy); the PUMA's friction makes its energy fall and never rise.
  Co-Simulation's first rows equal the numpy RK4 reference plant at the same step; Model Exchange keeps
  the joints that Coulomb friction can hold exactly at rest; explicit Euler's first rows equal an explicit
  Euler of the numpy dynamics.

The importers' own quirks (``../shared/tools/README.md``): fmusim exits 0 on NaN results, the checker exits
0 even on fatal errors (its log is read instead) and steps at stop time / 500 unless given ``-h``.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmu_support import fmus
from importers import (
    PlantDefaults,
    Run,
    controller_outputs_at_defaults,
    find_tool,
    joint_columns,
    read_csv,
    require_tool,
    run_all,
)

from plant.dynamics import forward_dynamics
from plant.simulate import rk4_step

pytestmark = pytest.mark.slow  # whole experiments and external tools

STOP = 10.0
PAPER_STEP = {"Puma560": 0.003, "TwoLinkArm": 0.005}  # the paper's sampling periods (Sections 3.3 and 5)
# The UR5e and the Panda run once per importer, to keep the run short: on the default step, but the checker on
# a shorter one. Its default, stop time / 500 = 20 ms, is beyond the stability of explicit Euler for these arms
# without motor inertia (the Panda's state diverges at 2.6 s); the UR5e is stable on 3 ms, its scenarios'
# sampling period, the Panda on 1 ms, its plant's RK4 step (on 3 ms its energy gains 18 J between rows).
NEW_ARMS = {"UR5e": 0.003, "Panda": 0.001}


@dataclasses.dataclass(frozen=True)
class Case:
    importer: str  # "fmpy", "fmusim", "checker"
    robot: str  # "Puma560", "TwoLinkArm"
    kind: str  # "controller", "plant"
    interface: str  # "cs", "me"
    step: float | None  # None: the importer's default
    fmi: int = 2

    @property
    def id(self) -> str:
        step = "default" if self.step is None else self.step
        return f"{self.importer}-fmi{self.fmi}-{self.interface}-{self.robot}-{self.kind}-{step}"

    @property
    def solver(self) -> str:
        """How the plant is integrated: the FMU's own RK4 (CS), CVODE or explicit Euler (ME)."""
        return "rk4" if self.interface == "cs" else "euler" if self.importer == "checker" else "cvode"


def _cases() -> list[Case]:
    cases = []
    for fmi, importers in ((2, ("fmusim", "checker")), (3, ("fmusim",))):
        for robot in (*PAPER_STEP, *NEW_ARMS):
            for kind, interfaces in (("controller", ("cs",)), ("plant", ("cs", "me"))):
                for interface in interfaces:
                    cases.append(Case("fmpy", robot, kind, interface, None, fmi))
                    for importer in importers:
                        if robot in PAPER_STEP:
                            steps = (None, PAPER_STEP[robot])
                        else:
                            steps = (NEW_ARMS[robot] if importer == "checker" else None,)
                        for step in steps:
                            cases.append(Case(importer, robot, kind, interface, step, fmi))
    return cases


CASES = _cases()


def _fmpy() -> str:
    exe = shutil.which("fmpy", path=str(Path(sys.executable).parent))
    assert exe, f"the fmpy command is not installed beside {sys.executable}"
    return exe


TOOLS = {"fmusim": "fmusim/fmusim", "checker": "fmuchecker/fmuCheck.linux64"}


def _fmu(case: Case) -> Path:
    return {paths["plant"].stem: paths for paths in fmus(case.fmi).values()}[case.robot][case.kind]


def _command(case: Case, folder: Path) -> Run | None:
    """The case's command line; None where its importer is not there."""
    fmu, out = _fmu(case), folder / f"{case.id}.csv"
    if case.importer == "fmpy":
        cmd = [_fmpy(), "simulate", str(fmu), "--stop-time", str(STOP), "--output-file", str(out)]
        if case.interface == "me":
            cmd += ["--interface-type", "ModelExchange"]
        return Run(cmd, out)
    exe = find_tool(TOOLS[case.importer])
    if exe is None:
        return None
    if case.importer == "fmusim":
        cmd = [str(exe), "--interface-type", case.interface, "--stop-time", str(STOP)]
        cmd += ["--solver", "cvode"] if case.interface == "me" else []
        cmd += [] if case.step is None else ["--output-interval", str(case.step)]
        cmd += ["--output-file", str(out), str(fmu)]
    else:
        unpack = folder / f"{case.id}.tmp"
        unpack.mkdir()
        cmd = [str(exe), "-l", "4", "-s", str(STOP), "-k", case.interface]
        cmd += [] if case.step is None else ["-h", str(case.step)]
        cmd += ["-o", str(out), "-e", str(folder / f"{case.id}.log"), "-t", str(unpack), str(fmu)]
    return Run(cmd, out)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Run]:
    """Every case whose importer is there, run once, two processes at a time."""
    folder = tmp_path_factory.mktemp("importers")
    commands = {c.id: _command(c, folder) for c in CASES}
    return run_all({key: run for key, run in commands.items() if run is not None})


def _step(case: Case, fmu: Path) -> float:
    """The communication step (CS) or Euler step (ME) the importer used."""
    if case.step is not None:
        return case.step
    if case.importer == "checker":
        return STOP / 500
    return float(read_model_description(str(fmu)).defaultExperiment.stepSize)


def _check_checker_log(run: Run) -> None:
    log = Path(run.cmd[run.cmd.index("-e") + 1]).read_text()
    assert "[FATAL]" not in log and "[ERROR]" not in log, log[-3000:]
    fmu = re.search(r"FMU reported:\s*(\d+) warning\(s\) and error\(s\)", log)
    checker = re.search(r"Checker reported:\s*(\d+) Warning\(s\)\s*(\d+) Error\(s\)", log)
    assert fmu and checker, f"no summary in the checker's log:\n{log[-3000:]}"
    assert int(fmu.group(1)) == 0, f"the FMU reported {fmu.group(1)} warning(s)/error(s):\n{log[-3000:]}"
    assert (int(checker.group(1)), int(checker.group(2))) == (0, 0), log[-3000:]
    finished = re.search(r"Simulation finished successfully at time (\S+)", log)
    assert finished and float(finished.group(1)) == pytest.approx(STOP), log[-3000:]


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_importer_runs_the_fmu_to_the_stop_time(case: Case, runs):
    if case.importer in TOOLS:
        require_tool(TOOLS[case.importer])
    run = runs[case.id]
    assert run.returncode == 0, run.describe()
    if case.importer == "checker":
        _check_checker_log(run)
    data = read_csv(run.output)
    t = data["time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(STOP, abs=1e-9) and np.all(np.diff(t) >= 0), run.describe()
    bad = [name for name, col in data.items() if not np.all(np.isfinite(col))]
    assert not bad, f"non-finite values in {bad}\n{run.describe()}"
    fmu = _fmu(case)
    if case.kind == "controller":
        _check_controller(data, fmu)
    else:
        _check_plant(case, data, fmu, _step(case, fmu))


def _check_controller(data: dict[str, np.ndarray], fmu: Path) -> None:
    """Constant inputs: every row holds the reference controller's outputs on the FMU's start values."""
    expected = controller_outputs_at_defaults(fmu)
    for name, value in expected.items():
        np.testing.assert_allclose(data[name], value, rtol=1e-9, atol=1e-9, err_msg=name)


# Energy drift allowed for a frictionless arm over 10 s (J; the two-link arm's weight times its reach is about
# 40 J, the UR5e's 170 J): fixed-step RK4 of 1 ms, and a variable-step CVODE at the importer's default tolerance.
# The UR5e falls through faster wrist turns (its last link has 2e-4 kg m^2 and no motor inertia): RK4 drifts
# by 5e-5 J there.
_DRIFT = {"rk4": 1e-5, "cvode": 0.5}
_DRIFT_RK4 = {"UR5e": 1e-4}
# Energy rise allowed between rows for the PUMA with friction (it dissipates about 50 J in 10 s): rounding for
# RK4, the solver's error for CVODE; explicit Euler gains energy by itself.
_RISE = {"rk4": 1e-6, "cvode": 1e-3, "euler": 0.1}
# The Panda collapses from its upright q = 0 far faster than the PUMA falls: explicit Euler on 1 ms gains up to
# 2.1 J between rows there (it still dissipates overall, which the check below requires).
_RISE_EULER = {"Panda": 5.0}


def _check_plant(case: Case, data: dict[str, np.ndarray], fmu: Path, h: float) -> None:
    plant = PlantDefaults.of(fmu)
    n = plant.robot.n
    t, q, qd = data["time"], joint_columns(data, "q", n), joint_columns(data, "qd", n)
    np.testing.assert_array_equal(q[0], plant.q0)
    np.testing.assert_array_equal(qd[0], plant.qd0)
    rows = np.unique(np.r_[np.arange(0, len(t), max(1, len(t) // 400)), len(t) - 1])
    energy = plant.energy(q[rows], qd[rows])
    if plant.frictionless:
        if case.solver != "euler":
            drift = np.max(np.abs(energy - energy[0]))
            allowed = _DRIFT_RK4.get(case.robot, _DRIFT["rk4"]) if case.solver == "rk4" else _DRIFT[case.solver]
            assert drift <= allowed, f"energy drifts by {drift:.3g} J"
    else:
        rise = np.max(np.diff(energy))
        allowed = _RISE_EULER.get(case.robot, _RISE["euler"]) if case.solver == "euler" else _RISE[case.solver]
        assert rise <= allowed, f"energy rises by {rise:.3g} J between rows"
        assert energy[-1] < energy[0] - 1.0, f"friction dissipated only {energy[0] - energy[-1]:.3g} J in 10 s"
    first = t <= 0.1 + 1e-9
    if case.solver == "rk4":
        _check_first_rows(plant, t[first], q[first], qd[first], h, euler=False)
    elif case.solver == "euler" and plant.frictionless:
        _check_first_rows(plant, t[first], q[first], qd[first], h, euler=True)
    if case.interface == "me":
        held = plant.held_at_rest()
        np.testing.assert_array_equal(q[first][:, held], np.broadcast_to(plant.q0[held], q[first][:, held].shape))
        moved = np.abs(q[first][-1] - plant.q0) > 0
        np.testing.assert_array_equal(moved, ~held)


def _check_first_rows(plant: PlantDefaults, t, q, qd, h: float, euler: bool) -> None:
    """Rows up to 0.1 s against the numpy reference stepped alike: the FMU's RK4 (Co-Simulation, zero torque
    held over steps of h) or explicit Euler with step h (the checker's Model Exchange)."""
    zero = np.zeros(plant.robot.n)
    opts = plant.options
    x, v, steps = plant.q0.copy(), plant.qd0.copy(), 0
    for k in range(1, len(t)):
        while steps < round(t[k] / h):
            if euler:
                a = forward_dynamics(
                    plant.robot, x, v, zero, gravity=opts.gravity, friction=opts.friction, armature=opts.armature
                )
                x, v = x + h * v, v + h * a
            else:
                x, v, _ = rk4_step(plant.robot, x, v, zero, h, plant.h_int, opts)
            steps += 1
        np.testing.assert_allclose(q[k], x, rtol=0, atol=1e-10, err_msg=f"q at t = {t[k]}")
        np.testing.assert_allclose(qd[k], v, rtol=0, atol=1e-9, err_msg=f"q' at t = {t[k]}")
