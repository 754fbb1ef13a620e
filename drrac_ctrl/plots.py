"""Figures in the manner of the paper's (PNG, matplotlib Agg), the schemes side by side.

* ``two-link`` (Figs. 3, 4, 5): positional error, v2^T q''* and v2^T q' against time;
* ``position`` (Figs. 6-9): positional error (and the orientation error of a pose task) and sigma_min, the
  smallest singular value of the task Jacobian, against time, and the path of the controlled point seen from
  above, its singular samples marked; for a PUMA-type arm with the singular circle of radius d3 (the boundary
  of the unreachable cylinder);
* ``wrist`` (Fig. 10): the angles of the scenario's three wrist joints (q4, q5, q6 for the PUMA) and the
  speeds of the outer two (joints 4 and 6) against time.

Each row of time panels shares its y axis across the schemes and all share one time axis (0 to the end of
the longest run), so that the schemes compare at a glance; a run that diverged is marked where it stopped. The
positional error goes on a log axis when a final error is below 1 % of the largest error (else it would not show).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from plant.ik import is_puma_type  # noqa: E402

from .results import columns  # noqa: E402
from .scenario import RunResult, Scenario  # noqa: E402
from .summary import singular_history  # noqa: E402

_COLORS = {"RAC": "tab:gray", "DARAC": "tab:red", "DRRAC": "tab:blue", "VRRAC": "tab:purple"}
_WRIST_STYLES = (("-", "tab:blue"), ("--", "tab:orange"), ("-.", "tab:green"))
_SINGULAR = {"color": "0.35", "ls": ":", "lw": 1.2}
_STOPPED = {"color": "k", "ls": "--", "lw": 1}
_V2 = (
    "v2: the degenerate joint-space direction, along which joint motion cannot move the tool at the singular\n"
    "configuration (the right singular vector of the Jacobian's smallest singular value)"
)

Series = tuple[np.ndarray, str, str, str | None]  # values, line style, colour, legend label


def _rows(scenario: Scenario, run: RunResult) -> list[tuple[str, str, list[Series]]]:
    """The time panels of one run, top to bottom: (title in words, y label, curves)."""
    res = run.result
    q, qd = columns(res, "plant.q"), columns(res, "plant.qd")
    color = _COLORS.get(run.scheme, "k")
    if scenario.plot == "wrist":
        joints = list(zip(scenario.wrist_joints, _WRIST_STYLES))
        outer = joints[::2]
        return [
            (
                "wrist joint angles",
                "joint angle [deg]",
                [(np.degrees(q[:, j - 1]), ls, c, f"$q_{j}$") for j, (ls, c) in joints],
            ),
            (
                f"speeds of wrist joints {outer[0][0]} and {outer[1][0]}",
                "joint speed [rad/s]",
                [(qd[:, j - 1], ls, c, rf"$\dot q_{j}$") for j, (ls, c) in outer],
            ),
        ]
    rows = [
        (
            "positional error (distance to the target)",
            "positional error [m]",
            [(res["controller.pos_err"], "-", color, None)],
        )
    ]
    if scenario.plot == "position":
        if any(r >= 3 for r in scenario.robot.task_rows(scenario.task)):
            rows.append(
                (
                    "orientation error (rotation angle to the target)",
                    "orientation error [deg]",
                    [(np.degrees(res["controller.ori_err"]), "-", color, None)],
                )
            )
        rows.append(
            (
                "smallest singular value of the task Jacobian",
                r"$\sigma_{min}$",
                [(res["controller.sigma_min"], "-", color, None)],
            )
        )
    if scenario.plot == "two-link":
        hist = singular_history(scenario.robot, scenario.task, q, qd, columns(res, "controller.qdd_cmd"))
        rows += [
            ("commanded acceleration along v2", r"$v_2^T\ddot q^*$ [rad/s$^2$]", [(hist.v_qdd, "-", color, None)]),
            ("joint velocity along v2", r"$v_2^T\dot q$ [rad/s]", [(hist.v_qd, "-", color, None)]),
        ]
    return rows


def _top_view(ax, scenario: Scenario, runs: list[RunResult]) -> None:
    """The paths of the controlled point seen from above, their singular samples (sigma_min below the scenario's
    threshold) marked, the start and the target; for a PUMA-type arm the whole singular circle of radius d3."""
    r0 = columns(runs[0].result, "controller.r")[0, :2]
    target = scenario.schedule(columns(runs[0].result, "plant.q")[0], scenario.robot).target[:2]
    pts = [r0[None], target[None]]
    if is_puma_type(scenario.robot):
        d3 = abs(scenario.robot.links[2].d)
        phi = np.linspace(0.0, 2.0 * np.pi, 721)
        circle = d3 * np.column_stack([np.cos(phi), np.sin(phi)])
        ax.plot(*circle.T, color="0.4", lw=1, ls="--", label=f"singular circle, radius d3 = {d3:g} m")
        pts.append(circle)
    singular = False
    for run in runs:
        path = columns(run.result, "controller.r")[:, :2]
        color = _COLORS.get(run.scheme, "k")
        ax.plot(*path.T, color=color, lw=1.2, label=f"controlled point, {run.scheme}")
        near = run.result["controller.sigma_min"] < scenario.singular_threshold
        ax.plot(*path[near].T, ".", color=color, ms=3)
        singular |= bool(near.any())
        pts.append(path)
    if singular:
        ax.plot([], [], ".", color="0.3", ms=3, label=rf"$\sigma_{{min}}$ < {scenario.singular_threshold:g} (singular)")
    ax.plot(*r0, "o", color="k", ms=5, label="start")
    ax.plot(*target, "x", color="k", ms=8, mew=2, label="target")
    ax.plot(0.0, 0.0, "+", color="0.4", ms=8, label="base z-axis")
    pts = np.vstack(pts + [np.zeros((1, 2))])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.08 * max(hi - lo) + 0.01
    ax.set(
        xlim=(lo[0] - pad, hi[0] + pad),
        ylim=(lo[1] - pad, hi[1] + pad),
        aspect="equal",
        xlabel="x [m]",
        ylabel="y [m]",
        title="controlled point seen from above",
    )
    ax.grid(True, lw=0.3)
    # Beside the axes: inside, the singular circle leaves no place where the legend hides nothing.
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.03, 1.0), borderaxespad=0.0, frameon=False)


def plot_runs(scenario: Scenario, runs: list[RunResult], path: str | Path) -> Path:
    """Draw the scenario's figure for these runs (one column per scheme) into ``path`` (PNG)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [_rows(scenario, run) for run in runs]
    nrows, ncols = len(rows[0]), len(runs)
    top = scenario.plot == "position"
    height = {"two-link": 2.4, "position": 2.6, "wrist": 2.8}[scenario.plot]
    fig = plt.figure(figsize=(5.2 * ncols, height * nrows + 4.2 * top + 1.3), layout="constrained")
    fig.get_layout_engine().set(wspace=0.04)  # room between the columns' time-tick labels
    grid = fig.add_gridspec(nrows + top, ncols, height_ratios=[1] * nrows + [1.5] * top)
    axes = np.empty((nrows, ncols), dtype=object)
    for i, j in np.ndindex(nrows, ncols):
        axes[i, j] = fig.add_subplot(
            grid[i, j], sharex=axes[0, 0] if i or j else None, sharey=axes[i, 0] if j else None
        )
    # A diverged run still gets the full time axis, so that where it stopped is visible.
    t_end = max(run.result["time"][-1] for run in runs)
    singular = stopped = False
    for j, run in enumerate(runs):
        t, t_singular = run.result["time"], run.summary().t_singular
        for i, (title, ylabel, curves) in enumerate(rows[j]):
            ax = axes[i, j]
            for y, ls, color, label in curves:
                ax.plot(t, y, ls, color=color, lw=1.2, label=label)
            ax.set_title(f"{run.scheme}: {title}", fontsize=10, color=_COLORS.get(run.scheme, "k"))
            if t_singular is not None:
                ax.axvline(t_singular, **_SINGULAR)
            if run.stopped:
                ax.axvline(t[-1], **_STOPPED)
                ax.axvspan(t[-1], t_end, color="0.9")
                ax.text(
                    t[-1],
                    0.96,
                    f" diverged, stopped at {t[-1]:.3g} s",
                    transform=ax.get_xaxis_transform(),
                    ha="left",
                    va="top",
                    fontsize=8,
                )
            if j == 0:
                ax.set_ylabel(ylabel)
                if curves[0][3] is not None:
                    ax.legend(fontsize=8, loc="best")
            else:
                ax.tick_params(labelleft=False)
            if i < nrows - 1:
                ax.tick_params(labelbottom=False)
            else:
                ax.set_xlabel("time [s]")
            ax.grid(True, lw=0.3)
        singular |= t_singular is not None
        stopped |= bool(run.stopped)
    axes[0, 0].set_xlim(0.0, t_end)
    if scenario.plot != "wrist":
        # Small final errors vanish on a linear axis: then a log axis, so that each scheme's final error shows.
        errors = [run.result["controller.pos_err"] for run in runs]
        if min(e[-1] for e in errors) < 0.01 * max(e.max() for e in errors):
            axes[0, 0].set_yscale("log")
            axes[0, 0].set_ylabel("positional error [m], log scale")
        else:
            axes[0, 0].set_ylim(bottom=0.0)
        for ax, e, run in zip(axes[0], errors, runs):
            ax.text(
                0.98,
                0.9,
                f"{'when stopped' if run.stopped else 'final'}: {e[-1]:.3g} m",
                transform=ax.transAxes,
                ha="right",
                va="top",
                fontsize=9,
                bbox={"facecolor": "white", "edgecolor": "0.7"},
            )
    if top:
        _top_view(fig.add_subplot(grid[nrows, :]), scenario, runs)
    handles = (
        [Line2D([], [], **_SINGULAR, label="dotted: the run first reaches the singular configuration")] * singular
        + [Patch(facecolor="0.9", edgecolor="k", ls="--", label="dashed, shaded: the run diverged and was stopped")]
        * stopped
        + [Line2D([], [], ls="none", label=_V2)] * (scenario.plot == "two-link")
    )
    if handles:
        fig.legend(handles=handles, loc="outside lower center", fontsize=9, frameon=False)
    fig.suptitle(f"{scenario.title} ({scenario.figures})" if scenario.figures else scenario.title, fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
