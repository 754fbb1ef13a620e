"""The C core of the FMUs (fmu_src/core) against the numpy reference, called through ctypes.

The core, the generated robot data and parameter headers are compiled into one shared library per robot
with -std=c99 -pedantic -Wall -Wextra -Werror, so a warning fails the build. The ctypes mirrors of the
parameter structs are made from the declarations the C structs are generated from; every mirror's
layout is checked against sizeof/offsetof of the C, from a small C file compiled into the library.
Kinematics, dynamics, the plant integrator and every control law are compared back to back with plant/
and drrac_ctrl/ on random states that include exact singular configurations; the SVD is checked against
its defining properties.
"""

from __future__ import annotations

import ctypes as ct
import dataclasses
import functools
import math
import shutil
import subprocess
import zlib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import plant
from drrac_ctrl import laws, orientation
from drrac_ctrl.controller import ControllerParams
from drrac_ctrl.fmu import core_headers, robot_c_source
from drrac_ctrl.fmu.codegen import ctypes_params, ctypes_struct, model_opts_ctypes
from plant import dynamics

CORE = Path(__file__).resolve().parents[1] / "fmu_src" / "core"
CFLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
ROBOTS = ("puma560", "two_link", "ur5e", "panda", "panda_tilted")
FORMS = orientation.ORIENTATION_FORMS  # DRC_ORI_* = index + 1
SCHEMES = laws.SCHEMES  # DRC_RAC.. = index + 1
TOL = 1e-9  # agreement, relative to max(1, |x|)
D = ct.c_double


def _load(name: str) -> plant.Robot:
    """A built-in robot; "panda_tilted": the Panda with a first row a0 = 0.05 m, alpha0 = 0.4 rad, so that the
    core's frame 0 is not the base frame (its base pose, plant.standard_equivalent, is exercised)."""
    if name != "panda_tilted":
        return plant.load_robot(name)
    panda = plant.load_robot("panda")
    first = dataclasses.replace(panda.links[0], a=0.05, alpha=0.4)
    return dataclasses.replace(panda, name="PandaTilted", links=(first,) + panda.links[1:])


def _compiler() -> str:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (gcc or cc) on PATH: the C core cannot be built")
    return cc


# ---- ctypes mirrors of fmu_src/core/*.h ----


class Link(ct.Structure):
    _fields_ = [
        ("a", D),
        ("alpha", D),
        ("d", D),
        ("m", D),
        ("r", D * 3),
        ("I", D * 9),
        ("Jm", D),
        ("G", D),
        ("B", D),
        ("Tc_pos", D),
        ("Tc_neg", D),
        ("qlim", D * 2),
        ("tau_max", D),
    ]


# drc_model_opts and (in mirrors) the parameter structs: made from the declarations the C structs are generated from.
ModelOpts = model_opts_ctypes()


@functools.cache
def mirrors(n: int, rows: int, tasks: int) -> SimpleNamespace:
    """The mirrors of the robot-sized types of a core built for n joints, tasks of up to `rows` rows and `tasks`
    tasks (robot_size.h), and each mirror with the C type it mirrors (compared in
    test_ctypes_mirrors_match_the_c_layout)."""
    task = type(
        "Task", (ct.Structure,), {"_fields_": [("name", ct.c_char_p), ("m", ct.c_int), ("rows", ct.c_int * rows)]}
    )
    robot = type(
        "RobotC",
        (ct.Structure,),
        {
            "_fields_": [
                ("name", ct.c_char_p),
                ("n", ct.c_int),
                ("link", Link * n),
                ("base_R", D * 9),
                ("base_p", D * 3),
                ("gravity", D * 3),
                ("tool", D * 3),
                ("n_tasks", ct.c_int),
                ("task", task * tasks),
            ]
        },
    )
    ctrl_in = type(
        "CtrlIn",
        (ct.Structure,),
        {
            "_fields_": [
                ("q", D * n),
                ("qd", D * n),
                ("r_d", D * 3),
                ("quat_d", D * 4),
                ("v_d", D * 3),
                ("a_d", D * 3),
                ("omega_d", D * 3),
                ("alpha_d", D * 3),
            ]
        },
    )
    ctrl_out = type(
        "CtrlOut",
        (ct.Structure,),
        {
            "_fields_": [
                ("tau", D * n),
                ("qdd_cmd", D * n),
                ("r", D * 3),
                ("pos_err", D),
                ("ori_err", D),
                ("sigma", D * rows),
                ("sigma_min", D),
                ("rho", D),
                ("deg_velocity", D * n),
                ("a_star", D * rows),
                ("qdd_est", D * n),
            ]
        },
    )
    joint_state = type(
        "JointState", (ct.Structure,), {"_fields_": [("tau", D * n), ("qd", D * n), ("started", ct.c_int)]}
    )
    ctrl_params, plant_params = ctypes_struct("controller", n), ctypes_struct("plant", n)
    c_types = {
        Link: "drc_link",
        task: "drc_task",
        robot: "drc_robot",
        ModelOpts: "drc_model_opts",
        ctrl_params: "drc_ctrl_params",
        ctrl_in: "drc_ctrl_in",
        ctrl_out: "drc_ctrl_out",
        joint_state: "drc_joint_state",
        plant_params: "drc_plant_params",
    }
    return SimpleNamespace(
        Task=task,
        RobotC=robot,
        CtrlIn=ctrl_in,
        CtrlOut=ctrl_out,
        JointState=joint_state,
        CtrlParams=ctrl_params,
        PlantParams=plant_params,
        C_TYPES=c_types,
    )


def mirrors_of(robot: plant.Robot) -> SimpleNamespace:
    return mirrors(robot.n, max(len(rows) for rows in robot.tasks.values()), len(robot.tasks))


def _layout_c(c_types: dict) -> str:
    """A C file with sizeof of every mirrored type and offsetof, sizeof of each member the mirror names."""
    rows = []
    for cls, c in c_types.items():
        rows.append(f"sizeof({c})")
        rows += [f"offsetof({c}, {f}), sizeof((({c} *)0)->{f})" for f, _ in cls._fields_]
    return (
        '#include <stddef.h>\n\n#include "control.h"\n#include "plant.h"\n\n'
        "const size_t drc_test_layout[] = {\n    " + ",\n    ".join(rows) + ",\n};\n"
    )


def _write_generated(out: Path, robot: plant.Robot) -> list[Path]:
    """The generated robot files and core headers, and the layout file, into out; returns the .c files."""
    for name, text in {**robot_c_source(robot), **core_headers()}.items():
        (out / name).write_text(text)
    (out / "layout.c").write_text(_layout_c(mirrors_of(robot).C_TYPES))
    return [out / "robot_data.c", out / "layout.c"]


def _p(a: np.ndarray):
    return a.ctypes.data_as(ct.POINTER(D))


def _arr(x, size: int | None = None) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=float)
    return a if size is None else np.ascontiguousarray(np.resize(a, size) if a.size != size else a)


class Core:
    """One compiled core + robot data, with numpy-in/numpy-out wrappers of the C functions."""

    def __init__(self, lib: ct.CDLL, robot: plant.Robot):
        self.lib, self.robot, self.n, self.m = lib, robot, robot.n, mirrors_of(robot)
        self.rb = self.m.RobotC.in_dll(lib, "DRC_ROBOT")
        self.prb = ct.byref(self.rb)
        lib.drc_svd.restype = ct.c_int
        for name in ("drc_forward_dynamics", "drc_plant_derivatives", "drc_plant_rk4", "drc_cholesky"):
            getattr(lib, name).restype = ct.c_int
        for name in ("drc_ctrl_check_params", "drc_ctrl_check_inputs", "drc_plant_check_params"):
            getattr(lib, name).restype = ct.c_char_p
        for name in ("drc_orientation_error", "drc_damping", "drc_speed_scale"):
            getattr(lib, name).restype = D
        lib.drc_damping.argtypes = [D, D, D, D]
        lib.drc_speed_scale.argtypes = [D, D, D, D]
        lib.drc_orientation_error.argtypes = [ct.POINTER(D), ct.POINTER(D), ct.c_int, ct.POINTER(D)]

    def tool_pose(self, q):
        R, p = np.zeros(9), np.zeros(3)
        self.lib.drc_tool_pose(self.prb, _p(_arr(q)), _p(R), _p(p))
        return R.reshape(3, 3), p

    def jacobian(self, q):
        J = np.zeros(6 * self.n)
        self.lib.drc_jacobian(self.prb, _p(_arr(q)), _p(J))
        return J.reshape(6, self.n)

    def jdot_qd(self, q, qd):
        out = np.zeros(6)
        self.lib.drc_jdot_qd(self.prb, _p(_arr(q)), _p(_arr(qd)), _p(out))
        return out

    def rnea(self, q, qd, qdd, opts):
        tau = np.zeros(self.n)
        self.lib.drc_rnea(self.prb, _p(_arr(q)), _p(_arr(qd)), _p(_arr(qdd)), ct.byref(ModelOpts(*opts)), _p(tau))
        return tau

    def bias(self, q, qd, opts):
        f = np.zeros(self.n)
        self.lib.drc_bias(self.prb, _p(_arr(q)), _p(_arr(qd)), ct.byref(ModelOpts(*opts)), _p(f))
        return f

    def mass_matrix(self, q, opts):
        M = np.zeros(self.n * self.n)
        self.lib.drc_mass_matrix(self.prb, _p(_arr(q)), ct.byref(ModelOpts(*opts)), _p(M))
        return M.reshape(self.n, self.n)

    def forward_dynamics(self, q, qd, tau, opts):
        qdd = np.zeros(self.n)
        rc = self.lib.drc_forward_dynamics(
            self.prb, _p(_arr(q)), _p(_arr(qd)), _p(_arr(tau)), ct.byref(ModelOpts(*opts)), _p(qdd)
        )
        assert rc == 0
        return qdd

    def rk4(self, q, qd, tau, H, h_int, opts, saturation):
        q, qd, sat = _arr(q).copy(), _arr(qd).copy(), ct.c_int(-1)
        params = self.m.PlantParams(model=ModelOpts(*opts), saturation=int(saturation), h_int=h_int)
        rc = self.lib.drc_plant_rk4(self.prb, ct.byref(params), _p(q), _p(qd), _p(_arr(tau)), D(H), ct.byref(sat))
        return rc, q, qd, bool(sat.value)

    def sample(self, params, inp, state=None):
        """One sample; ``state``: the memory of robust joint control, advanced in place (None: computed torque)."""
        out = self.m.CtrlOut()
        self.lib.drc_ctrl_sample(
            self.prb, ct.byref(params), ct.byref(inp), None if state is None else ct.byref(state), ct.byref(out)
        )
        return out

    def check(self, params, inp=None) -> str | None:
        msg = self.lib.drc_ctrl_check_params(self.prb, ct.byref(params))
        if msg is None and inp is not None:
            msg = self.lib.drc_ctrl_check_inputs(self.prb, ct.byref(params), ct.byref(inp))
        return None if msg is None else msg.decode()


def _build(cc: str, robot: plant.Robot, out: Path) -> Path:
    generated = _write_generated(out, robot)
    lib = out / f"libdrc_{robot.name}.so"
    sources = sorted(str(f) for f in CORE.glob("*.c")) + [str(f) for f in generated]
    cmd = [cc, *CFLAGS, "-shared", "-fPIC", f"-I{CORE}", f"-I{out}", *sources, "-o", str(lib), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, f"C core does not build cleanly:\n{' '.join(cmd)}\n{res.stderr}"
    return lib


@pytest.fixture(scope="module")
def cores(tmp_path_factory) -> dict[str, Core]:
    cc = _compiler()
    built = {}
    for name in ROBOTS:
        robot = _load(name)
        lib = _build(cc, robot, tmp_path_factory.mktemp(name))
        built[name] = Core(ct.CDLL(str(lib)), robot)
    return built


def _rel(c: np.ndarray, ref: np.ndarray) -> float:
    """max |c - ref| / max(1, max |ref|)."""
    c, ref = np.asarray(c, dtype=float), np.asarray(ref, dtype=float)
    return float(np.max(np.abs(c - ref)) / max(1.0, float(np.max(np.abs(ref)))))


# ---- build hygiene ----


def test_sources_compile_clean_pedantic(tmp_path):
    """Every source, and the generated robot data, compiles warning-free as strict C99 with no mutable globals."""
    cc = _compiler()
    files = sorted(CORE.glob("*.c")) + _write_generated(tmp_path, plant.load_robot("puma560"))
    objdump = shutil.which("objdump")
    for f in files:
        obj = tmp_path / (f.stem + ".o")
        res = subprocess.run(
            [cc, *CFLAGS, f"-I{CORE}", f"-I{tmp_path}", "-c", str(f), "-o", str(obj)], capture_output=True, text=True
        )
        assert res.returncode == 0, f"{f.name}:\n{res.stderr}"
        if objdump:  # objects in .data / .bss would be global mutable state (.data.rel.ro is read-only)
            table = subprocess.run([objdump, "-t", str(obj)], capture_output=True, text=True, check=True).stdout
            writable = [
                line
                for line in table.splitlines()
                if " O " in line
                and any(f" {sec}" in line for sec in (".data\t", ".bss", ".data.rel\t", ".data.rel.local"))
            ]
            assert not writable, f"{f.name} has mutable static data: {writable}"
    for f in CORE.glob("*.[ch]"):
        text = f.read_text()
        assert "malloc" not in text and "calloc" not in text, f"{f.name} allocates"


def test_ctypes_mirrors_match_the_c_layout(cores):
    """Every mirror has the size of its C type, and each member its offset and size, in every robot's core."""
    for core in cores.values():
        c_types = core.m.C_TYPES
        n = sum(1 + 2 * len(cls._fields_) for cls in c_types)
        layout = iter((ct.c_size_t * n).in_dll(core.lib, "drc_test_layout"))
        for cls, c in c_types.items():
            assert next(layout) == ct.sizeof(cls), c
            for f, _ in cls._fields_:
                assert (next(layout), next(layout)) == (getattr(cls, f).offset, getattr(cls, f).size), f"{c}.{f}"


def test_robot_data_round_trips_bit_exactly(cores):
    """The core's data is the robot's, as standard DH: a modified-DH robot regrouped (plant.standard_equivalent)
    behind its base pose, which is the identity for a standard-DH robot and for the Panda."""
    for name, core in cores.items():
        rb, (robot, base) = core.rb, plant.standard_equivalent(core.robot)
        assert rb.name.decode() == robot.name and rb.n == robot.n
        assert list(rb.base_R) == list(base[:3, :3].reshape(-1)) and list(rb.base_p) == list(base[:3, 3])
        assert (base == np.eye(4)).all() == (name != "panda_tilted")
        for L, Lc in zip(robot.links, rb.link):
            assert (Lc.a, Lc.alpha, Lc.d, Lc.m) == (L.a, L.alpha, L.d, L.m)
            assert list(Lc.r) == list(L.r) and list(Lc.I) == list(L.I.reshape(-1))
            assert (Lc.Jm, Lc.G, Lc.B, Lc.Tc_pos, Lc.Tc_neg) == (L.Jm, L.G, L.B, L.Tc[0], L.Tc[1])
            assert tuple(Lc.qlim) == L.qlim and Lc.tau_max == L.tau_max
        assert list(rb.gravity) == list(robot.gravity) and list(rb.tool) == list(robot.tool)
        assert rb.n_tasks == len(robot.tasks)
        for t, (tname, rows) in zip(rb.task, robot.tasks.items()):
            assert t.name.decode() == tname and tuple(t.rows[: t.m]) == rows


def test_robot_data_unlimited_torque_is_infinity(tmp_path):
    """A link without tau_max (+inf in Python) must become INFINITY, not the invalid C token 'inf'."""
    robot = plant.load_robot("two_link")
    links = (robot.links[0], dataclasses.replace(robot.links[1], tau_max=math.inf))
    source = robot_c_source(plant.Robot(robot.name, links, robot.gravity, robot.tool, robot.tasks))["robot_data.c"]
    assert ".tau_max = INFINITY" in source and "inf," not in source


# ---- linear algebra ----


def _svd(core: Core, A: np.ndarray):
    m, n = A.shape
    s, U, V = np.zeros(m), np.zeros(m * m), np.zeros(n * n)
    sweeps = core.lib.drc_svd(m, n, _p(_arr(A)), _p(s), _p(U), _p(V))
    return sweeps, s, U.reshape(m, m), V.reshape(n, n)


def _check_svd(core: Core, A: np.ndarray, rank: int | None = None):
    m, n = A.shape
    sweeps, s, U, V = _svd(core, A)
    scale = max(1.0, float(np.max(np.abs(A))))
    assert sweeps >= 0, "Jacobi rotations did not converge"
    assert np.all(np.diff(s) <= 0.0) and np.all(s >= 0.0)
    assert np.allclose(U.T @ U, np.eye(m), atol=1e-14, rtol=0)
    assert np.allclose(V.T @ V, np.eye(n), atol=1e-14, rtol=0)
    assert np.max(np.abs(U @ np.diag(s) @ V[:, :m].T - A)) <= 1e-14 * scale
    assert np.max(np.abs(s - np.linalg.svd(A, compute_uv=False))) <= 1e-14 * scale
    if n > m:
        assert np.max(np.abs(A @ V[:, m:])) <= 1e-14 * scale
    if rank is not None:
        assert np.all(s[rank:] <= 1e-15 * scale), s
        assert np.max(np.abs(A @ V[:, rank:])) <= 1e-14 * scale  # the completion spans the null space


def test_svd_random_all_shapes(cores):
    core, rng = cores["panda"], np.random.default_rng(1)  # sized for 7 joints
    for n in range(1, 8):
        for m in range(1, n + 1):
            for _ in range(20):
                _check_svd(core, rng.normal(size=(m, n)) * 10.0 ** rng.uniform(-3, 3))


def test_svd_exact_rank_deficiency_and_repeated_values(cores):
    core, rng = cores["panda"], np.random.default_rng(2)
    _check_svd(core, np.zeros((3, 6)), rank=0)
    _check_svd(core, np.zeros((1, 1)), rank=0)
    A = rng.normal(size=(4, 6))
    A[2] = 0.0
    _check_svd(core, A, rank=3)
    A[2] = A[0]  # repeated row
    _check_svd(core, A, rank=3)
    A = np.outer([1.0, -2.0, 3.0], [4.0, 0.0, -1.0, 2.0, 5.0])  # rank one, exact in binary
    _check_svd(core, A, rank=1)
    B = rng.normal(size=(6, 6))
    B[:, 5] = B[:, 0] - 2.0 * B[:, 3]  # a column combination: rank 5 up to rounding
    _check_svd(core, B)
    for dims, sv in (((6, 6), [3.0, 3.0, 3.0, 1.0, 1.0, 0.0]), ((3, 5), [2.0, 2.0, 2.0]), ((6, 6), [1.0] * 6)):
        Q1 = np.linalg.qr(rng.normal(size=(dims[0], dims[0])))[0]
        Q2 = np.linalg.qr(rng.normal(size=(dims[1], dims[1])))[0]
        A = Q1 @ np.diag(sv) @ Q2[: dims[0]]
        _check_svd(core, A)
        assert np.allclose(_svd(core, A)[1], sv, atol=1e-14)
    _check_svd(core, np.eye(6))
    _check_svd(core, np.diag([0.0, 1.0, 0.0, 2.0]), rank=2)


def test_svd_converges_at_singular_configurations(cores):
    """The task Jacobians at exact singularities, where sigma_min is rounding noise that no rotation can make
    orthogonal to the other columns: the rotations stop, and the factors satisfy the defining properties."""
    for name in ("puma560", "ur5e", "panda"):
        core, rng = cores[name], np.random.default_rng(12)
        robot = core.robot
        for _ in range(300):
            J = plant.jacobian(robot, _singular_q(robot, rng))
            for rows in robot.tasks.values():
                _check_svd(core, J[list(rows)])


def test_cholesky_solve(cores):
    lib, rng = cores["panda"].lib, np.random.default_rng(3)
    for n in range(1, 8):
        X = rng.normal(size=(n, n))
        A = X @ X.T + 0.1 * np.eye(n)
        b = rng.normal(size=n)
        L, x = A.copy(), np.zeros(n)
        assert lib.drc_cholesky(n, _p(L)) == 0
        lib.drc_cholesky_solve(n, _p(L), _p(b), _p(x))
        assert np.allclose(x, np.linalg.solve(A, b), rtol=1e-12, atol=1e-12)
        assert np.allclose(np.tril(L.reshape(n, n)), np.linalg.cholesky(A), atol=1e-12)
        bad = A - 2.0 * abs(np.linalg.eigvalsh(A)[0]) * np.eye(n)
        assert lib.drc_cholesky(n, _p(bad.copy())) == -1


# ---- states, including exact singular configurations ----


PANDA_STRETCHED = -0.467002423653011  # q4 of the Panda's largest extension (Franka's FCI documentation)


def _singular_q(robot: plant.Robot, rng: np.random.Generator) -> np.ndarray:
    """A configuration on a singularity of one of the robot's tasks."""
    lo, hi = np.array([L.qlim for L in robot.links]).T
    q = rng.uniform(lo, hi)
    if robot.n == 2:  # arm stretched or folded: sin(q2) = 0
        q[1] = rng.choice([0.0, math.pi])
        return q
    if robot.n == 7:  # the Panda stretched in one plane (q3 = q5 = 0): the pose task loses a direction
        q[2], q[3], q[4] = 0.0, PANDA_STRETCHED, 0.0
        return q
    if not plant.is_puma_type(robot):  # the UR5e: wrist (axes 4 and 6 parallel) or elbow straight / folded
        q[4 if rng.random() < 0.5 else 2] = rng.choice([0.0, math.pi])
        return q
    a2, a3, d4 = robot.links[1].a, robot.links[2].a, robot.links[3].d
    kind = rng.integers(3)
    if kind == 0:  # wrist: joint axes 4 and 6 aligned
        q[4] = 0.0
    elif kind == 1:  # elbow straight: wrist centre at the largest distance from the joint-2 axis
        q[2] = math.atan2(-d4, a3)
    else:  # wrist centre on the cylinder of radius d3 about joint axis 1 (its frame-1 x component is 0)
        A = a2 + a3 * math.cos(q[2]) - d4 * math.sin(q[2])
        B = a3 * math.sin(q[2]) + d4 * math.cos(q[2])
        q[1] = math.atan2(A, B)
    return q


def _random_q(robot: plant.Robot, rng: np.random.Generator, p_singular: float = 0.3) -> np.ndarray:
    if rng.random() < p_singular:
        return _singular_q(robot, rng)
    lo, hi = np.array([L.qlim for L in robot.links]).T
    return rng.uniform(lo, hi)


def test_singular_configurations_are_singular():
    """The generator's configurations really are singular (sigma_min at rounding level)."""
    rng = np.random.default_rng(4)
    for name in ROBOTS:
        robot = _load(name)
        for _ in range(50):
            q = _singular_q(robot, rng)
            J = plant.jacobian(robot, q)
            sv = [np.linalg.svd(J[list(rows)], compute_uv=False)[-1] for rows in robot.tasks.values()]
            assert min(sv) < 1e-12, (name, q, sv)


# ---- kinematics and dynamics ----


def test_kinematics_match_reference(cores):
    rng = np.random.default_rng(5)
    worst = 0.0
    for core in cores.values():
        robot = core.robot
        for _ in range(500):
            q, qd = _random_q(robot, rng), rng.normal(size=robot.n) * 2.0
            T = plant.tool_pose(robot, q)
            R, p = core.tool_pose(q)
            worst = max(
                worst,
                _rel(R, T[:3, :3]),
                _rel(p, T[:3, 3]),
                _rel(core.jacobian(q), plant.jacobian(robot, q)),
                _rel(core.jdot_qd(q, qd), plant.jdot_qd(robot, q, qd)),
            )
    assert worst < 1e-13, worst


def _opts(rng: np.random.Generator) -> tuple[int, int, int]:
    return tuple(int(b) for b in rng.integers(0, 2, size=3))  # (gravity, friction, armature)


def test_dynamics_match_reference(cores):
    rng = np.random.default_rng(6)
    worst = 0.0
    for core in cores.values():
        robot = core.robot
        for k in range(500):
            q, qd, qdd = _random_q(robot, rng), rng.normal(size=robot.n) * 2.0, rng.normal(size=robot.n) * 5.0
            if k % 10 == 0:
                qd[rng.integers(robot.n)] = 0.0  # Coulomb friction is 0 at rest
            g, f, a = opts = _opts(rng)
            kw = dict(gravity=bool(g), friction=bool(f))
            tau = dynamics.rnea(robot, q, qd, qdd, armature=bool(a), **kw)
            worst = max(
                worst,
                _rel(core.rnea(q, qd, qdd, opts), tau),
                _rel(core.bias(q, qd, opts), dynamics.bias(robot, q, qd, **kw)),
                _rel(core.mass_matrix(q, opts), dynamics.mass_matrix(robot, q, armature=bool(a))),
                _rel(
                    core.forward_dynamics(q, qd, tau, opts),
                    dynamics.forward_dynamics(robot, q, qd, tau, armature=bool(a), **kw),
                ),
            )
    assert worst < TOL, worst


def test_plant_rk4_matches_reference(cores):
    from plant import simulate

    rng = np.random.default_rng(7)
    worst = 0.0
    for core in cores.values():
        robot = core.robot
        for _ in range(60):
            q, qd = _random_q(robot, rng), rng.normal(size=robot.n)
            g, f, a = opts = _opts(rng)
            sat = bool(rng.integers(2))
            # Some torques beyond tau_max when saturating. Without armature the PUMA wrist is stiff (viscous
            # friction over a tiny link inertia): keep the steps inside RK4's stability region there.
            tau = rng.normal(size=robot.n) * robot.tau_max * (0.8 if sat else 0.05)
            if a or robot.n == 2:
                H, h_int = float(rng.choice([0.003, 0.001, 0.0025, 0.01])), float(rng.choice([1e-3, 5e-4, 0.003]))
            else:
                H, h_int = float(rng.choice([0.001, 0.0025])), 2e-4
            rc, qc, qdc, satc = core.rk4(q, qd, tau, H, h_int, opts, sat)
            popts = simulate.PlantOptions(gravity=bool(g), friction=bool(f), armature=bool(a), saturation=sat)
            qr, qdr, satr = simulate.rk4_step(robot, q, qd, tau, H, h_int=h_int, opts=popts)
            assert rc == 0 and satc == satr
            worst = max(worst, _rel(qc, qr), _rel(qdc, qdr))
    assert worst < TOL, worst
    core = cores["two_link"]
    assert core.rk4([0, 0], [0, 0], [0, 0], -1.0, 1e-3, (1, 1, 1), True)[0] == -2
    assert core.rk4([0, 0], [0, 0], [0, 0], 0.01, 0.0, (1, 1, 1), True)[0] == -2
    rc, q, qd, _ = core.rk4([0.3, 0.2], [0.1, 0.0], [1.0, 2.0], 0.0, 1e-3, (1, 1, 1), True)
    assert rc == 0 and list(q) == [0.3, 0.2] and list(qd) == [0.1, 0.0]  # H = 0: no step


# ---- control laws ----


def test_orientation_error_forms_match_reference(cores):
    lib, rng = cores["puma560"].lib, np.random.default_rng(8)
    for angle in (0.0, 1e-14, 1e-10, 1e-7, 1e-6, 1.1e-6, 1e-3, 0.5, 2.0, 3.0, math.pi - 1e-6):
        for _ in range(5):
            R = orientation.quat_to_rot(*rng.normal(size=4))
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            qe = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
            R_d = orientation.quat_to_rot(*qe) @ R
            quat_d = orientation.rot_to_quat(R_d) * rng.uniform(0.3, 3.0)  # any non-zero scale is accepted
            for k, form in enumerate(FORMS):
                if form == "tan_half" and angle > 3.0:
                    continue
                e = np.zeros(3)
                theta = lib.drc_orientation_error(_p(_arr(R)), _p(_arr(quat_d)), k + 1, _p(e))
                ref = orientation.orientation_error(R, R_d, form)
                assert np.max(np.abs(e - ref)) <= 1e-14 * max(1.0, np.max(np.abs(ref))), (angle, form, e, ref)
                assert abs(theta - orientation.rotation_angle(R, R_d)) <= 1e-14
    # exactly aligned: every form is exactly zero
    e = np.ones(3)
    lib.drc_orientation_error(_p(_arr(np.eye(3))), _p(_arr([1.0, 0, 0, 0])), 1, _p(e))
    assert list(e) == [0.0, 0.0, 0.0]


def test_damping_and_speed_factor(cores):
    lib = cores["two_link"].lib
    for s in (0.0, 0.01, 0.02, 0.05, 0.3, 2.0):
        assert lib.drc_damping(s, 0.02, 0.02, 1250.0) == pytest.approx(
            laws.damping(s, 0.02, 0.02, 1250.0), rel=1e-15, abs=0
        )
    assert lib.drc_damping(0.0, 0.02, 0.02, 1250.0) == pytest.approx(0.02 * math.exp(-0.5), rel=1e-15)
    for e, kp, kd, vmax in (
        (0.0, 64, 16, 0.1),
        (0.5, 64, 16, 0.1),
        (0.01, 64, 16, 0.1),
        (0.5, 64, 0.0, 0.1),
        (0.5, 0.0, 16, 0.1),
        (0.5, 64, 16, 0.0),
    ):
        ref = laws.speed_factor(np.array([e, 0.0]), kp, kd, vmax)
        assert lib.drc_speed_scale(kp, kd, vmax, e) == pytest.approx(ref, rel=1e-15, abs=0)
    assert lib.drc_speed_scale(64.0, 16.0, 0.1, 0.5) == pytest.approx(0.1 / (4.0 * 0.5), rel=1e-15)  # eq. (38)


# ---- the sampled controller, back to back with drrac_ctrl.controller ----


def _random_params(robot: plant.Robot, task: str, scheme: str, form: str, rng: np.random.Generator):
    """Matching (ControllerParams, CtrlParams) with random gains, damping, speed limit and model options."""
    default_damping = rng.random() < 0.5
    d = ControllerParams()
    kw = dict(
        scheme=scheme,
        task=task,
        ori_error=form,
        Ts=float(rng.uniform(1e-3, 1e-2)),
        kp_pos=float(rng.uniform(1.0, 200.0)),
        kd_pos=float(rng.uniform(1.0, 40.0)),
        kp_ori=float(rng.uniform(1.0, 200.0)),
        kd_ori=float(rng.uniform(1.0, 40.0)),
        rho_max=d.rho_max if default_damping else float(rng.uniform(0.005, 0.05)),
        sigma_0=d.sigma_0 if default_damping else float(rng.uniform(0.0, 0.05)),
        rho_width=d.rho_width if default_damping else float(rng.uniform(200.0, 2000.0)),
        v_max=0.0 if rng.random() < 0.5 else float(rng.uniform(0.05, 1.0)),
        omega_max=0.0 if rng.random() < 0.5 else float(rng.uniform(0.05, 2.0)),
        posture=bool(rng.integers(2)),
        kp_posture=float(rng.uniform(0.0, 50.0)),
        kd_posture=float(rng.uniform(0.0, 20.0)),
        beta=float(rng.uniform(0.02, 0.5)),
        k_mu=float(rng.uniform(0.01, 1.0)),
        gravity=bool(rng.integers(2)),
        friction=bool(rng.integers(2)),
        armature=bool(rng.integers(2)),
        friction_sign=str(rng.choice(["measured", "commanded"])),
    )
    params = ControllerParams(**kw)
    return params, ctypes_params("controller", robot, params)


def _random_inputs(robot: plant.Robot, rows: tuple[int, ...], rng: np.random.Generator) -> dict:
    """A state (30 % on a singularity) and setpoints around the current tool pose, numpy keyword form."""
    q = _random_q(robot, rng)
    qd = rng.normal(size=robot.n) if rng.random() < 0.9 else np.zeros(robot.n)
    T = plant.tool_pose(robot, q)
    pos = [r for r in rows if r < 3]
    nori = len(rows) - len(pos)
    inp = dict(
        q=q,
        qd=qd,
        r_d=T[:3, 3][pos] + rng.normal(size=len(pos)) * rng.choice([0.0, 1e-3, 0.2]),
        v_d=rng.normal(size=len(pos)) * 0.3,
        a_d=rng.normal(size=len(pos)),
    )
    if nori:
        kind = rng.integers(4)
        angle = (0.0, float(rng.uniform(0, 1e-6)), float(rng.uniform(0, 0.5)), float(rng.uniform(0.5, 2.8)))[kind]
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        qe = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
        R_d = orientation.quat_to_rot(*qe) @ T[:3, :3]
        inp.update(
            quat_d=orientation.rot_to_quat(R_d) * rng.uniform(0.5, 2.0),
            omega_d=rng.normal(size=nori) * 0.3,
            alpha_d=rng.normal(size=nori),
        )
    return inp


def _c_inputs(core: Core, inp: dict):
    c = core.m.CtrlIn()
    for name, size in (
        ("q", core.n),
        ("qd", core.n),
        ("r_d", 3),
        ("quat_d", 4),
        ("v_d", 3),
        ("a_d", 3),
        ("omega_d", 3),
        ("alpha_d", 3),
    ):
        v = np.zeros(size)
        if name in inp:
            v[: len(inp[name])] = inp[name]
        getattr(c, name)[:] = list(v)
    return c


def _combinations():
    for name in ROBOTS:
        for task in _load(name).tasks:
            for scheme in SCHEMES:
                for form in FORMS if task == "pose" else ("theta",):
                    yield name, task, scheme, form


@pytest.mark.parametrize("name,task,scheme,form", list(_combinations()))
def test_controller_sample_matches_reference(cores, name, task, scheme, form):
    """tau and q''* (and every other output) of drc_ctrl_sample agree with SampledController.sample, with and
    without the posture task."""
    import warnings

    from drrac_ctrl.controller import SampledController

    core, robot = cores[name], cores[name].robot
    rows = robot.tasks[task]
    rng = np.random.default_rng(zlib.crc32(f"{name} {task} {scheme} {form}".encode()))  # the same in every run
    worst = dict(tau=0.0, qdd=0.0)
    n_states = 0
    for _ in range(6):
        params, cparams = _random_params(robot, task, scheme, form, rng)
        assert core.check(cparams) is None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # GainWarning for random gains is irrelevant here
            ctrl = SampledController(robot, params)
        for _ in range(12):
            inp = _random_inputs(robot, rows, rng)
            cin = _c_inputs(core, inp)
            assert core.check(cparams, cin) is None
            ref = ctrl.sample(**inp)
            out = core.sample(cparams, cin)
            m, n = len(rows), robot.n
            # tau = M q''* + f sums terms that cancel near a singularity (q''* large along v_m): measure its
            # error against the size of the terms, the scale at which two correct implementations can agree.
            M = plant.mass_matrix(robot, inp["q"], armature=params.armature)
            f = plant.bias(robot, inp["q"], inp["qd"], gravity=params.gravity, friction=params.friction)
            tau_scale = max(1.0, float(np.max(np.abs(M) @ np.abs(ref.qdd_cmd) + np.abs(f))))
            worst["tau"] = max(worst["tau"], float(np.max(np.abs(out.tau[:n] - ref.tau))) / tau_scale)
            worst["qdd"] = max(worst["qdd"], _rel(out.qdd_cmd[:n], ref.qdd_cmd))
            other = dict(
                r=_rel(out.r, ref.r),
                pos_err=abs(out.pos_err - ref.pos_err),
                ori_err=abs(out.ori_err - ref.ori_err),
                sigma=_rel(out.sigma[:m], ref.sigma),
                sigma_min=abs(out.sigma_min - ref.sigma_min),
                rho=abs(out.rho - ref.rho),
                a_star=_rel(out.a_star[:m], ref.a_star),
            )
            # V^T q' is unique up to a rotation within each group of equal singular values (the null space
            # counting as sigma = 0), and up to sign for a simple one: compare the norm over each group.
            dv, dv_ref = np.asarray(out.deg_velocity[:n]), ref.deg_velocity
            sv = np.concatenate([ref.sigma, np.zeros(n - m)])
            starts = [0] + [i for i in range(1, n) if sv[i - 1] - sv[i] > 1e-6 * sv[0]] + [n]
            other["deg_velocity"] = max(
                abs(np.linalg.norm(dv[i:j]) - np.linalg.norm(dv_ref[i:j])) for i, j in zip(starts, starts[1:])
            ) / max(1.0, np.max(np.abs(dv_ref)))
            assert list(out.sigma[m:]) == [0.0] * (len(out.sigma) - m)
            for key, err in other.items():
                worst[key] = max(worst.get(key, 0.0), err)
            n_states += 1
    assert n_states == 72
    bad = {key: err for key, err in worst.items() if not err < TOL}
    assert not bad, f"disagreement beyond {TOL}: {bad}"


def test_resolve_matches_closed_forms(cores):
    """drc_resolve against the normal-equation forms: DARAC eq. (9)/(12), DRRAC eq. (25), RAC the pseudo-inverse;
    with a posture acceleration x0 each plus N x0, DRRAC's null-space rate damping -(1/dt) N q' removed;
    drc_resolve_vrrac against VRRAC's normal equations, with the posture as DRRAC's."""
    lib, rng = cores["panda"].lib, np.random.default_rng(9)
    for _ in range(200):
        n = int(rng.integers(1, 8))
        m = int(rng.integers(1, n + 1))
        J = rng.normal(size=(m, n))
        if rng.random() < 0.3 and m > 1:
            J[-1] = J[0] * 2.0  # exactly rank deficient
        a, qd = rng.normal(size=m), rng.normal(size=n)
        rho, dt = float(rng.uniform(0.001, 0.05)), float(rng.uniform(1e-3, 1e-2))
        _, s, U, V = _svd(cores["panda"], J)
        A = J.T @ J + rho**2 * np.eye(n)
        expected = {
            1: np.linalg.pinv(J, rcond=max(m, n) * np.finfo(float).eps) @ a,
            2: np.linalg.solve(A, J.T @ a),
            3: np.linalg.solve(A, J.T @ a - rho**2 / dt * qd),  # eq. (25)
        }
        x0 = rng.normal(size=n)
        null = np.r_[s <= max(m, n) * np.finfo(float).eps * s[0], np.ones(n - m, dtype=bool)]
        N = V[:, null] @ V[:, null].T  # the null-space projector, the truncated direction of a rank deficient J too
        assert np.max(np.abs(J @ N)) <= 1e-14 * max(1.0, np.max(np.abs(J)))
        for scheme, ref in expected.items():
            # the normal equations lose accuracy with cond(A) = (sigma_1^2 + rho^2) / rho^2, the pseudo-inverse with
            # the condition number of the singular values it keeps
            kept = s[s > max(m, n) * np.finfo(float).eps * s[0]]
            cond = s[0] / kept[-1] if scheme == 1 else np.linalg.cond(A)
            tol = 1e-13 + 100 * np.finfo(float).eps * cond
            with_posture = ref + N @ x0 + (N @ qd / dt if scheme == 3 else 0.0)  # DRRAC: N q' / dt no longer removed
            for posture, expect in ((None, ref), (x0, with_posture)):
                qdd = np.zeros(n)
                lib.drc_resolve(
                    scheme,
                    m,
                    n,
                    _p(s),
                    _p(U.reshape(-1)),
                    _p(V.reshape(-1)),
                    _p(a),
                    _p(qd),
                    D(rho),
                    D(dt),
                    None if posture is None else _p(posture),
                    _p(qdd),
                )
                scale = max(1.0, np.max(np.abs(ref)), np.max(np.abs(expect)))  # N q'/dt cancels part of ref
                assert np.max(np.abs(qdd - expect)) < tol * scale, (scheme, m, n, qdd, expect)
        # VRRAC: (J^T J + beta^2 I) q'' = J^T a - (beta^2/dt)(q' - q'_ref) with, for one mu^2 on every direction,
        # q'_ref = (J^T J + rho^2 I)^-1 J^T x_ff + (J^T J + mu^2 I)^-1 J^T x_fb
        # and the step damping kappa along v_m added as kappa v_m v_m^T to both normal matrices
        x_ff, x_fb = rng.normal(size=m), rng.normal(size=m)
        beta, mu2, kappa = float(rng.uniform(0.02, 0.5)), float(rng.uniform(1e-4, 0.1)), float(rng.uniform(0.0, 0.1))
        K = kappa * np.outer(V[:, m - 1], V[:, m - 1])
        B, M = J.T @ J + beta**2 * np.eye(n), J.T @ J + mu2 * np.eye(n) + K
        qd_ref = np.linalg.solve(A + K, J.T @ x_ff) + np.linalg.solve(M, J.T @ x_fb)
        ref = np.linalg.solve(B, J.T @ a - beta**2 / dt * (qd - qd_ref))
        # the reference's own error: cond(B) in its solve, and q'_ref's error (cond(A), cond(M)) amplified by at
        # most 1/dt; with a posture, the null-space part N x0 in place of the removal -(1/dt) N q'
        cond = np.linalg.cond(A + K) + np.linalg.cond(M)
        tol = 1e-13 + 100 * np.finfo(float).eps * (np.linalg.cond(B) + cond * np.abs(qd_ref).max() / dt)
        for posture, expect in ((None, ref), (x0, ref + N @ x0 + N @ qd / dt)):
            qdd = np.zeros(n)
            lib.drc_resolve_vrrac(
                m,
                n,
                _p(s),
                _p(U.reshape(-1)),
                _p(V.reshape(-1)),
                _p(a),
                _p(qd),
                _p(x_ff),
                _p(x_fb),
                D(beta),
                D(rho),
                D(mu2),
                _p(np.r_[np.zeros(m - 1), kappa]),
                D(dt),
                None if posture is None else _p(posture),
                _p(qdd),
            )
            scale = max(1.0, np.max(np.abs(ref)), np.max(np.abs(expect)))
            assert np.max(np.abs(qdd - expect)) < tol * scale, ("VRRAC", m, n, qdd, expect)


def test_jdot_v_from_the_jacobian_matches_the_chain_recursion(cores):
    """J'(q, v) v from the columns of J alone (drc_jdot_v_from_jacobian) against plant.jdot_qd, and against a
    central second difference of the tool pose along q + tau v (position rows)."""
    for core in cores.values():
        robot, rng = core.robot, np.random.default_rng(13)
        for _ in range(50):
            q, v = _random_q(robot, rng), rng.normal(size=robot.n)
            out = np.zeros(6)
            core.lib.drc_jdot_v_from_jacobian(robot.n, _p(_arr(core.jacobian(q).reshape(-1))), _p(_arr(v)), _p(out))
            ref = plant.jdot_qd(robot, q, v)
            assert _rel(out, ref) < 1e-13, (out, ref)
            h = 1e-4
            pos = [plant.tool_pose(robot, q + k * h * v)[:3, 3] for k in (-1, 0, 1)]
            np.testing.assert_allclose(out[:3], (pos[0] - 2 * pos[1] + pos[2]) / h**2, atol=1e-5 * (1 + v @ v))


# ---- validation: every message names the variable to fix ----


def _params(robot: plant.Robot, **kw):
    """The default parameters (the position task) with members changed, e.g. ``Ts=0.0``, ``model.gravity=2``."""
    p = ctypes_params("controller", robot, ControllerParams())
    for key, value in kw.items():
        if key.startswith("model."):
            setattr(p.model, key[6:], value)
        else:
            setattr(p, key, value)
    return p


@pytest.mark.parametrize(
    "key,value",
    [
        ("scheme", 0),
        ("scheme", 5),
        ("Ts", 0.0),
        ("Ts", -0.003),
        ("Ts", math.nan),
        ("Ts", math.inf),
        ("kp_pos", -1.0),
        ("kd_pos", -1e-9),
        ("kp_ori", -1.0),
        ("kd_ori", math.nan),
        ("rho_max", -0.02),
        ("sigma_0", math.inf),
        ("rho_width", -1.0),
        ("v_max", -0.1),
        ("omega_max", -0.1),
        ("posture", 2),
        ("kp_posture", -1.0),
        ("kd_posture", math.nan),
        ("ori_error", 0),
        ("ori_error", 5),
        ("task", 2),
        ("task", -1),
        ("model.gravity", 2),
        ("model.friction", -1),
        ("model.armature", 7),
        ("beta", 0.0),
        ("beta", -0.2),
        ("beta", math.inf),
        ("k_mu", 0.0),
        ("k_mu", -0.1),
        ("k_mu", math.nan),
        ("friction_sign", 0),
        ("friction_sign", 3),
    ],
)
def test_bad_parameters_are_named(cores, key, value):
    msg = cores["puma560"].check(_params(cores["puma560"].robot, **{key: value}))
    assert msg is not None and msg.startswith(key), msg


def test_pose_task_on_planar_arm_is_rejected(cores):
    core = cores["two_link"]
    assert core.check(_params(core.robot, task=0)) is None
    msg = core.check(_params(core.robot, task=1))
    assert msg is not None and "task" in msg and "pose" in msg


def test_bad_inputs_are_named(cores):
    puma, arm = cores["puma560"], cores["two_link"]
    pose = _params(puma.robot, task=1)
    good = dict(
        q=np.full(6, 0.3),
        qd=np.zeros(6),
        r_d=np.array([0.4, 0.1, 0.3]),
        quat_d=np.array([1.0, 0, 0, 0]),
        v_d=np.zeros(3),
        a_d=np.zeros(3),
        omega_d=np.zeros(3),
        alpha_d=np.zeros(3),
    )
    assert puma.check(pose, _c_inputs(puma, good)) is None
    for name, index, value in (
        ("q", 4, math.nan),
        ("qd", 0, math.inf),
        ("r_d", 2, math.nan),
        ("v_d", 1, -math.inf),
        ("a_d", 0, math.nan),
        ("omega_d", 1, math.nan),
        ("alpha_d", 2, math.inf),
    ):
        bad = {k: v.copy() for k, v in good.items()}
        bad[name][index] = value
        msg = puma.check(pose, _c_inputs(puma, bad))
        assert msg is not None and msg.startswith(f"{name}[{index + 1}]"), msg  # FMI names count from 1
    for quat in ([0.0, 0.0, 0.0, 0.0], [1.0, math.nan, 0.0, 0.0]):
        msg = puma.check(pose, _c_inputs(puma, {**good, "quat_d": np.array(quat)}))
        assert msg is not None and msg.startswith("quat_d"), msg
    # the position task does not use quat_d; the planar arm does not use r_d[2]
    assert puma.check(_params(puma.robot, task=0), _c_inputs(puma, {**good, "quat_d": np.zeros(4)})) is None
    arm_in = dict(q=np.zeros(2), qd=np.zeros(2), r_d=np.array([0.5, 0.5, math.nan]))
    assert arm.check(_params(arm.robot), _c_inputs(arm, arm_in)) is None
    # Rodrigues parameters do not exist at a half-turn error
    R = plant.tool_pose(puma.robot, good["q"])[:3, :3]
    half_turn = orientation.rot_to_quat(orientation.quat_to_rot(0.0, 0.0, 0.0, 1.0) @ R)
    half = {**good, "quat_d": half_turn}
    assert puma.check(_params(puma.robot, task=1, ori_error=1), _c_inputs(puma, half)) is None
    msg = puma.check(_params(puma.robot, task=1, ori_error=2), _c_inputs(puma, half))
    assert msg is not None and msg.startswith("ori_error"), msg


def test_plant_validation(cores):
    core = cores["puma560"]
    lib = core.lib
    lib.drc_plant_check_tau.restype = ct.c_char_p

    def check(**kw):
        p = core.m.PlantParams(
            model=ModelOpts(1, 1, 1), saturation=kw.get("saturation", 1), h_int=kw.get("h_int", 1e-3)
        )
        msg = lib.drc_plant_check_params(core.prb, ct.byref(p))
        return None if msg is None else msg.decode()

    assert check() is None
    for key, value in (("h_int", 0.0), ("h_int", -1e-3), ("h_int", math.nan), ("saturation", 2)):
        msg = check(**{key: value})
        assert msg is not None and msg.startswith(key), msg
    tau = np.zeros(6)
    assert lib.drc_plant_check_tau(core.prb, _p(tau)) is None
    tau[3] = math.nan
    assert lib.drc_plant_check_tau(core.prb, _p(tau)).decode().startswith("tau[4]")  # FMI names count from 1
