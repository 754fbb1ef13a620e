"""What a run shows, as numbers: reaching the singular configuration, passes through it, final state.

Definitions (all evaluated at the samples t_k of a recorded run):

* signed singular distance d_k = sign(det(J V_0)) sigma_min, with J the task Jacobian (m x n) at q(t_k) and
  V_0 (n x m) the right singular vectors of the m singular values at the run's start: J V_0 is J on the
  joint directions the task used at the start (for a square J, det(J V_0) = det J det V_0, so its sign is
  that of det J; for the PUMA's position task, which joints 1-3 alone serve, that of det J_123). sigma_min
  is the controller's; det(J V_0) changes sign when the arm passes through the singular set (the elbow of the
  two-link arm flips, the middle wrist joint's angle changes sign), or when a redundant arm's null space has
  turned a quarter turn from its start direction, which self-motion of that size would need.
* the run *reaches* the singular configuration at the first t_k with |d_k| < threshold, or at the first
  t_k whose d has the other sign than at t_{k-1} (the arm went through it between two samples);
* a *pass* through it is a change of side with hysteresis: d goes from above +threshold to below
  -threshold or back (the fluctuation of Fig. 1: B -> C -> B);
* travel of a joint: its path length, the integral of |q'| dt (trapezoidal);
* time to 1 cm: the first t_k from which on the position error stays below :data:`SETTLE_ERROR` = 1 cm to
  the end of the run (none when the run ends 1 cm or more from the target).
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

import numpy as np

from plant.kinematics import jacobian
from plant.robot import Robot

from .laws import task_svd
from .results import columns

SETTLE_ERROR = 0.01  # m: the position error of the time to 1 cm


@dataclass(frozen=True)
class SingularHistory:
    """The singular direction along a run: d_k, v_m^T q' and v_m^T q''* (v_m: right singular vector of sigma_min)."""

    distance: np.ndarray  # signed singular distance d_k (see the module docstring)
    v_qd: np.ndarray  # v_m^T q' [rad/s] (the paper's v2^T q' for the two-link arm)
    v_qdd: np.ndarray  # v_m^T q''* [rad/s^2] (the paper's v2^T q'')


def singular_history(robot: Robot, task: str, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> SingularHistory:
    """d_k, v_m^T q', v_m^T q''* for each row of q [rad], qd = q' [rad/s] and qdd = q''* [rad/s^2], all (N, n).

    J is the Jacobian of ``robot`` restricted to the rows of its task named ``task`` (:meth:`Robot.task_rows`).
    """
    rows = list(robot.task_rows(task))
    m = len(rows)
    if not len(q):
        return SingularHistory(np.empty(0), np.empty(0), np.empty(0))
    J = np.array([jacobian(robot, qk)[rows] for qk in q]).reshape(len(q), m, robot.n)
    svd = task_svd(J)  # of all rows at once: numpy's calls cost more than their work on one 6 x 6 matrix
    v = svd.Vt[:, m - 1]
    V0 = svd.Vt[0, :m].T  # d's sign: det(J V0) changes sign where sigma_min crosses 0 along the run
    d = np.sign(np.linalg.det(J @ V0)) * svd.s[:, -1]
    return SingularHistory(d, np.einsum("kj,kj->k", v, qd), np.einsum("kj,kj->k", v, qdd))


@dataclass(frozen=True)
class Summary:
    """The numbers ``drrac run`` prints for one run."""

    scheme: str
    t_end: float  # s
    stopped: str | None  # why the run ended early (diverged), else None
    t_singular: float | None  # s, first reaching of the singular configuration (None: never)
    passes: int  # passes through it (changes of side with hysteresis)
    final_pos_err: float  # m
    final_ori_err: float | None  # rad (pose tasks)
    final_speeds: np.ndarray  # |q'| of each joint at the end [rad/s]
    travel: np.ndarray  # path length of each joint [rad]
    net: np.ndarray  # q(end) - q(0) of each joint [rad]
    t_1cm: float | None = None  # s, from when on the position error stays below SETTLE_ERROR (None: it does not)


def summarize(
    result: np.ndarray, robot: Robot, task: str, scheme: str, threshold: float, stopped: str | None = None
) -> Summary:
    """The :class:`Summary` of a recorded run (see the module docstring for the definitions).

    ``result`` is the run's structured array (fields ``time``, ``plant.q``, ``plant.qd``,
    ``controller.qdd_cmd``, ``controller.pos_err``, ``controller.ori_err``), ``robot`` and ``task`` (a name of
    ``robot.tasks``) give the Jacobian of :func:`singular_history`, ``scheme`` labels the summary, ``threshold``
    is the sigma_min below which the arm counts as at the singular configuration (also the hysteresis of a
    pass), and ``stopped`` says why the run ended early (None: it ran to the end).
    """
    t = result["time"]
    q, qd = columns(result, "plant.q"), columns(result, "plant.qd")
    hist = singular_history(robot, task, q, qd, columns(result, "controller.qdd_cmd"))
    d = hist.distance
    near = np.abs(d) < threshold
    crossed = np.zeros(len(d), dtype=bool)
    crossed[1:] = np.sign(d[1:]) * np.sign(d[:-1]) < 0
    hits = np.flatnonzero(near | crossed)
    passes, side = 0, 0
    for dk in d:
        if abs(dk) > threshold:
            s = 1 if dk > 0 else -1
            passes += side != 0 and s != side
            side = s
    speeds = np.abs(qd)
    travel = np.sum(0.5 * (speeds[1:] + speeds[:-1]) * np.diff(t)[:, None], axis=0) if len(t) > 1 else np.zeros(robot.n)
    pose = any(r >= 3 for r in robot.task_rows(task))
    far = np.flatnonzero(~(result["controller.pos_err"] < SETTLE_ERROR))
    settled = 0 if not far.size else far[-1] + 1  # the first row of the final stretch below SETTLE_ERROR
    return Summary(
        scheme=scheme,
        t_end=float(t[-1]),
        stopped=stopped,
        t_singular=float(t[hits[0]]) if hits.size else None,
        passes=int(passes),
        final_pos_err=float(result["controller.pos_err"][-1]),
        final_ori_err=float(result["controller.ori_err"][-1]) if pose else None,
        final_speeds=speeds[-1].copy(),
        travel=travel,
        net=q[-1] - q[0],
        t_1cm=float(t[settled]) if settled < len(t) else None,
    )


WIDTH = 100  # of the table format_summaries prints (one column per scheme, up to four schemes)


def format_summaries(summaries: list[Summary], threshold: float, travel_joints: tuple[int, ...] = ()) -> str:
    """A table of ``summaries`` (of :func:`summarize`), one column per scheme, each row saying what it measures,
    then what stopped a run early.

    Rows in words: when the smallest singular value of the task Jacobian first fell below ``threshold``
    (the one the summaries were made with; or the arm went through the singular configuration between two
    samples), the passes through it, the final errors, each joint's final speed, and the path length and net
    turn of the joints ``travel_joints`` (1-based; the wrist joints that turn against each other in
    self-motion). Lines are at most :data:`WIDTH` characters for up to four schemes.
    """
    n = len(summaries[0].final_speeds)
    lines: list[tuple[str, list[str]]] = []

    def row(label: str, cells) -> None:
        lines.append((label, [str(c) for c in cells]))

    row("run ended at [s]", [f"{s.t_end:.3f}" + (" (stopped)" if s.stopped else "") for s in summaries])
    row(
        f"first reached sigma_min < {threshold:g} [s]",
        ["never" if s.t_singular is None else f"{s.t_singular:.3f}" for s in summaries],
    )
    row("passes through the singularity", [s.passes for s in summaries])
    row("final position error [m]", [f"{s.final_pos_err:.3e}" for s in summaries])
    if summaries[0].final_ori_err is not None:
        row("final orientation error [deg]", [f"{np.degrees(s.final_ori_err):.3e}" for s in summaries])
    for j in range(n):
        row(f"final speed of joint {j + 1} [rad/s]", [f"{s.final_speeds[j]:.2e}" for s in summaries])
    for j in travel_joints:
        row(
            f"joint {j} path length / net turn [deg]",
            [f"{np.degrees(s.travel[j - 1]):.2f} / {np.degrees(s.net[j - 1]):+.2f}" for s in summaries],
        )
    header = ["", *[s.scheme for s in summaries]]
    widths = [max(len(header[0]), *(len(label) for label, _ in lines))]
    widths += [max(len(header[i + 1]), *(len(cells[i]) for _, cells in lines)) for i in range(len(summaries))]
    out = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
    out += [
        "  ".join([label.ljust(widths[0])] + [c.ljust(w) for c, w in zip(cells, widths[1:])]).rstrip()
        for label, cells in lines
    ]
    out += textwrap.wrap(
        f"sigma_min: the smallest singular value of the task Jacobian, 0 at a singular "
        "configuration (going through one between two samples counts as reaching it). A pass: "
        f"from sigma_min > {threshold:g} on one side of the singular configuration to "
        f"sigma_min > {threshold:g} on the other.",
        WIDTH,
    )
    out += [
        textwrap.fill(f"{s.scheme}: {s.stopped}", WIDTH, subsequent_indent="  ", break_on_hyphens=False)
        for s in summaries
        if s.stopped
    ]
    return "\n".join(out)
