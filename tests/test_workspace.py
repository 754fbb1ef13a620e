"""Workspace models against inverse kinematics and the Jacobian: a point is reachable exactly when the closed-form
inverse kinematics finds joint angles for it, and the boundary of the reachable set is where the arm is singular."""

from __future__ import annotations

import numpy as np
import pytest

from plant import jacobian, load_robot, puma_ik, tool_pose, two_link_ik
from plant.workspace import workspace

ROBOTS = {"two_link": two_link_ik, "puma560": lambda r, p: np.r_[puma_ik(r, p), 0.0, 0.0, 0.0]}  # wrist at 0


def _sigma_min(robot, q) -> float:
    rows = list(robot.task_rows("position"))
    return float(np.linalg.svd(jacobian(robot, q)[rows], compute_uv=False)[-1])


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_regions_against_inverse_kinematics(name):
    robot, ik = load_robot(name), ROBOTS[name]
    space = workspace(robot)
    rng = np.random.default_rng(7)
    for _ in range(60):
        p = space.sample("inside", rng, margin=0.01)
        q = ik(robot, p)  # reachable: raises otherwise
        assert np.allclose(tool_pose(robot, q)[: len(p), 3], p, atol=1e-9)
        assert space.distance(p) <= -0.01 and space.region(p) == "inside"
        p = space.sample("beyond", rng, margin=0.01, depth=0.3)
        with pytest.raises(ValueError, match="out of reach|inside the cylinder"):
            ik(robot, p)
        assert 0.01 <= space.distance(p) <= 0.3 + 1e-12 and space.region(p) == "beyond"


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_every_boundary_surface_is_singular(name):
    robot, ik = load_robot(name), ROBOTS[name]
    space = workspace(robot)
    rng = np.random.default_rng(3)
    for surface in space.surfaces:
        for _ in range(10):
            p = space.sample("on", rng, surfaces=(surface,))
            q = ik(robot, p)
            assert abs(space.distance(p)) < 1e-12
            assert _sigma_min(robot, q) < 1e-5, (surface, p)


def test_two_link_annulus_and_distance():
    space = workspace(load_robot("two_link"))  # l1 = 0.55, l2 = 0.45
    assert space.surfaces["outer"].radius == pytest.approx(1.0) and space.surfaces["inner"].radius == pytest.approx(0.1)
    assert space.distance([0.0, 1.2]) == pytest.approx(0.2)  # the paper's Fig. 3 target, 0.2 m out
    assert space.distance([0.0, 0.5]) == pytest.approx(-0.4)  # the paper's start
    assert space.distance([0.03, 0.04]) == pytest.approx(0.05)  # in the hole about the base
    assert space.region([0.0, 1.0]) == "on"


def test_puma_cylinder_distance_is_the_least_error_of_experiment_2():
    # README: DRRAC stops at the singular point nearest the target (-0.05, 0.05, 0.8), 0.07934 m from it
    space = workspace(load_robot("puma560"))
    assert space.distance([-0.05, 0.05, 0.8]) == pytest.approx(0.15005 - np.hypot(0.05, 0.05))
    assert space.distance([-0.05, 0.05, 0.8]) == pytest.approx(0.07934, abs=5e-6)


def test_other_arms_need_a_reach_and_get_a_ball():
    robot = load_robot("two_link")
    ball = workspace(robot, reach=0.8)
    assert list(ball.surfaces) == ["outer"] and ball.distance([0.0, 1.0]) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="reach"):
        workspace(robot, reach=-1.0)
    with pytest.raises(ValueError, match="surfaces"):
        ball.sample("on", np.random.default_rng(0), surfaces=("cylinder",))
    with pytest.raises(ValueError, match="no point beyond"):  # the hole about the base is 0.1 m across
        workspace(robot).sample("beyond", np.random.default_rng(0), margin=0.2, depth=0.3, surfaces=("inner",))
