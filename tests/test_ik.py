"""Closed-form inverse kinematics: round trips through forward kinematics, branch geometry, errors."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from plant import jacobian, link_frames, load_robot, tool_pose
from plant.ik import (
    ARMS,
    ELBOWS,
    joint_limit_centre,
    numeric_ik,
    puma_branch,
    puma_ik,
    puma_wrist_angles,
    puma_wrist_centre,
    two_link_ik,
)

PUMA = load_robot("puma560")
TWO = load_robot("two_link")
A2, A3, D3, D4 = 0.4318, 0.0203, 0.15005, 0.4318
UPRIGHT = np.radians([180.0, 90.0, -90.0, 0.0, 0.0, 0.0])
BRANCHES = [(arm, elbow) for arm in ARMS for elbow in ELBOWS]

angles = st.floats(-np.pi, np.pi, allow_nan=False)
q123s = st.lists(angles, min_size=3, max_size=3).map(np.array)


def same_angles(a, b, atol=1e-9):
    d = (np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi
    return bool(np.all(np.abs(d) < atol))


def geometric_branch(q):
    """Branch from the frames alone: righty if the wrist centre is ahead of the shoulder along x1,
    up if the elbow (origin of frame 2) lies above the shoulder-to-wrist line in the arm plane."""
    T = link_frames(PUMA, np.concatenate([q[:3], np.zeros(3)]))
    x1, shoulder, elbow, wrist = T[1, :3, 0], T[1, :3, 3], T[2, :3, 3], T[4, :3, 3]
    ahead = (wrist - shoulder) @ x1
    u = np.sign(ahead) * x1  # horizontal reach direction
    w, e = wrist - shoulder, elbow - shoulder
    above = (e[2] * (w @ u) - w[2] * (e @ u)) > 0
    return ("righty" if ahead > 0 else "lefty"), ("up" if above else "down")


def well_inside(q, margin=1e-3):
    """Away from the shoulder (r = 0) and elbow (straight or folded forearm) singularities."""
    T = link_frames(PUMA, np.concatenate([q[:3], np.zeros(3)]))
    r = (T[4, :3, 3] - T[1, :3, 3]) @ T[1, :3, 0]
    phi3 = q[2] + math.atan2(D4, A3)
    return abs(r) > margin and abs(math.sin(phi3)) > margin


def test_upright_pose_is_righty_up():
    np.testing.assert_allclose(puma_wrist_centre(PUMA, UPRIGHT), [-A3, D3, A2 + D4], atol=1e-14)
    assert puma_branch(PUMA, UPRIGHT) == ("righty", "up") == geometric_branch(UPRIGHT)
    assert same_angles(puma_ik(PUMA, [-A3, D3, A2 + D4], "righty", "up"), UPRIGHT[:3])


@settings(max_examples=40, deadline=None)
@given(q=q123s)
def test_branch_names_match_geometry_and_ik_recovers_q(q):
    assume(well_inside(q))
    branch = puma_branch(PUMA, q)
    assert branch == geometric_branch(q)
    assert same_angles(puma_ik(PUMA, puma_wrist_centre(PUMA, q), *branch), q, atol=1e-8)


@settings(max_examples=40, deadline=None)
@given(q=q123s)
def test_ik_round_trip_on_all_branches(q):
    """Any reachable point (made by forward kinematics) is reached on each of the four branches."""
    assume(well_inside(q))
    p = puma_wrist_centre(PUMA, q)
    for arm, elbow in BRANCHES:
        sol = puma_ik(PUMA, p, arm, elbow)
        np.testing.assert_allclose(puma_wrist_centre(PUMA, sol), p, atol=1e-12)
        assert puma_branch(PUMA, sol) == (arm, elbow) == geometric_branch(sol)
        assert np.all(np.abs(sol) <= np.pi)


def test_unreachable_points_name_the_limit():
    with pytest.raises(ValueError, match=r"cylinder of radius d3 = 0.15005"):
        puma_ik(PUMA, [0.05, 0.05, 0.3])
    with pytest.raises(ValueError, match=r"\(2.0, 0.0, 0.0\) is out of reach.*0.864"):
        puma_ik(PUMA, [2.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="arm must be one of"):
        puma_ik(PUMA, [0.5, 0.2, 0.1], "left", "up")
    with pytest.raises(ValueError, match="PUMA geometry"):
        puma_ik(TWO, [0.5, 0.2, 0.1])


def _rotation(quaternion):
    w, x, y, z = np.asarray(quaternion) / np.linalg.norm(quaternion)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@settings(max_examples=40, deadline=None)
@given(q=q123s, quat=st.lists(st.floats(-1, 1), min_size=4, max_size=4))
def test_wrist_angles_reach_the_orientation_for_both_flips(q, quat):
    assume(np.linalg.norm(quat) > 0.1)
    R = _rotation(quat)
    solutions = []
    for flip in (False, True):
        q456 = puma_wrist_angles(PUMA, q, R, flip=flip)
        np.testing.assert_allclose(tool_pose(PUMA, np.concatenate([q, q456]))[:3, :3], R, atol=1e-9)
        solutions.append(q456)
    assert solutions[0][1] >= 0 and same_angles(solutions[1][1], -solutions[0][1])


def test_wrist_angles_tool_z_up_start_pose():
    """Start poses with the tool z-axis along +Z, including the wrist singularity at the upright pose."""
    assert same_angles(puma_wrist_angles(PUMA, UPRIGHT[:3], tool_pose(PUMA, UPRIGHT)[:3, :3]), [0, 0, 0])
    R = np.eye(3)
    for arm, elbow in BRANCHES:
        q123 = puma_ik(PUMA, [0.45, 0.25, 0.15], arm, elbow)
        for flip in (False, True):
            T = tool_pose(PUMA, np.concatenate([q123, puma_wrist_angles(PUMA, q123, R, flip)]))
            np.testing.assert_allclose(T[:3, :3], R, atol=1e-12)
            np.testing.assert_allclose(T[:3, 3], [0.45, 0.25, 0.15], atol=1e-12)
    Rdown = np.diag([1.0, -1.0, -1.0])  # q5 = pi at the upright pose
    q456 = puma_wrist_angles(PUMA, UPRIGHT[:3], Rdown)
    np.testing.assert_allclose(tool_pose(PUMA, np.concatenate([UPRIGHT[:3], q456]))[:3, :3], Rdown, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(q=st.lists(angles, min_size=2, max_size=2).map(np.array))
def test_two_link_round_trip_both_elbows(q):
    assume(abs(math.sin(q[1])) > 1e-4)
    p = tool_pose(TWO, q)[:2, 3]
    for elbow in (+1, -1):
        sol = two_link_ik(TWO, p, elbow)
        np.testing.assert_allclose(tool_pose(TWO, sol)[:2, 3], p, atol=1e-12)
        assert np.sign(sol[1]) == elbow
    assert same_angles(two_link_ik(TWO, p, int(np.sign(q[1]))), q, atol=1e-8)


def test_two_link_limits():
    np.testing.assert_allclose(two_link_ik(TWO, [0.0, 1.0]), [np.pi / 2, 0.0], atol=1e-7)  # paper's target B
    with pytest.raises(ValueError, match=r"out of reach.*\[0.1, 1\] m"):
        two_link_ik(TWO, [0.0, 1.01])
    with pytest.raises(ValueError, match="out of reach"):
        two_link_ik(TWO, [0.05, 0.0])
    with pytest.raises(ValueError, match="elbow must be"):
        two_link_ik(TWO, [0.5, 0.5], elbow=0)
    with pytest.raises(ValueError, match="planar two-link"):
        two_link_ik(PUMA, [0.5, 0.5])


UR5E = load_robot("ur5e")
PANDA = load_robot("panda")
ANY = {"puma": PUMA, "ur5e": UR5E, "panda": PANDA}


@settings(max_examples=30, deadline=None)
@given(
    name=st.sampled_from(sorted(ANY)),
    q=st.lists(angles, min_size=7, max_size=7).map(np.array),
    offset=st.lists(st.floats(-0.3, 0.3), min_size=7, max_size=7).map(np.array),
)
def test_numeric_ik_reaches_poses_and_positions_from_a_nearby_seed(name, q, offset):
    """A pose made by forward kinematics is reached again from a seed up to 0.3 rad per joint away (a regular
    one: at a singular pose the iteration converges only linearly along the degenerate direction)."""
    robot = ANY[name]
    q, seed = q[: robot.n], q[: robot.n] + offset[: robot.n]
    assume(np.linalg.svd(jacobian(robot, q), compute_uv=False)[-1] > 1e-3)
    T = tool_pose(robot, q)
    sol = numeric_ik(robot, T[:3, 3], T[:3, :3], seed)
    np.testing.assert_allclose(tool_pose(robot, sol), T, atol=1e-9)
    assert np.all(np.abs(sol - seed) <= np.pi)
    sol = numeric_ik(robot, T[:3, 3], seed=seed)
    np.testing.assert_allclose(tool_pose(robot, sol)[:3, 3], T[:3, 3], atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(q=q123s)
def test_numeric_ik_seed_chooses_the_closed_form_branch(q):
    """From a seed on a branch (0.05 rad off its closed-form solution), the numeric solution is the closed form's
    (away from the shoulder and elbow singularities, where two branches come closer than that)."""
    assume(well_inside(q, margin=0.05))
    p = puma_wrist_centre(PUMA, q)
    for arm, elbow in BRANCHES:
        exact = np.concatenate([puma_ik(PUMA, p, arm, elbow), [0.3, 0.8, -0.5]])  # away from q5 = 0
        T = tool_pose(PUMA, exact)
        sol = numeric_ik(PUMA, T[:3, 3], T[:3, :3], exact + 0.05)
        assert same_angles(sol, exact, atol=1e-8)
        assert puma_branch(PUMA, sol) == (arm, elbow)


def test_numeric_ik_two_link_elbow_from_the_seed():
    p = tool_pose(TWO, np.array([0.4, 1.1]))[:2, 3]
    assert same_angles(numeric_ik(TWO, p, seed=np.array([0.0, 0.5])), two_link_ik(TWO, p, +1))
    assert same_angles(numeric_ik(TWO, p, seed=np.array([1.0, -0.5])), two_link_ik(TWO, p, -1))


def test_numeric_ik_out_of_reach_says_how_close_it_came():
    """The two-link arm reaches 1 m: the target (0, 1.2) of the paper's Figs. 3-4 stays 0.2 m away."""
    with pytest.raises(ValueError, match=r"the closest reached is 0\.2 \(m, rad\) away \(out of reach"):
        numeric_ik(TWO, [0.0, 1.2], seed=np.array([1.0, 0.3]))
    with pytest.raises(ValueError, match="seed must be 7 finite joint angles"):
        numeric_ik(PANDA, [0.3, 0.0, 0.5], seed=np.zeros(6))
    with pytest.raises(ValueError, match="rotation matrix"):
        numeric_ik(PANDA, [0.3, 0.0, 0.5], 2 * np.eye(3))


def test_numeric_ik_default_seed_is_the_middle_of_the_joint_ranges():
    """The Panda's joint 4 range [-176, -4] deg and joint 6's [-1, 215] deg centre the default seed's elbow."""
    np.testing.assert_allclose(joint_limit_centre(PANDA), [0, 0, 0, -1.5708, 0, 1.8675, 0], atol=1e-12)
    T = tool_pose(PANDA, joint_limit_centre(PANDA) + 0.1)
    np.testing.assert_allclose(tool_pose(PANDA, numeric_ik(PANDA, T[:3, 3], T[:3, :3]))[:3], T[:3], atol=1e-9)
