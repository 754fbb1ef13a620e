"""Timing and reporting shared by the benchmarks: interleaved repeats, medians, spreads, ratios.

On a shared machine the absolute times drift from one second to the next. So every case of a benchmark
is timed once per repeat, the cases taking turns within the repeat (in a rotated order), and a ratio
between two cases is formed per repeat before its median is taken: both sides of a ratio saw the same
load. Absolute times are reported as the median over the repeats with their spread (min .. max).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from drrac_ctrl.components import Component
from drrac_ctrl.master import write_values


@dataclass(frozen=True)
class Options:
    repeat: int  # timed repeats of every case
    block: float  # seconds of calls per case and repeat
    quick: bool
    fmu_dir: str | None  # where the FMUs are built; None: the per-user cache of drrac_ctrl.fmu.ensure_fmus


def parse_args(description: str, argv: list[str] | None = None) -> Options:
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--repeat", type=int, default=None, help="timed repeats of every case (default 7, --quick 3)")
    parser.add_argument("--quick", action="store_true", help="fewer repeats, shorter blocks and runs (a smoke test)")
    parser.add_argument(
        "--fmu-dir",
        default=None,
        help="folder to build the FMUs into (default: the cache of drrac_ctrl.fmu.ensure_fmus)",
    )
    args = parser.parse_args(argv)
    repeat = args.repeat if args.repeat is not None else (3 if args.quick else 7)
    if repeat < 1:
        parser.error(f"--repeat must be >= 1, got {repeat}")
    return Options(repeat=repeat, block=0.03 if args.quick else 0.15, quick=args.quick, fmu_dir=args.fmu_dir)


def cpu_name() -> str:
    """The processor's model name (Linux /proc/cpuinfo), else what platform reports."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def print_environment(opts: Options) -> None:
    import fmpy

    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{time.strftime('%Y-%m-%d')}, {cpu_name()}, {os.cpu_count()} CPUs, load average {load}")
    print(f"python {platform.python_version()}, numpy {np.__version__}, fmpy {fmpy.__version__}")
    print(
        f"{opts.repeat} repeats of ~{opts.block:g} s per case, cases interleaved; "
        "times: median [min .. max] over the repeats"
    )


@dataclass(frozen=True)
class Fresh:
    """A case whose every call needs a set-up of its own, not timed: ``prepare()`` returns the callable to
    time; its ``close()``, if it has one, runs after the call, not timed either."""

    prepare: Callable[[], Callable[[], Any]]


def _seconds_per_call(fn: Callable[[], Any] | Fresh, number: int) -> float:
    if isinstance(fn, Fresh):
        total = 0.0
        for _ in range(number):
            call = fn.prepare()
            t0 = time.perf_counter()
            call()
            total += time.perf_counter() - t0
            getattr(call, "close", lambda: None)()
        return total / number
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


def measure(cases: Mapping[str, Callable[[], Any] | Fresh], repeat: int, block: float) -> dict[str, np.ndarray]:
    """Seconds per call of each case, one value per repeat.

    Each case is called ``number`` times per repeat, with ``number`` chosen from a first (warm-up) call so
    that a block lasts about ``block`` seconds.
    """
    numbers = {name: max(1, round(block / _seconds_per_call(fn, 1))) for name, fn in cases.items()}
    names = list(cases)
    times: dict[str, list[float]] = {name: [] for name in names}
    for r in range(repeat):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            times[name].append(_seconds_per_call(cases[name], numbers[name]))
    return {name: np.array(t) for name, t in times.items()}


def start(comp: Component, values: Mapping[str, Any], start_time: float = 0.0) -> None:
    """Instantiate a component, set its start values (scalar name -> value), initialise it.

    ``values`` are those a :class:`~drrac_ctrl.master.Master` holds (``Master.start_values``).
    """
    comp.instantiate(start_time)
    write_values(comp, values)
    comp.enter_initialization_mode()
    comp.exit_initialization_mode()


def spread(x: np.ndarray, fmt: str) -> str:
    """'median [min .. max]' of x."""
    return f"{np.median(x):{fmt}} [{x.min():{fmt}} .. {x.max():{fmt}}]"


@dataclass(frozen=True)
class Row:
    """One timed case: seconds per call (one value per repeat), an optional ratio text."""

    label: str
    per_call: np.ndarray
    ratio: str = ""


@dataclass
class Section:
    """A group of rows measured in one interleaved run, with the unit they are reported in (``scale``: the
    unit in seconds, inverted) and notes."""

    title: str
    unit: str = "us"
    scale: float = 1e6
    rows: list[Row] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, label: str, per_call: np.ndarray, ratio: str = "") -> None:
        self.rows.append(Row(label, per_call, ratio))


@dataclass
class Result:
    """What a benchmark prints: check lines (the cases compute the same thing) and sections of rows."""

    checks: list[str] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)


def print_result(result: Result) -> None:
    """A benchmark's own output: its checks, then each section as lines."""
    for line in result.checks:
        print(f"check: {line}")
    for s in result.sections:
        print(f"\n{s.title}: {s.unit}")
        for r in s.rows:
            print(f"  {r.label:<50} {spread(r.per_call * s.scale, '8.2f')} {s.unit}  {r.ratio}".rstrip())
        for note in s.notes:
            print(f"  => {note}")


def print_table(results: list[Result]) -> None:
    """All benchmarks' checks, then one Markdown table of every section's rows."""
    for result in results:
        for line in result.checks:
            print(f"check: {line}")
    print("\n| case | time, median [min .. max] | ratio, median [min .. max] of the per-repeat ratios |")
    print("|---|---|---|")
    for result in results:
        for s in result.sections:
            print(f"| **{s.title}** ({s.unit}) | | |")
            for r in s.rows:
                print(f"| {r.label} | {spread(r.per_call * s.scale, '.2f')} | {r.ratio} |")
    notes = [note for result in results for s in result.sections for note in s.notes]
    if notes:
        print()
        for note in notes:
            print(f"- {note}")


def speedup(candidate: np.ndarray, baseline: np.ndarray, baseline_name: str) -> str:
    """'12.3x faster than <baseline> [11.9 .. 13.0]' from the per-repeat ratios baseline / candidate."""
    r = baseline / candidate
    if np.median(r) >= 1.0:
        return f"{np.median(r):.1f}x faster than {baseline_name} [{r.min():.1f} .. {r.max():.1f}]"
    r = 1.0 / r
    return f"{np.median(r):.2f}x slower than {baseline_name} [{r.min():.2f} .. {r.max():.2f}]"


def ratio(candidate: np.ndarray, baseline: np.ndarray, baseline_name: str) -> str:
    """'1.35 x <baseline> [1.30 .. 1.41]' from the per-repeat ratios candidate / baseline."""
    r = candidate / baseline
    return f"{np.median(r):.2f} x {baseline_name} [{r.min():.2f} .. {r.max():.2f}]"


def run_one(doc: str, run: Callable[[Options], Result], argv: list[str] | None = None) -> int:
    """The command line of one benchmark module: its options (described by the first line of ``doc``, the module
    docstring), the environment, then the table of ``run`` (the module's run(opts)); ``argv`` as sys.argv[1:]."""
    opts = parse_args(doc.splitlines()[0], argv)
    print_environment(opts)
    print_result(run(opts))
    return 0
