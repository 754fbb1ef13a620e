"""The controller FMUs (DRRAC_<robot>.fmu) through FMI 2.0, against the numpy reference SampledController.

Back to back on > 1000 random states (30 % exactly singular), the sampling semantics (sample k computed by
the step that starts at k Ts, outputs held, any communication step holding its inputs into the samples
it contains, strict_sampling), the FMI call sequence, reset, FMU states, independent instances and every kind of
bad input.
"""

from __future__ import annotations

import ctypes
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
from fmu_support import FMICallException, Instance, fmus

import plant
from drrac_ctrl import orientation
from drrac_ctrl.controller import ControllerParams, SampledController
from drrac_ctrl.laws import SCHEMES

ROBOTS = {"puma560": "Puma560", "two_link": "TwoLinkArm"}
TS = 0.003
TOL = 1e-9


def _controller(robot: str, **kw) -> Instance:
    return Instance(fmus()[ROBOTS[robot]]["controller"], **kw)


def _enum(inst: Instance, type_name: str, item: str) -> int:
    """Value of an Enumeration item as declared in the FMU's modelDescription.xml."""
    t = next(t for t in inst.md.typeDefinitions if t.name == type_name)
    return int(next(i.value for i in t.items if i.name == item))


def _close(a, ref) -> bool:
    a, ref = np.asarray(a, float), np.asarray(ref, float)
    return bool(np.max(np.abs(a - ref), initial=0.0) <= TOL * max(1.0, np.max(np.abs(ref), initial=0.0)))


# ---- random parameters and states, with exact singularities ----


def _singular_q(robot: plant.Robot, rows: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    """A configuration where the task Jacobian loses rank exactly."""
    lo, hi = np.array([L.qlim for L in robot.links]).T
    q = rng.uniform(lo, hi)
    if robot.n == 2:  # stretched or folded
        q[1] = rng.choice([0.0, math.pi])
        return q
    a2, a3, d4 = robot.links[1].a, robot.links[2].a, robot.links[3].d
    kind = rng.integers(0 if max(rows) >= 3 else 1, 3)  # the wrist only matters with orientation rows
    if kind == 0:  # wrist: axes 4 and 6 aligned
        q[4] = 0.0
    elif kind == 1:  # elbow stretched: the forearm a3 + d4 points along the upper arm
        q[2] = math.atan2(-d4, a3)
    else:  # wrist centre on the cylinder about axis 1 where the shoulder is singular
        A = a2 + a3 * math.cos(q[2]) - d4 * math.sin(q[2])
        B = a3 * math.sin(q[2]) + d4 * math.cos(q[2])
        q[1] = math.atan2(A, B)
    return q


def _state(robot: plant.Robot, rows: tuple[int, ...], rng: np.random.Generator) -> tuple[dict, bool]:
    """(inputs in SampledController.sample form, exactly singular?)"""
    singular = rng.random() < 0.3
    if singular:
        q = _singular_q(robot, rows, rng)
    else:
        lo, hi = np.array([L.qlim for L in robot.links]).T
        q = rng.uniform(lo, hi)
    T = plant.tool_pose(robot, q)
    pos = [r for r in rows if r < 3]
    nori = len(rows) - len(pos)
    inp = dict(
        q=q,
        qd=rng.normal(size=robot.n) * rng.choice([0.0, 1.0]),
        r_d=T[:3, 3][pos] + rng.normal(size=len(pos)) * rng.choice([0.0, 1e-3, 0.2]),
        v_d=rng.normal(size=len(pos)) * 0.3,
        a_d=rng.normal(size=len(pos)),
    )
    if nori:
        angle = rng.choice([0.0, 1e-7, rng.uniform(0, 2.5)])
        axis = rng.normal(size=3)
        R_d = orientation.quat_to_rot(math.cos(angle / 2), *(math.sin(angle / 2) * axis / np.linalg.norm(axis)))
        inp.update(
            quat_d=orientation.rot_to_quat(R_d @ T[:3, :3]) * rng.uniform(0.5, 2.0),
            omega_d=rng.normal(size=nori) * 0.3,
            alpha_d=rng.normal(size=nori),
        )
    return inp, singular


def _fmu_inputs(inst: Instance, robot: plant.Robot, inp: dict, rng: np.random.Generator) -> dict:
    """The FMU's inputs for a reference input set; inputs the task does not use get random values."""
    out = dict(
        q=inp["q"],
        qd=inp["qd"],
        r_d=inp["r_d"],
        v_d=inp["v_d"],
        a_d=inp["a_d"],
        omega_d=inp.get("omega_d", rng.normal(size=3)),
        alpha_d=inp.get("alpha_d", rng.normal(size=3)),
    )
    if "quat_d[1]" in inst.vr:
        out["quat_d"] = inp.get("quat_d", rng.normal(size=4))
    return out


def _params(inst: Instance, robot: plant.Robot, task: str, scheme: str, rng: np.random.Generator):
    """(ControllerParams, the same as FMU parameter values)."""
    form = str(rng.choice(orientation.ORIENTATION_FORMS)) if task == "pose" else "theta"
    kw = dict(
        scheme=scheme,
        task=task,
        ori_error=form,
        Ts=float(rng.uniform(1e-3, 1e-2)),
        kp_pos=float(rng.uniform(1, 200)),
        kd_pos=float(rng.uniform(1, 40)),
        kp_ori=float(rng.uniform(1, 200)),
        kd_ori=float(rng.uniform(1, 40)),
        rho_max=float(rng.uniform(0.005, 0.05)),
        sigma_0=float(rng.uniform(0, 0.05)),
        rho_width=float(rng.uniform(200, 2000)),
        v_max=float(rng.choice([0.0, rng.uniform(0.05, 1.0)])),
        omega_max=float(rng.choice([0.0, rng.uniform(0.05, 2.0)])),
        beta=float(rng.uniform(0.02, 0.5)),
        k_mu=float(rng.uniform(0.01, 1.0)),
        gravity=bool(rng.integers(2)),
        friction=bool(rng.integers(2)),
        armature=bool(rng.integers(2)),
    )
    fmu = dict(
        kw,
        scheme=_enum(inst, "Scheme", scheme),
        task=_enum(inst, "Task", task),
        ori_error=_enum(inst, "OriError", form),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # random gains may be badly damped: irrelevant here
        return SampledController(robot, ControllerParams(**kw)), fmu


def _combinations():
    for name in ROBOTS:
        for task in plant.load_robot(name).tasks:
            for scheme in SCHEMES:
                yield name, task, scheme


N_PARAM_SETS, N_STATES = 3, 40  # 12 combinations x 120 states = 1440 states


@pytest.mark.parametrize("name,task,scheme", list(_combinations()))
def test_matches_reference_controller(name, task, scheme):
    """tau and q''* (and r, pos_err, ori_err, sigma, rho) agree with SampledController.sample to 1e-9."""
    robot = plant.load_robot(name)
    rows = robot.tasks[task]
    rng = np.random.default_rng(sum(map(ord, name + task + scheme)))
    inst = _controller(name)
    n_singular = 0
    for p in range(N_PARAM_SETS):
        ref_ctrl, fmu_params = _params(inst, robot, task, scheme, rng)
        if p:
            inst.fmu.reset()
        inp, _ = _state(robot, rows, rng)
        inst.start(**fmu_params, **_fmu_inputs(inst, robot, inp, rng))
        Ts = fmu_params["Ts"]
        for k in range(N_STATES):
            inp, singular = _state(robot, rows, rng)
            if singular:  # really singular: the smallest singular value is at rounding level
                assert np.linalg.svd(plant.jacobian(robot, inp["q"])[list(rows)], compute_uv=False)[-1] < 1e-12
                n_singular += 1
            inst.set(**_fmu_inputs(inst, robot, inp, rng))
            inst.fmu.doStep(k * Ts, Ts)
            ref = ref_ctrl.sample(**inp)
            got = {key: inst.get(key) for key in ("tau", "qdd_cmd", "r", "pos_err", "ori_err", "sigma")}
            assert _close(got["tau"], ref.tau), (k, inp, got["tau"], ref.tau)
            assert _close(got["qdd_cmd"], ref.qdd_cmd), (k, inp, got["qdd_cmd"], ref.qdd_cmd)
            assert _close(got["r"], ref.r) and _close(got["pos_err"], ref.pos_err)
            assert _close(got["ori_err"], ref.ori_err)
            m = len(rows)
            assert _close(got["sigma"][:m], ref.sigma) and np.all(got["sigma"][m:] == 0.0)
            assert _close(inst.get("sigma_min"), ref.sigma_min) and _close(inst.get("rho"), ref.rho)
    assert n_singular >= 10
    inst.free()


# ---- sampling semantics ----


def _ramp_inputs(robot: plant.Robot, t: float) -> dict:
    """Smoothly time-varying inputs, so that every sample differs."""
    n = robot.n
    q = 0.3 + 0.5 * np.sin(2.0 * t + np.arange(n))
    qd = np.cos(3.0 * t + np.arange(n))
    r = plant.tool_pose(robot, q)[:3, 3][: 2 if n == 2 else 3]
    return dict(q=q, qd=qd, r_d=r + 0.05 * math.cos(t), v_d=np.full(r.size, 0.1 * t), a_d=np.zeros(r.size))


@pytest.mark.parametrize("divisor", [1, 2, 3, 7])
def test_every_step_that_divides_Ts_gives_the_zero_order_hold(divisor):
    """With steps Ts/d the outputs after each step are those of SampledController.step (the ZOH)."""
    robot = plant.load_robot("two_link")
    ref = SampledController(robot)
    inst = _controller("two_link").start(**_ramp_inputs(robot, 0.0))
    h = TS / divisor
    t = 0.0
    for j in range(4 * divisor + 1):
        t = j * h
        inp = _ramp_inputs(robot, t)
        inst.set(**inp)
        inst.fmu.doStep(t, h)
        expected = ref.step(t, **inp)  # holds except at t = k Ts
        assert _close(inst.get("tau"), expected.tau), (j, t)
        assert _close(inst.get("qdd_cmd"), expected.qdd_cmd)
    inst.free()


def test_outputs_hold_between_samples_and_exit_init_computes_sample_0():
    robot = plant.load_robot("two_link")
    ref = SampledController(robot)
    a, b = _ramp_inputs(robot, 0.0), _ramp_inputs(robot, 0.5)
    inst = _controller("two_link").start(**a)
    tau0 = ref.sample(**a).tau
    assert _close(inst.get("tau"), tau0)  # sample 0 from the initial inputs
    inst.set(**b)
    assert _close(inst.get("tau"), tau0)  # setting inputs does not change held outputs
    inst.fmu.doStep(0.0, 0.001)  # the step at t0 computes sample 0 from the inputs set before it
    assert _close(inst.get("tau"), ref.sample(**b).tau)
    inst.set(**a)
    inst.fmu.doStep(0.001, 0.001)
    inst.fmu.doStep(0.002, 0.001)
    assert _close(inst.get("tau"), ref.sample(**b).tau)  # held: no sample instant in between
    inst.fmu.doStep(0.003, 0.001)
    assert _close(inst.get("tau"), tau0)  # sample 1
    inst.free()


def test_start_time_offsets_the_sample_instants():
    robot = plant.load_robot("two_link")
    ref = SampledController(robot)
    a, b = _ramp_inputs(robot, 0.0), _ramp_inputs(robot, 0.5)
    inst = _controller("two_link").start(start_time=1.0, **a)
    inst.fmu.doStep(1.0, 0.002)
    inst.set(**b)
    inst.fmu.doStep(1.002, 0.001)  # ends at 1.003 = t0 + Ts, computes nothing
    assert _close(inst.get("tau"), ref.sample(**a).tau)
    inst.fmu.doStep(1.003, 0.003)
    assert _close(inst.get("tau"), ref.sample(**b).tau)
    inst.free()


@pytest.mark.parametrize("steps", [[0.006], [0.002, 0.002], [0.003, 0.004], [0.001, 0.0025]])
def test_strict_sampling_refuses_a_step_that_holds_inputs_into_a_later_sample(steps):
    robot = plant.load_robot("two_link")
    inst = _controller("two_link")
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(strict_sampling=True, **_ramp_inputs(robot, 0.0))
    inst.fmu.exitInitializationMode()
    t = 0.0
    for h in steps[:-1]:
        inst.fmu.doStep(t, h)
        t += h
    with pytest.raises(FMICallException):
        inst.fmu.doStep(t, steps[-1])
    assert any("strict_sampling = true" in m for m in inst.errors()), inst.log
    inst.free()


def _expected_source(steps: list[float], t0: float = 0.0) -> list[int | None]:
    """For each step, the index of the step whose inputs the held outputs come from (None: sample 0 of
    the initial inputs): the last step that contained a sample instant t0 + k Ts in [t, t + h)."""
    source, t, out = None, t0, []
    for j, h in enumerate(steps):
        k_first = math.ceil((t - t0) / TS - 1e-6)
        if t0 + k_first * TS < t + h - 1e-6 * TS:
            source = j
        out.append(source)
        t += h
    return out


@pytest.mark.parametrize("seed", range(4))
def test_any_communication_step_holds_its_inputs_into_the_samples_it_contains(seed):
    """Steps of any length, on and off the sample grid, several samples per step: the outputs after each
    step are the sample of the inputs set before the last step that contained a sample instant."""
    robot = plant.load_robot("two_link")
    ref = SampledController(robot)
    rng = np.random.default_rng(seed)
    steps = list(rng.choice([0.0005, 0.001, 0.002, 0.003, 0.0045, 0.006, 0.01, 0.0031], size=30))
    t0 = [0.0, 1.0, 0.0015, 0.0][seed]
    inputs = [_ramp_inputs(robot, 0.1 * j) for j in range(len(steps))]
    inst = _controller("two_link").start(start_time=t0, **_ramp_inputs(robot, -1.0))
    t = t0
    for j, (h, source) in enumerate(zip(steps, _expected_source(steps, t0))):
        inst.set(**inputs[j])
        inst.fmu.doStep(t, h)
        expected = ref.sample(**(inputs[source] if source is not None else _ramp_inputs(robot, -1.0)))
        assert _close(inst.get("tau"), expected.tau), (j, t, h, source)
        t += h
    inst.free()


def test_inputs_held_into_a_later_sample_are_noted_once():
    robot = plant.load_robot("two_link")
    inst = _controller("two_link", logging=True).start(**_ramp_inputs(robot, 0.0))
    t = 0.0
    for h in (0.002, 0.002, 0.006, 0.003):
        inst.fmu.doStep(t, h)
        t += h
    notes = [m for status, _, m in inst.log if status == 0 and "held since" in m]
    assert len(notes) == 1 and "sample at 0.003" in notes[0], inst.log
    inst.free()


def test_uneven_steps_that_land_on_the_sample_instants_work():
    robot = plant.load_robot("two_link")
    ref = SampledController(robot)
    inst = _controller("two_link").start(**_ramp_inputs(robot, 0.0))
    t = 0.0
    for h in (0.002, 0.001, 0.0005, 0.0025, 0.003):
        inp = _ramp_inputs(robot, t)
        inst.set(**inp)
        inst.fmu.doStep(t, h)
        assert _close(inst.get("tau"), ref.step(t, **inp).tau), t
        t += h
    inst.free()


def test_simulate_on_the_command_line_with_an_input_file(tmp_path):
    """`fmpy simulate --input-file`: each recorded tau is the sample of the inputs at the last k Ts."""
    robot = plant.load_robot("two_link")
    times = np.linspace(0.0, 0.03, 31)
    columns = {"time": times}
    inputs = [_ramp_inputs(robot, t) for t in times]
    for key in ("q", "qd", "r_d"):
        for i in range(len(inputs[0][key])):
            columns[f"{key}[{i + 1}]"] = [inp[key][i] for inp in inputs]
    csv_in, csv_out = tmp_path / "in.csv", tmp_path / "out.csv"
    csv_in.write_text(
        ",".join(f'"{c}"' for c in columns)
        + "\n"
        + "\n".join(",".join(repr(float(columns[c][j])) for c in columns) for j in range(len(times)))
        + "\n"
    )
    path = fmus()["TwoLinkArm"]["controller"]
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "fmpy",
            "simulate",
            str(path),
            "--input-file",
            str(csv_in),
            "--stop-time",
            "0.03",
            "--output-interval",
            "0.001",
            "--output-file",
            str(csv_out),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stderr
    out = np.genfromtxt(csv_out, delimiter=",", names=True, deletechars="")
    ref = SampledController(robot)
    checked = 0
    for row in out[1:]:
        t = float(row["time"])
        k = math.floor((t - 0.001) / TS + 1e-6)  # the step that ended here started at t - 0.001
        # the inputs at k Ts are the file's rows there (it has one row per ms; no interpolation needed)
        expected = ref.sample(**{key: inputs[round(k * TS / 0.001)][key] for key in ("q", "qd", "r_d")})
        got = [row[f"tau[{i + 1}]"] for i in range(2)]
        assert _close(got, expected.tau), (t, got, expected.tau)
        checked += 1
    assert checked == 30


# ---- FMI call sequence, reset, FMU states, instances ----


def test_calls_in_the_wrong_state_are_errors_with_a_reason():
    inst = _controller("two_link")
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.001)  # not initialized
    assert any("fmi2DoStep" in m and "illegal call sequence" in m for m in inst.errors()), inst.log
    with pytest.raises(FMICallException):  # in the error state only getters, reset, free, set-state
        inst.fmu.setupExperiment()
    inst.fmu.reset()
    inst.fmu.setupExperiment()
    with pytest.raises(FMICallException):
        inst.fmu.getReal([inst.vr["tau[1]"]])  # not readable before initialization
    inst.fmu.reset()
    inst.start()
    with pytest.raises(FMICallException):
        inst.set(kp_pos=10.0)  # fixed parameter after initialization
    assert any("kp_pos is a fixed parameter" in m for m in inst.errors())
    inst.fmu.reset()
    inst.start()
    with pytest.raises(FMICallException):
        inst.fmu.setReal([inst.vr["tau[1]"]], [1.0])  # an output
    inst.fmu.reset()
    inst.start()
    with pytest.raises(FMICallException):
        inst.fmu.enterInitializationMode()  # initialized already
    inst.fmu.reset()
    inst.start()
    enter_event_mode = inst.fmu.dll.fmi2EnterEventMode  # a Model Exchange function
    enter_event_mode.argtypes, enter_event_mode.restype = [ctypes.c_void_p], ctypes.c_int
    assert enter_event_mode(inst.fmu.component) == 3  # fmi2Error
    assert any("Model Exchange function" in m for m in inst.errors())
    inst.fmu.reset()
    inst.start()
    inst.fmu.terminate()
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.001)
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.001)  # stays an error
    inst.fmu.reset()
    inst.start()
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.5, 0.001)  # not the FMU's time
    assert any("is not the FMU's time" in m for m in inst.errors())
    inst.free()


def test_model_exchange_and_wrong_guid_are_refused():
    from fmpy.fmi2 import FMU2Model, FMU2Slave

    path = fmus()["TwoLinkArm"]["controller"]
    inst = _controller("two_link")
    unzipdir = inst.fmu.unzipDirectory
    inst.free()
    me = FMU2Model(guid=inst.md.guid, unzipDirectory=unzipdir, modelIdentifier="DRRAC_TwoLinkArm", instanceName="me")
    with pytest.raises(Exception, match="Failed to instantiate"):
        me.instantiate()
    bad = FMU2Slave(
        guid="{00000000-0000-0000-0000-000000000000}",
        unzipDirectory=unzipdir,
        modelIdentifier="DRRAC_TwoLinkArm",
        instanceName="bad",
    )
    with pytest.raises(Exception, match="Failed to instantiate"):
        bad.instantiate()
    assert path.exists()


def _run(inst: Instance, robot: plant.Robot, t0: float, steps: int, h: float = 0.001) -> list[np.ndarray]:
    out = []
    for j in range(steps):
        t = t0 + j * h
        inst.set(**_ramp_inputs(robot, t))
        inst.fmu.doStep(t, h)
        out.append(inst.get("tau"))
    return out


def test_reset_starts_over():
    robot = plant.load_robot("puma560")
    inst = _controller("puma560").start(scheme=1, **_ramp_inputs(robot, 0.0))
    first = _run(inst, robot, 0.0, 10)
    inst.fmu.reset()  # back to the start values: DRRAC, not RAC
    inst.start(**_ramp_inputs(robot, 0.0))
    again = _run(inst, robot, 0.0, 10)
    fresh = _controller("puma560", name="fresh").start(**_ramp_inputs(robot, 0.0))
    assert np.array_equal(again, _run(fresh, robot, 0.0, 10))
    assert not np.allclose(first, again)
    inst.free()
    fresh.free()


def test_fmu_state_get_set_and_serialize_round_trip():
    robot = plant.load_robot("puma560")
    inst = _controller("puma560").start(**_ramp_inputs(robot, 0.0))
    _run(inst, robot, 0.0, 5)
    state = inst.fmu.getFMUstate()
    later = _run(inst, robot, 0.005, 7)
    inst.fmu.setFMUstate(state)
    assert np.array_equal(_run(inst, robot, 0.005, 7), later)
    blob = inst.fmu.serializeFMUstate(state)
    other = _controller("puma560", name="other").start(**_ramp_inputs(robot, 0.3))
    restored = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(restored)
    assert np.array_equal(_run(other, robot, 0.005, 7), later)
    other.fmu.freeFMUstate(restored)
    inst.fmu.freeFMUstate(state)
    with pytest.raises(FMICallException):
        other.fmu.deSerializeFMUstate(bytes(len(blob)))  # not a state of this FMU
    assert any("not an FMU state of a drrac FMU" in m for m in other.errors())
    inst.free()
    other.free()


def test_fmu_state_restores_after_an_error():
    robot = plant.load_robot("two_link")
    inst = _controller("two_link").start(**_ramp_inputs(robot, 0.0))
    state = inst.fmu.getFMUstate()
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.5, 0.003)  # not the FMU's time
    inst.fmu.freeFMUstate(inst.fmu.getFMUstate())  # allowed in the error state too (FMI 2.0)
    inst.fmu.setFMUstate(state)
    inst.fmu.doStep(0.0, 0.003)  # running again
    inst.fmu.freeFMUstate(state)
    inst.free()


def test_two_instances_are_independent():
    robot = plant.load_robot("puma560")
    a = _controller("puma560", name="a").start(scheme=2, **_ramp_inputs(robot, 0.0))
    b = _controller("puma560", name="b").start(kp_pos=10.0, **_ramp_inputs(robot, 1.0))
    ref_a = SampledController(robot, ControllerParams(scheme="DARAC"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref_b = SampledController(robot, ControllerParams(kp_pos=10.0))
    for k in range(6):  # interleaved calls
        t = k * TS
        ia, ib = _ramp_inputs(robot, t), _ramp_inputs(robot, 1.0 + t)
        a.set(**ia)
        b.set(**ib)
        b.fmu.doStep(t, TS)
        a.fmu.doStep(t, TS)
        assert _close(a.get("tau"), ref_a.sample(**ia).tau)
        assert _close(b.get("tau"), ref_b.sample(**ib).tau)
    a.free()
    b.free()


# ---- bad inputs and parameters ----

BAD_PARAMETERS = [
    ("kp_pos", -1.0),
    ("kd_pos", -0.5),
    ("kp_ori", -1.0),
    ("kd_ori", -2.0),
    ("Ts", 0.0),
    ("Ts", -0.003),
    ("Ts", math.inf),
    ("rho_max", -0.01),
    ("rho_width", -1.0),
    ("v_max", -0.1),
    ("omega_max", -0.1),
    ("sigma_0", math.nan),
    ("kp_pos", math.nan),
    ("scheme", 0),
    ("scheme", 5),
    ("ori_error", 5),
    ("ori_error", 0),
    ("task", 3),
    ("beta", 0.0),
    ("beta", -0.1),
    ("k_mu", -0.1),
    ("k_mu", math.nan),
    ("friction_sign", 0),
    ("friction_sign", 3),
]


@pytest.mark.parametrize("name,value", BAD_PARAMETERS)
def test_bad_parameter_is_an_error_naming_it(name, value):
    inst = _controller("puma560")
    inst.fmu.setupExperiment()
    inst.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        inst.set(**{name: value})
    assert any(m.startswith("fmi2Set") and name in m for m in inst.errors()), inst.log
    inst.free()


@pytest.mark.parametrize(
    "name,value",
    [
        ("q", math.nan),
        ("qd", math.inf),
        ("r_d", -math.inf),
        ("v_d", math.nan),
        ("a_d", math.nan),
        ("omega_d", math.nan),
        ("alpha_d", math.inf),
        ("quat_d", math.nan),
    ],
)
def test_non_finite_input_is_an_error_naming_it(name, value):
    inst = _controller("puma560").start()
    vr = inst.vr[f"{name}[2]"]
    with pytest.raises(FMICallException):
        inst.fmu.setReal([vr], [value])
    assert any(f"{name}[2]" in m and "not a finite number" in m for m in inst.errors()), inst.log
    inst.free()


def test_zero_quaternion_is_an_error_when_the_task_uses_it():
    inst = _controller("puma560")
    pose = _enum(inst, "Task", "pose")
    inst.fmu.setupExperiment()
    inst.fmu.enterInitializationMode()
    inst.set(task=pose, quat_d=[0.0, 0.0, 0.0, 0.0])
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    assert any("quat_d" in m for m in inst.errors()), inst.log
    inst.fmu.reset()
    inst.start(task=pose)
    inst.fmu.doStep(0.0, 0.001)
    inst.set(quat_d=[0.0, 0.0, 0.0, 0.0])
    inst.fmu.doStep(0.001, 0.002)  # no sample instant: inputs not read
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.003, 0.003)
    assert any("fmi2DoStep" in m and "quat_d" in m for m in inst.errors()), inst.log
    inst.free()


def test_log_categories():
    robot = plant.load_robot("two_link")
    inst = _controller("two_link", logging=True).start(**_ramp_inputs(robot, 0.0))
    inst.fmu.doStep(0.0, 0.001)
    inst.fmu.doStep(0.001, 0.002)
    assert ("logCalls", "fmi2DoStep") in [(c, m) for _, c, m in inst.log]
    assert [m for _, c, m in inst.log if c == "logEvents"] == ["sample computed in the step from t = 0"]
    inst.fmu.setDebugLogging(False, ["logCalls"])
    del inst.log[:]
    inst.fmu.doStep(0.003, 0.003)
    assert [c for _, c, _ in inst.log] == ["logEvents"]
    inst.fmu.setDebugLogging(False, [])  # all off: errors are still logged
    with pytest.raises(FMICallException):
        inst.fmu.setDebugLogging(True, ["logNothing"])
    assert inst.log[-1][1] == "logStatusError" and "unknown log category 'logNothing'" in inst.log[-1][2]
    inst.free()
