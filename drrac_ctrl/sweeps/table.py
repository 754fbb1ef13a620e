"""The results table of a sweep: one row per run, its parameters and metrics; CSV written as runs finish, Parquet.

Columns, in order: ``run`` (position in the sweep), ``run_id`` (hash of the run's scenario and scheme),
``scheme``, ``sample`` (the random draw), the varied keys (a vector as ``key[1]``, ``key[2]`` ...), then

* ``target_distance`` [m]: the target's signed distance from the workspace boundary (:mod:`plant.workspace`:
  < 0 inside, > 0 beyond; empty for an arm without a model), ``target_region`` ("inside", "on", "beyond");
* the summary's figures (:mod:`drrac_ctrl.summary`): ``t_end``, ``stopped`` and ``stop_reason`` (it ended
  early: a joint speed beyond max_joint_speed), ``t_singular``, ``passes``, ``final_pos_err``,
  ``pos_err_excess`` (the final error beyond the least possible one, max(target_distance, 0)),
  ``final_ori_err`` (pose tasks), ``t_1cm``, ``max_final_speed`` and per joint ``final_speed[j]``,
  ``travel[j]`` (path length, self-motion) and ``net[j]`` [rad, rad/s, s, m];
* ``wall_time`` and ``cpu_time`` [s] (of the worker process) and ``worker`` (host:pid) of the run, ``warning``
  (what the run warned, e.g. gains too high for Ts), ``error`` (empty unless the run raised: then the metrics are
  empty and this says why).

Empty cells (CSV) and nulls (Parquet) stand for "none": never reached, not a pose task, not measured.
The CSV is the journal of a sweep: each row is one line, appended and flushed when its run ends.
"""

from __future__ import annotations

import csv
import io
import os
import socket
import time
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..components import FMUPool
from ..scenario import Scenario, run_scenario
from .spec import Run, Sweep

INT, FLOAT, BOOL, STR = "int", "float", "bool", "str"


@dataclass(frozen=True)
class Column:
    name: str
    kind: str  # INT, FLOAT, BOOL or STR


def _kind(values: list) -> str:
    if all(isinstance(v, bool) for v in values):
        return BOOL
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return INT
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return FLOAT
    return STR


def _param_columns(sweep: Sweep, runs: list[Run]) -> list[Column]:
    """The columns of the varied keys: one per number, ``key[i]`` per element of a vector."""
    cols = []
    for key in sweep.varied:
        values = [run.params[key] for run in runs]
        if any(isinstance(v, list) for v in values):
            size = max(len(v) for v in values if isinstance(v, list))
            cols += [
                Column(f"{key}[{i + 1}]", _kind([v[i] for v in values if isinstance(v, list) and len(v) > i]))
                for i in range(size)
            ]
        else:
            cols.append(Column(key, _kind(values)))
    return cols


def params_row(run: Run) -> dict[str, Any]:
    """The cells that say which run ``run`` is: ``run``, ``run_id``, ``scheme``, ``sample`` and the varied keys'
    values, a vector spread over ``key[1]``, ``key[2]`` ..."""
    row: dict[str, Any] = {"run": run.index, "run_id": run.run_id, "scheme": run.scheme, "sample": run.sample}
    for key, value in run.params.items():
        if isinstance(value, list):
            row.update({f"{key}[{i + 1}]": v for i, v in enumerate(value)})
        else:
            row[key] = value
    return row


def columns(sweep: Sweep, runs: list[Run]) -> list[Column]:
    """Every column of the table of ``sweep`` (module docstring); its expansion ``runs`` (:meth:`Sweep.runs`)
    gives the kind of each varied key's column and the length of a vector key."""
    n = sweep.robot.n
    head = [Column("run", INT), Column("run_id", STR), Column("scheme", STR), Column("sample", INT)]
    metrics = [
        Column("target_distance", FLOAT),
        Column("target_region", STR),
        Column("t_end", FLOAT),
        Column("stopped", BOOL),
        Column("stop_reason", STR),
        Column("t_singular", FLOAT),
        Column("passes", INT),
        Column("final_pos_err", FLOAT),
        Column("pos_err_excess", FLOAT),
        Column("final_ori_err", FLOAT),
        Column("t_1cm", FLOAT),
        Column("max_final_speed", FLOAT),
    ]
    metrics += [Column(f"{what}[{j + 1}]", FLOAT) for what in ("final_speed", "travel", "net") for j in range(n)]
    tail = [
        Column("wall_time", FLOAT),
        Column("cpu_time", FLOAT),
        Column("worker", STR),
        Column("warning", STR),
        Column("error", STR),
    ]
    return head + _param_columns(sweep, runs) + metrics + tail


def _one_line(text: str) -> str:
    return " | ".join(line.strip() for line in str(text).splitlines() if line.strip())


def error_text(e: BaseException) -> str:
    """The exception ``e`` as one line: its type and message (the FMU log lines joined with ' | ')."""
    return _one_line(f"{type(e).__name__}: {e}")


def run_metrics(scenario: Scenario, scheme: str, pool: FMUPool | None = None) -> dict[str, Any]:
    """Run ``scenario`` with ``scheme`` (:func:`~drrac_ctrl.scenario.run_scenario`: the controller FMU, the
    scenario's plant) and return its metrics (the columns from ``t_end`` on); what the run raises is returned
    as its ``error``, never raised. The FMUs come from ``pool``, their instances reused from run to run (a
    worker's :class:`~drrac_ctrl.components.FMUPool`); None: fresh instances of the cached FMUs."""
    t0, cpu0 = time.perf_counter(), time.process_time()
    out: dict[str, Any] = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            s = run_scenario(scenario, scheme, fmu_pool=pool).summary()
            out = {
                "t_end": s.t_end,
                "stopped": s.stopped is not None,
                "stop_reason": s.stopped,
                "t_singular": s.t_singular,
                "passes": s.passes,
                "final_pos_err": s.final_pos_err,
                "final_ori_err": s.final_ori_err,
                "t_1cm": s.t_1cm,
                "max_final_speed": float(np.max(s.final_speeds)),
            }
            for what, values in (("final_speed", s.final_speeds), ("travel", s.travel), ("net", s.net)):
                out.update({f"{what}[{j + 1}]": float(v) for j, v in enumerate(values)})
        except Exception as e:  # a failed run is a row with its error
            out = {"error": error_text(e)}
    texts = dict.fromkeys(_one_line(w.message) for w in caught)
    out.update(
        wall_time=time.perf_counter() - t0,
        cpu_time=time.process_time() - cpu0,
        worker=f"{socket.gethostname()}:{os.getpid()}",
        warning=" ; ".join(texts) or None,
    )
    return out


def target_columns(sweep: Sweep, scenario: Scenario) -> dict[str, Any]:
    """``target_distance`` and ``target_region`` of the target of a run's ``scenario``, measured against the
    workspace model of ``sweep`` (:meth:`Sweep.workspace`); empty without a model or when the start is out of
    reach."""
    space = sweep.workspace()
    if space is None:
        return {}
    try:
        target = scenario.schedule(scenario.initial_state()[0]).target
    except ValueError:  # a start out of reach: the run reports it
        return {}
    return {"target_distance": space.distance(target), "target_region": space.region(target)}


def excess(row: dict[str, Any]) -> float | None:
    """The final position error of a table ``row`` beyond the least possible one, max(target_distance, 0);
    None when the row lacks either."""
    if row.get("final_pos_err") is None or row.get("target_distance") is None:
        return None
    return row["final_pos_err"] - max(row["target_distance"], 0.0)


def _cell(value: Any, kind: str) -> str:
    if value is None:
        return ""
    if kind == FLOAT:
        return repr(float(value))
    if kind == BOOL:
        return "true" if value else "false"
    return str(value)


def _parse(text: str, kind: str, where: str) -> Any:
    if text == "":
        return None
    try:
        if kind == FLOAT:
            return float(text)
        if kind == INT:
            return int(text)
        if kind == BOOL:
            if text not in ("true", "false"):
                raise ValueError(text)
            return text == "true"
    except ValueError:
        raise ValueError(f"{where}: {text!r} is not a {kind}") from None
    return text


class ResultsCSV:
    """DIR/results.csv, appended one line per finished run; :meth:`read` reads back what an earlier
    (perhaps interrupted) sweep wrote."""

    def __init__(self, path: Path, cols: list[Column]):
        self.path, self.cols = path, cols
        self.names = [c.name for c in cols]
        self._file: io.TextIOWrapper | None = None

    def read(self) -> list[dict[str, Any]]:
        """The rows in the file; a last line cut short (the writer was killed) is dropped from the file."""
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            data = data[: data.rfind(b"\n") + 1]
            with self.path.open("r+b") as f:
                f.truncate(len(data))
        reader = csv.reader(io.StringIO(data.decode()))
        header = next(reader, None)
        if header is None:
            return []
        if header != self.names:
            missing, extra = sorted(set(self.names) - set(header)), sorted(set(header) - set(self.names))
            raise ValueError(
                f"{self.path} holds a sweep with other columns (the sweep file changed?): "
                f"missing {missing}, not made by this sweep {extra}; use another --out"
            )
        rows = []
        for i, cells in enumerate(reader, start=2):
            if len(cells) != len(self.cols):
                raise ValueError(f"{self.path}, line {i}: {len(cells)} cells, the header has {len(self.cols)}")
            rows.append(
                {c.name: _parse(v, c.kind, f"{self.path}, line {i}, {c.name}") for c, v in zip(self.cols, cells)}
            )
        return rows

    def append(self, row: dict[str, Any]) -> None:
        """Append ``row`` (column name -> value; a column it lacks is left empty) as one line and flush it; the
        file is opened on the first append, and the header written if it is new or empty. A KeyError names
        keys that are not columns."""
        if self._file is None:
            new = not self.path.exists() or self.path.stat().st_size == 0
            self._file = self.path.open("a", newline="")
            if new:
                csv.writer(self._file, lineterminator="\n").writerow(self.names)
        unknown = set(row) - set(self.names)
        if unknown:
            raise KeyError(f"not columns of this sweep: {sorted(unknown)}")
        csv.writer(self._file, lineterminator="\n").writerow([_cell(row.get(c.name), c.kind) for c in self.cols])
        self._file.flush()

    def close(self) -> None:
        """Close the file (if open); a later :meth:`append` opens it again."""
        if self._file is not None:
            self._file.close()
            self._file = None


def write_parquet(rows: Iterable[dict[str, Any]], cols: list[Column], path: Path) -> Path:
    """Write ``rows`` (column name -> value; a column a row lacks is null) as the Parquet file ``path``, typed
    by ``cols``, and return the path. The file is written beside and then moved into place, so a reader never
    sees half of it."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    types = {INT: pa.int64(), FLOAT: pa.float64(), BOOL: pa.bool_(), STR: pa.string()}
    rows = list(rows)
    table = pa.table({c.name: pa.array([_typed(r.get(c.name), c.kind) for r in rows], types[c.kind]) for c in cols})
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def _typed(value: Any, kind: str) -> Any:
    if value is not None and kind == STR:
        return str(value)
    if value is not None and kind == FLOAT:
        return float(value)
    return value
