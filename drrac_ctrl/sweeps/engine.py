"""Running a sweep on dask.distributed: a local cluster of worker processes or an existing one, the same way.

The client builds the FMUs of the sweep's robot once (:func:`~drrac_ctrl.fmu.ensure_fmus`) and ships their
bytes to the workers in a worker plugin (:class:`FMUShipment`), so a worker on another machine needs the
drrac package but neither the client's cache nor a compiler; the cluster hands the plugin to every worker,
also to one that joins or is restarted later. Each worker writes the FMUs into its local directory once and
keeps an :class:`~drrac_ctrl.components.FMUPool` over them: one extraction per FMU, instances reused from run
to run (fmi2Reset, fmi3Reset). Every run is one task (:func:`~drrac_ctrl.sweeps.table.run_metrics`: the co-simulation
``drrac run`` does, and its summary); a task lost with its worker is run again elsewhere (the scheduler
reschedules it, up to its ``allowed-failures``; ``retries`` covers a task that raised), and a run that
raises comes back as a row with its error. Rows are appended to DIR/results.csv as runs finish, so an
interruption loses only the runs in flight and ``resume`` goes on from the table.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from distributed import WorkerPlugin

from ..components import FMUPool
from ..scenario import fmu_paths
from .spec import Run, Sweep, SweepError
from .table import (
    Column,
    ResultsCSV,
    columns,
    error_text,
    excess,
    params_row,
    run_metrics,
    target_columns,
    write_parquet,
)

RETRIES = 2  # reruns of a task that raised outside the run (run_metrics turns a failing run into a row)


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: the finished runs are in the table; ``done`` of ``total`` runs."""

    def __init__(self, done: int, total: int):
        super().__init__(f"interrupted with {done} of {total} runs in the table")
        self.done, self.total = done, total


class FMUShipment(WorkerPlugin):
    """A dask worker plugin carrying the FMU files (their bytes): on each worker it writes them into the
    worker's local directory and keeps an :class:`FMUPool` over them until the worker or plugin goes."""

    def __init__(self, paths: dict[str, Path]):
        self.files = {role: (Path(p).name, Path(p).read_bytes()) for role, p in paths.items()}
        digest = hashlib.sha1(b"".join(data for _, data in self.files.values())).hexdigest()[:12]
        self.name = f"drrac-fmus-{digest}"
        self.pool: FMUPool | None = None

    def setup(self, worker) -> None:
        folder = Path(worker.local_directory) / self.name
        folder.mkdir(parents=True, exist_ok=True)
        paths = {}
        for role, (filename, data) in self.files.items():
            paths[role] = folder / filename
            paths[role].write_bytes(data)
        self.pool = FMUPool(paths)
        for path in paths.values():
            self.pool.extracted(path)
        import control  # noqa: F401  # what every run's gain check imports on first use: here, not in a run's time

    def teardown(self, worker) -> None:
        if self.pool is not None:
            self.pool.close()


def _run_on_worker(plugin: str, run: Run) -> dict[str, Any]:
    from distributed import get_worker

    return run_metrics(run.scenario, run.scheme, get_worker().plugins[plugin].pool)


def default_workers() -> int:
    """One worker process per core this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


@contextmanager
def local_cluster(workers: int | None = None) -> Iterator[Any]:
    """The local dask cluster a sweep runs on without a scheduler: ``workers`` processes (default one per core)
    of one thread each, on this machine's loopback interface."""
    import dask
    from distributed import LocalCluster

    # The workers' statistical profiler samples the running task's stack every 10 ms: 6-10 % of a run's time.
    with (
        dask.config.set({"distributed.worker.profile.enabled": False}),
        LocalCluster(
            n_workers=workers or default_workers(),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",  # a free port: no clash with another cluster
        ) as cluster,
    ):
        yield cluster


@contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    from distributed import Client  # the one engine of both: a local cluster, or the one given

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


def _duration(seconds: float) -> str:
    s = int(round(seconds))
    return (
        f"{s // 3600} h {s % 3600 // 60:02d} min"
        if s >= 3600
        else (f"{s // 60} min {s % 60:02d} s" if s >= 60 else f"{s} s")
    )


class Progress:
    """Runs done of the total, runs per second and the time left: a bar on a terminal, else a line every
    ``every`` seconds (and at the end)."""

    def __init__(self, total: int, done: int, enabled: bool = True, every: float = 10.0, stream=None):
        self.total, self.done, self.start_done, self.every = total, done, done, every
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.t0 = self.last = time.monotonic()
        self.bar = None
        if enabled and self.stream.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="run", file=self.stream, desc="sweep", smoothing=0.1)

    def line(self) -> str:
        """The progress as one line: runs done of the total, the rate of the runs made since this bar started
        (not those resumed), the time so far and the estimated time left ("?" before the first run)."""
        elapsed = time.monotonic() - self.t0
        rate = (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0
        eta = _duration((self.total - self.done) / rate) if rate > 0 else "?"
        return f"sweep: {self.done}/{self.total} runs, {rate:.2f} runs/s, {_duration(elapsed)} so far, ETA {eta}"

    def update(self) -> None:
        """Count one more run done: advance the bar, or (enabled, no terminal) print :meth:`line` when ``every``
        seconds have passed since the last line (or the start)."""
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled and time.monotonic() - self.last >= self.every:
            self.last = time.monotonic()
            print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        """Close the bar and, if enabled, print the final :meth:`line`."""
        if self.bar is not None:
            self.bar.close()
        if self.enabled:
            print(self.line(), file=self.stream, flush=True)


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` made: every row of the table (in run order), its columns and where it is."""

    rows: list[dict[str, Any]]
    columns: list[Column]
    out: Path
    resumed: int  # rows that were in the table already
    ran: int  # runs made now

    @property
    def errors(self) -> int:
        return sum(1 for r in self.rows if r.get("error"))


def run_sweep(
    sweep: Sweep,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    fmi: int = 2,
    log: Callable[[str], None] | None = None,
) -> SweepOutcome:
    """Run every run of ``sweep`` not yet in out/results.csv, appending each row as its run ends; write
    out/results.parquet of the rows there are (also when interrupted: :class:`SweepInterrupted`) and, once every
    run has its row, rewrite results.csv in run order. A malformed request raises
    :class:`~drrac_ctrl.sweeps.spec.SweepError`.

    Parameters
    ----------
    sweep
        The parsed sweep (:func:`~drrac_ctrl.sweeps.spec.load_sweep`).
    out
        Output folder, created if need be.
    workers
        Worker processes (>= 1) of the local cluster; None: one per core. Not with ``scheduler``.
    scheduler
        Address (tcp://HOST:PORT) of an existing cluster's scheduler; None: a local cluster.
    resume
        Go on with the table in ``out``, running only the runs not in it; without it ``out`` must hold no
        results. A table with runs this sweep does not make is refused.
    progress
        Show the progress on stderr (:class:`Progress`).
    fmi
        FMI version of the FMUs, 2 or 3.
    log
        Takes the line saying how many runs run where; None: printed on stderr.
    """
    if scheduler is not None and workers is not None:
        raise SweepError("--workers sizes the local cluster; an existing cluster (--scheduler) has its own workers")
    if workers is not None and workers < 1:
        raise SweepError(f"--workers must be at least 1, got {workers}")
    say = log or (lambda text: print(text, file=sys.stderr, flush=True))
    runs = sweep.runs()
    cols = columns(sweep, runs)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = ResultsCSV(out / "results.csv", cols)
    rows: list[dict[str, Any]] = []
    if table.path.exists() and table.path.stat().st_size:
        if not resume:
            raise SweepError(
                f"{out} holds the results of a sweep already: --resume goes on with it; or choose another --out"
            )
        rows = table.read()
        ids = {run.run_id for run in runs}
        foreign = sum(1 for r in rows if r["run_id"] not in ids)
        if foreign:
            raise SweepError(
                f"{table.path} holds {foreign} runs this sweep does not make (the sweep file or its "
                "scenario changed?): use another --out, or remove those rows"
            )
    done = {r["run_id"] for r in rows}
    todo = [run for run in runs if run.run_id not in done]
    resumed = len(rows)
    where = (
        f"the cluster at {scheduler}"
        if scheduler
        else f"a local cluster of {workers or default_workers()} worker processes"
    )
    points = math.prod(len(values) for values in sweep.grid.values())
    say(
        f"{sweep.name}: {len(runs)} runs ({sweep.samples} sample(s) x {points} grid point(s) x {len(sweep.schemes)} "
        f"scheme(s)); {resumed} in {table.path} already; {len(todo)} to run on {where}"
    )
    targets: dict[int, dict[str, Any]] = {}
    for run in todo:
        if id(run.scenario) not in targets:
            targets[id(run.scenario)] = target_columns(sweep, run.scenario)
    try:
        if todo:
            bar = Progress(len(runs), resumed, progress)
            try:
                _run(todo, targets, sweep, scheduler, workers, fmi, table, rows, bar)
            finally:
                bar.close()
    finally:
        table.close()
        rows.sort(key=lambda r: r["run"])
        if rows:
            write_parquet(rows, cols, out / "results.parquet")
    if rows and len(rows) == len(runs):  # complete: the journal rewritten in run order
        tmp = out / ".results.csv.tmp"
        sorted_table = ResultsCSV(tmp, cols)
        for r in rows:
            sorted_table.append(r)
        sorted_table.close()
        os.replace(tmp, table.path)
    return SweepOutcome(rows, cols, out, resumed, len(rows) - resumed)


def _run(
    todo: list[Run],
    targets: dict[int, dict[str, Any]],
    sweep: Sweep,
    scheduler: str | None,
    workers: int | None,
    fmi: int,
    table: ResultsCSV,
    rows: list[dict[str, Any]],
    bar: Progress,
) -> None:
    from distributed import as_completed

    shipment = FMUShipment(fmu_paths(sweep.robot, fmi=fmi))
    with _client(workers, scheduler) as client:
        client.register_plugin(shipment)
        futures = {}
        try:
            for run in todo:
                future = client.submit(
                    _run_on_worker,
                    shipment.name,
                    run,
                    key=f"drrac-run-{run.index}-{run.run_id}",
                    retries=RETRIES,
                    pure=False,
                )
                futures[future] = run
            for future in as_completed(futures):
                run = futures.pop(future)
                try:
                    metrics = future.result()
                except Exception as e:  # the task itself failed (e.g. its worker died too often): still a row
                    metrics = {"error": error_text(e)}
                row = {**dict.fromkeys(table.names), **params_row(run), **targets[id(run.scenario)], **metrics}
                row["pos_err_excess"] = excess(row)
                table.append(row)
                rows.append(row)
                bar.update()
        except KeyboardInterrupt:
            client.cancel(list(futures))
            raise SweepInterrupted(len(rows), len(rows) + len(futures)) from None
        finally:
            if scheduler is not None:  # a cluster that stays: free the instances and the files
                try:
                    client.unregister_worker_plugin(shipment.name)
                except Exception:
                    pass
