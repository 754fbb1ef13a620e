"""Simulation results: numpy structured arrays (``time`` plus ``instance.variable`` fields), CSV in and out,
and whether a run's results fit in memory."""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")
_UNIT = re.compile(r"^(?P<name>.+) \[(?P<unit>[^\[\]]+)\]$")  # "plant.q[1] [rad]" -> plant.q[1], rad


def columns(result: np.ndarray, name: str) -> np.ndarray:
    """The field ``name`` (N,), or the elements ``name[1]`` .. ``name[n]`` of an array as (N, n).

    >>> columns(result, "plant.q")[:, 0]    # q1 over time
    """
    if name in result.dtype.names:
        return np.asarray(result[name])
    elements = []
    for field in result.dtype.names:
        m = _ELEMENT.match(field)
        if m and m.group("base") == name:
            elements.append((int(m.group("index")), field))
    if not elements:
        raise KeyError(f"the result has no field or array {name!r}; it has {', '.join(result.dtype.names)}")
    elements.sort()
    return np.column_stack([np.asarray(result[f], dtype=float) for _, f in elements])


def write_csv(result: np.ndarray, path: str | Path, units: Mapping[str, str] | None = None) -> Path:
    """Write ``result`` (a structured array as :meth:`~drrac_ctrl.master.Master.run` returns it, one row per
    communication point) as CSV to ``path`` (its folder created if need be), and return the path.

    The header holds the field names; a field with a unit in ``units`` (field -> unit, as
    :meth:`~drrac_ctrl.master.Master.units` gives them; None: no units) is headed ``name [unit]``, e.g.
    ``plant.q[1] [rad]``. Reals are written with 17 significant digits, so that reading the file back gives the
    same numbers.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = result.dtype.names
    kinds = [result.dtype[n].kind for n in names]
    units = units or {}
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([f"{n} [{units[n]}]" if units.get(n) else n for n in names])
        for row in result:
            w.writerow(
                [repr(float(v)) if k == "f" else (int(bool(v)) if k == "b" else int(v)) for v, k in zip(row, kinds)]
            )
    return path


def _header(path: str | Path, row: list[str] | None) -> list[tuple[str, str]]:
    """(field name, unit or "") of each column of a CSV header row."""
    if row is None:
        raise ValueError(f"{path} is empty: expected a header row of field names")
    return [(m.group("name"), m.group("unit")) if (m := _UNIT.match(h)) else (h, "") for h in row]


def read_csv(path: str | Path) -> np.ndarray:
    """Read the CSV at ``path``, written by :func:`write_csv`, back as a structured array of floats, one field per
    column named without its unit (the units: :func:`csv_units`)."""
    with Path(path).open(newline="") as f:
        rows = list(csv.reader(f))
    names, body = [name for name, _ in _header(path, rows[0] if rows else None)], rows[1:]
    out = np.empty(len(body), dtype=[(n, np.float64) for n in names])
    if body:
        values = np.array(body, dtype=float)
        for i, n in enumerate(names):
            out[n] = values[:, i]
    return out


def csv_units(path: str | Path) -> dict[str, str]:
    """{field: unit} of the columns that carry a unit in the header of the CSV at ``path`` (written by
    :func:`write_csv`)."""
    with Path(path).open(newline="") as f:
        header = next(csv.reader(f), None)
    return {name: unit for name, unit in _header(path, header) if unit}


# --- memory ----------------------------------------------------------------------------------------------


class ResultTooLarge(MemoryError):
    """A run's results would not fit in the memory available; the message says how much they need."""


def available_memory() -> int | None:
    """Bytes a new allocation can take without swapping, None where unknown.

    MemAvailable of /proc/meminfo (Linux; the free physical memory elsewhere), capped by the room left
    under a cgroup v2 memory limit (containers, CI runners).
    """
    available = None
    try:
        with open("/proc/meminfo") as f:
            available = next(int(line.split()[1]) * 1024 for line in f if line.startswith("MemAvailable:"))
    except (OSError, StopIteration, ValueError, IndexError):
        try:
            available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            pass
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit != "max":
            room = int(limit) - int(Path("/sys/fs/cgroup/memory.current").read_text())
            available = room if available is None else min(available, room)
    except (OSError, ValueError):
        pass
    return available


def size_text(n_bytes: float) -> str:
    """``n_bytes`` for people, in binary units with one decimal: 82.0 GiB, 512.0 MiB (below 1 KiB: 12 B)."""
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n_bytes >= size:
            return f"{n_bytes / size:.1f} {unit}"
    return f"{n_bytes:.0f} B"


def check_memory(needed: int, what: str, fix: Callable[[float], str]) -> None:
    """Raise :class:`ResultTooLarge` when ``needed`` bytes exceed :func:`available_memory`.

    The message reads "{what} need {size} of memory, {size} is available: {fix(fraction)}", where
    fraction = available / needed is the part that fits (to say how much shorter a run must be).
    """
    available = available_memory()
    if available is not None and needed > available:
        raise ResultTooLarge(
            f"{what} need {size_text(needed)} of memory, {size_text(max(available, 0))} is "
            f"available: {fix(max(available, 0) / needed)}"
        )
