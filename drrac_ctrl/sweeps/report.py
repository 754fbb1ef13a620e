"""What a sweep shows: per scheme the median and the 10th and 90th percentiles of each metric, for all runs
and for each target region; and plots of the distributions and of the final error against the target's
distance from the workspace boundary."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

# (column, label, scale): the metrics the summary gives, each over the runs that have it
METRICS: tuple[tuple[str, str, float], ...] = (
    ("passes", "passes through the singularity", 1.0),
    ("final_pos_err", "final position error [m]", 1.0),
    ("pos_err_excess", "final error beyond the least possible [m]", 1.0),
    ("final_ori_err", "final orientation error [deg]", 180.0 / math.pi),
    ("t_1cm", "time to 1 cm [s] (runs within 1 cm at the end)", 1.0),
    ("max_final_speed", "largest final joint speed [rad/s]", 1.0),
)
_REGIONS = ("inside", "on", "beyond")
_PASS_BINS = (0, 1, 2, 3, 6, 11, 21, 51, math.inf)  # the bars of the passes plot: 0, 1, 2, 3-5, ... 51+


def _finite(rows: list[dict[str, Any]], key: str, scale: float = 1.0) -> np.ndarray:
    return np.array([scale * float(r[key]) for r in rows if r.get(key) is not None and math.isfinite(float(r[key]))])


def _stat(values: np.ndarray) -> str:
    if not values.size:
        return "-"
    lo, mid, hi = np.percentile(values, [10, 50, 90])
    return f"{mid:.3g} [{lo:.3g}, {hi:.3g}]"


def _groups(rows: list[dict[str, Any]]) -> list[tuple[str, list[dict[str, Any]]]]:
    """All runs, then the runs of each target region (when there is more than one)."""
    regions = [g for g in _REGIONS if any(r.get("target_region") == g for r in rows)]
    groups = [("all runs", rows)]
    if len(regions) > 1:
        groups += [
            (
                f"targets {g} the workspace" if g != "on" else "targets on its boundary",
                [r for r in rows if r.get("target_region") == g],
            )
            for g in regions
        ]
    return groups


def summary_tables(rows: list[dict[str, Any]], schemes: tuple[str, ...], markdown: bool = False) -> str:
    """One table per group (all runs, each target region), a row per metric and a column per scheme:
    ``median [p10, p90]`` over the runs that have the metric (none: "-"), after the counts of runs, runs
    stopped early (diverged), runs that raised and runs within 1 cm of the target at the end.

    ``rows`` are the table's rows (column -> value, as :func:`~drrac_ctrl.sweeps.engine.run_sweep` gives them),
    ``schemes`` the columns in their order; ``markdown`` gives Markdown tables and the note as a paragraph
    (summary.md), else aligned plain text with the note wrapped at 100 characters."""
    out = []
    for title, group in _groups(rows):
        by = {s: [r for r in group if r["scheme"] == s] for s in schemes}
        ok = {s: [r for r in by[s] if not r.get("error")] for s in schemes}
        lines = [
            ("runs", [str(len(by[s])) for s in schemes]),
            ("stopped early (diverged)", [str(sum(bool(r.get("stopped")) for r in ok[s])) for s in schemes]),
            ("raised an error", [str(len(by[s]) - len(ok[s])) for s in schemes]),
            ("within 1 cm at the end", [str(sum(r.get("t_1cm") is not None for r in ok[s])) for s in schemes]),
        ]
        for key, label, scale in METRICS:
            cells = [_stat(_finite(ok[s], key, scale)) for s in schemes]
            if any(c != "-" for c in cells):
                lines.append((label, cells))
        header = [f"{title} ({len(group)} runs)", *schemes]
        if markdown:
            out.append("| " + " | ".join(header) + " |")
            out.append("|" + "---|" * len(header))
            out += ["| " + " | ".join([label, *cells]) + " |" for label, cells in lines]
        else:
            widths = [max(len(header[0]), *(len(label) for label, _ in lines))]
            widths += [max(len(header[i + 1]), *(len(cells[i]) for _, cells in lines)) for i in range(len(schemes))]
            out.append("  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip())
            out += [
                "  ".join([label.ljust(widths[0])] + [c.ljust(w) for c, w in zip(cells, widths[1:])]).rstrip()
                for label, cells in lines
            ]
        out.append("")
    note = (
        "Cells: median [10th, 90th percentile] over the runs of the scheme that have the figure; the least "
        "possible final error is the target's distance beyond the workspace boundary (0 for a reachable one)."
    )
    return "\n".join(out + ([note] if markdown else textwrap.wrap(note, 100)))


def plot_sweep(rows: list[dict[str, Any]], schemes: tuple[str, ...], out: Path, title: str) -> list[Path]:
    """Plot the ``rows`` of a sweep's table that did not raise and return the files written into the folder
    ``out``: out/distributions.png (final error and passes per scheme) and out/error-vs-distance.png (final
    error against the target's distance from the boundary, one panel per scheme; only when the robot has a
    model). ``schemes`` are the schemes drawn, in this order; ``title`` (the sweep's name) begins each figure's
    title."""
    from ..plots import _COLORS, plt

    color = {s: _COLORS.get(s, f"C{i + 3}") for i, s in enumerate(schemes)}
    ok = [r for r in rows if not r.get("error")]
    written = []
    fig, (ax_e, ax_p) = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
    errors = {s: _finite([r for r in ok if r["scheme"] == s], "final_pos_err") for s in schemes}
    floor = 1e-12  # errors below it (exact convergence) are drawn at it
    pooled = np.concatenate([np.maximum(e, floor) for e in errors.values()] or [np.array([1.0])])
    bins = np.logspace(math.log10(pooled.min()) - 0.1, math.log10(pooled.max()) + 0.1, 40)
    for s in schemes:
        if errors[s].size:
            ax_e.hist(np.maximum(errors[s], floor), bins=bins, histtype="step", lw=1.6, color=color[s], label=s)
    ax_e.set(
        xscale="log",
        xlabel="final position error [m]",
        ylabel="runs",
        title="final position error (below 1e-12 m drawn at 1e-12)",
    )
    ax_e.legend()
    passes = {s: _finite([r for r in ok if r["scheme"] == s], "passes") for s in schemes}
    labels = [
        str(e) if e + 1 == f else (f"{e}-{f - 1}" if f < math.inf else f"{e}+")
        for e, f in zip(_PASS_BINS[:-1], _PASS_BINS[1:])
    ]
    width = 0.8 / len(schemes)
    for i, s in enumerate(schemes):
        counts, _ = np.histogram(passes[s], bins=_PASS_BINS)
        ax_p.bar(np.arange(len(labels)) - 0.4 + (i + 0.5) * width, counts, width=width, color=color[s], label=s)
    ax_p.set_xticks(np.arange(len(labels)), labels)
    ax_p.set(xlabel="passes through the singular configuration", ylabel="runs", title="passes per run")
    ax_p.legend()
    fig.suptitle(f"{title}: {len(rows)} runs")
    written.append(out / "distributions.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    if not any(r.get("target_distance") is not None for r in ok):
        return written
    fig, axes = plt.subplots(
        1,
        len(schemes),
        figsize=(4.2 * len(schemes), 4.2),
        sharex=True,
        sharey=True,
        layout="constrained",
        squeeze=False,
    )
    d_all = _finite(ok, "target_distance")
    line = np.linspace(min(d_all.min(), 0.0), d_all.max(), 200)
    for ax, s in zip(axes[0], schemes):
        mine = [r for r in ok if r["scheme"] == s and r.get("target_distance") is not None]
        for stopped, marker, label in ((False, "o", "ran to the end"), (True, "x", "stopped early (diverged)")):
            pts = [r for r in mine if bool(r.get("stopped")) == stopped]
            ax.scatter(
                [r["target_distance"] for r in pts],
                [max(r["final_pos_err"], floor) for r in pts],
                s=12,
                marker=marker,
                color=color[s],
                alpha=0.6,
                label=label,
            )
        ax.plot(line, np.maximum(line, floor), color="k", lw=1, ls="--", label="least possible: max(d, 0)")
        ax.axvline(0.0, color="0.5", lw=0.8, ls=":")
        ax.set(yscale="log", xlabel="target's distance d beyond the workspace boundary [m]", title=s)
    axes[0][0].set_ylabel("final position error [m]")
    axes[0][0].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{title}: final error against the target's distance from the boundary (< 0: inside)")
    written.append(out / "error-vs-distance.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    return written
