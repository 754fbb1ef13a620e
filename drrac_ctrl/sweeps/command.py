"""``drrac sweep``: run a sweep, then print its summary per scheme and write the table, summary and plots."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

from ..cli import EXIT_INTERRUPTED, EXIT_OK, EXIT_RUN_ERRORS, _check_output
from ..summary import WIDTH
from .engine import SweepInterrupted, run_sweep
from .report import plot_sweep, summary_tables
from .spec import load_sweep


def sweep_command(
    spec: str,
    *,
    workers: int | None,
    scheduler: str | None,
    out: Path | None,
    resume: bool,
    progress: bool,
    fmi: int = 2,
) -> int:
    """``drrac sweep``: run a sweep, print its summary per scheme, write DIR/summary.md and the plots beside the
    table, and return the exit status (``SWEEP_EPILOG`` of :mod:`drrac_ctrl.cli`).

    Parameters
    ----------
    spec
        A shipped sweep's name or a sweep file's path (:func:`~drrac_ctrl.sweeps.spec.load_sweep`).
    workers
        Worker processes of the local cluster; None: one per core.
    scheduler
        Address (tcp://HOST:PORT) of an existing cluster's scheduler to run on instead; None: a local cluster.
    out
        Output folder DIR, checked to be writable before anything runs; None: results/NAME.
    resume
        Go on with the sweep whose table is in DIR, running only its missing runs; without it DIR must hold
        no results.
    progress
        Show the progress on stderr: a bar on a terminal, else a line every 10 s.
    fmi
        FMI version of the FMUs, 2 or 3.
    """
    sweep = load_sweep(spec)
    out = out if out is not None else Path("results") / sweep.name
    _check_output(out, "--out", folder=True)
    try:
        outcome = run_sweep(sweep, out, workers=workers, scheduler=scheduler, resume=resume, progress=progress, fmi=fmi)
    except SweepInterrupted as e:
        print(
            f"drrac: interrupted: {e}; they are in {out / 'results.csv'} and {out / 'results.parquet'}; "
            f"`drrac sweep {spec} --out {out} --resume` goes on",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    rows = outcome.rows
    print(textwrap.fill(f"{sweep.name}: {sweep.description}" if sweep.description else sweep.name, WIDTH))
    print(summary_tables(rows, sweep.schemes))
    (out / "summary.md").write_text(summary_tables(rows, sweep.schemes, markdown=True) + "\n")
    for path in plot_sweep(rows, sweep.schemes, out, sweep.name):
        print(f"wrote {path}")
    print(f"wrote {out / 'results.parquet'}, {out / 'results.csv'}, {out / 'summary.md'}")
    if outcome.errors:
        print(
            f"drrac: {outcome.errors} of {len(rows)} runs raised an error; column error of the table says why",
            file=sys.stderr,
        )
        return EXIT_RUN_ERRORS
    return EXIT_OK
