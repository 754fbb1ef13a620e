"""A redundant arm's null space: the Panda (seven joints) under a pose task (six rows), in the ideal closed loop.

q'' = q''* over each sample (the paper's ideal computed torque, eq. 5), integrated exactly; the controller is
the numpy reference (drrac_ctrl.controller), whose law the C core matches (tests/test_c_core.py), and the
controller FMU is run once the same way. Expectations from first principles: the task rows do not see the
null space (J N = 0), the posture task is a PD on the joints (kp_posture, kd_posture: natural frequency 4
rad/s, critically damped by default) acting only along the self-motion, and DRRAC removes a null-space
velocity that RAC and DARAC leave alone.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import plant
from drrac_ctrl.controller import ControllerParams, SampledController
from drrac_ctrl.laws import task_svd
from drrac_ctrl.orientation import rot_to_quat
from drrac_ctrl.scenario import parse_scenario, run_scenario

PANDA = plant.load_robot("panda")
CENTRE = plant.joint_limit_centre(PANDA)
TS = 0.003
START = np.radians([60.0, 40.0, -30.0, -90.0, 20.0, 100.0, 0.0])  # off the centre along its self-motion too


def closed_loop(
    params: ControllerParams, q0: np.ndarray, target: np.ndarray, duration: float, qd0: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """The ideal sampled loop towards the pose ``target`` (4 x 4); histories at the sample instants."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = SampledController(PANDA, params)
    q, qd = q0.copy(), np.zeros(7) if qd0 is None else qd0.copy()
    quat = rot_to_quat(target[:3, :3])
    out = {key: [] for key in ("q", "qd", "pos_err", "ori_err", "null_speed", "sigma_min", "elbow")}
    for _ in range(int(round(duration / TS)) + 1):
        s = ctrl.sample(q, qd, target[:3, 3], quat_d=quat)
        null = self_motion(q)
        for key, value in (
            ("q", q),
            ("qd", qd),
            ("pos_err", s.pos_err),
            ("ori_err", s.ori_err),
            ("null_speed", abs(null @ qd)),
            ("sigma_min", s.sigma_min),
            ("elbow", plant.link_frames(PANDA, q)[4, :3, 3]),
        ):
            out[key].append(value)
        q, qd = q + TS * qd + 0.5 * TS**2 * s.qdd_cmd, qd + TS * s.qdd_cmd
    return {key: np.array(value) for key, value in out.items()}


def self_motion(q: np.ndarray) -> np.ndarray:
    """v_n: the null-space direction of the pose Jacobian, with a continuous sign (laws.task_svd's rule)."""
    return task_svd(plant.jacobian(PANDA, q)).Vt[6]


def null_gradient(q: np.ndarray) -> float:
    """v_n^T (q_c - q): the component of the way to the joint centre along the self-motion direction v_n."""
    return float(self_motion(q) @ (CENTRE - q))


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["DARAC", "DRRAC"])
def test_panda_holds_its_pose_while_the_posture_task_moves_the_elbow(scheme):
    """Holding the start pose with the posture task on, the flange stays put (errors below 0.1 mm, 0.01 deg)
    while the elbow swings about the shoulder-wrist line (it moves 9 cm) until the way to the joint centre
    has no component along the self-motion left, and it goes there as the posture PD says: the component
    decays like the critically damped g0 (1 + 4 t) exp(-4 t) to within 7 % of g0. Off, nothing moves."""
    target = plant.tool_pose(PANDA, START)
    on = closed_loop(ControllerParams(scheme=scheme, task="pose", posture=True), START, target, 3.0)
    assert on["pos_err"].max() < 1e-4 and np.degrees(on["ori_err"].max()) < 1e-2
    assert np.linalg.norm(on["elbow"][-1] - on["elbow"][0]) > 0.05
    g = np.array([null_gradient(q) for q in on["q"]])
    t = TS * np.arange(len(g))
    assert abs(g[-1]) < 1e-4 * abs(g[0])
    assert np.max(np.abs(g - g[0] * (1 + 4 * t) * np.exp(-4 * t))) < 0.07 * abs(g[0])
    off = closed_loop(ControllerParams(scheme=scheme, task="pose"), START, target, 0.5)
    assert np.abs(off["q"] - START).max() < 1e-12


@pytest.mark.slow
def test_a_self_motion_velocity_is_kept_by_darac_removed_by_drrac_and_steered_by_the_posture_task():
    """Released holding the start pose with a pure self-motion velocity (0.5 rad/s along v_n): DARAC keeps it
    turning (the elbow still moves after 1 s), DRRAC stops it within the first sample, and with the posture
    task the elbow follows the posture PD instead, coming to rest."""
    target = plant.tool_pose(PANDA, START)
    qd0 = 0.5 * self_motion(START)
    darac = closed_loop(ControllerParams(scheme="DARAC", task="pose"), START, target, 1.0, qd0)
    drrac = closed_loop(ControllerParams(scheme="DRRAC", task="pose"), START, target, 1.0, qd0)
    assert darac["null_speed"][-1] > 0.4
    assert drrac["null_speed"][1] < 1e-6 and drrac["null_speed"][-1] < 1e-6  # 0 along the v_n of the last sample
    for scheme in ("DARAC", "DRRAC"):
        posture = closed_loop(ControllerParams(scheme=scheme, task="pose", posture=True), START, target, 3.0, qd0)
        assert posture["null_speed"][-1] < 1e-3 and posture["pos_err"].max() < 1e-3


def test_no_self_motion_builds_up_at_the_workspace_boundary_with_drrac():
    """panda-reach in the ideal loop (controller FMU), 6 s: on the boundary beyond which the target lies the Jacobian
    loses rank. DARAC keeps every joint moving there, with the posture task too (it steers the null space, not
    the degenerate direction); DRRAC, with or without it, comes to rest: its joint speeds over the last second
    stay below 0.05 rad/s."""
    from importlib import resources

    import tomllib

    data = tomllib.loads(resources.files("drrac_ctrl").joinpath("scenarios", "panda-reach.toml").read_text())
    data["plant"], data["stop_time"] = {"model": "ideal"}, 6.0
    for posture in (False, True):
        data["controller"]["posture"] = posture
        sc = parse_scenario(data, "panda-reach.toml")
        for scheme, moving in (("DARAC", True), ("DRRAC", False)):
            res = run_scenario(sc, scheme).result
            last = res["time"] > res["time"][-1] - 1.0
            speed = np.max(np.abs(np.column_stack([res[f"plant.qd[{i}]"] for i in range(1, 8)])[last]))
            assert res["controller.sigma_min"][last].min() < 0.005  # at the boundary
            assert (speed > 1.0) if moving else (speed < 0.05), (posture, scheme, speed)


def test_the_controller_fmu_runs_the_posture_task_as_the_reference_does():
    """The posture parameters reach the FMU's C law: a run of the FMU controller in the ideal loop equals the
    reference controller's, and the posture moves the arm (without it, it stays still)."""
    target = plant.tool_pose(PANDA, START)
    data = {
        "name": "posture",
        "robot": "panda",
        "stop_time": 0.3,
        "plant": {"model": "ideal"},
        "controller": {"task": "pose", "posture": True},
        "start": {"q_deg": list(np.degrees(START))},
        "setpoint": {"target": list(target[:3, 3]), "orientation": list(rot_to_quat(target[:3, :3]))},
    }
    sc = parse_scenario(data, "posture.toml")
    fmu = run_scenario(sc, "DRRAC", controller="fmu")
    ref = run_scenario(sc, "DRRAC", controller="reference")
    q_fmu = np.column_stack([fmu.result[f"plant.q[{i}]"] for i in range(1, 8)])
    q_ref = np.column_stack([ref.result[f"plant.q[{i}]"] for i in range(1, 8)])
    np.testing.assert_allclose(q_fmu, q_ref, atol=1e-12)
    assert np.abs(q_fmu[-1] - START).max() > 1e-3
