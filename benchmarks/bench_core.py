"""Per-call cost of the C core's numerics (fmu_src/core), timed in C loops, against Pinocchio from Python.

    python -m benchmarks.bench_core [--repeat R] [--quick]

Run from the project folder. fmu_src/core, the generated PUMA 560 data and parameter headers (drrac_ctrl.fmu) and
benchmarks/bench_core.c are compiled with the FMUs' CFLAGS into a shared library; each of its drb_* calls
runs one core operation many times, so the ctypes call costs nothing per operation. PUMA 560 at the start
of puma-exp2, every joint moving at 0.1 rad/s, the gravity torque applied, the scenario's model terms
(gravity and armature, no friction). Cases, each timed in every repeat (see benchmarks/README.md):

- forward dynamics q'' = M^-1 (tau - f), the plant's right-hand side: drc_forward_dynamics against
  Pinocchio's articulated-body algorithm ``pin.aba`` on the same robot;
- the mass matrix (drc_mass_matrix against ``pin.crba``) and inverse dynamics (drc_rnea against ``pin.rnea``);
- the Model Exchange right-hand side drc_plant_hybrid_derivatives (M and f, Cholesky, holding torques);
- one plant communication step of Ts = 3 ms in three RK4 substeps, drc_plant_rk4, against the same RK4
  written in Python on ``pin.aba``;
- one controller sample (DRRAC and VRRAC, the position task of puma-exp2 and the pose task of puma-exp3),
  drc_ctrl_sample, against the C plant step: the two halves of a co-simulation step;
- Pinocchio's call floor: ``pin.aba`` on a model without joints (the binding and argument conversion).

Pinocchio (``pip install '.[bench]'``) is only a benchmark dependency; without it its rows are left out.
"""

from __future__ import annotations

import ctypes as ct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import plant
from benchmarks.common import (
    Options,
    Result,
    Section,
    measure,
    ratio,
    run_one,
    speedup,
)
from drrac_ctrl.controller import ControllerParams, SampledController
from drrac_ctrl.fmu import CFLAGS, FMU_SRC, compiler, core_headers, robot_c_source
from drrac_ctrl.fmu.codegen import ctypes_params
from drrac_ctrl.scenario import load_scenario
from plant.dynamics import gravity_torque

HERE = Path(__file__).resolve().parent
CORE = FMU_SRC / "core"
TASKS = {"position": "puma-exp2", "pose": "puma-exp3"}
QD = 0.1  # rad/s on every joint
H, H_INT = 0.003, 0.001  # plant communication step and RK4 substep [s]
SCHEMES = ("DRRAC", "VRRAC")  # of the controller sample
LOOPS = {"fd": 2000, "M": 2000, "rnea": 2000, "me": 2000, "step": 200, "position": 500, "pose": 500}  # per call

D, I_P = ct.POINTER(ct.c_double), ct.POINTER(ct.c_int)


def build_library(robot: plant.Robot, out: Path) -> ct.CDLL:
    """The core, the robot's data and the timing loops as one shared library, compiled as the FMUs are."""
    for name, text in {**robot_c_source(robot), **core_headers()}.items():
        (out / name).write_text(text)
    lib = out / "libdrb.so"
    sources = [*sorted(str(f) for f in CORE.glob("*.c")), str(out / "robot_data.c"), str(HERE / "bench_core.c")]
    cmd = [compiler(), *CFLAGS, "-shared", f"-I{CORE}", f"-I{out}", *sources, "-o", str(lib), "-lm"]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0 or run.stderr:
        raise RuntimeError(f"compiling the benchmark library failed or warned:\n{' '.join(cmd)}\n{run.stderr}")
    return ct.CDLL(str(lib))


def _a(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


def _p(a: np.ndarray):
    return a.ctypes.data_as(D) if a.dtype == float else a.ctypes.data_as(I_P)


def pinocchio_model(robot: plant.Robot, armature: bool):
    """The robot as a Pinocchio model: a revolute-z joint per DH row, link i in the frame after joint i.

    Standard DH A_i = Rz(q_i) Tz(d) Tx(a) Rx(alpha): joint i+1 sits at Tz(d) Tx(a) Rx(alpha) in joint i's
    frame, and link i's inertia (given in frame i about its centre of mass) is moved there as well.
    """
    import pinocchio as pin

    model = pin.Model()
    model.gravity = pin.Motion(np.asarray(robot.gravity, dtype=float), np.zeros(3))
    parent, placement = 0, pin.SE3.Identity()
    for i, L in enumerate(robot.links):
        joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        ca, sa = np.cos(L.alpha), np.sin(L.alpha)
        after = pin.SE3(np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]]), np.array([L.a, 0.0, L.d]))
        model.appendBodyToJoint(
            joint, after.act(pin.Inertia(L.m, np.asarray(L.r, float), np.asarray(L.I, float))), pin.SE3.Identity()
        )
        parent, placement = joint, after
    if armature:
        model.armature = np.array([L.Jm * L.G**2 for L in robot.links])
    return model, model.createData()


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def run(opts: Options) -> Result:
    """Measure every case; the checks and three sections of rows."""
    sc = load_scenario(TASKS["position"])
    robot = sc.robot
    terms = {k: bool(sc.plant_options.get(k, True)) for k in ("gravity", "friction", "armature")}
    model = np.array([int(on) for on in terms.values()], dtype=np.intc)
    saturation = int(sc.plant_options.get("saturation", True))
    q0, _ = sc.initial_state()
    q, qd = _a(q0), np.full(robot.n, QD)
    tau = _a(gravity_torque(robot, q))
    n = robot.n
    out, M = np.zeros(n), np.zeros(n * n)
    result = Result()
    cases = {}

    with tempfile.TemporaryDirectory(prefix="drrac-bench-") as tmp:
        lib = build_library(robot, Path(tmp))
        for name in (
            "drb_forward_dynamics",
            "drb_rnea",
            "drb_mass_matrix",
            "drb_hybrid_derivatives",
            "drb_plant_step",
            "drb_ctrl_sample",
        ):
            getattr(lib, name).restype = ct.c_double
        lib.drb_plant_step.argtypes = [ct.c_long, I_P, ct.c_int, ct.c_double, ct.c_double, D, D, D, D, D]
        L = {**LOOPS, **{f"{task} {scheme}": LOOPS[task] for task in TASKS for scheme in SCHEMES}}  # calls per case
        cases["fd"] = lambda: lib.drb_forward_dynamics(L["fd"], _p(model), _p(q), _p(qd), _p(tau), _p(out))
        cases["M"] = lambda: lib.drb_mass_matrix(L["M"], _p(model), _p(q), _p(M))
        zero = np.zeros(n)
        cases["rnea"] = lambda: lib.drb_rnea(L["rnea"], _p(model), _p(q), _p(qd), _p(zero), _p(out))
        cases["me"] = lambda: lib.drb_hybrid_derivatives(
            L["me"], _p(model), saturation, _p(q), _p(qd), _p(tau), _p(out)
        )
        q1, qd1 = np.zeros(n), np.zeros(n)
        cases["step"] = lambda: lib.drb_plant_step(
            L["step"], _p(model), saturation, H, H_INT, _p(q), _p(qd), _p(tau), _p(q1), _p(qd1)
        )
        for task, scenario in TASKS.items():
            for scheme in SCHEMES:
                add_controller(lib, cases, result, task, load_scenario(scenario), scheme)
        have_pin = add_pinocchio(cases, robot, terms, q, qd, tau)
        if have_pin:  # the C result of each case against Pinocchio's
            for case, c_out, base, what in (
                ("fd", out, "pin aba", "forward dynamics against pin.aba"),
                ("me", out, "pin aba", "Model Exchange derivatives against pin.aba"),
                ("M", M, "pin crba", "mass matrix against pin.crba"),
                ("rnea", out, "pin rnea", "inverse dynamics against pin.rnea"),
                ("step", qd1, "pin step", "plant step: q' against the RK4 on pin.aba"),
            ):
                cases[case]()
                c_result = c_out.copy()
                ref = np.asarray(cases[base]()[1] if case == "step" else cases[base](), float)
                if case == "M":
                    ref = (np.triu(ref) + np.triu(ref, 1).T).reshape(-1)  # Pinocchio fills the upper triangle
                result.checks.append(f"C core {what}: max relative difference {_rel(c_result, ref):.1e}")
        t = measure(cases, opts.repeat, opts.block)
    t = {name: t[name] / L.get(name, 1) for name in t}  # per operation

    s = Section(
        f"C core, PUMA 560 ({sc.name} start, q' = {QD} rad/s, gravity torque), one operation timed "
        "in a C loop; Pinocchio from Python",
        "us/call",
    )
    rows = (
        ("fd", "forward dynamics drc_forward_dynamics (CRBA, Cholesky)", "pin aba", "pin.aba"),
        ("me", "Model Exchange derivatives drc_plant_hybrid_derivatives", "pin aba", "pin.aba"),
        ("M", "mass matrix drc_mass_matrix (CRBA)", "pin crba", "pin.crba"),
        ("rnea", "inverse dynamics drc_rnea", "pin rnea", "pin.rnea"),
    )
    for case, label, base, base_name in rows:
        s.add(label, t[case], speedup(t[case], t[base], base_name) if have_pin else "")
    if have_pin:
        for base, label in (
            ("pin aba", "Pinocchio pin.aba, from Python"),
            ("pin crba", "Pinocchio pin.crba, from Python"),
            ("pin rnea", "Pinocchio pin.rnea, from Python"),
            ("pin floor", "Pinocchio pin.aba on a model without joints (call floor)"),
        ):
            s.add(label, t[base])
    else:
        s.notes.append("Pinocchio is not installed (pip install '.[bench]'): its baselines are left out")
    result.sections.append(s)

    s = Section("C core, plant step and controller sample, each timed in a C loop", "us/call")
    s.add(
        f"plant step drc_plant_rk4, H = {H * 1e3:g} ms, {round(H / H_INT)} RK4 substeps",
        t["step"],
        speedup(t["step"], t["pin step"], "RK4 on pin.aba") if have_pin else "",
    )
    if have_pin:
        s.add("the same RK4 in Python on pin.aba", t["pin step"])
    for task in TASKS:
        for scheme in SCHEMES:
            case = f"{task} {scheme}"
            s.add(
                f"controller sample drc_ctrl_sample, {scheme}, {task} task",
                t[case],
                ratio(t[case], t["step"], "plant step"),
            )
    result.sections.append(s)
    return result


def add_controller(lib: ct.CDLL, cases: dict, result: Result, task: str, sc, scheme: str) -> None:
    """Case `task scheme`: one controller sample at the scenario's start, moving at QD; checked against numpy."""
    robot = sc.robot
    params = ControllerParams(scheme=scheme, **sc.controller)
    cparams = ctypes_params("controller", robot, params)
    q0, _ = sc.initial_state()
    sp = sc.schedule(q0)
    q, qd = _a(q0), np.full(robot.n, QD)
    r_d = np.zeros(3)
    r_d[: len(sp.target)] = sp.target
    quat = _a(sp.quat) if task == "pose" else _a([1.0, 0.0, 0.0, 0.0])
    tau = np.zeros(robot.n)
    args = (ct.byref(cparams), _p(q), _p(qd), _p(r_d), _p(quat), _p(tau))
    cases[f"{task} {scheme}"] = lambda: lib.drb_ctrl_sample(LOOPS[task], *args)
    lib.drb_ctrl_sample(1, *args)
    ref = SampledController(robot, params).sample(q, qd, sp.target, quat_d=sp.quat if task == "pose" else None)
    result.checks.append(
        f"C controller sample, {scheme}, {task} task: tau against numpy: max relative difference "
        f"{_rel(tau, ref.tau):.1e}"
    )


def add_pinocchio(cases: dict, robot: plant.Robot, terms: dict[str, bool], q, qd, tau) -> bool:
    """Cases 'pin aba|crba|rnea|floor|step'; False (and no cases) if Pinocchio is not installed."""
    try:
        import pinocchio as pin
    except ImportError:
        return False
    if terms["friction"]:
        raise RuntimeError("Pinocchio has no Coulomb friction: the benchmark needs a scenario without friction")
    pm, pd = pinocchio_model(robot, terms["armature"])
    if not terms["gravity"]:
        pm.gravity = pin.Motion.Zero()
    empty = pin.Model()
    ed, e0 = empty.createData(), np.zeros(0)
    zero = np.zeros(robot.n)
    cases["pin aba"] = lambda: pin.aba(pm, pd, q, qd, tau)
    cases["pin crba"] = lambda: pin.crba(pm, pd, q)
    cases["pin rnea"] = lambda: pin.rnea(pm, pd, q, qd, zero)  # drc_rnea's case: q'' = 0
    cases["pin floor"] = lambda: pin.aba(empty, ed, e0, e0, e0)
    cases["pin step"] = lambda: pin_rk4(pin, pm, pd, q, qd, tau)
    return True


def pin_rk4(pin, pm, pd, q, qd, tau):
    """One communication step of H from (q, qd) with tau held: RK4 substeps of H_INT on pin.aba."""
    steps, h = round(H / H_INT), H / round(H / H_INT)
    for _ in range(steps):
        k1v = pin.aba(pm, pd, q, qd, tau).copy()
        k2q, k2v = qd + 0.5 * h * k1v, pin.aba(pm, pd, q + 0.5 * h * qd, qd + 0.5 * h * k1v, tau).copy()
        k3q, k3v = qd + 0.5 * h * k2v, pin.aba(pm, pd, q + 0.5 * h * k2q, qd + 0.5 * h * k2v, tau).copy()
        k4q, k4v = qd + h * k3v, pin.aba(pm, pd, q + h * k3q, qd + h * k3v, tau).copy()
        q, qd = q + h / 6.0 * (qd + 2.0 * k2q + 2.0 * k3q + k4q), qd + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return q, qd


def main(argv: list[str] | None = None) -> int:
    return run_one(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())
