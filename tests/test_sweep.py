"""drrac sweep on dask.distributed: the same metrics as the runs made one by one, every row though a worker dies,
errors as rows, --resume after an interruption, FMUs shipped to workers that could not build them."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from drrac_ctrl.cli import main
from drrac_ctrl.scenario import run_scenario
from drrac_ctrl.sweeps import SweepError, load_sweep
from drrac_ctrl.sweeps.engine import run_sweep
from drrac_ctrl.sweeps.table import ResultsCSV, columns

pytestmark = pytest.mark.slow  # whole experiments and external tools

distributed = pytest.importorskip("distributed")
ROOT = Path(__file__).resolve().parents[1]

# 10 targets (inside, on and beyond the workspace) x ideal and plant-FMU dynamics x 2 schemes = 40 short runs
FORTY = """
scenario = "two-link-outside"
schemes = ["DARAC", "DRRAC"]
samples = 10
seed = 5
[set]
stop_time = {stop}
[grid]
plant.model = ["ideal", "dynamics"]
[random]
setpoint.target = {{region = ["inside", "on", "beyond"], margin = 0.01, depth = 0.4}}
"""


def spec_file(tmp_path: Path, stop: float = 0.4, text: str = FORTY) -> Path:
    path = tmp_path / "forty.toml"
    path.write_text(text.format(stop=stop))
    return path


def _close(a, b) -> bool:  # equal, both missing, or both NaN
    return (
        a == b
        or (a is None and b is None)
        or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))
    )


@pytest.fixture(scope="module")
def cluster():
    """An existing cluster (2 worker processes) whose workers have neither an FMU cache nor a compiler."""
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
        env={"DRRAC_FMU_CACHE": "/dev/null/no-cache", "CC": "false"},
    ) as c:
        yield c.scheduler_address


def sweep_cli(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "drrac_ctrl.cli", "sweep", *args, "--no-progress"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for_rows(path: Path, rows: int, proc: subprocess.Popen, timeout: float = 120.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        done = len(path.read_text().splitlines()) - 1 if path.exists() else 0
        if done >= rows:
            return done
        assert proc.poll() is None, f"the sweep ended before {rows} rows:\n{proc.communicate()}"
        time.sleep(0.01)
    raise AssertionError(f"no {rows} rows in {path} after {timeout} s")


def test_forty_runs_on_two_local_workers_equal_the_runs_one_by_one(tmp_path):
    sweep = load_sweep(spec_file(tmp_path))
    outcome = run_sweep(sweep, tmp_path / "out", workers=2, progress=False, log=lambda text: None)
    rows = outcome.rows
    assert len(rows) == 40 and outcome.errors == 0
    assert {r["target_region"] for r in rows} == {"inside", "on", "beyond"}
    assert len({r["worker"] for r in rows}) == 2 and not any(r["worker"].endswith(f":{os.getpid()}") for r in rows)
    metrics = [c.name for c in outcome.columns if c.name not in ("wall_time", "cpu_time", "worker")]
    for run, row in zip(sweep.runs(), rows):
        s = run_scenario(run.scenario, run.scheme).summary()  # in this process, fresh instances
        assert row["run_id"] == run.run_id and row["scheme"] == run.scheme
        expected = {
            "t_end": s.t_end,
            "stopped": s.stopped is not None,
            "stop_reason": s.stopped,
            "t_singular": s.t_singular,
            "passes": s.passes,
            "final_pos_err": s.final_pos_err,
            "final_ori_err": s.final_ori_err,
            "t_1cm": s.t_1cm,
            "max_final_speed": max(s.final_speeds),
        }
        for j in range(2):
            expected.update(
                {f"final_speed[{j + 1}]": s.final_speeds[j], f"travel[{j + 1}]": s.travel[j], f"net[{j + 1}]": s.net[j]}
            )
        for key, value in expected.items():
            assert row[key] == value, (run.index, key)  # exactly: the FMUs are deterministic
    assert sum(r["stopped"] for r in rows) > 0 and any(r["passes"] for r in rows)  # the metrics vary
    parquet = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    csv_rows = ResultsCSV(tmp_path / "out" / "results.csv", outcome.columns).read()
    for a, b, c in zip(rows, parquet, csv_rows):
        assert all(_close(a[k], b[k]) and _close(a[k], c[k]) for k in metrics + ["run"])


def test_fmi3_fmus_are_shipped_and_a_failing_run_is_a_row_with_its_error(cluster, tmp_path):
    def cache_here() -> str:
        from drrac_ctrl.fmu import ensure_fmus
        from plant import load_robot

        try:
            ensure_fmus(load_robot("two_link"))
        except Exception as e:
            return type(e).__name__
        return "built"

    with distributed.Client(cluster) as client:
        assert set(client.run(cache_here).values()) != {"built"}  # the workers cannot build or cache FMUs
    spec = tmp_path / "s.toml"
    spec.write_text(
        'scenario = "two-link-outside"\nschemes = ["DRRAC"]\n[set]\nstop_time = 0.2\n'
        "[grid]\nstart.position = [[0.0, 0.5], [0.0, 1.5], [0.5, 0.0]]\n"
    )  # (0, 1.5) is out of reach
    status = main(
        ["sweep", str(spec), "--scheduler", cluster, "--out", str(tmp_path / "out"), "--no-progress", "--fmi", "3"]
    )
    assert status == 4
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert [r["start.position[2]"] for r in rows] == [0.5, 1.5, 0.0]
    assert [bool(r["error"]) for r in rows] == [False, True, False]
    assert "ScenarioError" in rows[1]["error"] and "out of reach" in rows[1]["error"]
    assert rows[1]["final_pos_err"] is None and rows[0]["final_pos_err"] > 0


def test_a_worker_killed_mid_sweep_loses_no_row(cluster, tmp_path):
    spec, out = spec_file(tmp_path, stop=4.0), tmp_path / "out"  # runs long enough to be caught mid-sweep
    with distributed.Client(cluster) as client:
        proc = sweep_cli(str(spec), "--scheduler", cluster, "--out", str(out))
        done = wait_for_rows(out / "results.csv", 3, proc)
        victim = next(iter(client.run(os.getpid).values()))
        os.kill(victim, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert done < 40 and len(rows) == 40 and not any(r["error"] for r in rows)
    assert [r["run_id"] for r in rows] == [run.run_id for run in load_sweep(spec).runs()]
    assert "all runs (40 runs)" in stdout


def test_resume_after_an_interruption_runs_only_what_is_missing(cluster, tmp_path):
    # 40 s runs: the sweep lasts seconds after its first rows, so the interrupt lands in it on a loaded machine too
    spec, out = spec_file(tmp_path, stop=40.0), tmp_path / "out"
    proc = sweep_cli(str(spec), "--scheduler", cluster, "--out", str(out))
    wait_for_rows(out / "results.csv", 4, proc)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "--resume" in stderr, stderr
    sweep = load_sweep(spec)
    table = ResultsCSV(out / "results.csv", columns(sweep, sweep.runs()))
    before = {r["run_id"]: r for r in table.read()}
    assert 4 <= len(before) < 40
    with (out / "results.csv").open("a") as f:
        f.write("12,3f2a")  # a line cut short, as a killed writer leaves it
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(sweep, out, scheduler=cluster, progress=False, log=lambda text: None)
    outcome = run_sweep(sweep, out, scheduler=cluster, resume=True, progress=False, log=lambda text: None)
    assert outcome.resumed == len(before) and outcome.ran == 40 - len(before)
    assert [r["run_id"] for r in outcome.rows] == [run.run_id for run in sweep.runs()]
    for r in outcome.rows:
        if r["run_id"] in before:
            assert r == before[r["run_id"]]  # kept as it was, not run again (its wall time and worker too)
    (tmp_path / "other").mkdir()
    other = spec_file(tmp_path / "other", stop=1.0)  # another stop time: other runs
    with pytest.raises(SweepError, match="does not make"):
        run_sweep(load_sweep(other), out, scheduler=cluster, resume=True, progress=False, log=lambda text: None)
