"""Inverse kinematics: numeric for any robot; closed forms for PUMA-type arms and the planar two-link arm.

:func:`numeric_ik` (damped least squares from a seed, the seed choosing the branch) puts the controlled point
of any robot at a position, and optionally the tool frame at an orientation. The closed forms below solve
the PUMA-type wrist centre (joints 1-3) and wrist (4-6), and the planar two-link tip, by branch name.

PUMA geometry, from the description's DH rows (standard DH, alpha = 90, 0, -90, 90, -90, 0 deg,
a1 = d2 = 0, a4 = a5 = a6 = d5 = 0, so frames 4, 5 and 6 share the wrist centre). With
q23 = q2 + q3 the wrist centre is

    p = (r c1 + d3 s1,  r s1 - d3 c1,  d1 + h),
    r = a2 c2 + a3 c23 - d4 s23,   h = a2 s2 + a3 s23 + d4 c23,

i.e. in the vertical arm plane (horizontal axis x1 = (c1, s1, 0), vertical z0) the shoulder-elbow link
has length a2 and the forearm, from the elbow to the wrist centre, length L3 = sqrt(a3^2 + d4^2) at
angle phi3 = q3 + atan2(d4, a3) to the upper arm; the arm plane is offset by d3 along the shoulder
axis z1 = (s1, -c1, 0).

Branch names (geometric meaning):

* arm "righty": r > 0, the wrist centre lies ahead of the shoulder along x1, so that, looking along
  the horizontal reach direction, the d3 offset is on the right, as for a human right arm; "lefty":
  r < 0, the wrist centre lies behind the shoulder along x1 and the offset is on the left.
* elbow "up": the elbow lies above the line from the shoulder to the wrist centre (in the arm plane,
  measured looking along the reach direction); "down": below it. Equivalently sign(r) sin(phi3) < 0
  for "up".

The upright pose q = (180, 90, -90, 0, 0, 0) deg puts the wrist centre at (-a3, d3, d1 + a2 + d4), with
r = a3 > 0 and phi3 = atan2(d4, a3) - 90 deg < 0: it is ("righty", "up").

Two-link arm (alpha = 0, d = 0): elbow = +1 is the solution with q2 > 0 (link 2 turned counter-clockwise
from link 1 about +z, so that, seen from +z and facing from the base to the tip, the elbow is on the
right), elbow = -1 the one with q2 < 0.
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import jacobian, link_frames, tool_pose
from .robot import Robot

ARMS = ("righty", "lefty")
ELBOWS = ("up", "down")
_PUMA_ALPHA_DEG = (90.0, 0.0, -90.0, 90.0, -90.0, 0.0)
_TOL = 1e-12  # relative slack at the reach limits, so that boundary points are accepted
_MAX_STEP = 0.2  # rad: the largest joint step of numeric_ik


def _wrap(angle: float) -> float:
    """Angle in (-pi, pi]."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


def is_puma_type(robot: Robot) -> bool:
    """Whether the robot has the PUMA geometry of the closed forms (module docstring): six standard-DH joints,
    a spherical wrist, and an offset d3 making the unreachable cylinder about the base z-axis."""
    if robot.n != 6 or robot.convention != "standard":
        return False
    L = robot.links
    alphas = tuple(round(math.degrees(link.alpha), 9) for link in L)
    return alphas == _PUMA_ALPHA_DEG and L[0].a == L[1].d == L[3].a == L[4].a == L[5].a == L[4].d == 0.0


def is_planar_two_link(robot: Robot) -> bool:
    """Whether the robot is a planar two-link arm (2 joints, alpha = d = 0, no tool offset), as two_link_ik needs."""
    return robot.n == 2 and all(link.alpha == 0.0 and link.d == 0.0 for link in robot.links) and not np.any(robot.tool)


def _check_puma(robot: Robot) -> None:
    if not is_puma_type(robot):
        raise ValueError(
            f"robot {robot.name!r} does not have the PUMA geometry (6 joints, alpha = {_PUMA_ALPHA_DEG} deg, "
            "a1 = d2 = a4 = a5 = a6 = d5 = 0) needed by the closed-form inverse kinematics"
        )


def _puma_dims(robot: Robot) -> tuple[float, float, float, float, float]:
    _check_puma(robot)
    L = robot.links
    return L[0].d, L[1].a, L[2].a, L[2].d, L[3].d  # d1, a2, a3, d3, d4


def puma_wrist_centre(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Base-frame position (3,) [m] of the wrist centre (origin of frame 4, = frames 5 and 6) of the PUMA-type
    ``robot`` at joint angles ``q`` [rad]; only q1..q3 matter. Raises ValueError for another geometry."""
    _check_puma(robot)
    q = np.asarray(q, dtype=float)
    return link_frames(robot, np.concatenate([q[:3], np.zeros(3)]))[4, :3, 3]


def puma_branch(robot: Robot, q: np.ndarray) -> tuple[str, str]:
    """The (arm, elbow) branch of the PUMA-type ``robot`` at joint angles ``q`` [rad], from q1..q3 (see the module
    docstring for the definitions). Raises ValueError for another geometry."""
    _, a2, a3, _, d4 = _puma_dims(robot)
    q1, q2, q3 = (float(v) for v in np.asarray(q, dtype=float)[:3])
    r = a2 * math.cos(q2) + a3 * math.cos(q2 + q3) - d4 * math.sin(q2 + q3)
    phi3 = q3 + math.atan2(d4, a3)
    arm = "righty" if r > 0 else "lefty"
    elbow = "up" if math.copysign(1.0, r) * math.sin(phi3) < 0 else "down"
    return arm, elbow


def puma_ik(robot: Robot, p: np.ndarray, arm: str = "righty", elbow: str = "up") -> np.ndarray:
    """Joint angles (q1, q2, q3) [rad], each in (-pi, pi], that put the wrist centre at ``p`` on the given branch.

    ``robot`` is a PUMA-type arm, ``p`` a base-frame point (3,) [m]; ``arm`` ("righty", "lefty") and ``elbow``
    ("up", "down") name the branch (module docstring). Raises ValueError for another geometry, and if p lies
    inside the cylinder of radius d3 about the base z-axis or outside the shell
    |a2 - L3| <= distance from the shoulder <= a2 + L3 in the arm plane.
    """
    if arm not in ARMS or elbow not in ELBOWS:
        raise ValueError(f"arm must be one of {ARMS} and elbow one of {ELBOWS}, got {arm!r}, {elbow!r}")
    d1, a2, a3, d3, d4 = _puma_dims(robot)
    px, py, pz = (float(v) for v in np.asarray(p, dtype=float))
    rho2 = px * px + py * py
    if rho2 < d3 * d3 * (1.0 - _TOL):
        raise ValueError(
            f"point {(px, py, pz)} lies inside the cylinder of radius d3 = {d3} m about the base z-axis "
            f"(its distance from the axis is {math.sqrt(rho2):.6g} m)"
        )
    r = math.copysign(math.sqrt(max(rho2 - d3 * d3, 0.0)), 1.0 if arm == "righty" else -1.0)
    h = pz - d1
    L3 = math.hypot(a3, d4)
    c = (r * r + h * h - a2 * a2 - L3 * L3) / (2.0 * a2 * L3)
    if abs(c) > 1.0 + _TOL:
        raise ValueError(
            f"point {(px, py, pz)} is out of reach: its distance from the shoulder in the arm plane is "
            f"{math.hypot(r, h):.6g} m, the reachable range is [{abs(a2 - L3):.6g}, {a2 + L3:.6g}] m"
        )
    # Elbow "up" needs sign(r) sin(phi3) < 0.
    phi3 = -math.copysign(1.0, r) * math.acos(min(1.0, max(-1.0, c)))
    if elbow == "down":
        phi3 = -phi3
    q1 = math.atan2(py, px) + math.atan2(d3, r)
    q2 = math.atan2(h, r) - math.atan2(L3 * math.sin(phi3), a2 + L3 * math.cos(phi3))
    q3 = phi3 - math.atan2(d4, a3)
    return np.array([_wrap(q1), _wrap(q2), _wrap(q3)])


def puma_wrist_angles(
    robot: Robot, q123: np.ndarray, R_desired: np.ndarray, flip: bool = False
) -> tuple[float, float, float]:
    """Wrist angles (q4, q5, q6) [rad] that give frame 6 of the PUMA-type ``robot`` the base-frame orientation
    ``R_desired`` (3 x 3 rotation matrix), the arm at ``q123`` = (q1, q2, q3) [rad] (further entries are ignored).

    With R36 = R3^T R_desired and the PUMA wrist, R36 = Rz(q4) Ry(-q5) Rz(q6). flip=False returns the
    solution with q5 >= 0, flip=True the other one, (q4 + pi, -q5, q6 + pi). At the wrist singularity
    q5 = 0 only q4 + q6 is defined; q4 = 0 (flip=False) is chosen.
    """
    _check_puma(robot)
    q123 = np.asarray(q123, dtype=float)[:3]
    R3 = link_frames(robot, np.concatenate([q123, np.zeros(3)]))[3, :3, :3]
    R = R3.T @ np.asarray(R_desired, dtype=float)
    s5 = math.hypot(R[0, 2], R[1, 2])
    q5 = math.atan2(s5, R[2, 2])
    if s5 > 1e-12:
        q4 = math.atan2(-R[1, 2], -R[0, 2])
        q6 = math.atan2(-R[2, 1], R[2, 0])
    elif R[2, 2] > 0:  # q5 = 0: R36 = Rz(q4 + q6)
        q4, q6 = 0.0, math.atan2(R[1, 0], R[0, 0])
    else:  # q5 = pi: R36 = Ry(pi) Rz(q6 - q4)
        q4, q6 = 0.0, math.atan2(R[1, 0], -R[0, 0])
    if flip:
        q4, q5, q6 = q4 + math.pi, -q5, q6 + math.pi
    return _wrap(q4), _wrap(q5), _wrap(q6)


def two_link_ik(robot: Robot, p: np.ndarray, elbow: int = +1) -> np.ndarray:
    """Joint angles (q1, q2) [rad] in (-pi, pi] that put the tip of the planar two-link ``robot`` at ``p`` = (x, y)
    [m] (further entries are ignored).

    elbow = +1 gives q2 >= 0, elbow = -1 gives q2 <= 0. Raises ValueError if |p| is outside
    [|l1 - l2|, l1 + l2], and for a robot that is not a planar two-link arm (:func:`is_planar_two_link`).
    """
    if elbow not in (1, -1):
        raise ValueError(f"elbow must be +1 or -1, got {elbow!r}")
    if not is_planar_two_link(robot):
        raise ValueError(f"robot {robot.name!r} is not a planar two-link arm (2 joints, alpha = d = 0, no tool offset)")
    l1, l2 = robot.links[0].a, robot.links[1].a
    x, y = (float(v) for v in np.asarray(p, dtype=float)[:2])
    c = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if abs(c) > 1.0 + _TOL:
        raise ValueError(
            f"point {(x, y)} is out of reach: its distance from the base is {math.hypot(x, y):.6g} m, "
            f"the reachable range is [{abs(l1 - l2):.6g}, {l1 + l2:.6g}] m"
        )
    q2 = elbow * math.acos(min(1.0, max(-1.0, c)))
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return np.array([_wrap(q1), _wrap(q2)])


def joint_limit_centre(robot: Robot) -> np.ndarray:
    """The middle of each joint's range (n,) [rad] of ``robot`` (its ``qlim``): :func:`numeric_ik`'s default seed."""
    return np.array([0.5 * (link.qlim[0] + link.qlim[1]) for link in robot.links])


def numeric_ik(
    robot: Robot,
    position: np.ndarray,
    orientation: np.ndarray | None = None,
    seed: np.ndarray | None = None,
    *,
    tol: float = 1e-10,
    max_iter: int = 500,
) -> np.ndarray:
    """Joint angles (n,) [rad] that put the controlled point of ``robot`` (any arm) at ``position`` (and the tool
    frame at ``orientation``).

    ``position`` holds the first k base-frame coordinates (k = 2 for a planar arm, else 3); ``orientation`` is a
    3 x 3 rotation matrix of the tool frame in the base frame, or None for a position alone. Damped least
    squares (Levenberg-Marquardt) from ``seed`` (default :func:`joint_limit_centre`): each step solves
    (J J^T + lambda^2 I) y = e, dq = J^T y, for the error e = [position error; rotation vector of R_d R^T], with
    lambda halved after a step that reduces |e| and quadrupled (the step refused) after one that does not, so
    it is a Gauss-Newton step near a solution and a short gradient step far from one, and no joint moves more
    than 0.2 rad a step. It converges to the solution the seed leads to: the seed chooses the branch (elbow up
    or down, wrist flipped or not) and, for a redundant arm or a position alone, the self-motion. Each angle is
    returned within pi of the seed.

    Raises ValueError when |e| does not fall below ``tol`` (m, rad) within ``max_iter`` steps (refused ones
    included): a point out of reach, or a seed from which the iteration stalls in a local minimum; the message
    gives the closest error reached.
    """
    position = np.asarray(position, dtype=float)
    k = position.size
    if k not in (2, 3) or not np.all(np.isfinite(position)):
        raise ValueError(f"position must be 2 or 3 finite coordinates, got {position!r}")
    R_d = None if orientation is None else np.asarray(orientation, dtype=float)
    if R_d is not None and (
        R_d.shape != (3, 3) or not np.allclose(R_d @ R_d.T, np.eye(3), atol=1e-9) or np.linalg.det(R_d) < 0
    ):
        raise ValueError("orientation must be a 3 x 3 rotation matrix")
    q0 = joint_limit_centre(robot) if seed is None else np.asarray(seed, dtype=float)
    if q0.shape != (robot.n,) or not np.all(np.isfinite(q0)):
        raise ValueError(f"seed must be {robot.n} finite joint angles [rad], got {seed!r}")
    rows = list(range(k)) + ([3, 4, 5] if R_d is not None else [])
    from scipy.spatial.transform import Rotation  # here: importing it costs a quarter of a second

    def error(q: np.ndarray) -> np.ndarray:
        T = tool_pose(robot, q)
        e = position - T[:k, 3]
        if R_d is None:
            return e
        return np.concatenate([e, Rotation.from_matrix(R_d @ T[:3, :3].T).as_rotvec()])

    q, e, lam = q0.copy(), error(q0), 1e-2
    for _ in range(max_iter):
        if np.linalg.norm(e) < tol:
            return q0 + _wrap_array(q - q0)
        J = jacobian(robot, q)[rows]
        dq = J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(len(rows)), e)
        dq *= min(1.0, _MAX_STEP / np.max(np.abs(dq)))  # stay in the seed's basin: no jumps onto another branch
        e_new = error(q + dq)
        if np.linalg.norm(e_new) < np.linalg.norm(e):
            q, e, lam = q + dq, e_new, max(0.5 * lam, 1e-12)
        else:
            lam *= 4.0
            if lam > 1e6:  # no step reduces the error: a minimum short of the target
                break
    what = "position" if R_d is None else "pose"
    raise ValueError(
        f"no joint angles found that put robot {robot.name!r} at the {what} {position.tolist()} from the "
        f"seed {np.round(q0, 6).tolist()} rad: the closest reached is {np.linalg.norm(e):.3g} (m, rad) "
        "away (out of reach, or give another seed)"
    )


def _wrap_array(angles: np.ndarray) -> np.ndarray:
    """Each angle in (-pi, pi]."""
    return np.pi - (np.pi - angles) % (2.0 * np.pi)
