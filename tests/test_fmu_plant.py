"""The plant FMUs (<robot>.fmu) through FMI 2.0: Co-Simulation against plant.simulate.rk4_step, Model
Exchange against plant.dynamics, free fall from first principles on the command line, FMU states,
independent instances, bad inputs."""

from __future__ import annotations

import ctypes
import math
import subprocess
import sys

import numpy as np
import pytest
from fmu_support import FMICallException, Instance, fmus

import plant
from plant.dynamics import StateDiverged, forward_dynamics, gravity_torque, mass_matrix
from plant.simulate import PlantOptions, rk4_step

ROBOTS = {"puma560": "Puma560", "two_link": "TwoLinkArm"}
TOL = 1e-9
Q0 = {"puma560": [0.2, 0.5, -0.4, 0.3, 0.6, -0.2], "two_link": [0.4, 0.9]}


def _plant(robot: str, **kw) -> Instance:
    return Instance(fmus()[ROBOTS[robot]]["plant"], **kw)


def _close(a, ref) -> bool:
    a, ref = np.asarray(a, float), np.asarray(ref, float)
    return bool(np.max(np.abs(a - ref)) <= TOL * max(1.0, np.max(np.abs(ref))))


def _ptr(x: np.ndarray):
    return x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


# ---- free fall on the command line: q(t) = q0 + a t^2 / 2 + O(t^4), a = M(q0)^-1 (-g(q0)) ----


@pytest.mark.parametrize("interface", ["CoSimulation", "ModelExchange"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_zero_torque_falls_under_gravity_on_the_command_line(tmp_path, name, interface):
    """At rest q''' = 0 (it is d/dt of a function of q alone), so the first milliseconds are a parabola."""
    robot = plant.load_robot(name)
    q0 = np.array(Q0[name])
    a = np.linalg.solve(mass_matrix(robot, q0), -gravity_torque(robot, q0))
    out = tmp_path / "out.csv"
    start = ["friction", "false"]  # Coulomb friction would act as soon as q' != 0
    for i, v in enumerate(q0):
        start += [f"q0[{i + 1}]", repr(float(v))]
    cmd = [
        sys.executable,
        "-m",
        "fmpy",
        "simulate",
        str(fmus()[ROBOTS[name]]["plant"]),
        "--interface-type",
        interface,
        "--stop-time",
        "0.005",
        "--output-interval",
        "0.001",
        "--output-file",
        str(out),
        "--start-values",
        *start,
    ]
    if interface == "ModelExchange":
        cmd += ["--relative-tolerance", "1e-10"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    res = np.genfromtxt(out, delimiter=",", names=True, deletechars="", dtype=None, encoding="utf-8")
    assert len(res) == 6
    for row in res[1:]:
        t = float(row["time"])
        q = np.array([row[f"q[{i + 1}]"] for i in range(robot.n)])
        qd = np.array([row[f"qd[{i + 1}]"] for i in range(robot.n)])
        np.testing.assert_allclose(q - q0, 0.5 * a * t**2, rtol=2e-3, atol=1e-9 * t**2 * np.abs(a).max())
        np.testing.assert_allclose(qd, a * t, rtol=2e-3, atol=1e-9 * t * np.abs(a).max())
        assert not row["saturated"]  # read as the Boolean False


# ---- Co-Simulation against the reference integrator ----


def _random_case(robot: plant.Robot, rng: np.random.Generator) -> dict:
    lo, hi = np.array([L.qlim for L in robot.links]).T
    return dict(
        q0=rng.uniform(lo, hi),
        qd0=rng.normal(size=robot.n),
        tau=robot.tau_max * rng.uniform(-1.3, 1.3, size=robot.n),  # often beyond the limits
        H=float(rng.choice([1e-4, 1e-3, 2.5e-3, 3e-3, 1e-2])),
        h_int=float(rng.choice([5e-4, 1e-3, 2e-3])),
        opts=PlantOptions(*(bool(b) for b in rng.integers(2, size=4))),
    )


@pytest.mark.parametrize("name", list(ROBOTS))
def test_one_step_matches_rk4_step(name):
    robot = plant.load_robot(name)
    rng = np.random.default_rng(11 if name == "puma560" else 12)
    inst = _plant(name)
    n_saturated = n_diverged = 0
    for case in range(150):
        c = _random_case(robot, rng)
        o = c["opts"]
        if case:
            inst.fmu.reset()
        inst.start(
            q0=c["q0"],
            qd0=c["qd0"],
            h_int=c["h_int"],
            gravity=o.gravity,
            friction=o.friction,
            armature=o.armature,
            saturation=o.saturation,
        )
        assert np.array_equal(inst.get("q"), c["q0"]) and np.array_equal(inst.get("qd"), c["qd0"])
        inst.set(tau=c["tau"])
        try:
            q, qd, saturated = rk4_step(robot, c["q0"], c["qd0"], c["tau"], c["H"], c["h_int"], o)
        except StateDiverged:
            # A large torque on the light wrist without armature: RK4 diverges; the FMU says so.
            with pytest.raises(FMICallException):
                inst.fmu.doStep(0.0, c["H"])
            assert any("the state diverged (max |qd| = " in m for m in inst.errors()), inst.log
            n_diverged += 1
            continue
        inst.fmu.doStep(0.0, c["H"])
        assert _close(inst.get("q"), q), (case, c)
        assert _close(inst.get("qd"), qd), (case, c)
        assert inst.get("saturated") == saturated
        assert _close(inst.get("r"), plant.tool_pose(robot, q)[:3, 3])
        n_saturated += saturated
    assert n_saturated > 20 and n_diverged < 10
    inst.free()


def test_steps_chain_and_saturated_reports_the_last_step():
    robot = plant.load_robot("puma560")
    inst = _plant("puma560").start(q0=Q0["puma560"])
    q, qd = np.array(Q0["puma560"]), np.zeros(6)
    t = 0.0
    for j, scale in enumerate([0.5, 1.5, 0.2, -2.0, 0.0]):
        tau = scale * robot.tau_max
        inst.set(tau=tau)
        inst.fmu.doStep(t, 0.003)
        t += 0.003
        q, qd, saturated = rk4_step(robot, q, qd, tau, 0.003)
        assert saturated == (abs(scale) > 1)
        inst.set(tau=np.zeros(6))  # a new input does not change what the last step reports
        assert inst.get("saturated") == saturated
        assert _close(inst.get("q"), q) and _close(inst.get("qd"), qd), j
    inst.free()


def test_no_saturation_applies_the_full_torque():
    robot = plant.load_robot("two_link")
    inst = _plant("two_link").start(saturation=False)
    tau = 3.0 * robot.tau_max
    inst.set(tau=tau)
    inst.fmu.doStep(0.0, 0.002)
    q, qd, _ = rk4_step(robot, np.zeros(2), np.zeros(2), tau, 0.002, opts=PlantOptions(saturation=False))
    assert _close(inst.get("q"), q) and not inst.get("saturated")
    inst.free()


# ---- Model Exchange ----


def test_model_exchange_derivatives_match_forward_dynamics():
    """Every joint moving: the friction modes are the signs of qd, so der(qd) is forward_dynamics (eq. 3)."""
    robot = plant.load_robot("puma560")
    rng = np.random.default_rng(3)
    inst = _plant("puma560", model_exchange=True).start(q0=Q0["puma560"])
    fmu = inst.fmu
    nx = 12
    x = np.zeros(nx)
    fmu.getContinuousStates(_ptr(x), nx)
    assert np.array_equal(x, np.concatenate([Q0["puma560"], np.zeros(6)]))
    for _ in range(50):
        q, qd = rng.uniform(-2, 2, size=6), rng.normal(size=6)
        tau = robot.tau_max * rng.uniform(-1.3, 1.3, size=6)
        fmu.reset()
        inst.start(start_time=float(rng.uniform(0, 1)), q0=q, qd0=qd, tau=tau)
        _event(inst)
        fmu.enterContinuousTimeMode()
        dx = np.zeros(nx)
        fmu.getDerivatives(_ptr(dx), nx)
        clipped = np.clip(tau, -robot.tau_max, robot.tau_max)
        assert np.array_equal(dx[:6], qd)
        assert _close(dx[6:], forward_dynamics(robot, q, qd, clipped))
        assert np.array_equal([inst.get(f"der(qd[{i + 1}])") for i in range(6)], dx[6:])
        assert inst.get("saturated") == bool(np.any(np.abs(tau) > robot.tau_max))
        assert _close(inst.get("r"), plant.tool_pose(robot, q)[:3, 3])
        fmu.completedIntegratorStep()
    nominal = np.zeros(nx)
    fmu.getNominalsOfContinuousStates(_ptr(nominal), nx)
    assert np.all(nominal == 1.0)
    with pytest.raises(FMICallException):
        fmu.getDerivatives(_ptr(np.zeros(nx)), nx - 1)  # wrong number of states
    assert any("continuous states" in m for m in inst.errors())
    inst.free()


def _event(inst: Instance) -> bool:
    """fmi2NewDiscreteStates in Event Mode; whether it changed the continuous states."""
    return bool(inst.fmu.newDiscreteStates()[3])


def _indicators(inst: Instance) -> np.ndarray:
    nz = inst.md.numberOfEventIndicators
    z = np.zeros(nz)
    inst.fmu.getEventIndicators(_ptr(z), nz)
    return z


def _derivatives(inst: Instance) -> np.ndarray:
    nx = 2 * inst.get("q").size
    dx = np.zeros(nx)
    inst.fmu.getDerivatives(_ptr(dx), nx)
    return dx


def test_model_exchange_modes_are_frozen_between_events():
    """PUMA at rest without gravity: every joint is stuck and holds exactly tau (no bias torque at rest), so
    the indicators are |G| Tc_pos - tau, tau - |G| Tc_neg and tau -+ tau_max; a torque beyond joint 1's
    Coulomb level and tau_max changes nothing in Continuous-Time Mode but asks for an event, after which
    joint 1 slips at qdd_1 = (tau_max - |G| Tc_pos) / M_11 (Karnopp, the others still held). That event
    changes modes but no state: it asks for the restart of the integrator once. The released joint's
    indicator qd_1 = 0 and a tau exactly at tau_max lie on the boundary, reported on the side of the modes."""
    robot = plant.load_robot("puma560")
    n, q0 = 6, np.array(Q0["puma560"])
    hi, lo = np.array([L.coulomb for L in robot.links]).T
    inst = _plant("puma560", model_exchange=True).start(q0=q0, gravity=False)
    assert inst.md.numberOfEventIndicators == 4 * n
    assert not _event(inst)  # initialization chose the modes
    inst.fmu.enterContinuousTimeMode()
    tau = np.zeros(n)
    tau[0] = 10.0
    inst.set(tau=tau)
    z = _indicators(inst)
    np.testing.assert_allclose(z[0 : 2 * n : 2], hi - tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(z[1 : 2 * n : 2], tau - lo, rtol=1e-12, atol=1e-12)
    assert np.array_equal(z[2 * n :: 2], tau - robot.tau_max) and np.array_equal(z[2 * n + 1 :: 2], tau + robot.tau_max)
    assert np.array_equal(_derivatives(inst), np.zeros(2 * n))
    state = inst.fmu.getFMUstate()

    tau[0] = 120.0  # beyond tau_max = 97.6 and the Coulomb level 24.7 of joint 1
    inst.set(tau=tau)
    assert not inst.get("saturated") and np.array_equal(_derivatives(inst), np.zeros(2 * n))
    assert _indicators(inst)[0] < 0 and _indicators(inst)[2 * n] > 0
    assert inst.fmu.completedIntegratorStep()[0]  # enterEventMode
    inst.fmu.enterEventMode()
    assert _event(inst) and not _event(inst)
    inst.fmu.enterContinuousTimeMode()
    z = _indicators(inst)
    assert inst.get("qd")[0] == 0.0 and 0.0 < z[0] < 1e-90  # slipping the positive way from rest
    M = mass_matrix(robot, q0)
    qdd1 = (robot.tau_max[0] - hi[0]) / M[0, 0]
    hold = -M[1:, 0] * qdd1
    assert np.all((lo[1:] <= hold) & (hold <= hi[1:]))  # so joints 2..6 stay stuck
    assert inst.get("saturated")
    assert _close(_derivatives(inst)[n:], np.r_[qdd1, np.zeros(n - 1)])
    tau[0] = robot.tau_max[0]
    inst.set(tau=tau)
    assert 0.0 < _indicators(inst)[2 * n] < 1e-90 and not inst.fmu.completedIntegratorStep()[0]

    inst.fmu.setFMUstate(state)  # the modes are part of the FMU state
    assert not inst.get("saturated") and np.array_equal(_derivatives(inst), np.zeros(2 * n))
    inst.fmu.freeFMUstate(state)
    inst.free()


# ---- Model Exchange with a variable-step solver (fmpy, CVode) ----


def _simulate_me(name: str, stop: float, start: dict, signal=None, rtol: float = 1e-8):
    """fmpy.simulate_fmu through Model Exchange with CVode; (result, event times) - fmpy records a row
    before and after every event, at the same time."""
    import fmpy

    out = [f"{b}[{i + 1}]" for b in ("q", "qd") for i in range(plant.load_robot(name).n)] + ["saturated"]
    res = fmpy.simulate_fmu(
        str(fmus()[ROBOTS[name]]["plant"]),
        fmi_type="ModelExchange",
        solver="CVode",
        stop_time=stop,
        output_interval=0.01,
        relative_tolerance=rtol,
        start_values=start,
        input=signal,
        output=out,
    )
    t = res["time"]
    return res, t[np.flatnonzero(np.diff(t) == 0)]


def _ramp(*points) -> np.ndarray:
    """fmpy input signal for tau[1], piecewise linear through (time, value) points."""
    return np.array([tuple(p) for p in points], dtype=[("time", float), ("tau[1]", float)])


def _start(q0=(), qd0=(), **kw) -> dict:
    return {**{f"q0[{i + 1}]": v for i, v in enumerate(q0)}, **{f"qd0[{i + 1}]": v for i, v in enumerate(qd0)}, **kw}


def test_cvode_with_coulomb_friction_completes_and_a_joint_without_gravity_torque_sticks():
    """Friction on, tau = 0, from rest: joint 1's axis is along gravity, so only the reaction of the falling
    links acts on it, far below its Coulomb level (24.7 N m): it stays at exactly qd_1 = 0."""
    res, events = _simulate_me("puma560", 1.0, _start(Q0["puma560"]))
    assert res["time"][-1] == pytest.approx(1.0)
    assert len(events) <= 10
    assert np.all(res["qd[1]"] == 0.0) and np.all(res["q[1]"] == Q0["puma560"][0])
    assert np.max(np.abs(res["qd[2]"])) > 1.0  # the upper arm falls


def test_cvode_agrees_with_co_simulation_while_every_joint_moves():
    """Every |qd_i| stays above 0.8 rad/s for 0.2 s (checked on the reference): there the hybrid model is
    the Co-Simulation model, and CVode converges to its RK4 trajectory (h_int = 1e-4, error ~1e-14) as the
    tolerance shrinks, with a global error of the order of 100 rtol |x|."""
    robot = plant.load_robot("puma560")
    q0, qd0 = np.array(Q0["puma560"]), np.array([3.0, -1.0, -3.0, -3.0, 3.0, -3.0])
    inst = _plant("puma560").start(q0=q0, qd0=qd0, h_int=1e-4)
    ref = []
    for j in range(20):
        inst.fmu.doStep(j * 0.01, 0.01)
        ref.append(np.concatenate([inst.get("q"), inst.get("qd")]))
    inst.free()
    ref = np.array(ref)
    assert np.all(np.abs(ref[:, 6:]) > 0.8) and np.all(np.sign(ref[:, 6:]) == np.sign(qd0))
    errors = []
    for rtol in (1e-7, 1e-10):
        res, events = _simulate_me("puma560", 0.2, _start(q0, qd0), rtol=rtol)
        assert len(events) == 0
        x = np.array([res[f"{b}[{i + 1}]"] for b in ("q", "qd") for i in range(robot.n)]).T[1:]
        errors.append(np.max(np.abs(x - ref)))
        assert errors[-1] < 100 * rtol * np.max(np.abs(ref))
    assert errors[1] < errors[0] / 100


@pytest.mark.parametrize("tau1", [40.0, -40.0])
def test_a_torque_beyond_the_coulomb_level_breaks_the_stuck_joint_loose(tau1):
    """Joint 1 at rest from the previous test; a step of tau_1 at t = 0.1 s beyond its Coulomb level
    (+24.7 / -27.2 N m) and the reaction torques of the falling links (a few N m) sets it slipping the
    torque's way at that event."""
    res, events = _simulate_me("puma560", 0.3, _start(Q0["puma560"]), _ramp((0, 0), (0.1, 0), (0.1, tau1), (0.3, tau1)))
    t = res["time"]
    assert np.any(np.isclose(events, 0.1, rtol=0, atol=1e-12)) and len(events) <= 10
    assert np.all(res["qd[1]"][t <= 0.1] == 0.0)
    assert np.all(np.sign(res["qd[1]"][t >= 0.11]) == np.sign(tau1))


@pytest.mark.parametrize("slope", [100.0, -100.0])
def test_break_away_is_located_where_the_held_torque_reaches_the_coulomb_level(slope):
    """Without gravity the robot at rest holds exactly tau, so a ramp tau_1 = slope t breaks joint 1 loose
    at t* = |G| Tc / |slope| (Tc_pos for a rising, Tc_neg for a falling torque)."""
    robot = plant.load_robot("puma560")
    level = robot.links[0].coulomb[0 if slope > 0 else 1]
    t_star = abs(level / slope)
    res, events = _simulate_me("puma560", 0.5, _start(Q0["puma560"], gravity=False), _ramp((0, 0), (0.5, 0.5 * slope)))
    assert events[0] == pytest.approx(t_star, abs=1e-9)
    t = res["time"]
    assert np.all(res["qd[1]"][t <= t_star] == 0.0)
    assert np.all(np.sign(res["qd[1]"][t > t_star + 0.01]) == np.sign(slope))


def test_saturated_changes_only_at_events_where_tau_crosses_tau_max():
    """Two-link arm, tau_1 ramps 0 -> 300 -> -300 N m (tau_max = 200): the crossings of +-200 N m are at
    t = 2/3, 7/6 and 11/6 s, and 'saturated' changes there, at events, and nowhere else. (rtol 1e-6: fmpy
    sets inputs in the root function only, so the right-hand side sees a slightly stale tau, which at 1e-8
    exhausts CVode's step budget on this light arm; the event times come from the root finder alone.)"""
    res, events = _simulate_me("two_link", 2.0, _start(gravity=False), _ramp((0, 0), (1, 300), (2, -300)), rtol=1e-6)
    np.testing.assert_allclose(events, [2 / 3, 7 / 6, 11 / 6], rtol=0, atol=1e-9)
    sat, t = res["saturated"], res["time"]
    flips = np.flatnonzero(sat[1:] != sat[:-1])
    assert len(flips) == 3 and np.all(t[flips] == t[flips + 1])
    assert list(sat[flips + 1]) == [True, False, True]


def test_model_exchange_call_sequence():
    inst = _plant("two_link", model_exchange=True)
    fmu = inst.fmu
    nominal = np.zeros(4)
    fmu.getNominalsOfContinuousStates(_ptr(nominal), 4)  # allowed right after instantiation (FMI 2.0)
    assert np.all(nominal == 1.0)
    inst.start()
    with pytest.raises(FMICallException):  # states are set in continuous-time mode only
        fmu.setContinuousStates(_ptr(np.zeros(4)), 4)
    assert any("illegal call sequence" in m for m in inst.errors())
    fmu.reset()
    inst.start()
    do_step = fmu.dll.fmi2DoStep  # a Co-Simulation function
    do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    do_step.restype = ctypes.c_int
    assert do_step(fmu.component, 0.0, 0.001, 1) == 3
    assert any("Co-Simulation function" in m for m in inst.errors())
    fmu.reset()
    inst.start()
    fmu.enterContinuousTimeMode()
    with pytest.raises(FMICallException):  # in Continuous-Time Mode only Reals may be set (FMI 2.0)
        fmu.setBoolean([inst.vr["saturation"]], [False])
    assert any("fmi2SetBoolean" in m and "illegal call sequence" in m for m in inst.errors())
    inst.free()


# ---- FMU states, instances ----


def _trajectory(inst: Instance, t0: float, steps: int) -> list[np.ndarray]:
    out = []
    for j in range(steps):
        t = t0 + j * 0.002
        inst.set(tau=10.0 * np.sin(np.arange(1, inst.get("q").size + 1) * t))
        inst.fmu.doStep(t, 0.002)
        out.append(np.concatenate([inst.get("q"), inst.get("qd")]))
    return out


def test_fmu_state_round_trip_and_serialization():
    inst = _plant("puma560").start(q0=Q0["puma560"])
    _trajectory(inst, 0.0, 4)
    state = inst.fmu.getFMUstate()
    later = _trajectory(inst, 0.008, 5)
    inst.fmu.setFMUstate(state)
    assert np.array_equal(_trajectory(inst, 0.008, 5), later)
    other = _plant("puma560", name="other").start()
    restored = other.fmu.deSerializeFMUstate(inst.fmu.serializeFMUstate(state))
    other.fmu.setFMUstate(restored)
    assert np.array_equal(_trajectory(other, 0.008, 5), later)
    other.fmu.freeFMUstate(restored)
    inst.fmu.freeFMUstate(state)
    inst.free()
    other.free()


def test_two_instances_are_independent():
    robot = plant.load_robot("two_link")
    a = _plant("two_link", name="a").start(q0=[0.1, 0.2])
    b = _plant("two_link", name="b").start(q0=[1.0, -0.5], gravity=False)
    qa, qda, qb, qdb = np.array([0.1, 0.2]), np.zeros(2), np.array([1.0, -0.5]), np.zeros(2)
    for j in range(5):
        a.set(tau=[5.0, 1.0])
        b.set(tau=[-3.0, 2.0])
        b.fmu.doStep(j * 0.003, 0.003)
        a.fmu.doStep(j * 0.003, 0.003)
        qa, qda, _ = rk4_step(robot, qa, qda, np.array([5.0, 1.0]), 0.003)
        qb, qdb, _ = rk4_step(robot, qb, qdb, np.array([-3.0, 2.0]), 0.003, opts=PlantOptions(gravity=False))
        assert _close(a.get("q"), qa) and _close(b.get("q"), qb)
    a.free()
    b.free()


# ---- bad inputs ----


@pytest.mark.parametrize(
    "name,value",
    [
        ("tau[2]", math.nan),
        ("tau[1]", math.inf),
        ("q0[2]", math.inf),
        ("qd0[1]", math.nan),
        ("h_int", 0.0),
        ("h_int", -1e-3),
    ],
)
def test_bad_value_is_an_error_naming_it(name, value):
    inst = _plant("two_link")
    inst.fmu.setupExperiment()
    inst.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        inst.fmu.setReal([inst.vr[name]], [value])
    assert any(name in m for m in inst.errors()), inst.log
    inst.free()


@pytest.mark.parametrize("h", [0.0, -0.001, math.nan])
def test_bad_step_size_is_an_error(h):
    inst = _plant("two_link").start()
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, h)
    assert any("communicationStepSize" in m for m in inst.errors()), inst.log
    inst.free()


def test_a_step_of_too_many_substeps_is_an_error_naming_h_int():
    inst = _plant("two_link").start(h_int=1e-9)
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 10.0)  # 1e10 substeps
    assert any("substeps" in m and "h_int" in m for m in inst.errors()), inst.log
    inst.free()


def test_a_diverged_state_is_an_error_saying_so():
    """|qd| = 1e154 rad/s overflows the Coriolis terms in the first RK4 stage; M(q) itself is fine."""
    inst = _plant("two_link").start(q0=[0.4, 0.9], qd0=[1e154, 0.0])
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.005)
    assert any("the state diverged (max |qd| = 1e+154 rad/s) in the step from t = 0" in m for m in inst.errors()), (
        inst.log
    )
    assert not any("positive definite" in m for m in inst.errors())
    inst.free()


def test_step_before_initialization_is_a_call_sequence_error():
    inst = _plant("two_link")
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.001)
    assert any("illegal call sequence" in m for m in inst.errors()), inst.log
    inst.free()
