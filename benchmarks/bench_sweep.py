"""Throughput of drrac sweep: runs per second in one process and on dask workers.

    python -m benchmarks.bench_sweep [--samples S] [--repeat R] [--workers 1,2]

Run from the project folder. The runs are the first S samples of the shipped two-link-random sweep (every
scheme, 3 s at Ts = 5 ms, ideal computed torque), the same runs for every case; each repeat times every case
once, the cases taking turns (in an order rotated from one repeat to the next) so that they see the same load:

- serial, fresh instances: run_scenario one run after the other in this process, each loading and
  instantiating the FMU afresh (what `drrac run` does per run) - the baseline;
- serial, pooled instances: the same with an FMUPool (what a sweep worker does per run, without dask);
- sweep on W local workers: run_sweep on a local cluster of W worker processes, started for the case and
  warmed up by a sweep of one sample off the clock, so the time is the sweep's (connecting, shipping the FMUs,
  the runs, writing the table), not the cluster's start-up, which is reported beside it. No cluster is up
  while the serial cases run.

Every process computes with one BLAS thread (dask gives its workers one; here it is set too). Before timing it
checks that the sweep's rows are the serial runs' metrics, exactly. Throughput is reported as the median
[min .. max] over the repeats of runs per second, and per repeat as a ratio to the serial baseline.
The last lines say how many cores the runs kept busy (their CPU time over the sweep's time: on two cores under
other load, less than two) and what this process took, and break one run down (co-simulation, summary).
"""

from __future__ import annotations

import os

# One BLAS thread in this process too, as dask gives each worker (distributed.nanny.pre-spawn-environ): on these
# small matrices OpenBLAS's own threads gain no time but about double the CPU time of a run, taking the other core.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import logging  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.common import cpu_name, spread  # noqa: E402
from drrac_ctrl.components import FMUPool  # noqa: E402
from drrac_ctrl.fmu import ensure_fmus  # noqa: E402
from drrac_ctrl.scenario import run_scenario  # noqa: E402
from drrac_ctrl.sweeps import load_sweep  # noqa: E402
from drrac_ctrl.sweeps.engine import local_cluster, run_sweep  # noqa: E402
from drrac_ctrl.sweeps.table import run_metrics  # noqa: E402

METRICS = ("t_end", "passes", "final_pos_err", "t_singular", "t_1cm", "max_final_speed", "stop_reason")


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=20, help="samples of two-link-random (x every scheme)")
    parser.add_argument("--repeat", type=int, default=3, help="timed repeats of every case")
    parser.add_argument("--workers", default="1,2", help="local cluster sizes, comma-separated")
    args = parser.parse_args(argv)

    logging.getLogger("distributed").setLevel(logging.ERROR)  # the clusters' start and close, line by line

    sweep = dataclasses.replace(load_sweep("two-link-random"), samples=args.samples)
    runs = sweep.runs()
    sizes = [int(w) for w in args.workers.split(",")]
    print(f"{time.strftime('%Y-%m-%d')}, {cpu_name()}, {os.cpu_count()} CPUs, load average {_load()}")
    print(
        f"{len(runs)} runs ({args.samples} samples of two-link-random x {len(sweep.schemes)} schemes), "
        f"{args.repeat} repeats, cases interleaved"
    )
    pool = FMUPool(ensure_fmus(sweep.robot))
    warm_up = dataclasses.replace(sweep, samples=1)
    out = Path(tempfile.mkdtemp(prefix="drrac-bench-sweep-"))
    count = iter(range(10**6))
    started: list[float] = []
    cores: dict[int, list[tuple[float, float]]] = {w: [] for w in sizes}  # (workers', client's) CPU s per s

    def sweep_on(w: int, check: bool = False) -> float:
        """Seconds of one sweep on a fresh local cluster of w workers, started and warmed up off the clock."""
        t0 = time.perf_counter()
        with local_cluster(w) as cluster:  # the cluster drrac sweep starts
            started.append(time.perf_counter() - t0)
            address = cluster.scheduler_address
            run_sweep(warm_up, out / str(next(count)), scheduler=address, progress=False, log=lambda text: None)
            t0, cpu0 = time.perf_counter(), time.process_time()
            rows = run_sweep(
                sweep, out / str(next(count)), scheduler=address, progress=False, log=lambda text: None
            ).rows
            elapsed = time.perf_counter() - t0
            cores[w].append((sum(r["cpu_time"] for r in rows) / elapsed, (time.process_time() - cpu0) / elapsed))
        if check:
            same = all(row[k] == s.get(k) for row, s in zip(rows, serial) for k in METRICS)
            print(f"check: the sweep on {w} worker(s) gives the serial runs' metrics exactly: {same}")
        return elapsed

    def timed(fn) -> float:
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0

    serial = [run_metrics(r.scenario, r.scheme) for r in runs]
    for w in sizes:
        sweep_on(w, check=True)
    cases = {
        "serial, fresh instances": lambda: timed(lambda: [run_metrics(r.scenario, r.scheme) for r in runs]),
        "serial, pooled instances": lambda: timed(lambda: [run_metrics(r.scenario, r.scheme, pool) for r in runs]),
    }
    cases.update({f"sweep on {w} local worker(s)": (lambda w=w: sweep_on(w)) for w in sizes})
    names = list(cases)
    seconds: dict[str, list[float]] = {n: [] for n in names}
    loads = []
    for rep in range(args.repeat):
        for name in names[rep % len(names) :] + names[: rep % len(names)]:
            seconds[name].append(cases[name]())
        loads.append(os.getloadavg()[0])
    print(f"local clusters started in {spread(np.array(started), '.1f')} s (not in the times below)")
    print(f"load average (1 min) after each repeat: {', '.join(f'{x:.2f}' for x in loads)}")
    base = np.array(seconds[names[0]])
    print(f"\n{'case':<32} {'runs/s, median [min .. max]':<30} ratio to serial, fresh")
    for name in names:
        rate = len(runs) / np.array(seconds[name])
        print(f"{name:<32} {spread(rate, '.2f'):<30} {spread(base / np.array(seconds[name]), '.2f')}")
    for w in sizes:
        used = np.array(cores[w][1:])  # the timed sweeps (the first one was the check)
        print(
            f"sweep on {w} worker(s): the runs kept {spread(used[:, 0], '.2f')} cores busy, this process "
            f"(client and scheduler) {spread(used[:, 1], '.2f')}"
        )
    sc, scheme = runs[2].scenario, runs[2].scheme  # one DRRAC run, broken down in CPU time (robust to load)
    t0 = time.process_time()
    for _ in range(5):
        run = run_scenario(sc, scheme, fmu_pool=pool)
    t_run = (time.process_time() - t0) / 5
    t0 = time.process_time()
    for _ in range(5):
        run.summary()
    t_sum = (time.process_time() - t0) / 5
    print(
        f"\none pooled run of {len(run.result)} samples, CPU time: co-simulation {t_run * 1e3:.1f} ms, summary "
        f"{t_sum * 1e3:.1f} ms (drrac_ctrl.summary: a Jacobian and an SVD per sample in numpy)"
    )
    pool.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
