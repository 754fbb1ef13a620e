"""Independent FMI importers run on the built FMUs: finding and running them, reading what they write, and
what the numpy reference expects of a run on the FMUs' default settings."""

from __future__ import annotations

import csv
import dataclasses
import os
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

import plant
from drrac_ctrl.controller import ControllerParams, SampledController
from plant.dynamics import gravity_torque, kinetic_energy, mass_matrix, potential_energy
from plant.robot import Robot
from plant.simulate import PlantOptions

ROOT = Path(__file__).resolve().parents[1]


def find_tool(relative: str) -> Path | None:
    """A prebuilt importer in ``shared/tools`` beside the project root, or beside one of its parent folders
    (for a git worktree)."""
    for folder in ROOT.parents:
        path = folder / "shared" / "tools" / relative
        if path.is_file():
            return path
    return None


def require_tool(relative: str) -> Path:
    """:func:`find_tool`, skipping the test where there is none; a failure under CI, which always has them."""
    path = find_tool(relative)
    if path is None:
        message = f"no shared/tools/{relative} beside {ROOT} or a parent folder"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return path


@dataclasses.dataclass
class Run:
    """One command line run: what it printed, where it wrote its CSV, how long it took."""

    cmd: list[str]
    output: Path
    returncode: int = -1
    stdout: str = ""
    stderr: str = ""
    seconds: float = 0.0

    def describe(self) -> str:
        return (
            f"$ {' '.join(self.cmd)}\nexit code {self.returncode} after {self.seconds:.2f} s\n"
            f"stdout: {self.stdout[-2000:]}\nstderr: {self.stderr[-2000:]}"
        )


def run_all(runs: dict[str, Run], timeout: float = 300.0) -> dict[str, Run]:
    """Run the commands, two at a time (the importers are single-threaded processes)."""

    def one(run: Run) -> None:
        t0 = time.perf_counter()
        p = subprocess.run(run.cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
        run.returncode, run.stdout, run.stderr = p.returncode, p.stdout, p.stderr
        run.seconds = time.perf_counter() - t0

    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(one, runs.values()))
    return runs


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A CSV with a header row (quoted or not) as column name -> float array; true/false read as 1/0."""
    words = {"true": 1.0, "false": 0.0}

    def number(text: str) -> float:
        text = text.strip().lower()
        return words[text] if text in words else float(text)

    with open(path, newline="") as f:
        header, *body = [row for row in csv.reader(f) if row]
    data = np.array([[number(x) for x in row] for row in body], dtype=float).reshape(len(body), len(header))
    return {name.strip(): data[:, i] for i, name in enumerate(header)}


# ---- the FMUs' default settings and what the numpy reference makes of them ---------------------------


def _start_values(path: Path) -> dict[str, object]:
    """Start value of every variable that has one: floats, bools, ints, enumerations by item name."""
    values: dict[str, object] = {}
    for v in read_model_description(str(path)).modelVariables:
        if v.start is None:
            continue
        if v.type in ("Real", "Float64"):
            values[v.name] = float(v.start)
        elif v.type == "Boolean":
            values[v.name] = v.start in ("true", "1")
        elif v.type == "Enumeration":
            values[v.name] = {int(i.value): i.name for i in v.declaredType.items}[int(v.start)]
        else:
            values[v.name] = int(v.start)
    return values


def _array(values: dict[str, object], base: str) -> np.ndarray | None:
    items, i = [], 1
    while f"{base}[{i}]" in values:
        items.append(values[f"{base}[{i}]"])
        i += 1
    return np.array(items, dtype=float) if items else None


def robot_of(path: Path) -> Robot:
    """The built-in robot an FMU was built for (its model name is DRRAC_<Robot> or <Robot>)."""
    model = read_model_description(str(path)).modelName.removeprefix("DRRAC_")
    for name in plant.builtin_robots():
        robot = plant.load_robot(name)
        if robot.name == model:
            return robot
    raise ValueError(f"{path}: no built-in robot named {model}")


def controller_outputs_at_defaults(path: Path) -> dict[str, float]:
    """The outputs the numpy reference controller computes from the controller FMU's start values (inputs
    and parameters, e.g. q = q' = 0): what any importer on default settings must read, at every time,
    since the inputs never change."""
    start = _start_values(path)
    fields = {f.name for f in dataclasses.fields(ControllerParams)}
    params = ControllerParams(**{k: v for k, v in start.items() if k in fields})
    ctrl = SampledController(robot_of(path), params)
    names = ("quat_d", "v_d", "a_d", "omega_d", "alpha_d")
    out = ctrl.sample(
        _array(start, "q"), _array(start, "qd"), _array(start, "r_d"), **{n: _array(start, n) for n in names}
    )
    expected = {"pos_err": out.pos_err, "ori_err": out.ori_err, "sigma_min": out.sigma_min, "rho": out.rho}
    for base, values in (("tau", out.tau), ("qdd_cmd", out.qdd_cmd), ("r", out.r), ("sigma", out.sigma)):
        expected.update({f"{base}[{i + 1}]": float(x) for i, x in enumerate(values)})
    return expected


@dataclasses.dataclass(frozen=True)
class PlantDefaults:
    """The plant FMU's default start and options, and the energy of its rows."""

    robot: Robot
    q0: np.ndarray
    qd0: np.ndarray
    options: PlantOptions
    h_int: float

    @classmethod
    def of(cls, path: Path) -> PlantDefaults:
        s = _start_values(path)
        options = PlantOptions(
            **{f.name: s[f.name] if f.name in s else _array(s, f.name) for f in dataclasses.fields(PlantOptions)}
        )
        return cls(robot_of(path), _array(s, "q0"), _array(s, "qd0"), options, float(s["h_int"]))

    @property
    def frictionless(self) -> bool:
        return not self.options.friction or all(
            link.viscous == 0.0 and not any(link.coulomb) for link in self.robot.links
        )

    def held_at_rest(self) -> np.ndarray:
        """Joints that Coulomb friction holds at the start (zero torque, at rest, the others slipping); a joint
        without Coulomb friction slips even where gravity pulls it with no torque.

        With F the slipping joints, M_FF q''_F = -g_F - f_F, f_F their Coulomb level against the motion;
        a joint is held if the friction torque that keeps it still, f_S = -g_S - M_SF q''_F, lies within its
        Coulomb levels. Starting from the joints whose own gravity torque friction can balance.
        """
        robot, q = self.robot, self.q0
        g = gravity_torque(robot, q)
        lo = np.array([link.coulomb[1] for link in robot.links])
        hi = np.array([link.coulomb[0] for link in robot.links])
        if not self.options.friction:
            return np.zeros(robot.n, bool)
        held = (lo < hi) & (lo <= -g) & (-g <= hi)  # a joint without Coulomb friction is never held
        free = ~held
        M = mass_matrix(robot, q, armature=self.options.armature)
        f_free = np.where(-g > 0, hi, lo)[free]
        qdd_free = np.linalg.solve(M[np.ix_(free, free)], -g[free] - f_free)
        f_held = -g[held] - M[np.ix_(held, free)] @ qdd_free
        assert np.all((lo[held] <= f_held) & (f_held <= hi[held])), "friction cannot hold those joints"
        return held

    def energy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Kinetic + potential energy of each row (q, q' of shape (rows, n))."""
        return np.array([kinetic_energy(self.robot, a, b) + potential_energy(self.robot, a) for a, b in zip(q, qd)])


def joint_columns(data: dict[str, np.ndarray], base: str, n: int) -> np.ndarray:
    return np.column_stack([data[f"{base}[{i + 1}]"] for i in range(n)])
