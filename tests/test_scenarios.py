"""The paper's results, as numbers, from co-simulations of the controller FMU with the plant (FMU or ideal).

Expectations are the paper's statements (Sections 3.3 and 5) and geometry: the workspace boundary of
the two-link arm at |p| = l1 + l2, the unreachable cylinder of radius d3 of the PUMA, and q4 + q6 being
the only wrist freedom at q5 = 0.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drrac_ctrl.results import columns
from drrac_ctrl.scenario import ScenarioError, load_scenario, parse_scenario, run_scenario, scenario_names
from drrac_ctrl.summary import singular_history, summarize

_RUNS: dict[tuple[str, str], object] = {}


def run(name: str, scheme: str):
    """Each scenario/scheme is simulated once per session (FMU controller, the scenario's plant)."""
    if (name, scheme) not in _RUNS:
        _RUNS[(name, scheme)] = run_scenario(load_scenario(name), scheme)
    return _RUNS[(name, scheme)]


def summary(name: str, scheme: str, t_from: float = 0.0):
    r = run(name, scheme)
    res = r.result[r.result["time"] >= t_from - 1e-12]
    sc = r.scenario
    return summarize(res, sc.robot, sc.controller["task"], scheme, sc.singular_threshold, r.stopped)


def at(result, t: float) -> int:
    return int(np.argmin(np.abs(result["time"] - t)))


def test_shipped_scenarios_load():
    assert scenario_names() == [
        "panda-reach",
        "panda-wrist",
        "puma-exp1",
        "puma-exp1-lab",
        "puma-exp2",
        "puma-exp2-lab",
        "puma-exp3",
        "puma-exp3-lab",
        "two-link-outside",
        "two-link-singular",
        "ur5e-reach",
        "ur5e-wrist",
    ]
    for name in scenario_names():
        sc = load_scenario(name)
        assert sc.name == name and sc.description and bool(sc.figures) == (sc.robot.name in ("Puma560", "TwoLinkArm"))
        q0, qd0 = sc.initial_state()
        assert np.all(qd0 == 0) and np.all(np.isfinite(q0))


def test_start_configurations():
    # Two-link: tip at (0, 0.5) on the elbow branch whose way out turns link 1 CCW and link 2 CW (Fig. 1).
    res = run("two-link-outside", "DRRAC").result
    np.testing.assert_allclose(columns(res, "controller.r")[0, :2], [0.0, 0.5], atol=1e-12)
    qd = columns(res, "plant.qd")[at(res, 0.05)]
    assert qd[0] > 0 > qd[1]
    # PUMA: wrist centre (-0.1, 0.2, 0.8), branch righty/up, q4 = q6 = 0, tool z-axis along +Z.
    from plant.ik import puma_branch
    from plant.kinematics import tool_pose

    sc = load_scenario("puma-exp3")
    q0, _ = sc.initial_state()
    T = tool_pose(sc.robot, q0)
    np.testing.assert_allclose(T[:3, 3], [-0.1, 0.2, 0.8], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, 1.0], atol=1e-12)
    assert q0[3] == q0[5] == 0.0 and puma_branch(sc.robot, q0) == ("righty", "up")
    # The target is the upright pose (-a3, d3, a2 + d4).
    L = sc.robot.links
    np.testing.assert_allclose(sc.schedule(q0).target, [-L[2].a, L[2].d, L[1].a + L[3].d], atol=1e-12)


def test_two_link_outside_darac_fluctuates_drrac_stops():
    """Figs. 3, 4: both reach the singular point (0, 1) near t = 0.25 s; DARAC keeps passing through it."""
    darac, drrac = summary("two-link-outside", "DARAC"), summary("two-link-outside", "DRRAC")
    assert 0.2 < darac.t_singular < 0.3 and 0.2 < drrac.t_singular < 0.35  # paper: 0.252 s and 0.305 s
    late_darac, late_drrac = summary("two-link-outside", "DARAC", 0.5), summary("two-link-outside", "DRRAC", 0.5)
    assert late_darac.passes >= 10 and late_drrac.passes == 0
    res_a, res_r = run("two-link-outside", "DARAC").result, run("two-link-outside", "DRRAC").result
    late_a, late_r = res_a["time"] > 1.0, res_r["time"] > 1.0
    # DARAC: the velocity along v2 survives; the error fluctuates just above the distance to the boundary.
    assert np.max(np.abs(columns(res_a, "plant.qd")[late_a])) > 1.0
    assert np.all((res_a["controller.pos_err"][late_a] >= 0.2 - 1e-9) & (res_a["controller.pos_err"][late_a] < 0.21))
    # DRRAC: stopped at the singular point, 0.2 m short of the target (1.2 - (l1 + l2)).
    assert np.max(np.abs(columns(res_r, "plant.qd")[late_r])) < 1e-3
    assert drrac.final_pos_err == pytest.approx(0.2, abs=1e-6)


def test_two_link_singular_target_drrac_converges_more_slowly():
    """Fig. 5: DARAC reaches (0, 1) faster; DRRAC's error is small after 2 s but still decaying."""
    res_a, res_r = run("two-link-singular", "DARAC").result, run("two-link-singular", "DRRAC").result
    e_a, e_r = res_a["controller.pos_err"], res_r["controller.pos_err"]
    assert e_a[-1] < 1e-4
    assert e_r[at(res_r, 2.0)] < 3e-3  # "almost insignificantly small after 2 seconds"
    assert e_r[-1] > 5 * e_a[-1]
    assert np.all(np.diff(e_r[res_r["time"] > 1.5]) < 0)  # still creeping towards the singular target


def test_puma_exp1_both_converge_drrac_more_slowly():
    """Fig. 7: both reach the target; DARAC fluctuates around the circle on the way, DRRAC does not."""
    runs = {s: run("puma-exp1", s).result for s in ("DARAC", "DRRAC")}
    t_mm = {}
    for s, res in runs.items():
        assert res["controller.pos_err"][-1] < 1e-6
        t_mm[s] = res["time"][np.argmax(res["controller.pos_err"] < 1e-3)]
    assert t_mm["DRRAC"] > t_mm["DARAC"] + 0.2
    darac, drrac = summary("puma-exp1", "DARAC"), summary("puma-exp1", "DRRAC")
    assert darac.passes >= 10 and drrac.passes <= 1
    # Position task: joints 4-6 span the null space. DARAC lets joint 4 drift, DRRAC removes that velocity.
    assert abs(math.degrees(darac.net[3])) > 5.0 and abs(math.degrees(drrac.net[3])) < 0.01


def test_puma_exp2_drrac_slides_to_the_nearest_singular_point_and_stops():
    """Fig. 9: target inside the cylinder of radius d3; DRRAC ends on the circle nearest the target."""
    sc = load_scenario("puma-exp2")
    d3 = sc.robot.links[2].d
    target = np.array(sc.setpoint["target"])
    nearest = np.append(d3 * target[:2] / np.linalg.norm(target[:2]), target[2])
    res = run("puma-exp2", "DRRAC").result
    r = columns(res, "controller.r")
    assert np.hypot(*r[-1, :2]) == pytest.approx(d3, abs=2e-4)  # on the boundary
    assert np.linalg.norm(r[-1] - nearest) < 3e-3
    # Along the boundary it only gets closer, and it comes to rest.
    on_circle = res["time"] > 1.5
    assert np.all(np.diff(np.linalg.norm(r[on_circle] - nearest, axis=1)) < 1e-9)
    drrac = summary("puma-exp2", "DRRAC")
    assert drrac.passes == 0 and np.max(drrac.final_speeds) < 0.01
    # DARAC keeps passing through the boundary with joint 1 swinging.
    darac = summary("puma-exp2", "DARAC", 2.0)
    assert darac.passes >= 10
    assert np.max(np.abs(columns(run("puma-exp2", "DARAC").result, "plant.qd")[-700:, 0])) > 0.5


def test_puma_exp3_darac_spins_joints_4_and_6_drrac_stops_them():
    """Fig. 10: at q5 = 0 DARAC leaves q4 and q6 turning at equal and opposite speed."""
    res_a = run("puma-exp3", "DARAC").result
    q_a, qd_a = columns(res_a, "plant.q"), columns(res_a, "plant.qd")
    assert abs(q_a[-1, 4]) < 1e-6
    last = res_a["time"] > 4.0
    assert np.all(np.abs(qd_a[last, 3]) > 0.05)
    np.testing.assert_allclose(qd_a[last, 3], -qd_a[last, 5], rtol=1e-4)
    res_r = run("puma-exp3", "DRRAC").result
    qd_r = columns(res_r, "plant.qd")
    assert max(abs(qd_r[-1, 3]), abs(qd_r[-1, 5])) < 0.1 * abs(qd_a[-1, 3])
    tail = np.abs(qd_r[res_r["time"] > 3.0][:, [3, 5]])
    assert np.all(np.diff(tail, axis=0) < 1e-9)  # decaying
    assert res_r["controller.pos_err"][-1] < 2e-3  # converging to the singular target, slowly


# ---- VRRAC (README: the fourth scheme): DRRAC's properties, DARAC's speed or better at singular targets ----


def run_to(name: str, scheme: str, stop_time: float):
    if (name, scheme, stop_time) not in _RUNS:
        _RUNS[(name, scheme, stop_time)] = run_scenario(load_scenario(name), scheme, stop_time=stop_time)
    return _RUNS[(name, scheme, stop_time)]


def test_vrrac_two_link_outside_comes_to_rest_on_the_boundary_without_passing_through_it():
    r = run_to("two-link-outside", "VRRAC", 3.0)
    sm = r.summary()
    assert sm.passes == 0 and 0.2 < sm.t_singular < 0.3
    assert np.max(sm.final_speeds) < 1e-6
    assert sm.final_pos_err == pytest.approx(0.2, abs=1e-6)  # 1.2 - (l1 + l2)


def test_vrrac_converges_to_the_singular_target_faster_than_darac():
    res = run_to("two-link-singular", "VRRAC", 3.0).result
    e = res["controller.pos_err"]
    assert e[at(res, 1.0)] <= 1e-4 and e[at(res, 3.0)] <= 1e-5
    assert e[-1] < 1e-3 * run("two-link-singular", "DARAC").result["controller.pos_err"][-1]
    assert run_to("two-link-singular", "VRRAC", 3.0).summary().passes == 0


def test_vrrac_puma_exp3_reaches_the_singular_pose_and_stops_joints_4_and_6():
    r = run_to("puma-exp3", "VRRAC", 12.0)
    sm, res = r.summary(), r.result
    assert sm.final_pos_err <= 1e-6 and math.degrees(sm.final_ori_err) <= 1e-4
    qd = columns(res, "plant.qd")
    assert np.max(np.abs(qd[res["time"] >= res["time"][-1] - 2.0][:, [3, 5]])) <= 1e-4
    assert abs(columns(res, "plant.q")[-1, 4]) < 1e-6  # q5 = 0: the singular target itself


def test_vrrac_puma_exp2_ends_at_the_nearest_singular_point_without_a_flip():
    sc = load_scenario("puma-exp2")
    d3 = sc.robot.links[2].d
    target = np.array(sc.setpoint["target"])
    nearest = np.append(d3 * target[:2] / np.linalg.norm(target[:2]), target[2])
    r = run("puma-exp2", "VRRAC")
    assert r.summary().passes == 0
    assert r.summary().final_pos_err == pytest.approx(np.linalg.norm(nearest - target), abs=1e-4)
    assert np.linalg.norm(columns(r.result, "controller.r")[-1] - nearest) < 3e-3


@pytest.mark.slow
def test_with_friction_compensated_by_the_commanded_velocity_vrrac_ends_at_the_nearest_singular_point():
    """puma-exp2 with Coulomb friction in plant and controller, compensated by the sign of q' + Ts q''*, 20 s:
    DRRAC and VRRAC both end at rest where the frictionless arm does, on the circle nearest the target, without
    a pass (compensated by the measured sign VRRAC drifts away along the circle instead: README)."""
    sc = load_scenario("puma-exp2").with_plant(friction=True)
    sc = dataclasses.replace(sc, controller={**sc.controller, "friction": True, "friction_sign": "commanded"})
    d3 = sc.robot.links[2].d
    target = np.array(sc.setpoint["target"])
    nearest = np.append(d3 * target[:2] / np.linalg.norm(target[:2]), target[2])
    final = {}
    for scheme in ("DRRAC", "VRRAC"):
        r = run_scenario(sc, scheme, stop_time=20.0)
        sm = r.summary()
        assert sm.passes == 0 and np.max(sm.final_speeds) < 0.01, (scheme, sm)
        assert np.linalg.norm(columns(r.result, "controller.r")[-1] - nearest) < 3e-3, scheme
        final[scheme] = sm.final_pos_err
        assert final[scheme] == pytest.approx(np.linalg.norm(nearest - target), abs=2e-5), scheme
    assert final["VRRAC"] <= final["DRRAC"] + 1e-6


def test_vrrac_puma_exp1_reaches_the_target_no_later_than_darac_without_self_motion():
    t_cm = {}
    for s in ("DARAC", "VRRAC"):
        res = run("puma-exp1", s).result
        t_cm[s] = res["time"][np.flatnonzero(res["controller.pos_err"] > 0.01)[-1] + 1]
    assert run("puma-exp1", "VRRAC").result["controller.pos_err"][-1] < 1e-6
    assert t_cm["VRRAC"] <= t_cm["DARAC"]
    assert abs(math.degrees(summary("puma-exp1", "VRRAC").net[3])) < 0.01  # as DRRAC: joint 4 does not drift


def test_dynamics_plant_makes_darac_diverge_at_the_two_link_boundary():
    """With the torque held over 5 ms instead of q'' = q''* (eq. 5), DARAC's passes through the boundary
    blow up: the run stops at the joint-speed limit, while DRRAC still comes to rest at (0, 1)."""
    sc = load_scenario("two-link-outside")
    darac = run_scenario(sc, "DARAC", plant="fmu")
    assert darac.stopped and "plant.qd" in darac.stopped and darac.result["time"][-1] < 0.4
    drrac = run_scenario(sc, "DRRAC", plant="fmu", stop_time=1.0)
    assert drrac.stopped is None and drrac.result["controller.pos_err"][-1] == pytest.approx(0.2, abs=1e-3)
    assert np.max(np.abs(columns(drrac.result, "plant.qd")[-1])) < 1e-2


def test_singular_history_matches_the_two_link_closed_form():
    """v2 of the planar arm at the stretched configuration is the elbow-flexing direction, sigma_2 -> 0."""
    from plant.robot import load_robot

    robot = load_robot("two_link")
    l1, l2 = robot.links[0].a, robot.links[1].a
    q = np.array([[math.pi / 2, 0.01], [math.pi / 2, -0.01]])
    hist = singular_history(robot, "position", q, np.array([[1.0, 0.0], [1.0, 0.0]]), np.zeros((2, 2)))
    # det J = l1 l2 sin q2 changes sign with q2. sigma_1 sigma_2 = |det J| and sigma_1^2 + sigma_2^2 = |J|_F^2
    # = l1^2 + 2 l2^2 + 2 l1 l2 cos q2 give sigma_2 in closed form.
    P, F = l1 * l2 * math.sin(0.01), l1**2 + 2 * l2**2 + 2 * l1 * l2 * math.cos(0.01)
    expected = math.sqrt(2 * P * P / (F + math.sqrt(F * F - 4 * P * P)))  # the smaller root, without cancellation
    np.testing.assert_allclose(hist.distance, [expected, -expected], rtol=1e-12)
    # v2 is close to (l2, -(l1 + l2)) / norm: moving joint 1 alone has that component along it.
    v2 = np.array([l2, -(l1 + l2)]) / math.hypot(l2, l1 + l2)
    assert abs(hist.v_qd[0]) == pytest.approx(abs(v2[0]), rel=1e-2)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"stop_tme": 1.0}, "unknown key(s) ['stop_tme']"),
        ({"controller": {"Ts": -1.0}}, "Ts must be > 0"),
        ({"controller": {"kp": 1.0}}, "[controller]: unknown key(s) ['kp']"),
        ({"plant": {"model": "magic"}}, "model must be one of"),
        ({"schemes": ["DARC"]}, "unknown scheme(s) ['DARC']"),
        ({"plot": "3d"}, "plot must be one of"),
        ({"stop_time": "one"}, "test.toml: stop_time must be a finite number, got 'one'"),
        ({"stop_time": 0.0}, "test.toml: stop_time must be > 0"),
        ({"max_joint_speed": True}, "max_joint_speed must be a finite number"),
    ],
)
def test_scenario_file_errors(change, message):
    from importlib import resources

    import tomllib

    data = tomllib.loads(resources.files("drrac_ctrl").joinpath("scenarios", "puma-exp2.toml").read_text())
    data.update(change)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "test.toml")
    assert message in str(info.value)


_DROP = object()  # a key removed from the table


@pytest.mark.parametrize(
    "section, change, message",
    [
        ("start", {"position": [-0.1, 0.2]}, "[start]: position needs 3 numbers, got [-0.1, 0.2]"),
        ("start", {"position": [0.0, 0.05, 0.8]}, "[start]: point (0.0, 0.05, 0.8) lies inside the cylinder"),
        ("start", {"arm": "left"}, "[start]: arm must be one of ('righty', 'lefty')"),
        ("start", {"q_deg": [0, 0, 0]}, "[start]: q_deg needs 6 numbers"),
        ("setpoint", {"target": "far"}, "[setpoint]: target needs 3 numbers, got 'far'"),
        ("setpoint", {"target_q_deg": [0, 0, 0]}, "[setpoint]: target_q_deg needs 6 numbers"),
        ("setpoint", {"kind": "spline"}, "[setpoint]: unknown setpoint kind 'spline'"),
        ("setpoint", {"kind": "line"}, "[setpoint]: a 'line' setpoint needs a duration > 0 s"),
        ("setpoint", {"t0": "soon"}, "[setpoint]: t0 must be a finite number"),
        ("setpoint", {"orientation": "start"}, "[setpoint]: orientation needs 4 numbers"),
        (
            "start",
            {"seed_deg": [0, 0, 0, 0, 0, 0]},
            "[start]: elbow, arm, wrist name(s) a branch of a closed form: "
            "numeric inverse kinematics takes the branch from seed_deg",
        ),
        ("start", {"orientation": [1, 0, 0, 0]}, "[start]: give one of wrist, wrist_deg and orientation"),
        ("start", {"orientation": [0, 0, 0, 0], "wrist": _DROP}, "[start]: quaternion (w, x, y, z) must be finite"),
    ],
)
def test_start_and_setpoint_errors_name_the_file_and_table(section, change, message):
    from importlib import resources

    import tomllib

    data = tomllib.loads(resources.files("drrac_ctrl").joinpath("scenarios", "puma-exp2.toml").read_text())
    data[section] = {k: v for k, v in {**data[section], **change}.items() if v is not _DROP}
    sc = parse_scenario(data, "test.toml")
    with pytest.raises(ScenarioError) as info:
        sc.schedule(sc.initial_state()[0])
    assert str(info.value).startswith("test.toml: ") and message in str(info.value)


def _start(robot: str, start: dict):
    data = {
        "name": "t",
        "robot": robot,
        "stop_time": 1.0,
        "controller": {"task": "pose"},
        "start": start,
        "setpoint": {"target": [0.4, 0.1, 0.5]},
    }
    return parse_scenario(data, "t.toml")


@pytest.mark.parametrize(
    "robot, seed",
    [
        ("ur5e", [0, -60, 90, -120, -90, 0]),
        ("panda", [0, -20, 0, -120, 0, 100, 45]),
        ("puma560", [170, 80, -80, 10, 30, 10]),
    ],
)
def test_position_and_orientation_starts_by_numeric_inverse_kinematics(robot, seed):
    """Any robot starts at a position and tool orientation, on the branch of the seed."""
    from drrac_ctrl.orientation import quat_to_rot
    from plant.kinematics import tool_pose

    quat = [0.0, 1.0, 0.0, 0.0]  # tool z-axis down
    sc = _start(robot, {"position": [0.35, -0.15, 0.45], "orientation": quat, "seed_deg": seed})
    q0, qd0 = sc.initial_state()
    T = tool_pose(sc.robot, q0)
    np.testing.assert_allclose(T[:3, 3], [0.35, -0.15, 0.45], atol=1e-10)
    np.testing.assert_allclose(T[:3, :3], quat_to_rot(*quat), atol=1e-10)
    assert np.all(qd0 == 0) and np.all(np.abs(q0 - np.radians(seed)) <= np.pi)


def test_closed_form_starts_stay_and_take_an_orientation():
    """Without seed_deg a PUMA-type arm starts by the closed form on the named branch; an orientation sets the
    wrist (q5 >= 0); a robot without a closed form refuses branch names."""
    from plant.ik import puma_branch
    from plant.kinematics import tool_pose

    sc = _start(
        "puma560", {"position": [-0.1, 0.2, 0.8], "arm": "lefty", "elbow": "down", "orientation": [0.5, 0.5, 0.5, 0.5]}
    )
    q0, _ = sc.initial_state()
    assert puma_branch(sc.robot, q0) == ("lefty", "down") and q0[4] >= 0
    np.testing.assert_allclose(tool_pose(sc.robot, q0)[:3, 3], [-0.1, 0.2, 0.8], atol=1e-12)
    with pytest.raises(ScenarioError, match="elbow name\\(s\\) a branch of a closed form, which this robot has not"):
        _start("ur5e", {"position": [0.4, 0.1, 0.5], "elbow": "up"}).initial_state()
    with pytest.raises(ScenarioError, match="t.toml: \\[start\\]: no joint angles found .*out of reach"):
        _start("ur5e", {"position": [2.0, 0.0, 0.5]}).initial_state()


def test_wrist_joints():
    assert load_scenario("puma-exp3").wrist_joints == (4, 5, 6)
    assert load_scenario("two-link-outside").wrist_joints == ()
    data = {
        "name": "t",
        "robot": "panda",
        "stop_time": 1.0,
        "controller": {},
        "start": {"q_deg": [0] * 7},
        "setpoint": {"target": [0.4, 0.1, 0.5]},
        "wrist_joints": [5, 6, 7],
    }
    assert parse_scenario(data, "t.toml").wrist_joints == (5, 6, 7)
    with pytest.raises(ScenarioError, match="wrist_joints must be three distinct joint numbers"):
        parse_scenario({**data, "wrist_joints": [5, 5, 7]}, "t.toml")
    with pytest.raises(ScenarioError, match="wrist_joints \\[6, 7, 8\\] name a joint beyond the robot's 7"):
        _ = parse_scenario({**data, "wrist_joints": [6, 7, 8]}, "t.toml").wrist_joints


@pytest.mark.parametrize("robot, wrist", [("ur5e", 5), ("panda", 5)])
def test_signed_singular_distance_changes_sign_through_a_wrist_singularity(robot, wrist):
    """Through the UR5e's wrist singularity (q5 = 0: axes 4 and 6 parallel) the signed distance of the pose task
    changes sign once; so it does for the Panda at its maximum extension (q4 = -0.467 rad, Franka's figure)
    turning joint 5 through 0, a singularity of its 6 x 7 Jacobian; sigma_min is 0 only there."""
    from plant.robot import load_robot

    arm = load_robot(robot)
    q0 = (
        np.radians([10, -60, 80, -110, 25, 30])
        if robot == "ur5e"
        else np.array([0.3, 0.4, -0.2, -0.467002423653011, 0.25, 1.2, 0.3])
    )
    q = np.repeat(q0[None], 41, axis=0)
    q[:, wrist - 1] = np.linspace(0.25, -0.25, 41)  # the middle wrist joint through 0
    hist = singular_history(arm, "pose", q, np.zeros_like(q), np.zeros_like(q))
    sides = np.sign(np.delete(hist.distance, 20))
    assert np.all(sides[:20] == sides[0]) and np.all(sides[20:] == -sides[0])
    assert abs(hist.distance[20]) < 1e-12 and np.all(np.abs(np.delete(hist.distance, 20)) > 1e-5)


def test_unknown_robot_names_the_scenario_file():
    import dataclasses

    sc = dataclasses.replace(load_scenario("puma-exp2"), robot_name="puma561")
    with pytest.raises(ScenarioError, match=r"puma-exp2.toml: robot = 'puma561': no built-in robot 'puma561'"):
        sc.initial_state()


def test_a_robot_file_is_found_next_to_the_scenario_file(tmp_path, monkeypatch):
    """robot = "arm.toml" means the file beside the scenario, wherever the command runs."""
    from importlib import resources

    from plant.robot import ROBOTS_DIR

    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "arm.toml").write_text((ROBOTS_DIR / "two_link.toml").read_text().replace("TwoLinkArm", "MyArm"))
    text = resources.files("drrac_ctrl").joinpath("scenarios", "two-link-outside.toml").read_text()
    (folder / "scn.toml").write_text(text.replace('robot = "two_link"', 'robot = "arm.toml"'))
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    sc = load_scenario(folder / "scn.toml")
    assert sc.robot.name == "MyArm" and sc.robot.n == 2


def test_runs_end_at_the_first_sample_instant_at_or_after_the_stop_time():
    sc = load_scenario("puma-exp2")  # Ts = 3 ms
    assert sc.end_time() == pytest.approx(2667 * 0.003, abs=1e-12)  # 8 s = 2666.67 periods: up to 8.001 s
    assert sc.end_time(10.0) == pytest.approx(3334 * 0.003, abs=1e-12)  # 10.002 s, not 9.999 s
    assert sc.end_time(2.373) == pytest.approx(2.373, abs=1e-12)  # 791 periods, though 2.373 / 0.003 > 791
    assert sc.end_time(0.001) == pytest.approx(0.003, abs=1e-12)  # at least one period
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="stop time must be a finite number > 0 s"):
            sc.end_time(bad)
    r = run_scenario(sc, "DRRAC", stop_time=0.01)
    assert len(r.result) == 5 and r.result["time"][-1] == pytest.approx(0.012, abs=1e-12)
    assert r.summary().t_end == pytest.approx(0.012, abs=1e-12)


def test_unknown_scenario_suggests_close_names():
    with pytest.raises(ScenarioError, match="did you mean puma-exp2"):
        load_scenario("puma-exp-2")


def test_path_setpoints_run_through_the_setpoint_source():
    """A minimum-jerk line is fed by the setpoint component; the arm tracks it with the feed-forward terms."""
    sc = load_scenario("puma-exp1")
    import dataclasses

    target = [-0.05, 0.3, 0.75]  # a reachable point away from the cylinder
    sc = dataclasses.replace(
        sc, setpoint={"kind": "min_jerk", "target": target, "duration": 1.0}, controller={**sc.controller, "v_max": 0.0}
    )
    r = run_scenario(sc, "DRRAC", stop_time=1.5)
    res = r.result
    assert columns(res, "controller.r")[-1] == pytest.approx(target, abs=1e-4)
    # While tracking, the error stays far below the path length (0.16 m): a* carries a_d and v_d.
    assert np.max(res["controller.pos_err"]) < 5e-3


@pytest.mark.parametrize("kind", ["line", "min_jerk"])
def test_schedule_derivatives_are_consistent(kind):
    """v_d and a_d are the time derivatives of r_d (central differences), and the path ends at rest on target."""
    from drrac_ctrl.schedule import Schedule

    s = Schedule(kind, target=[0.3, -0.2, 0.9], start=[0.1, 0.2, 0.8], t0=0.5, duration=2.0)
    h = 1e-5
    for t in (0.7, 1.3, 2.2):
        np.testing.assert_allclose(s.at(t).v, (s.at(t + h).r - s.at(t - h).r) / (2 * h), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(s.at(t).a, (s.at(t + h).v - s.at(t - h).v) / (2 * h), rtol=1e-5, atol=1e-7)
    assert np.all(s.at(0.0).r == [0.1, 0.2, 0.8]) and np.all(s.at(3.0).r == [0.3, -0.2, 0.9])
    assert np.all(s.at(3.0).v == 0.0)
    if kind == "min_jerk":  # starts and ends with zero velocity and acceleration
        for t in (0.5, 2.5):
            assert np.allclose(s.at(t).v, 0.0) and np.allclose(s.at(t).a, 0.0)
        np.testing.assert_allclose(np.linalg.norm(s.at(1.5).v), 1.875 * np.linalg.norm([0.2, -0.4, 0.1]) / 2.0)
