"""The ``drrac`` command, run as a subprocess the way a user runs it."""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import zipfile
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from drrac_ctrl.results import csv_units, read_csv

ROOT = Path(__file__).resolve().parents[1]


def drrac(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [sys.executable, "-m", "drrac_ctrl.cli", *args], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    if check:
        assert proc.returncode == 0, f"drrac {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


def test_list_names_every_scenario_with_its_figures():
    out = drrac("list").stdout
    for name, figures in [
        ("two-link-outside", "Figs. 3, 4"),
        ("two-link-singular", "Fig. 5"),
        ("puma-exp1", "Figs. 6, 7"),
        ("puma-exp2", "Figs. 8, 9"),
        ("puma-exp3", "Fig. 10"),
    ]:
        line = next(line for line in out.splitlines() if line.startswith(name + " "))
        assert figures in line


@pytest.mark.slow
def test_run_writes_summary_csv_and_plot(tmp_path):
    proc = drrac(
        "run",
        "two-link-outside",
        "--scheme",
        "darac,drrac",
        "--stop-time",
        "0.6",
        "--csv",
        str(tmp_path / "out.csv"),
        "--plot",
        str(tmp_path / "plots"),
    )
    out = proc.stdout
    assert "controller fmu, plant ideal" in out
    header = next(line for line in out.splitlines() if "DARAC" in line and "DRRAC" in line)
    assert header.split() == ["DARAC", "DRRAC"]
    row = next(line for line in out.splitlines() if line.startswith("final position error [m]"))
    errors = [float(v) for v in row.split()[-2:]]
    assert errors[1] == pytest.approx(0.2, abs=1e-4)  # DRRAC at rest on the boundary, 0.2 m short
    for scheme in ("DARAC", "DRRAC"):
        res = read_csv(tmp_path / f"out-{scheme}.csv")
        assert res["time"][-1] == pytest.approx(0.6) and "controller.pos_err" in res.dtype.names
        assert res["controller.pos_err"][0] == pytest.approx(0.7)  # (0, 0.5) -> (0, 1.2)
        header = (tmp_path / f"out-{scheme}.csv").read_text().splitlines()[0].split(",")
        assert header[:2] == ["time [s]", "plant.q[1] [rad]"] and "controller.tau[2] [N.m]" in header
        units = csv_units(tmp_path / f"out-{scheme}.csv")
        assert units["controller.qdd_cmd[2]"] == "rad/s2" and units["controller.pos_err"] == "m"
        assert units["plant.qd[1]"] == "rad/s" and units["controller.sigma_min"] == "1"
    png = (tmp_path / "plots" / "two-link-outside.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    # Run again: the figure and the CSV files of the first run are overwritten, not refused.
    drrac(
        "run",
        "two-link-outside",
        "--scheme",
        "darac,drrac",
        "--stop-time",
        "0.05",
        "--csv",
        str(tmp_path / "out.csv"),
        "--plot",
        str(tmp_path / "plots"),
    )
    assert read_csv(tmp_path / "out-DRRAC.csv")["time"][-1] == pytest.approx(0.05)


@pytest.mark.slow
def test_the_plot_puts_every_scheme_side_by_side(tmp_path):
    """Four schemes: four columns, each as wide as the two of a two-scheme figure (PNG header: the width)."""
    widths = {}
    for schemes in ("darac,drrac", "rac,darac,drrac,vrrac"):
        out = tmp_path / schemes.replace(",", "-")
        proc = drrac("run", "two-link-singular", "--scheme", schemes, "--stop-time", "0.2", "--plot", str(out))
        assert "VRRAC" in proc.stdout or "vrrac" not in schemes
        png = (out / "two-link-singular.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        widths[schemes.count(",") + 1] = int.from_bytes(png[16:20], "big")
    assert widths[4] == pytest.approx(2 * widths[2], rel=0.02)


def test_run_with_reference_components():
    out = drrac("run", "puma-exp3", "--scheme", "DRRAC", "--stop-time", "0.15", "--reference").stdout
    assert "controller reference, plant reference" in out
    assert "joint 4 path length / net turn [deg]" in out


def test_a_run_that_stops_early_is_summarised_and_exits_3():
    proc = drrac("run", "two-link-outside", "--scheme", "darac,drrac", "--plant", "fmu", check=False)
    assert proc.returncode == 3, proc.stderr
    out = proc.stdout
    assert "(stopped)" in out and "DARAC: stopped at t = " in out and "plant.qd" in out
    assert "DRRAC: stopped" not in out  # the other scheme ran to its stop time


@pytest.mark.parametrize(
    "args, code, message",
    [
        (("run", "puma-exp9"), 1, "no scenario 'puma-exp9'; did you mean"),
        (("run", "missing.toml"), 1, "scenario file missing.toml does not exist"),
        (("run", "puma-exp1", "--scheme", "fast"), 2, "schemes must be a comma-separated list"),
        (("run", "puma-exp1", "--stop-time", "-1"), 2, "must be > 0 s"),
        (("frobnicate",), 2, "invalid choice"),
    ],
)
def test_errors_are_one_line_with_the_fix(args, code, message):
    proc = drrac(*args, check=False)
    assert proc.returncode == code and message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_malformed_scenario_file_is_one_line_naming_the_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\nrobot = "puma560"\nstop_time = "ten"\n[controller]\n[start]\n[setpoint]\n')
    proc = drrac("run", str(path), check=False)
    assert proc.returncode == 1
    assert proc.stderr == f"drrac: error: {path}: stop_time must be a finite number, got 'ten'\n"
    path.write_text('name = "bad"\n[controller\n')
    proc = drrac("run", str(path), check=False)
    assert proc.returncode == 1 and proc.stderr.startswith(f"drrac: error: {path}: not valid TOML: ")
    assert proc.stderr.count("\n") == 1


def test_build_writes_both_fmus(tmp_path):
    out = drrac("build", "--robot", "two_link", "--out", str(tmp_path)).stdout
    paths = {Path(line).name for line in out.split()}
    assert paths == {"DRRAC_TwoLinkArm.fmu", "TwoLinkArm.fmu"}
    for name in paths:
        with zipfile.ZipFile(tmp_path / name) as z:
            assert "modelDescription.xml" in z.namelist()


@pytest.mark.slow
def test_build_both_versions_and_run_on_either(tmp_path):
    """`drrac build --fmi 2 --fmi 3` writes FMI 3.0 beside FMI 2.0; `drrac run --fmi 3` on them writes the CSV
    of the FMI 2.0 run, byte for byte."""
    out = drrac("build", "--robot", "two_link", "--out", str(tmp_path / "fmu"), "--fmi", "2", "--fmi", "3").stdout
    assert [Path(line).relative_to(tmp_path / "fmu").as_posix() for line in out.split()] == [
        "DRRAC_TwoLinkArm.fmu",
        "TwoLinkArm.fmu",
        "fmi3/DRRAC_TwoLinkArm.fmu",
        "fmi3/TwoLinkArm.fmu",
    ]
    csv = {}
    for fmi in ("2", "3"):
        csv[fmi] = tmp_path / f"fmi{fmi}.csv"
        proc = drrac(
            "run",
            "two-link-singular",
            "--scheme",
            "darac",
            "--plant",
            "fmu",
            "--stop-time",
            "0.3",
            "--fmu-dir",
            str(tmp_path / "fmu"),
            "--fmi",
            fmi,
            "--csv",
            str(csv[fmi]),
            "--no-progress",
        )
        assert f"controller fmu, plant fmu (FMI {fmi}.0)" in proc.stdout
    assert csv["3"].read_bytes() == csv["2"].read_bytes()


@pytest.mark.slow
def test_export_ssp(tmp_path):
    target = tmp_path / "exp3.ssp"
    drrac("export-ssp", "puma-exp3", str(target), "--scheme", "darac", "--stop-time", "1")
    with zipfile.ZipFile(target) as z:
        assert "SystemStructure.ssd" in z.namelist()
        assert b'name="controller.task"' in z.read("resources/parameters.ssv")


@pytest.mark.parametrize("command", [(), ("run",), ("build",), ("export-ssp",), ("list",)])
def test_help(command):
    out = drrac(*command, "--help").stdout
    assert out.startswith("usage: drrac")
    if not command:
        assert "examples:" in out and "export-ssp" in out


def test_progress_bar_goes_to_stderr(capsys):
    from drrac_ctrl.cli import _Progress

    bar = _Progress("puma-exp1 DRRAC", enabled=True)
    for k in range(0, 1001, 100):
        bar(k, 1000)
    bar.close()
    captured = capsys.readouterr()
    assert captured.out == "" and "puma-exp1 DRRAC" in captured.err


# The console script pip installs beside this interpreter (found without the venv's bin/ on PATH).
ENTRY_POINT = shutil.which("drrac", path=str(Path(sys.executable).parent)) or shutil.which("drrac")


@pytest.mark.skipif(ENTRY_POINT is None, reason="the drrac entry point is installed by pip install .")
def test_installed_entry_point(tmp_path):
    proc = subprocess.run([ENTRY_POINT, "list"], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 0 and "puma-exp2" in proc.stdout
    from drrac_ctrl.scenario import scenario_names

    np.testing.assert_equal(len(proc.stdout.splitlines()), len(scenario_names()))  # one line per scenario


def _jury_poles(kp: float, kd: float, Ts: float) -> np.ndarray:
    """Closed-loop poles of the ZOH double integrator under sampled PD, from its characteristic polynomial
    z^2 - (2 - kd Ts - kp Ts^2/2) z + (1 - kd Ts + kp Ts^2/2), derived by hand (no computation delay)."""
    return np.roots([1.0, -(2.0 - kd * Ts - kp * Ts**2 / 2.0), 1.0 - kd * Ts + kp * Ts**2 / 2.0])


def test_gains_of_a_scenario_and_of_a_design():
    out = drrac("gains", "puma-exp3").stdout.splitlines()
    rows = {(line.split()[0], line.split()[4]): line.split() for line in out[1:]}
    assert set(rows) == {("position", "0"), ("position", "1"), ("orientation", "0"), ("orientation", "1")}
    radius = float(rows[("position", "0")][5])
    assert radius == pytest.approx(max(abs(_jury_poles(64.0, 16.0, 0.003))), abs=1e-4)
    assert all(r[-1] == "ok" for r in rows.values())
    # wn = 400 rad/s at 5 ms is wn Ts = 2, beyond wn Ts < 1, the stability limit of the critically damped design.
    hot = drrac("gains", "--wn", "400", "--ts", "0.005").stdout
    assert hot.count("unstable") == 2 and max(abs(_jury_poles(160000.0, 800.0, 0.005))) > 1.0


def test_gains_errors_and_warning_on_a_run(tmp_path):
    proc = drrac("gains", "--kp", "64", check=False)
    assert proc.returncode == 1 and proc.stdout == "" and proc.stderr.count("\n") == 1
    text = (ROOT / "drrac_ctrl" / "scenarios" / "two-link-outside.toml").read_text()
    hot = tmp_path / "hot.toml"
    hot.write_text(text.replace("kp_pos = 100.0", "kp_pos = 40000.0").replace("kd_pos = 20.0", "kd_pos = 400.0"))
    proc = drrac("run", str(hot), "--scheme", "drrac", "--stop-time", "0.01", "--no-progress", check=False)
    assert proc.returncode == 3  # the unstable loop diverges at once
    warning = [line for line in proc.stderr.splitlines() if line.startswith("drrac: warning: position gains")]
    assert len(warning) == 1 and "unstable" in warning[0]


# --- exit status, faults and what a newcomer reads -------------------------------------------------------


def test_version_is_the_installed_package_version():
    proc = drrac("--version")
    assert proc.stdout == f"drrac {version('drrac')}\n"


def test_run_help_documents_the_exit_statuses():
    out = drrac("run", "--help").stdout
    statuses = dict(re.findall(r"^  (\d+) +(\S.*)$", out.split("exit status:")[1], re.MULTILINE))
    assert set(statuses) == {"0", "1", "2", "3", "130"}
    assert "stop time" in statuses["0"] and "stopped early" in statuses["3"] and "Ctrl-C" in statuses["130"]


def test_gain_margin_in_db_and_phase_margin_in_degrees():
    """Undelayed, the loop gain may grow by 2 / (kd Ts) (the Jury condition 1 - a1 + a0 > 0 of
    z^2 - (2 - K kd Ts - K kp Ts^2/2) z + 1 - K kd Ts + K kp Ts^2/2 gives K < 2 / (kd Ts))."""
    lines = drrac("gains", "puma-exp3").stdout.splitlines()
    assert "GM [dB]" in lines[0] and "PM [deg]" in lines[0]
    gm = float(lines[1].split()[8])  # position, delay 0: kp = 64, kd = 16, Ts = 3 ms
    assert gm == pytest.approx(20 * math.log10(2 / (16 * 0.003)), abs=0.05)


def _blocker(tmp_path: Path) -> Path:
    path = tmp_path / "a-file"
    path.write_text("not a folder\n")
    return path


@pytest.mark.parametrize(
    "option, where, message",
    [
        ("--plot", lambda t: _blocker(t) / "plots", "--plot {p}: cannot be created, {b} is a file, not a folder"),
        ("--plot", _blocker, "--plot {p}: exists and is not a folder"),
        ("--csv", lambda t: t, "--csv {p}: exists and is not a file"),
        ("--csv", lambda t: _blocker(t) / "out.csv", "--csv {p}: cannot be created, {b} is a file, not a folder"),
        ("--fmu-dir", lambda t: _blocker(t) / "fmu", "--fmu-dir {p}: cannot be created, {b} is a file, not a folder"),
    ],
)
def test_outputs_that_cannot_be_written_are_refused_before_the_run(tmp_path, option, where, message):
    path = where(tmp_path)
    proc = drrac("run", "puma-exp2", "--scheme", "drrac", option, str(path), check=False)
    expected = message.format(p=path, b=tmp_path / "a-file")
    assert proc.returncode == 1 and proc.stderr == f"drrac: error: {expected}\n"
    assert proc.stdout == ""  # nothing ran


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc, where nothing can be created")
def test_a_folder_that_cannot_be_created_is_refused_even_for_root(tmp_path):
    proc = drrac("run", "puma-exp2", "--plot", "/proc/drrac-plots", "--csv", str(tmp_path / "out.csv"), check=False)
    assert proc.returncode == 1 and proc.stderr.startswith(
        "drrac: error: --plot /proc/drrac-plots: cannot write in /proc"
    )
    assert proc.stdout == "" and not list(tmp_path.iterdir())


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="permission bits do not bind root")
def test_a_read_only_folder_is_refused(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        proc = drrac("run", "puma-exp2", "--csv", str(folder / "out.csv"), check=False)
    finally:
        folder.chmod(0o700)
    assert proc.returncode == 1 and proc.stderr.startswith(f"drrac: error: --csv {folder / 'out.csv'}: cannot write in")


def test_a_run_too_large_for_memory_is_refused_up_front(tmp_path):
    drrac("run", "two-link-outside", "--scheme", "darac", "--stop-time", "0.01", "--csv", str(tmp_path / "a.csv"))
    columns = len(read_csv(tmp_path / "a.csv").dtype.names)
    proc = drrac("run", "two-link-outside", "--stop-time", "1e9", check=False)  # two schemes, Ts = 5 ms
    assert proc.returncode == 1 and proc.stdout == "" and proc.stderr.count("\n") == 1
    rows = round(1e9 / 0.005) + 1
    # Both finished runs are kept for the summary, and the last one holds its table twice while it is assembled.
    needed = 3 * rows * columns * 8
    found = re.search(rf"\({rows} rows of {columns} numbers each\) need ([\d.]+) TiB of memory", proc.stderr)
    assert found and float(found.group(1)) == pytest.approx(needed / 2**40, abs=0.05)
    assert "use --stop-time " in proc.stderr and "or one scheme at a time" in proc.stderr


@pytest.mark.slow
def test_the_summary_fits_100_columns_and_says_what_it_measures():
    from drrac_ctrl.laws import SCHEMES
    from drrac_ctrl.scenario import load_scenario, run_scenario, scenario_names
    from drrac_ctrl.summary import WIDTH, format_summaries

    assert WIDTH == 100
    for name in scenario_names():
        sc = load_scenario(name)
        summaries = [run_scenario(sc, s, stop_time=0.05).summary() for s in SCHEMES]
        table = format_summaries(summaries, sc.singular_threshold)
        assert max(len(line) for line in table.splitlines()) <= 100, table
        assert f"sigma_min < {sc.singular_threshold:g}" in table and "|d|" not in table
        assert "sigma_min: the smallest singular value of the task Jacobian" in table
    out = drrac("run", "two-link-outside", "--plant", "fmu", check=False).stdout  # DARAC stops: the reason too
    assert "DARAC: stopped at t = " in out and max(len(line) for line in out.splitlines()) <= 100
    out = drrac(
        "run", "puma-exp2", "--scheme", "rac,darac,drrac,vrrac", "--stop-time", "0.1"
    ).stdout  # the longest title
    assert max(len(line) for line in out.splitlines()) <= 100


def _interrupting(scheme: str, at: int):
    """A progress display that presses Ctrl-C once row ``at`` of ``scheme``'s run is complete."""

    class Interrupting:
        def __init__(self, label: str, enabled: bool):
            self.label = label

        def __call__(self, k: int, n: int) -> None:
            if self.label.endswith(scheme) and k == at:
                raise KeyboardInterrupt

        def close(self) -> None:
            pass

    return Interrupting


def test_ctrl_c_keeps_the_finished_runs_and_the_rows_so_far(tmp_path, monkeypatch, capsys):
    from drrac_ctrl import cli
    from drrac_ctrl.scenario import load_scenario, run_scenario

    monkeypatch.setattr(cli, "_Progress", _interrupting("DRRAC", 120))
    code = cli.main(
        [
            "run",
            "two-link-outside",
            "--scheme",
            "darac,drrac",
            "--csv",
            str(tmp_path / "out.csv"),
            "--plot",
            str(tmp_path / "plots"),
        ]
    )
    captured = capsys.readouterr()
    assert code == 130
    assert captured.err == (
        f"drrac: interrupted in DRRAC at t = 0.605 s; its 121 rows so far are in "
        f"{tmp_path / 'out-DRRAC.csv'}; finished: DARAC\n"
    )
    assert [line.strip() for line in captured.out.splitlines()].count("DARAC") == 1  # the finished run's table
    assert "DRRAC" not in captured.out.split("run ended")[0].splitlines()[-1]
    assert (tmp_path / "plots" / "two-link-outside.png").read_bytes()[:4] == b"\x89PNG"
    assert len(read_csv(tmp_path / "out-DARAC.csv")) == 301  # 1.5 s at 5 ms, complete
    partial = read_csv(tmp_path / "out-DRRAC.csv")
    full = run_scenario(load_scenario("two-link-outside"), "DRRAC").result
    assert len(partial) == 121  # rows t_0 .. t_120, the last one complete
    for name in partial.dtype.names:
        np.testing.assert_array_equal(partial[name], full[name][:121].astype(float))


@pytest.mark.slow
def test_sigint_to_a_running_command_exits_130_with_the_csv_so_far(tmp_path):
    """A real SIGINT, sent once the progress bar (stderr on a terminal) shows the run is under way."""
    import fcntl
    import pty
    import select
    import struct
    import termios

    target = tmp_path / "out.csv"
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # tqdm draws nothing 0 wide
    # A shell that starts jobs in the background ignores SIGINT for them; Python then keeps it ignored.
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drrac_ctrl.cli",
            "run",
            "puma-exp2",
            "--scheme",
            "drrac",
            "--stop-time",
            "2000",
            "--csv",
            str(target),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=follower,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    os.close(follower)
    err = b""
    try:
        while not re.search(rb"\| *[1-9]\d*/\d+ ", err):  # tqdm: "puma-exp2 DRRAC:   1%|  | 3333/666667 [..."
            ready, _, _ = select.select([leader], [], [], 120)
            assert ready, f"no progress shown: {err!r}"
            err += os.read(leader, 4096)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=120)
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:  # the terminal closed with the process
                break
            if not chunk:
                break
            err += chunk
    finally:
        proc.kill()
        os.close(leader)
    assert proc.returncode == 130 and out == ""
    text = err.decode()
    assert "Traceback" not in text
    messages = [line.split("\r")[-1] for line in text.replace("\r\n", "\n").split("\n") if "drrac:" in line]
    assert len(messages) == 1 and messages[0].startswith("drrac: interrupted in DRRAC at t = ")
    rows = int(re.search(r"its (\d+) rows so far are in (.+)$", messages[0]).group(1))
    partial = read_csv(target)
    assert rows == len(partial) > 3333
    np.testing.assert_allclose(partial["time"], 0.003 * np.arange(rows), rtol=1e-12, atol=1e-12)
    # The rows kept are those an uninterrupted run to the last of them computes.
    t_last = f"{partial['time'][-1]:.6f}"
    drrac("run", "puma-exp2", "--scheme", "drrac", "--stop-time", t_last, "--csv", str(tmp_path / "ref.csv"))
    ref = read_csv(tmp_path / "ref.csv")
    assert len(ref) == rows
    for name in partial.dtype.names:
        np.testing.assert_array_equal(partial[name], ref[name])
