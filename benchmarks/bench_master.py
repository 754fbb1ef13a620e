"""The co-simulation master's cost beyond the FMU calls (a C loop), against OSP libcosim; drrac run's wall time.

    python -m benchmarks.bench_master [--repeat R] [--quick] [--fmu-dir DIR]

Run from the project folder. Cases, each timed in every repeat (see benchmarks/README.md):

- controller FMU then plant FMU (Gauss-Seidel), PUMA 560, puma-exp2, DRRAC, Ts = 3 ms, whole runs
  (instantiate, initialise, N steps, terminate) per communication step:
  - C loop (baseline): the master's two FMU instances, set up as the master does, stepped by
    benchmarks/bench_loop.c, which makes the master's FMI calls without Python in between - the cost of
    the FMU calls themselves;
  - hand loop: the same calls written out in Python on FMPy's FMU2Slave wrappers;
  - the master on the same wiring, recording plant.q; as ``build_master`` wires it for ``drrac run`` (ten
    recorded arrays, the joint-speed limit); the same with the numpy reference parts (fewer steps);
- the README's scripting example, a 12 s closed loop of the PUMA (4000 steps of 3 ms, position task):
  OSP libcosim (``libcosimpy``, C++: one ``simulate_until`` on the same FMUs; baseline) against
  ``Master.run`` (Gauss-Seidel, and Jacobi with ``initial_inputs="iterated"``, libcosim's semantics) and
  the C loop;
- ``drrac run puma-exp3 --scheme drrac --stop-time 12`` as a command (wall time of the process) against
  ``python -c "import numpy"``, the floor of any command on numpy.
"""

from __future__ import annotations

import ctypes as ct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.common import (
    Fresh,
    Options,
    Result,
    Section,
    measure,
    ratio,
    run_one,
    start,
)
from drrac_ctrl.components import BOOLEAN, ENUMERATION, INTEGER, REAL, FMUComponent, expand
from drrac_ctrl.fmu import CFLAGS, compiler, ensure_fmus, fmi_headers_dir
from drrac_ctrl.master import Master
from drrac_ctrl.results import columns
from drrac_ctrl.scenario import Scenario, build_master, fmu_paths, load_scenario
from plant import load_robot, puma_ik

HERE = Path(__file__).resolve().parent
SCENARIO, SCHEME = "puma-exp2", "DRRAC"
CLI = ["run", "puma-exp3", "--scheme", "drrac", "--stop-time", "12", "--no-progress"]


class _Fmu(ct.Structure):
    """drb_fmu of bench_loop.c."""

    _fields_ = [
        ("set_real", ct.c_void_p),
        ("do_step", ct.c_void_p),
        ("get_real", ct.c_void_p),
        ("instance", ct.c_void_p),
        ("in_vr", ct.c_void_p),
        ("n_in", ct.c_size_t),
        ("out_vr", ct.c_void_p),
        ("n_out", ct.c_size_t),
        ("inputs", ct.c_void_p),
        ("outputs", ct.c_void_p),
    ]


def build_loop(out: Path) -> ct.CDLL:
    """bench_loop.c as a shared library, compiled with the FMUs' flags."""
    lib = out / "libdrb_loop.so"
    cmd = [compiler(), *CFLAGS, "-shared", f"-I{fmi_headers_dir()}", str(HERE / "bench_loop.c"), "-o", str(lib)]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0 or run.stderr:
        raise RuntimeError(f"compiling the benchmark loop failed or warned:\n{' '.join(cmd)}\n{run.stderr}")
    lib = ct.CDLL(str(lib))
    lib.drb_loop.argtypes = [ct.POINTER(_Fmu), ct.POINTER(_Fmu), ct.c_size_t, ct.c_size_t, ct.c_double, ct.c_void_p]
    return lib


def _loop_fmu(comp: FMUComponent, inputs: list[str], outputs: list[str]) -> tuple[_Fmu, list[np.ndarray]]:
    """The C loop's view of an instantiated FMU component: its FMI functions, instance, ports (kept alive)."""
    arrays = []

    def port(names: list[str]) -> tuple[int, int, int]:
        variables = [v for name in names for v in expand(comp.variables, name)]
        vrs, values = np.array([v.vr for v in variables], dtype=np.uint32), np.zeros(len(variables))
        arrays.extend((vrs, values))
        return vrs.ctypes.data, len(variables), values.ctypes.data

    dll = comp.fmu.dll
    (in_vr, n_in, inp), (out_vr, n_out, out) = port(inputs), port(outputs)
    fmu = _Fmu(
        *(ct.cast(getattr(dll, f), ct.c_void_p).value for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")),
        comp.fmu.component,
        in_vr,
        n_in,
        out_vr,
        n_out,
        inp,
        out,
    )
    return fmu, arrays


def c_loop(lib: ct.CDLL, m: Master, n_steps: int, h: float) -> np.ndarray:
    """The run of ``minimal_master`` with the steps in C (bench_loop.c); returns plant.q per row."""
    ctrl, plant = m.component("controller"), m.component("plant")
    start(ctrl, m.start_values("controller"))
    start(plant, m.start_values("plant"))
    c, keep_c = _loop_fmu(ctrl, ["q", "qd"], ["tau"])
    p, keep_p = _loop_fmu(plant, ["tau"], ["q", "qd"])
    for fmu in (c, p):  # the outputs after initialisation
        ct.CFUNCTYPE(ct.c_int, ct.c_void_p, ct.c_void_p, ct.c_size_t, ct.c_void_p)(fmu.get_real)(
            fmu.instance, fmu.out_vr, fmu.n_out, fmu.outputs
        )
    n = len(expand(plant.variables, "q"))
    q = np.empty((n_steps + 1, n))
    status = lib.drb_loop(ct.byref(c), ct.byref(p), n, n_steps, h, q.ctypes.data)
    ctrl.terminate()
    plant.terminate()
    if status:
        raise RuntimeError(f"the C loop's FMI call {status} (bench_loop.c) failed")
    return q


def minimal_master(sc: Scenario, fmu_dir: str | None) -> Master:
    """Controller FMU -> plant FMU in a loop, at the scenario's start and target, recording plant.q only."""
    paths = fmu_paths(sc.robot, fmu_dir)
    q0, qd0 = sc.initial_state()
    m = Master()
    m.add_fmu("controller", paths["controller"])
    m.add_fmu("plant", paths["plant"])
    m.connect("plant.q", "controller.q")
    m.connect("plant.qd", "controller.qd")
    m.connect("controller.tau", "plant.tau")
    m.set("controller", scheme=SCHEME, r_d=sc.schedule(q0).target, **sc.controller)
    m.set("plant", q0=q0, qd0=qd0, **sc.plant_options)
    m.record("plant.q")
    return m


def readme_master(fmu_dir: str | None) -> Master:
    """The README's "Scripting a co-simulation" example."""
    robot = load_robot("puma560")
    q0 = np.r_[puma_ik(robot, [-0.1, 0.2, 0.8], arm="righty", elbow="up"), 0.0, 0.0, 0.0]
    fmus = ensure_fmus(robot) if fmu_dir is None else fmu_paths(robot, fmu_dir)
    m = Master()
    m.add_fmu("controller", fmus["controller"])
    m.add_fmu("plant", fmus["plant"])
    m.connect("plant.q", "controller.q")
    m.connect("plant.qd", "controller.qd")
    m.connect("controller.tau", "plant.tau")
    m.set("controller", scheme="DRRAC", Ts=0.003, v_max=0.1, r_d=[-0.05, 0.05, 0.8], friction=False)
    m.set("plant", q0=q0, friction=False)
    m.record("controller.pos_err", "controller.sigma_min", "plant.q")
    return m


def hand_loop(m: Master, n_steps: int, h: float) -> np.ndarray:
    """The run of ``minimal_master`` written out on FMPy's FMU2Slave wrappers; returns plant.q per row."""
    ctrl, plant = m.component("controller"), m.component("plant")
    start(ctrl, m.start_values("controller"))
    start(plant, m.start_values("plant"))
    state = expand(plant.variables, "q") + expand(plant.variables, "qd")
    c_in = ctrl.port(expand(ctrl.variables, "q") + expand(ctrl.variables, "qd"))
    c_out, p_in, p_out = (
        ctrl.port(expand(ctrl.variables, "tau")),
        plant.port(expand(plant.variables, "tau")),
        plant.port(state),
    )
    c, p = ctrl.fmu, plant.fmu
    c.fmi2GetReal(c.component, c_out.c_vrs, len(c_out), c_out.c_values)  # outputs after initialisation
    p.fmi2GetReal(p.component, p_out.c_vrs, len(p_out), p_out.c_values)
    n = len(p_in)
    q = np.empty((n_steps + 1, n))
    for k in range(n_steps + 1):
        t = k * h
        q[k] = p_out.values[:n]
        c_in.values[:] = p_out.values
        c.fmi2SetReal(c.component, c_in.c_vrs, len(c_in), c_in.c_values)
        c.fmi2DoStep(c.component, t, h, 1)
        c.fmi2GetReal(c.component, c_out.c_vrs, len(c_out), c_out.c_values)
        if k == n_steps:  # the last row: the sampled controller steps once more, the plant does not
            break
        p_in.values[:] = c_out.values
        p.fmi2SetReal(p.component, p_in.c_vrs, len(p_in), p_in.c_values)
        p.fmi2DoStep(p.component, t, h, 1)
        p.fmi2GetReal(p.component, p_out.c_vrs, len(p_out), p_out.c_values)
    ctrl.terminate()
    plant.terminate()
    return q


class LibcosimRun:
    """A libcosim execution of a master's components, start values and connections, made ready to run to
    ``stop`` by one ``simulate_until`` (the call timed). Enumerations keep their start values: libcosim does
    not set them."""

    def __init__(self, m: Master, stop: float, h: float):
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        self.stop_ns = round(stop * 1e9)
        self.execution = CosimExecution.from_step_size(round(h * 1e9))
        setters = {
            REAL: self.execution.real_initial_value,
            INTEGER: self.execution.integer_initial_value,
            BOOLEAN: self.execution.boolean_initial_value,
        }
        self.index, self.slaves = {}, []  # instance name -> libcosim's slave index
        for comp in m.components:
            self.slaves.append(CosimLocalSlave(fmu_path=str(comp.path), instance_name=comp.name))
            self.index[comp.name] = self.execution.add_local_slave(self.slaves[-1])
            for name, value in m.start_values(comp.name).items():
                var = comp.variables[name]
                if var.type != ENUMERATION:
                    setters[var.type](self.index[comp.name], var.vr, value)
                elif value != var.start:
                    raise RuntimeError(f"libcosim cannot set the enumeration {comp.name}.{name} = {value}")
        for s, sv, d, dv in m.connections:
            self.execution.connect_real_variables(self.index[s], sv.vr, self.index[d], dv.vr)
        self.observer = CosimObserver.create_last_value()
        self.execution.add_observer(self.observer)

    def __call__(self) -> None:
        if not self.execution.simulate_until(self.stop_ns):
            raise RuntimeError(f"libcosim's simulate_until failed: {self.execution.status()}")

    def close(self) -> None:
        del self.execution  # before the slaves it holds
        self.slaves.clear()


def libcosim_available() -> bool:
    try:
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except ImportError:
        return False
    log_output_level(CosimLogLevel.ERROR)  # its warning that enumerations are ignored
    return True


def _command(args: list[str]):
    """A case running ``python args`` as a process (its output discarded; a failure raises)."""

    def run() -> None:
        subprocess.run([sys.executable, *args], check=True, stdout=subprocess.DEVNULL)

    return run


def run(opts: Options) -> Result:
    """Measure every case; the checks and three sections of rows."""
    sc = load_scenario(SCENARIO)
    Ts = sc.Ts
    n_fmu, n_ref = (300, 30) if opts.quick else (1000, 100)
    stop = 12.0  # the README example's 4000 steps
    result = Result()
    have_libcosim = libcosim_available()
    cli = CLI + (["--fmu-dir", opts.fmu_dir] if opts.fmu_dir else [])
    with (
        tempfile.TemporaryDirectory(prefix="drrac-bench-") as tmp,
        minimal_master(sc, opts.fmu_dir) as m,
        build_master(sc, SCHEME, fmu_dir=opts.fmu_dir) as full,
        build_master(sc, SCHEME, controller="reference", plant="reference") as ref,
        readme_master(opts.fmu_dir) as readme,
    ):
        lib = build_loop(Path(tmp))
        q_master = columns(m.run(n_fmu * Ts, Ts), "plant.q")
        for name, q in (("C loop", c_loop(lib, m, n_fmu, Ts)), ("hand loop", hand_loop(m, n_fmu, Ts))):
            result.checks.append(
                f"{name} against the master, plant.q over {n_fmu} steps: max |difference| "
                f"{np.max(np.abs(q - q_master)):.1e} rad"
            )
        q_readme = columns(readme.run(stop, Ts), "plant.q")
        result.checks.append(
            f"C loop against the master, README example over {stop:g} s: max |difference| "
            f"{np.max(np.abs(c_loop(lib, readme, round(stop / Ts), Ts) - q_readme)):.1e} rad"
        )
        if have_libcosim:
            q_jacobi = columns(readme.run(stop, Ts, ordering="jacobi", initial_inputs="iterated"), "plant.q")
            lc = LibcosimRun(readme, stop, Ts)
            lc()
            vrs = [v.vr for v in expand(readme.component("plant").variables, "q")]
            q_lc = np.array(lc.observer.last_real_values(lc.index["plant"], vrs))
            lc.close()
            result.checks.append(
                f"libcosim against the master (Jacobi, iterated), README example, plant.q at "
                f"{stop:g} s: max |difference| {np.max(np.abs(q_lc - q_jacobi[-1])):.1e} rad"
            )
        steps = {"c": n_fmu, "hand": n_fmu, "master": n_fmu, "full": n_fmu, "reference": n_ref}
        cases = {
            "c": lambda: c_loop(lib, m, n_fmu, Ts),
            "hand": lambda: hand_loop(m, n_fmu, Ts),
            "master": lambda: m.run(n_fmu * Ts, Ts),
            "full": lambda: full.run(n_fmu * Ts, Ts),
            "reference": lambda: ref.run(n_ref * Ts, Ts),
            "readme c": lambda: c_loop(lib, readme, round(stop / Ts), Ts),
            "readme gs": lambda: readme.run(stop, Ts),
            "readme jacobi": lambda: readme.run(stop, Ts, ordering="jacobi", initial_inputs="iterated"),
            "numpy": _command(["-c", "import numpy"]),
            "cli": _command(["-m", "drrac_ctrl.cli", *cli]),
        }
        if have_libcosim:
            cases["readme libcosim"] = Fresh(lambda: LibcosimRun(readme, stop, Ts))
        t = measure(cases, opts.repeat, opts.block)

    per_step = {name: t[name] / steps[name] for name in steps}
    s = Section(
        f"Co-simulation of {SCENARIO} ({SCHEME}), controller then plant, Ts = {Ts * 1e3:g} ms, runs of {n_fmu} "
        f"steps ({n_ref} with the reference parts), a run's set-up included",
        "us/step",
    )
    s.add("C loop over the master's FMU instances (baseline)", per_step["c"])
    for case, label in (
        ("hand", "hand loop in Python over FMPy's FMU2Slave calls"),
        ("master", "master, FMUs, recording plant.q"),
        ("full", "master, FMUs, scenario recording and limit"),
        ("reference", "master, numpy reference parts, scenario recording"),
    ):
        s.add(label, per_step[case], ratio(per_step[case], per_step["c"], "C loop"))
    for case, what in (("master", "recording plant.q"), ("full", "with drrac run's recording and limit")):
        extra = per_step[case] - per_step["c"]
        s.notes.append(
            f"the master {what} costs {np.median(extra) * 1e6:.1f} us per step "
            f"[{extra.min() * 1e6:.1f} .. {extra.max() * 1e6:.1f}] beyond the C loop"
        )
    result.sections.append(s)

    s = Section(
        f"README example (Scripting a co-simulation) run to {stop:g} s: PUMA 560, DRRAC, position task, "
        f"{round(stop / Ts)} steps of {Ts * 1e3:g} ms",
        "ms/run",
        1e3,
    )
    base, base_name = ("readme libcosim", "libcosim") if have_libcosim else ("readme c", "C loop")
    if have_libcosim:
        s.add("OSP libcosim (libcosimpy), one simulate_until (baseline)", t["readme libcosim"])
    else:
        s.notes.append("libcosimpy is not installed (pip install '.[bench]'): its baseline is left out")
    for case, label in (
        ("readme gs", "Master.run, Gauss-Seidel"),
        ("readme jacobi", "Master.run, Jacobi, iterated"),
        ("readme c", "C loop over the master's FMU instances"),
    ):
        s.add(label, t[case], "" if case == base else ratio(t[case], t[base], base_name))
    extra = (t["readme gs"] - t["readme c"]) / round(stop / Ts)
    s.notes.append(
        f"over the {stop:g} s run, Master.run (Gauss-Seidel) costs {np.median(extra) * 1e6:.1f} us per step "
        f"[{extra.min() * 1e6:.1f} .. {extra.max() * 1e6:.1f}] beyond the C loop"
    )
    rtf = stop / t["readme gs"]
    s.notes.append(
        f"Master.run (Gauss-Seidel) runs the {stop:g} s loop {np.median(rtf):.0f} times faster than real "
        f"time [{rtf.min():.0f} .. {rtf.max():.0f}]"
    )
    result.sections.append(s)

    s = Section(f"Command line: drrac {' '.join(CLI)}, wall time of the process", "s/run", 1.0)
    s.add('python -c "import numpy" (baseline)', t["numpy"])
    s.add(f"drrac {' '.join(CLI[:2])} ...", t["cli"], ratio(t["cli"], t["numpy"], "import numpy"))
    result.sections.append(s)
    return result


def main(argv: list[str] | None = None) -> int:
    return run_one(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())
