"""The ``drrac`` command: list and run the paper's scenarios, build the FMUs, export an SSP archive."""

from __future__ import annotations

import argparse
import math
import os
import sys
import textwrap
import warnings
from pathlib import Path

EPILOG = """\
examples:
  drrac list                                    the scenarios and what of the paper they reproduce
  drrac run puma-exp2 --plot results            DARAC and DRRAC, summary table, results/puma-exp2.png
  drrac run puma-exp3 --scheme drrac,vrrac      DRRAC beside VRRAC, the fourth scheme (README)
  drrac run puma-exp3 --scheme drrac --csv out.csv --stop-time 3
  drrac run two-link-outside --reference        numpy reference controller instead of the FMU
  drrac build --robot puma560 --out build/fmu   the controller and plant FMUs of a robot (FMI 2.0)
  drrac build --fmi 2 --fmi 3                   FMI 2.0 into build/fmu, FMI 3.0 into build/fmu/fmi3
  drrac run puma-exp1 --fmi 3                   the same run on the FMI 3.0 FMUs
  drrac export-ssp puma-exp2 exp2.ssp           SSP 1.0 archive: both FMUs, connections, parameters
  drrac gains puma-exp1                         the sampled loop of a scenario's gains, with and without delay
  drrac gains --wn 20 --ts 0.005                a critically damped design kp = wn^2, kd = 2 wn
  drrac sweep two-link-random --out results/r   200 random targets x every scheme on a local dask cluster
"""

# Exit statuses (README.md, `drrac run --help`). 2 is argparse's for a malformed command line.
EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_STOPPED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
RUN_EPILOG = f"""\
exit status:
  {EXIT_OK}    every run reached its stop time
  {EXIT_ERROR}    an error (the message says what to fix); the run in progress is lost
  {EXIT_USAGE}    a malformed command line
  {EXIT_STOPPED}    a run stopped early: a joint speed beyond the scenario's max_joint_speed (it diverged);
       the other schemes still run, and the summary says which run stopped, when and why
  {EXIT_INTERRUPTED}  interrupted (Ctrl-C): the runs that finished are summarised, written and plotted; the
       one in progress is written to its CSV (--csv) up to where it was interrupted
"""

EXIT_RUN_ERRORS = 4  # drrac sweep: some runs raised
SWEEP_EPILOG = f"""\
sweep file (TOML; README.md, Sweeps, and drrac_ctrl/sweeps/spec.py give every key):
  scenario = "two-link-outside"   schemes = [...]   samples = 200   seed = 1
  [set]     controller.v_max = 0.1                              (every run)
  [grid]    plant.friction = [true, false]                      (every combination)
  [random]  setpoint.target = {{region = ["inside", "on", "beyond"]}}   controller.kp_pos = {{uniform = [50, 150]}}

exit status:
  {EXIT_OK}    every run has its row without an error (a run that stopped early, diverged, is a result too)
  {EXIT_ERROR}    an error (the message says what to fix)
  {EXIT_USAGE}    a malformed command line
  {EXIT_RUN_ERRORS}    some runs raised an error: the column error of their rows says why
  {EXIT_INTERRUPTED}  interrupted (Ctrl-C): the finished runs are in DIR/results.csv; --resume goes on
"""


def _schemes(text: str) -> list[str]:
    from .laws import SCHEMES

    schemes = [s.strip().upper() for s in text.split(",") if s.strip()]
    bad = [s for s in schemes if s not in SCHEMES]
    if bad or not schemes:
        raise argparse.ArgumentTypeError(
            f"schemes must be a comma-separated list of {', '.join(SCHEMES)} (any case), got {text!r}"
        )
    return schemes


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0 s, got {value}")
    return value


def _kilograms(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a mass in kg, got {text!r}") from None
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite mass >= 0 kg, got {value}")
    return value


def _version() -> str:
    """The installed package's version (its metadata), or a note that it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drrac")
    except PackageNotFoundError:
        return "(not installed: pip install .)"


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``drrac``: its options and the subcommands list, run, build, export-ssp, gains and
    sweep, each with its help."""
    parser = argparse.ArgumentParser(
        prog="drrac",
        description="Damped-rate resolved-acceleration control (DRRAC) of robot arms near singularities: "
        "co-simulation of a controller FMU and a robot plant FMU, reproducing the paper's "
        "two-link simulations and PUMA 560 experiments.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"drrac {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    sub.add_parser("list", help="list the scenarios", description="List the scenarios shipped with drrac.")

    run = sub.add_parser(
        "run",
        help="run a scenario with one or more schemes",
        description="Run a scenario as a co-simulation (setpoint -> controller -> plant, Gauss-Seidel, one step "
        "per sampling period) with each scheme, and print a summary: when the arm first reaches "
        "the singular configuration, how often it passes through it, the final error and joint "
        "speeds, and how far joints 4 and 6 travelled. The FMUs are built on first use.",
        epilog=RUN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("scenario", metavar="SCENARIO", help="scenario name (see `drrac list`) or a .toml file")
    run.add_argument(
        "--scheme",
        type=_schemes,
        default=None,
        metavar="S[,S...]",
        help="schemes to run: rac, darac, drrac, vrrac (default: the scenario's, darac,drrac)",
    )
    run.add_argument(
        "--stop-time",
        type=_positive,
        default=None,
        metavar="T",
        help="simulated time in s, rounded up to a whole number of sampling periods (default: the scenario's)",
    )
    run.add_argument(
        "--plot", type=Path, default=None, metavar="DIR", help="write DIR/SCENARIO.png, the schemes side by side"
    )
    run.add_argument(
        "--csv",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the recorded variables; with several schemes FILE-SCHEME.csv each",
    )
    run.add_argument(
        "--reference", action="store_true", help="use the numpy reference controller and plant instead of the FMUs"
    )
    run.add_argument(
        "--controller", choices=("fmu", "reference"), default=None, help="controller implementation (default: fmu)"
    )
    run.add_argument(
        "--plant",
        choices=("fmu", "reference", "ideal"),
        default=None,
        help="plant: the FMU or numpy reference of the dynamics (eq. 3), or ideal computed torque "
        "q'' = q''* (eq. 5) (default: the scenario's)",
    )
    run.add_argument(
        "--fmu-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="build/find the FMUs in DIR (FMI 3.0: DIR/fmi3; default: a cache under ~/.cache/drrac)",
    )
    run.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI version of the FMUs (default: %(default)s; both give the same results)",
    )
    run.add_argument(
        "--payload",
        type=_kilograms,
        default=None,
        metavar="KG",
        help="a payload of KG kg at the tool point that the plant carries and the controller does not "
        "know (the plant's payload_mass)",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")

    build = sub.add_parser(
        "build",
        help="build the controller and plant FMUs",
        description="Build DRRAC_<robot>.fmu (controller) and <robot>.fmu (plant) for each "
        "robot: FMI 2.0 into DIR, FMI 3.0 into DIR/fmi3.",
    )
    build.add_argument(
        "--robot",
        action="append",
        metavar="NAME|FILE.toml",
        help="robot to build (repeatable; default: all built-in robots)",
    )
    build.add_argument(
        "--out", type=Path, default=Path("build/fmu"), metavar="DIR", help="output folder (default: %(default)s)"
    )
    build.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        action="append",
        help="FMI version to build (repeatable: --fmi 2 --fmi 3 builds both; default: 2)",
    )

    ssp = sub.add_parser(
        "export-ssp",
        help="write a scenario as an SSP 1.0 archive",
        description="Write the scenario's controller and plant FMUs, their connections and "
        "parameter values (resources/parameters.ssv) as an SSP 1.0 archive. "
        "FMPy's SSP simulator steps the components Jacobi-style, so its results "
        "equal `Master.run(ordering='jacobi', initial_inputs='zero')`, not `drrac run` "
        "(see drrac_ctrl/ssp.py).",
    )
    ssp.add_argument("scenario", metavar="SCENARIO", help="scenario name or .toml file (step setpoints only)")
    ssp.add_argument("file", type=Path, metavar="FILE", help="archive to write (.ssp)")
    ssp.add_argument(
        "--scheme",
        type=lambda t: _schemes(t)[0],
        default="DRRAC",
        metavar="S",
        help="scheme set in the archive (default: DRRAC)",
    )
    ssp.add_argument(
        "--stop-time",
        type=_positive,
        default=None,
        metavar="T",
        help="default experiment stop time in s, rounded up to a whole number of sampling periods "
        "(default: the scenario's)",
    )
    ssp.add_argument("--fmu-dir", type=Path, default=None, metavar="DIR", help="where to build/find the FMUs")
    gains = sub.add_parser(
        "gains",
        help="analyse the sampled control loop of a set of gains",
        description="With ideal computed torque every task axis is a double integrator under sampled PD control "
        "(zero-order hold at Ts). Print, without and with one sample of computation delay, the "
        "largest closed-loop pole radius max |z| (below 1: stable), the smallest damping ratio zeta, "
        "the natural frequency of the dominant pole, the gain margin GM in dB (how far the loop gain "
        "may rise before the loop goes unstable; negative: unstable already) and the phase margin PM "
        "in degrees, and say when the gains are too high for the sampling period. Give a scenario, "
        "or --kp/--kd (or --wn) and --ts.",
    )
    gains.add_argument(
        "scenario",
        metavar="SCENARIO",
        nargs="?",
        default=None,
        help="scenario name or .toml file whose controller gains to analyse",
    )
    gains.add_argument("--kp", type=float, default=None, help="proportional gain [1/s^2]")
    gains.add_argument("--kd", type=float, default=None, help="derivative gain [1/s]")
    gains.add_argument(
        "--wn",
        type=float,
        default=None,
        help="natural frequency [rad/s] of the critically damped design kp = wn^2, kd = 2 wn",
    )
    gains.add_argument(
        "--ts",
        type=_positive,
        default=None,
        metavar="TS",
        help="sampling period in s (default: the scenario's, else 0.003)",
    )
    _add_sweep_parser(sub)
    return parser


def _add_sweep_parser(sub) -> None:
    sweep = sub.add_parser(
        "sweep",
        help="run many variations of a scenario on a dask cluster into one table",
        description="Run a sweep file's runs (a base scenario with grids and seeded random draws of targets, "
        "starts, controller parameters and plant switches, times each scheme) as co-simulations on "
        "dask.distributed: a local cluster of one worker process per core, or an existing cluster. "
        "Writes DIR/results.csv (as runs finish) and DIR/results.parquet, one row per run with its "
        "parameters and metrics; prints the median and percentiles of the metrics per scheme "
        "(DIR/summary.md) and plots them (DIR/*.png).",
        epilog=SWEEP_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sweep.add_argument("spec", metavar="SPEC", help="sweep name (shipped: two-link-random) or a .toml file")
    sweep.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes of the local cluster (default: one per core)",
    )
    sweep.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the existing cluster whose scheduler is at ADDRESS (tcp://HOST:PORT)",
    )
    sweep.add_argument("--out", type=Path, default=None, metavar="DIR", help="output folder (default: results/NAME)")
    sweep.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of the FMUs (default: 2)")
    sweep.add_argument(
        "--resume", action="store_true", help="go on with the sweep in DIR: run only what is not in its table"
    )
    sweep.add_argument("--no-progress", action="store_true", help="no progress on stderr")


def _gain_sets(args) -> list[tuple[str, float, float, float]]:
    """(label, kp, kd, Ts) to analyse, from a scenario or from --kp/--kd/--wn/--ts."""
    from .controller import ControllerParams

    if args.scenario is not None:
        if args.kp is not None or args.kd is not None or args.wn is not None:
            raise ValueError("give either a scenario or --kp/--kd/--wn, not both")
        from .scenario import load_scenario

        sc = load_scenario(args.scenario)
        p = ControllerParams(**sc.controller)
        Ts = args.ts or p.Ts
        rows = sc.robot.task_rows(p.task)
        sets = [("position", p.kp_pos, p.kd_pos, Ts)] if any(r < 3 for r in rows) else []
        return sets + ([("orientation", p.kp_ori, p.kd_ori, Ts)] if any(r >= 3 for r in rows) else [])
    Ts = args.ts or ControllerParams.Ts
    if args.wn is not None:
        if args.kp is not None or args.kd is not None:
            raise ValueError("give either --wn or --kp and --kd, not both")
        from .gains import critically_damped

        return [("wn", *critically_damped(args.wn), Ts)]
    if args.kp is None or args.kd is None:
        raise ValueError("give a scenario, or both --kp and --kd (or --wn)")
    return [("gains", args.kp, args.kd, Ts)]


def _cmd_gains(args) -> int:
    from .gains import analyse

    sets = _gain_sets(args)
    print(
        f"{'axes':<12} {'kp':>8} {'kd':>7} {'Ts [s]':>7} {'delay':>5} {'max |z|':>8} {'zeta':>6} "
        f"{'wn [rad/s]':>10} {'GM [dB]':>7} {'PM [deg]':>8}  verdict"
    )
    for label, kp, kd, Ts in sets:
        for delay in (0, 1):
            a = analyse(kp, kd, Ts, delay)
            gm_db = 20.0 * math.log10(a.gain_margin) if a.gain_margin > 0 else -math.inf
            print(
                f"{label:<12} {kp:>8g} {kd:>7g} {Ts:>7g} {delay:>5d} {a.spectral_radius:>8.4f} {a.zeta:>6.3f} "
                f"{a.wn:>10.3g} {gm_db:>7.1f} {a.phase_margin:>8.2f}  {a.verdict}"
            )
    if args.scenario is not None:
        _print_robust_joint(args, sets)
    return EXIT_OK


def _print_robust_joint(args, sets) -> None:
    """The robust joint controller of a scenario that uses it: per joint j_i / M_ii(q) over the joint ranges
    against the stable range of the sampled loop, for the scheme given (default: each of the scenario's)."""
    from .controller import ControllerParams, joint_inertia
    from .gains import analyse_robust_joint
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    if sc.controller.get("joint_control") != "robust_independent":
        return
    gains = [(kp, kd) for _, kp, kd, _ in sets]
    Ts = sets[0][3]
    for scheme in sc.schemes:
        p = ControllerParams(scheme=scheme, **sc.controller)
        a = analyse_robust_joint(sc.robot, joint_inertia(sc.robot, p), gains, Ts, scheme)
        print(f"\nrobust joint control, {scheme}, Ts = {Ts:g} s: stable for j/m in ({a.low:.4g}, {a.high:.4g})")
        for label, _, _, low, high in a.channels:
            what = "DRRAC's rate damping q''* = -q'/Ts" if label == "rate" else label
            print(f"  {what}: ({low:.4g}, {high:.4g})")
        print(f"{'joint':>7} {'j [kg m2]':>10} {'M_ii min':>9} {'M_ii max':>9} {'j/M_ii':>15}  verdict")
        for i in range(sc.robot.n):
            ok = a.low < a.ratio_min[i] and a.ratio_max[i] < a.high
            print(
                f"{i + 1:>7} {a.j[i]:>10.4g} {a.m_min[i]:>9.4g} {a.m_max[i]:>9.4g} "
                f"{a.ratio_min[i]:>7.3f}..{a.ratio_max[i]:<6.3f}  {'ok' if ok else 'outside'}"
            )
        print(
            f"  coupled: the eigenvalues of M(q)^-1 diag(j) over the joint ranges lie in "
            f"[{a.coupled[0]:.3f}, {a.coupled[1]:.3f}]"
        )


def _cmd_list() -> int:
    from .scenario import load_scenario, scenario_names

    scenarios = [load_scenario(name) for name in scenario_names()]
    width = max(len(s.name) for s in scenarios)
    for s in scenarios:
        print(f"{s.name:<{width}}  {s.figures:<11} {s.robot_name:<9} {s.stop_time:>5g} s  {s.title}")
    return EXIT_OK


class _Progress:
    """A tqdm bar on stderr for one run (only on a terminal, and only for runs of more than 500 steps)."""

    def __init__(self, label: str, enabled: bool):
        self.label, self.enabled, self.bar = label, enabled, None

    def __call__(self, k: int, n: int) -> None:
        if not self.enabled or n <= 500:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=n, desc=self.label, unit="step", file=sys.stderr, leave=False)
        self.bar.update(k - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_output(path: Path, option: str, *, folder: bool) -> None:
    """Refuse, before anything runs, an output path that could not be written: a file where a folder is
    wanted or the reverse, or a place where nothing can be created. The message names the path.

    Writing is tried (a temporary file in the folder, the file opened for appending) rather than judged
    from permission bits, which say nothing for root, read-only file systems or /proc.
    """
    import tempfile

    kind = "folder" if folder else "file"
    if path.exists() and path.is_dir() != folder:
        raise ValueError(f"{option} {path}: exists and is not a {kind}")
    where = path if path.exists() else path.absolute().parent
    while not where.exists():
        where = where.parent
    if where != path and not where.is_dir():
        raise ValueError(f"{option} {path}: cannot be created, {where} is a file, not a folder")
    try:
        if where == path and not folder:
            with path.open("a"):
                pass
        else:
            with tempfile.NamedTemporaryFile(dir=where, prefix=".drrac-write-test-"):
                pass
    except OSError as e:
        raise ValueError(f"{option} {path}: cannot write in {where} ({e.strerror or e})") from None


def _csv_targets(csv: Path | None, schemes: list[str]) -> dict[str, Path]:
    """The CSV file of each scheme: FILE itself for one scheme, FILE-SCHEME.csv for several."""
    if csv is None:
        return {}
    if len(schemes) == 1:
        return {schemes[0]: csv}
    return {s: csv.with_name(f"{csv.stem}-{s}{csv.suffix or '.csv'}") for s in schemes}


def _check_run_memory(scenario, schemes: list[str], args, plant: str | None) -> None:
    """Refuse a run whose results would not fit in memory: the finished runs are kept for the summary and
    the plot, and the run in progress holds its table twice at its end."""
    from .results import check_memory
    from .scenario import run_result_bytes, run_steps

    per_run = run_result_bytes(scenario, plant=plant, stop_time=args.stop_time)
    stop = scenario.end_time(args.stop_time)
    rows = run_steps(stop, scenario.Ts) + 1
    n = len(schemes)

    def fix(fraction: float) -> str:
        one = f", or one scheme at a time (--scheme; then {stop * fraction * (n + 1) / 2:.3g} s fits)" if n > 1 else ""
        return f"use --stop-time {stop * fraction:.3g} or less{one}"

    check_memory(
        (n + 1) * per_run,
        f"the results of {n} run{'s' * (n > 1)} of {scenario.name} to {stop:g} s "
        f"({rows} rows of {per_run // (8 * rows)} numbers each)",
        fix,
    )


def _cmd_run(args) -> int:
    from .master import SimulationInterrupted
    from .results import write_csv
    from .scenario import load_scenario, run_scenario
    from .summary import WIDTH, format_summaries

    scenario = load_scenario(args.scenario)
    if args.payload is not None:
        scenario = scenario.with_plant(payload_mass=args.payload)
    schemes = args.scheme or list(scenario.schemes)
    controller = args.controller or ("reference" if args.reference else "fmu")
    plant = args.plant or ("reference" if args.reference and scenario.default_plant() == "fmu" else None)
    csv_targets = _csv_targets(args.csv, schemes)
    for target in csv_targets.values():
        _check_output(target, "--csv", folder=False)
    if args.plot is not None:
        _check_output(args.plot, "--plot", folder=True)
        _check_output(args.plot / f"{scenario.name}.png", "--plot", folder=False)
    if args.fmu_dir is not None and "fmu" in (controller, plant or scenario.default_plant()):
        _check_output(args.fmu_dir, "--fmu-dir", folder=True)
    _check_run_memory(scenario, schemes, args, plant)

    runs, interrupted = [], None
    for scheme in schemes:
        progress = _Progress(f"{scenario.name} {scheme}", not args.no_progress and sys.stderr.isatty())
        try:
            run = run_scenario(
                scenario,
                scheme,
                controller=controller,
                plant=plant,
                stop_time=args.stop_time,
                fmu_dir=args.fmu_dir,
                progress=progress,
                fmi=args.fmi,
            )
        except KeyboardInterrupt as e:  # keep what is complete: the finished runs, and this one's rows so far
            interrupted = f"drrac: interrupted in {scheme}"
            if isinstance(e, SimulationInterrupted):
                interrupted += f" at t = {e.time:.6g} s"
                if scheme in csv_targets and len(e.result):
                    write_csv(e.result, csv_targets[scheme], e.units)
                    interrupted += f"; its {len(e.result)} rows so far are in {csv_targets[scheme]}"
                elif len(e.result):
                    interrupted += f"; its {len(e.result)} rows so far are not kept without --csv"
            break
        finally:
            progress.close()
        runs.append(run)
        if scheme in csv_targets:
            print(f"wrote {write_csv(run.result, csv_targets[scheme], run.units)}")
    if runs:
        used = f"controller {runs[0].controller}, plant {runs[0].plant}"
        if "fmu" in (runs[0].controller, runs[0].plant):
            used += f" (FMI {args.fmi}.0)"
        figures = f" ({scenario.figures})" if scenario.figures else ""
        print(textwrap.fill(f"{scenario.name}: {scenario.title}{figures}", WIDTH))
        payload = scenario.plant_options.get("payload_mass", 0.0)
        print(f"{used}; Ts = {scenario.Ts:g} s" + (f"; payload {payload:g} kg at the tool" if payload else ""))
        wrist = scenario.wrist_joints
        print(format_summaries([run.summary() for run in runs], scenario.singular_threshold, wrist[::2]))
        if args.plot is not None:
            from .plots import plot_runs

            print(f"wrote {plot_runs(scenario, runs, args.plot / f'{scenario.name}.png')}")
    if interrupted is not None:
        done = ", ".join(run.scheme for run in runs)
        print(interrupted + (f"; finished: {done}" if done else ""), file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_STOPPED if any(run.stopped for run in runs) else EXIT_OK


def _cmd_build(args) -> int:
    import plant

    from .fmu import build_fmus

    _check_output(args.out, "--out", folder=True)
    for fmi in dict.fromkeys(args.fmi or [2]):
        for fmus in build_fmus(args.robot or plant.builtin_robots(), args.out, fmi=fmi).values():
            for path in fmus.values():
                print(path)
    return EXIT_OK


def _cmd_export_ssp(args) -> int:
    from .scenario import load_scenario
    from .ssp import export_ssp

    scenario = load_scenario(args.scenario)
    _check_output(args.file, "FILE", folder=False)
    if args.fmu_dir is not None:
        _check_output(args.fmu_dir, "--fmu-dir", folder=True)
    path = export_ssp(scenario, args.file, scheme=args.scheme, stop_time=args.stop_time, fmu_dir=args.fmu_dir)
    print(f"wrote {path}")
    if scenario.plant_model == "ideal":
        print(
            f"note: {scenario.name} runs with ideal computed torque by default; the archive holds the plant "
            "FMU (eq. 3) instead",
            file=sys.stderr,
        )
    return EXIT_OK


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings (e.g. gains too high for the sampling period) as one line on stderr."""
    print(f"drrac: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``drrac`` command: run the command line ``argv`` (the arguments after the program
    name; None: ``sys.argv[1:]``) and return its exit status (``RUN_EPILOG``, ``SWEEP_EPILOG``). A ValueError,
    RuntimeError, OSError or MemoryError is printed on stderr as one line and returned as EXIT_ERROR; a
    malformed command line exits (SystemExit) with status 2, as argparse does."""
    args = build_parser().parse_args(argv)
    warnings.showwarning = _show_warning
    try:
        if args.command == "list":
            return _cmd_list()
        if args.command == "run":
            return _cmd_run(args)
        if args.command == "build":
            return _cmd_build(args)
        if args.command == "gains":
            return _cmd_gains(args)
        if args.command == "sweep":
            from .sweeps.command import sweep_command

            return sweep_command(
                args.spec,
                workers=args.workers,
                scheduler=args.scheduler,
                out=args.out,
                resume=args.resume,
                progress=not args.no_progress,
                fmi=args.fmi,
            )
        return _cmd_export_ssp(args)
    except BrokenPipeError:  # the reader went away (`drrac run ... | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that the exit flush does not fail too
        return EXIT_ERROR
    except (ValueError, RuntimeError, OSError, MemoryError) as e:
        print(f"drrac: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:  # outside a run (building the FMUs, writing the results)
        print("drrac: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
