"""Robust independent joint control (drrac_ctrl.joint, fmu_src/core/joint.c), its sampled stability range
(drrac_ctrl.gains) and the payload the controller does not know (plant.payload): first-principles checks,
simulation against the analysis, FMU against the numpy reference, and the laboratory scenarios."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from fmu_support import FMICallException, Instance, fmus

import plant
from drrac_ctrl.controller import MAX_STEP_SAMPLES, ControllerParams, SampledController
from drrac_ctrl.gains import GainWarning, _radius, robust_joint_loop, robust_ratio_range
from drrac_ctrl.joint import JointMemory, default_joint_inertia, robust_torque, workspace_mass_matrices
from drrac_ctrl.results import columns
from drrac_ctrl.scenario import build_master, load_scenario, run_scenario
from plant.dynamics import gravity_torque
from plant.kinematics import jacobian
from plant.payload import with_payload
from plant.robot import parse_robot
from plant.simulate import PlantOptions, rk4_step

TS = 0.003
ROBUST = dict(joint_control="robust_independent")


# ---- the stability range ----


@pytest.mark.parametrize("c", [1.0, 0.5, 0.25])
def test_rate_damping_range_is_the_jury_bound(c):
    """u = -(c/Ts) q': z^2 - (2 - r - r c) z + (1 - r) is stable (Jury) for 0 < r < min(2, 4 / (2 + c))."""
    low, high = robust_ratio_range(0.0, c / TS, TS)
    assert low == 0.0 and high == pytest.approx(min(2.0, 4.0 / (2.0 + c)), abs=1e-7)


def test_pd_range_lies_inside_the_ideal_one():
    """With the PD of the paper the range shrinks from (0, 2): its lower end is where the torque lag outlasts the
    PD (the continuous lag Ts m/j in s^2 (tau s + 1) + kd s + kp is stable for tau < kd / kp, Routh), its upper
    end lies a little below 2."""
    low, high = robust_ratio_range(64.0, 16.0, TS)
    assert low == pytest.approx(TS * 64.0 / 16.0, rel=0.02)
    assert 1.9 < high < 2.0
    for r in (0.5 * low, 1.01 * high):
        assert _radius(r, 64.0, 16.0, TS) > 1.0
    for r in (2.0 * low, 1.0, 0.99 * high):
        assert _radius(r, 64.0, 16.0, TS) < 1.0


def test_the_composed_loop_is_python_controls():
    import control

    for r, kp, kv in ((0.4, 64.0, 16.0), (1.7, 100.0, 20.0), (1.2, 0.0, 1 / TS)):
        assert max(abs(control.poles(robust_joint_loop(r, kp, kv, TS)))) == pytest.approx(
            _radius(r, kp, kv, TS), rel=1e-12
        )


def _one_link(inertia: float) -> plant.Robot:
    """A single revolute joint without gravity or friction, of inertia `inertia` about its axis."""
    return parse_robot(
        {
            "name": "OneLink",
            "gravity": [0.0, 0.0, 0.0],
            "tasks": {"position": [0]},
            "links": [
                {
                    "a": 0.0,
                    "alpha_deg": 0.0,
                    "d": 0.0,
                    "m": 0.0,
                    "r": [0.0, 0.0, 0.0],
                    "I": [0.5 * inertia, 0.5 * inertia, inertia, 0.0, 0.0, 0.0],
                }
            ],
        }
    )


def _simulate(ratio: float, kp: float, kd: float, samples: int = 800) -> float:
    """Robust joint control of the plant (RK4) from q = 0.1 rad, q' = 1 rad/s under q''* = -kp q - kd q': the
    largest of |q| / 0.1 and |q'| / 1 after `samples` (|q'| alone for kp = 0, where q is not fed back)."""
    robot, m = _one_link(2.0), 2.0
    opts = PlantOptions(gravity=False, friction=False, saturation=False, h_int=TS / 2)
    q, qd, memory = np.array([0.1]), np.ones(1), JointMemory.fresh(1)
    for _ in range(samples):
        qdd_cmd = -kp * q - kd * qd
        tau, _, memory = robust_torque(np.array([ratio * m]), TS, robot.tau_max, memory, qd, qdd_cmd)
        q, qd, _ = rk4_step(robot, q, qd, tau, TS, opts=opts)
        if not np.isfinite(qd[0]) or abs(qd[0]) > 1e6:
            return math.inf
    return float(max(abs(qd[0]), abs(q[0]) / 0.1 if kp else 0.0))


@pytest.mark.parametrize("kp, kd", [(64.0, 16.0), (0.0, 1.0 / TS)])
def test_stability_range_against_simulation(kp, kd):
    """3 % inside the upper end of the range the simulated joint comes to rest, 3 % outside it diverges."""
    _, high = robust_ratio_range(kp, kd, TS)
    assert _simulate(0.97 * high, kp, kd) < 1e-3
    assert _simulate(1.03 * high, kp, kd) > 1e3


def test_the_default_inertias_are_inside_the_range_and_larger_ones_warn():
    """The default j_i is the smallest M_ii(q) over the workspace: j_i / M_ii <= 1 < 4/3 everywhere; 1.5 times it
    leaves DRRAC's range (joint 1 of the PUMA varies by a factor 2.15) and the controller says so."""
    robot = plant.load_robot("puma560")
    j = default_joint_inertia(robot)
    diag = np.diagonal(workspace_mass_matrices(robot), axis1=1, axis2=2)
    assert np.all(j <= diag + 1e-12) and np.allclose(j, diag.min(axis=0))
    assert diag[:, 0].max() / diag[:, 0].min() > 2.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", GainWarning)
        c = SampledController(robot, ControllerParams(**ROBUST))
    assert c.gain_analysis["joints"].stable and c.gain_analysis["joints"].high == pytest.approx(4 / 3, abs=1e-6)
    with pytest.warns(GainWarning, match="joint 1"):
        SampledController(robot, ControllerParams(joint_inertia=1.5 * j, **ROBUST))
    with warnings.catch_warnings():  # DARAC has no rate damping: its range reaches 1.95
        warnings.simplefilter("error", GainWarning)
        SampledController(robot, ControllerParams(scheme="DARAC", joint_inertia=1.5 * j, **ROBUST))


# ---- the payload ----


def test_payload_gravity_is_its_weight_through_the_jacobian_of_its_centre():
    """g(q) of the loaded arm minus the arm's is J_c(q)^T (-m_p gravity), J_c the Jacobian of the payload's centre."""
    robot = plant.load_robot("puma560")
    com = np.array([0.02, -0.01, 0.1])
    loaded = with_payload(robot, 2.0, com, [0.01, 0.02, 0.005, 0.001, 0.0, 0.002])
    rng = np.random.default_rng(3)
    for q in rng.uniform(-2.0, 2.0, size=(5, 6)):
        J = jacobian(dataclasses.replace(robot, tool=robot.tool + com), q)[:3]  # of the payload's centre
        expected = J.T @ (-2.0 * robot.gravity)
        np.testing.assert_allclose(gravity_torque(loaded, q) - gravity_torque(robot, q), expected, atol=1e-10)


def test_payload_mass_and_inertia_add_up():
    """Total mass, mass-weighted centre, and the inertia about the base axis of the last joint for a point mass."""
    robot = plant.load_robot("puma560")
    last = robot.links[-1]
    loaded = with_payload(robot, 3.0, [0.0, 0.0, 0.2]).links[-1]
    assert loaded.m == pytest.approx(last.m + 3.0)
    np.testing.assert_allclose(loaded.m * loaded.r, last.m * last.r + 3.0 * (robot.tool + [0, 0, 0.2]))

    # about the link origin the inertia of a point mass on the z-axis adds 3 * 0.2^2 to Ixx and Iyy, nothing to Izz
    def about_origin(link):
        return link.I + link.m * (link.r @ link.r * np.eye(3) - np.outer(link.r, link.r))

    np.testing.assert_allclose(about_origin(loaded) - about_origin(last), np.diag([0.12, 0.12, 0.0]), atol=1e-12)
    with pytest.raises(ValueError, match="payload_inertia"):
        PlantOptions(payload_inertia=(1.0, 1.0, 1.0, 2.0, 0.0, 0.0))


def test_plant_fmu_refuses_a_payload_inertia_that_is_none():
    inst = Instance(fmus()["Puma560"]["plant"])
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(payload_inertia=[1.0, 1.0, 1.0, 2.0, 0.0, 0.0])
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    assert any("payload_inertia is not an inertia tensor" in m for m in inst.errors())
    inst.free()


# ---- the FMU's memory ----


def _inputs(robot: plant.Robot, t: float) -> dict:
    q = 0.3 + 0.5 * np.sin(2.0 * t + np.arange(robot.n))
    qd = np.cos(3.0 * t + np.arange(robot.n))
    return dict(q=q, qd=qd, r_d=plant.tool_pose(robot, q)[:3, 3] + 0.05 * math.cos(t))


def _robust(name: str = "c", **start) -> Instance:
    inst = Instance(fmus()["Puma560"]["controller"], name=name)
    return inst.start(joint_control=2, **start)


def _steps(inst: Instance, robot: plant.Robot, t0: float, n: int) -> np.ndarray:
    out = []
    for k in range(n):
        t = t0 + k * TS
        inst.set(**_inputs(robot, t))
        inst.fmu.doStep(t, TS)
        out.append(np.concatenate([inst.get("tau"), inst.get("qdd_est")]))
    return np.array(out)


def test_fmu_samples_follow_the_reference_with_its_memory():
    """Sample by sample, tau and the acceleration estimate equal SampledController's, which carries the memory."""
    robot = plant.load_robot("puma560")
    inst = _robust(**_inputs(robot, 0.0))
    ref = SampledController(robot, ControllerParams(**ROBUST))
    got = _steps(inst, robot, 0.0, 20)
    for k in range(20):
        out = ref.sample(**_inputs(robot, k * TS))
        np.testing.assert_allclose(got[k], np.concatenate([out.tau, out.qdd_est]), rtol=1e-12, atol=1e-12)
    assert np.any(got[1:, 6:] != 0.0) and np.all(got[0, 6:] == 0.0)
    inst.free()


def test_a_step_holding_its_inputs_computes_every_sample_in_it():
    """One step of 3 Ts = three steps of Ts on the same inputs (tau ramps by j q''* a sample), not one sample."""
    robot = plant.load_robot("puma560")
    start = _inputs(robot, 0.0)
    a, b = _robust("a", **start), _robust("b", **start)
    a.fmu.doStep(0.0, 3 * TS)
    for k in range(3):
        b.fmu.doStep(k * TS, TS)
    np.testing.assert_array_equal(a.get("tau"), b.get("tau"))
    ref = SampledController(robot, ControllerParams(**ROBUST))
    taus = [ref.sample(**start).tau for _ in range(3)]
    np.testing.assert_allclose(a.get("tau"), taus[2], rtol=1e-12, atol=1e-12)
    assert not np.allclose(taus[2], taus[0])
    a.free()
    b.free()


def test_a_step_over_more_samples_than_the_bound_is_refused():
    inst = Instance(fmus()["TwoLinkArm"]["controller"]).start(joint_control=2, Ts=TS, q=[0.3, 0.5], r_d=[0.5, 0.5])
    inst.fmu.doStep(0.0, MAX_STEP_SAMPLES * TS)  # the most one step may hold
    t = MAX_STEP_SAMPLES * TS
    with pytest.raises(FMICallException):
        inst.fmu.doStep(t, (MAX_STEP_SAMPLES + 1) * TS)
    assert any(f"at most {MAX_STEP_SAMPLES} in one step" in m for m in inst.errors())
    inst.free()


def test_fmu_states_reset_and_serialization_carry_the_memory():
    robot = plant.load_robot("puma560")
    inst = _robust(**_inputs(robot, 0.0))
    _steps(inst, robot, 0.0, 5)
    state = inst.fmu.getFMUstate()
    later = _steps(inst, robot, 5 * TS, 6)
    inst.fmu.setFMUstate(state)
    np.testing.assert_array_equal(_steps(inst, robot, 5 * TS, 6), later)
    other = _robust("other", **_inputs(robot, 0.0))
    restored = other.fmu.deSerializeFMUstate(inst.fmu.serializeFMUstate(state))
    other.fmu.setFMUstate(restored)
    np.testing.assert_array_equal(_steps(other, robot, 5 * TS, 6), later)
    fresh = _robust("fresh", **_inputs(robot, 0.0))
    _steps(fresh, robot, 0.0, 0)
    assert not np.allclose(_steps(fresh, robot, 0.0, 6), later)  # the memory, not the inputs alone, made `later`
    inst.fmu.reset()
    inst.start(joint_control=2, **_inputs(robot, 0.0))
    fresh2 = _robust("fresh2", **_inputs(robot, 0.0))
    np.testing.assert_array_equal(_steps(inst, robot, 0.0, 4), _steps(fresh2, robot, 0.0, 4))
    other.fmu.freeFMUstate(restored)
    inst.fmu.freeFMUstate(state)
    for i in (inst, other, fresh, fresh2):
        i.free()


# ---- the laboratory configuration ----


def _lab(name: str, scheme: str, **kw):
    return run_scenario(load_scenario(name), scheme, **kw)


def test_fmu_and_reference_agree_back_to_back_with_memory_friction_and_payload():
    """puma-exp1-lab with DRRAC and a 2 kg payload, 1.5 s (past the first contact with the singular circle):
    the FMUs against the numpy reference, the controller's memory (tau, the acceleration estimate) included."""
    sc = load_scenario("puma-exp1-lab").with_plant(payload_mass=2.0)
    rows = []
    for part in ("fmu", "reference"):
        with build_master(sc, "DRRAC", controller=part, plant=part) as m:
            m.record("plant.q", "plant.qd", "controller.tau", "controller.qdd_est")
            rows.append(m.run(sc.end_time(1.5), sc.Ts))
    fmu, ref = rows
    assert len(fmu) == 501
    for name, tol in (("plant.q", 1e-12), ("plant.qd", 1e-10), ("controller.tau", 1e-9), ("controller.qdd_est", 1e-8)):
        assert np.max(np.abs(columns(fmu, name) - columns(ref, name))) < tol, name
    assert np.max(np.abs(columns(fmu, "controller.qdd_est"))) > 0.1


def _tracking(result: np.ndarray, t0: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Per joint: RMS of the acceleration over each sampling period minus the q''* commanded at its start, relative
    to the RMS of q''*, and that RMS."""
    t, qd, cmd = result["time"], columns(result, "plant.qd"), columns(result, "controller.qdd_cmd")
    acc = np.diff(qd, axis=0) / np.diff(t)[:, None]
    keep = t[:-1] > t0
    rms = np.sqrt(np.mean(cmd[:-1][keep] ** 2, axis=0))
    return np.sqrt(np.mean((acc[keep] - cmd[:-1][keep]) ** 2, axis=0)) / rms, rms


def test_the_robust_loop_tracks_the_commanded_acceleration_with_friction():
    """puma-exp3-lab, DRRAC, 1.5 s of a free motion of all joints (no singular configuration on the way): with
    friction on, each joint that is commanded a real acceleration follows it (measured: 0.3 % to 37 % RMS error);
    computed torque without a friction model on the same plant does not (measured 100 % to 640 %)."""
    sc = load_scenario("puma-exp3-lab")
    robust, rms = _tracking(run_scenario(sc, "DRRAC", stop_time=1.5).result)
    moving = rms > 0.1
    assert moving.sum() >= 4 and np.all(robust[moving] < 0.5)
    ct = dataclasses.replace(sc, controller={**sc.controller, "joint_control": "computed_torque", "friction": False})
    computed, rms_ct = _tracking(run_scenario(ct, "DRRAC", stop_time=1.5).result)
    assert np.all(computed[rms_ct > 0.1] > 0.9)


def test_lab_experiments_1_and_2_darac_flips_drrac_does_not():
    """Measured (FMUs): exp. 1 DARAC 14 passes, final error 9.9e-5 m, DRRAC 1 pass, 4.0e-4 m; exp. 2 DARAC 11 passes,
    DRRAC none, both 0.07934 m from the target, the distance of the nearest singular point."""
    expected = {
        "puma-exp1-lab": {"DARAC": (10, 2e-4), "DRRAC": (1, 6e-4)},
        "puma-exp2-lab": {"DARAC": (8, None), "DRRAC": (0, None)},
    }
    for name, by_scheme in expected.items():
        for scheme, (passes, err) in by_scheme.items():
            s = _lab(name, scheme).summary()
            if scheme == "DARAC":
                assert s.passes >= passes, (name, s.passes)
            else:
                assert s.passes <= passes, (name, s.passes)
            if err is None:
                assert s.final_pos_err == pytest.approx(0.07934, abs=2e-5)
            else:
                assert s.final_pos_err < err


def test_lab_experiment_3_darac_keeps_turning_the_wrist_drrac_stops_it():
    """Measured: DARAC reaches q5 = 0 at 1.54 s and leaves q4 and q6 turning at 9.1e-3 rad/s, equal and opposite
    (q6 25 deg in all); DRRAC does not reach it: 1.6 mm and 0.025 deg from the target at 6 s, q4 at 6e-4 rad/s."""
    darac, drrac = _lab("puma-exp3-lab", "DARAC").summary(), _lab("puma-exp3-lab", "DRRAC").summary()
    assert darac.t_singular == pytest.approx(1.536, abs=0.05)
    assert darac.final_speeds[3] > 5e-3 and darac.final_speeds[3] == pytest.approx(darac.final_speeds[5], rel=0.05)
    assert np.degrees(abs(darac.net[5])) > 20.0
    assert drrac.t_singular is None and drrac.final_speeds[3] < 2e-3
    assert drrac.final_pos_err < 2.5e-3 and np.degrees(drrac.final_ori_err) < 0.05


def test_a_payload_the_controller_does_not_know():
    """2 kg at the wrist centre, puma-exp1: the robust loop rejects it (measured 4.4e-4 m from the target, as
    without it), computed torque with the arm's model alone does not (0.88 m, the arm sags under v_max)."""
    lab = run_scenario(load_scenario("puma-exp1-lab").with_plant(payload_mass=2.0), "DRRAC").summary()
    ct = run_scenario(load_scenario("puma-exp1").with_plant(payload_mass=2.0), "DRRAC").summary()
    assert lab.final_pos_err < 1e-3 and lab.passes <= 1
    assert ct.final_pos_err > 0.5
