"""Sweep files: a base scenario and what varies over its runs, expanded into the list of runs.

Format (TOML; keys of the base scenario are written dotted, ``controller.kp_pos``, or as sub-tables)::

    name = "two-link-random"          # default: the file name without .toml
    description = "..."
    scenario = "two-link-outside"     # base scenario: a shipped name or a .toml path (relative to this file)
    schemes = ["DARAC", "DRRAC"]      # default: every scheme (drrac_ctrl.laws.SCHEMES)
    samples = 200                     # random draws (default 1); each is run with every grid point and scheme
    seed = 1                          # of the random draws (default 0)

    [set]                             # changes of the base scenario made for every run
    stop_time = 3.0
    plant.model = "dynamics"

    [grid]                            # lists of values: every combination is run
    controller.rho_max = [0.02, 0.08]
    plant.friction = [true, false]

    [random]                          # one draw per sample
    controller.kp_pos = {uniform = [50.0, 150.0]}
    controller.rho_width = {log_uniform = [100.0, 10000.0]}
    plant.friction = {choice = [true, false]}
    start.q_deg = {uniform = [-180.0, 180.0]}        # every joint alike; or one [lo, hi] per joint
    setpoint.target = {region = ["inside", "on", "beyond"], margin = 0.01, depth = 0.5}

The keys that can change are the scenario's ``stop_time``, ``singular_threshold``, ``max_joint_speed`` and the
keys of its ``[controller]``, ``[plant]``, ``[start]`` and ``[setpoint]`` tables (drrac_ctrl.scenario);
setting ``start.position`` drops the base's ``start.q_deg`` and the reverse, and so for ``setpoint.target``
and ``setpoint.target_q_deg``.

Random draws: sample i of key K comes from a generator seeded with (seed, i, crc32(K)), so a draw does not
depend on the other keys nor on ``samples``: raising ``samples`` keeps the earlier runs (and ``--resume``
runs only the new ones), and every scheme and grid point gets the same draws (paired comparisons).
``region`` draws a position (``setpoint.target`` or ``start.position``) against the workspace boundary
(:mod:`plant.workspace`): sample i is in ``region[i % len(region)]``, "inside" at least ``margin`` m from the
boundary (default 0), "on" it, or "beyond" by a distance in [``margin``, ``depth``] (default depth 0.5 m),
optionally on some ``surfaces`` only ("outer", "inner"; the PUMA's also "cylinder"). The planar two-link
and PUMA-type arms have exact models; any other arm needs ``reach = R`` (m), the ball of that radius about
the base (``centre``), which is its workspace only as far as R is its reach.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import sys
import zlib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from plant.robot import Robot
from plant.workspace import REGIONS, Workspace, workspace

from ..interface import position_size
from ..laws import SCHEMES
from ..scenario import Scenario, ScenarioError, parse_scenario, scenario_data

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_TOP_KEYS = {"name", "description", "scenario", "schemes", "samples", "seed", "set", "grid", "random"}
_SCENARIO_TOP = {"stop_time", "singular_threshold", "max_joint_speed"}
_SCENARIO_TABLES = {"controller", "plant", "start", "setpoint"}
_EXCLUSIVE = {
    "start.q_deg": "start.position",
    "start.position": "start.q_deg",
    "setpoint.target": "setpoint.target_q_deg",
    "setpoint.target_q_deg": "setpoint.target",
}
_POSITIONS = ("setpoint.target", "start.position")  # the keys a region draw may give
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "log_uniform", "choice", "region")
_REGION_OPTIONS = {"region", "margin", "depth", "surfaces", "reach", "centre"}


class SweepError(ValueError):
    """A sweep file is malformed; the message names the key to fix."""


@dataclass(frozen=True)
class Draw:
    """One key's random draw: ``kind`` (one of DISTRIBUTIONS) with its options as written."""

    key: str
    kind: str
    options: dict[str, Any]
    size: int | None  # elements of a vector key drawn by uniform/log_uniform (None: a number)
    space: Workspace | None = None  # of a region draw

    def value(self, rng: np.random.Generator, sample: int) -> Any:
        """The draw of sample ``sample`` (plain Python values, as TOML would give them) from ``rng``, the
        generator of this key and sample (:meth:`Sweep.runs` seeds it). ``sample`` also picks a region draw's
        region, ``region[sample % len(region)]``."""
        o = self.options
        if self.kind == "choice":
            return o["choice"][int(rng.integers(len(o["choice"])))]
        if self.kind == "region":
            regions = o["region"]
            region = regions[sample % len(regions)]
            surfaces = tuple(o["surfaces"]) if "surfaces" in o else None
            p = self.space.sample(
                region, rng, margin=o.get("margin", 0.0), depth=o.get("depth", 0.5), surfaces=surfaces
            )
            return [float(v) for v in p]
        bounds = np.array(o[self.kind], dtype=float)
        lo, hi = (bounds[..., 0], bounds[..., 1])
        shape = None if self.size is None or bounds.ndim == 2 else self.size
        if self.kind == "log_uniform":
            x = np.exp(rng.uniform(np.log(lo), np.log(hi), size=shape))
        else:
            x = rng.uniform(lo, hi, size=shape)
        return x.tolist() if np.ndim(x) else float(x)


@dataclass(frozen=True)
class Run:
    """One run of a sweep: a scenario (the base with this run's changes) and a scheme."""

    index: int  # position in the sweep's expansion
    run_id: str  # hash of the run's scenario table and scheme: the same run has the same id
    scheme: str
    sample: int  # the random draw (0 without [random])
    params: dict[str, Any]  # the varied keys' values (grid and random)
    scenario: Scenario


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file."""

    name: str
    description: str
    source: str
    base: dict  # the base scenario's TOML table (without the changes of [set])
    base_source: str
    schemes: tuple[str, ...]
    samples: int
    seed: int
    fixed: dict[str, Any]
    grid: dict[str, list]
    draws: dict[str, Draw]
    robot: Robot = field(repr=False)

    @property
    def varied(self) -> list[str]:
        """The keys that differ between runs, in the order of the table's columns."""
        return [*self.grid, *self.draws]

    def workspace(self) -> Workspace | None:
        """The model against which targets are measured: a region draw's, else the robot's (None if it has none)."""
        for d in self.draws.values():
            if d.space is not None and d.key == "setpoint.target":
                return d.space
        try:
            return workspace(self.robot)
        except ValueError:
            return None

    def runs(self) -> list[Run]:
        """Every run: samples x grid points x schemes, in this order (so that a partial sweep covers every
        scheme and grid point alike). Each run's scenario is checked as ``drrac run`` checks a file."""
        runs = []
        grid = [dict(zip(self.grid, values)) for values in itertools.product(*self.grid.values())]
        for sample in range(self.samples):
            draws = {
                key: d.value(np.random.default_rng([self.seed, sample, zlib.crc32(key.encode())]), sample)
                for key, d in self.draws.items()
            }
            for point in grid:
                params = {**point, **draws}
                data = _apply(self.base, {**self.fixed, **params})
                try:
                    scenario = parse_scenario(data, self.base_source)
                except ScenarioError as e:
                    raise SweepError(f"{self.source}: the run of {_describe(params)}: {e}") from None
                for scheme in self.schemes:
                    digest = hashlib.sha1(json.dumps([data, scheme], sort_keys=True).encode()).hexdigest()[:16]
                    runs.append(Run(len(runs), digest, scheme, sample, params, scenario))
        return runs


def _describe(params: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in params.items()) or "the base scenario"


def _apply(base: dict, changes: dict[str, Any]) -> dict:
    """The base scenario table with dotted-key changes."""
    data = copy.deepcopy(base)
    for key, value in changes.items():
        table, dot, name = key.partition(".")
        if not dot:
            data[key] = value
            continue
        data.setdefault(table, {})[name] = value
        other = _EXCLUSIVE.get(key)
        if other is not None:
            data[table].pop(other.partition(".")[2], None)
    return data


def _flatten(table: dict) -> dict[str, Any]:
    """A scenario table's sub-table (``[grid.controller]``, ``controller.kp_pos = ...``) to dotted keys."""
    out = {}
    for k, v in table.items():
        if k in _SCENARIO_TABLES and isinstance(v, dict):
            out.update({f"{k}.{name}": value for name, value in v.items()})
        else:
            out[k] = v
    return out


def _check_key(key: str, where: str) -> None:
    table, dot, name = key.partition(".")
    ok = (not dot and key in _SCENARIO_TOP) or (dot and table in _SCENARIO_TABLES and name and "." not in name)
    if not ok:
        raise SweepError(
            f"{where} {key}: not a key of the base scenario; use stop_time, singular_threshold, "
            f"max_joint_speed or TABLE.KEY with TABLE one of {sorted(_SCENARIO_TABLES)}"
        )


def _check_value(sweep_base: dict, base_source: str, key: str, value: Any, where: str) -> None:
    """Refuse a value the base scenario would not take, naming the sweep file's key."""
    try:
        parse_scenario(_apply(sweep_base, {key: value}), base_source)
    except ScenarioError as e:
        raise SweepError(f"{where} {key} = {value!r}: {e}") from None


def _vector_size(key: str, robot: Robot) -> int | None:
    """Elements of a vector-valued scenario key (None: a number)."""
    return {
        "start.q_deg": robot.n,
        "setpoint.target_q_deg": robot.n,
        "start.wrist_deg": 3,
        "start.position": position_size(robot),
        "setpoint.target": position_size(robot),
    }.get(key)


def _bounds(key: str, value: Any, size: int | None, where: str) -> None:
    def pair(b) -> bool:
        return (
            isinstance(b, list)
            and len(b) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in b)
            and b[0] <= b[1]
        )

    per_element = size is not None and isinstance(value, list) and len(value) == size and all(pair(b) for b in value)
    if not (pair(value) or per_element):
        raise SweepError(
            f"{where} {key}: needs [low, high] (low <= high)"
            + (f" or {size} such pairs, one per element" if size else "")
            + f", got {value!r}"
        )


def _draw(key: str, spec: Any, robot: Robot, where: str) -> Draw:
    kinds = [k for k in DISTRIBUTIONS if isinstance(spec, dict) and k in spec]
    if len(kinds) != 1:
        raise SweepError(
            f"{where} {key}: needs a table with one of {', '.join(DISTRIBUTIONS)}, e.g. "
            f"{{uniform = [0.0, 1.0]}}, got {spec!r}"
        )
    kind = kinds[0]
    size = _vector_size(key, robot)
    if kind == "region":
        unknown = sorted(set(spec) - _REGION_OPTIONS)
        if unknown:
            raise SweepError(f"{where} {key}: unknown option(s) {unknown}; allowed: {sorted(_REGION_OPTIONS)}")
        if key not in _POSITIONS:
            raise SweepError(f"{where} {key}: region draws a position: only for {' and '.join(_POSITIONS)}")
        regions = spec["region"] if isinstance(spec["region"], list) else [spec["region"]]
        if not regions or any(r not in REGIONS for r in regions):
            raise SweepError(
                f"{where} {key}: region must be one of {REGIONS} or a list of them, got {spec['region']!r}"
            )
        for option in ("margin", "depth", "reach"):
            v = spec.get(option)
            if v is not None and (
                isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or not math.isfinite(v)
            ):
                raise SweepError(f"{where} {key}: {option} must be a number >= 0 (m), got {v!r}")
        if spec.get("depth", 0.5) < spec.get("margin", 0.0):
            raise SweepError(f"{where} {key}: depth must be at least margin, got {spec.get('depth', 0.5)!r}")
        centre = spec.get("centre")
        if centre is not None and not (
            isinstance(centre, list)
            and len(centre) == position_size(robot)
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in centre)
        ):
            raise SweepError(f"{where} {key}: centre needs {position_size(robot)} numbers (m), got {centre!r}")
        if centre is not None and "reach" not in spec:
            raise SweepError(f"{where} {key}: centre is the centre of the ball of radius reach: give reach too")
        try:
            space = workspace(robot, spec.get("reach"), centre)
        except ValueError as e:
            raise SweepError(f"{where} {key}: {e} (option reach)") from None
        surfaces = spec.get("surfaces")
        if surfaces is not None and not (
            isinstance(surfaces, list) and surfaces and all(s in space.surfaces for s in surfaces)
        ):
            raise SweepError(
                f"{where} {key}: surfaces must be a list of {list(space.surfaces)} ({space.kind}), got {surfaces!r}"
            )
        return Draw(key, kind, {**spec, "region": regions}, size, space)
    if len(spec) != 1:
        raise SweepError(f"{where} {key}: {kind} takes no options, got {sorted(set(spec) - {kind})}")
    if kind == "choice":
        if not isinstance(spec["choice"], list) or not spec["choice"]:
            raise SweepError(f"{where} {key}: choice needs a non-empty list of values, got {spec['choice']!r}")
        return Draw(key, kind, spec, None)
    _bounds(key, spec[kind], size, where)
    if kind == "log_uniform" and np.min(spec[kind]) <= 0:
        raise SweepError(f"{where} {key}: log_uniform needs bounds > 0, got {spec[kind]!r}")
    return Draw(key, kind, spec, size)


def parse_sweep(data: dict, source: str = "<dict>", folder: Path | None = None) -> Sweep:
    """A :class:`Sweep` from ``data``, a sweep file's table as TOML parses it (module docstring), checked key by
    key; a :class:`SweepError` names the key to fix. ``source`` is the file named in the messages, whose stem is
    the default name. A base scenario given as a relative .toml path is taken relative to ``folder`` (the
    file's), or to the working folder when ``folder`` is None."""
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise SweepError(f"{source}: unknown key(s) {unknown}; allowed: {sorted(_TOP_KEYS)}")
    if "scenario" not in data or not isinstance(data["scenario"], str):
        raise SweepError(f"{source}: scenario: give the base scenario, a shipped name or a .toml path")
    ref = data["scenario"]
    if ref.endswith(".toml") and folder is not None and not Path(ref).is_absolute():
        ref = str(folder / ref)
    try:
        base, base_source = scenario_data(ref)
        base_scenario = parse_scenario(base, base_source)
        robot = base_scenario.robot
    except ScenarioError as e:
        raise SweepError(f"{source}: scenario = {data['scenario']!r}: {e}") from None
    schemes = data.get("schemes", list(SCHEMES))
    if not (
        isinstance(schemes, list) and schemes and all(isinstance(s, str) and s.upper() in SCHEMES for s in schemes)
    ):
        raise SweepError(f"{source}: schemes must be a non-empty list of {', '.join(SCHEMES)}, got {schemes!r}")
    numbers = {}
    for key, default, low in (("samples", 1, 1), ("seed", 0, 0)):
        v = data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise SweepError(f"{source}: {key} must be an integer >= {low}, got {v!r}")
        numbers[key] = v
    tables = {}
    for name in ("set", "grid", "random"):
        table = data.get(name, {})
        if not isinstance(table, dict):
            raise SweepError(f"{source}: [{name}] must be a table of scenario keys, got {table!r}")
        tables[name] = _flatten(table)
        for key in tables[name]:
            _check_key(key, f"{source}: [{name}]")
    seen: dict[str, str] = {}
    for name, table in tables.items():
        for key in table:
            if key in seen:
                raise SweepError(f"{source}: {key} is in [{seen[key]}] and in [{name}]; give it in one of them")
            seen[key] = name
    fixed = tables["set"]
    for key, value in fixed.items():
        _check_value(base, base_source, key, value, f"{source}: [set]")
    with_fixed = _apply(base, fixed)
    grid = {}
    for key, values in tables["grid"].items():
        if not isinstance(values, list) or not values:
            raise SweepError(f"{source}: [grid] {key}: needs a non-empty list of values, got {values!r}")
        for i, value in enumerate(values):
            if value in values[:i]:
                raise SweepError(f"{source}: [grid] {key}: {value!r} is listed twice (the same runs twice)")
            _check_value(with_fixed, base_source, key, value, f"{source}: [grid]")
        grid[key] = values
    draws = {key: _draw(key, spec, robot, f"{source}: [random]") for key, spec in tables["random"].items()}
    if draws and "samples" not in data:
        raise SweepError(f"{source}: samples: give the number of random draws of [random]")
    if not draws and numbers["samples"] > 1:
        raise SweepError(f"{source}: samples: without [random] every sample is the same run; leave samples out")
    for key, d in draws.items():
        _check_value(with_fixed, base_source, key, d.value(np.random.default_rng(0), 0), f"{source}: [random]")
    name = data.get("name", Path(source).stem)
    return Sweep(
        name=str(name),
        description=str(data.get("description", "")).strip(),
        source=source,
        base=base,
        base_source=base_source,
        schemes=tuple(s.upper() for s in schemes),
        samples=numbers["samples"],
        seed=numbers["seed"],
        fixed=fixed,
        grid=grid,
        draws=draws,
        robot=robot,
    )


def sweep_names() -> list[str]:
    """The sweep files shipped with the package."""
    return sorted(
        p.name[:-5] for p in resources.files("drrac_ctrl").joinpath("sweeps").iterdir() if p.name.endswith(".toml")
    )


def load_sweep(name_or_path: str | Path) -> Sweep:
    """Load a shipped sweep by name (:func:`sweep_names`) or a sweep file by path (``name_or_path`` ending in
    .toml), whose base scenario path is relative to the file's folder."""
    p = Path(name_or_path)
    if p.suffix == ".toml":
        if not p.is_file():
            raise SweepError(f"sweep file {p} does not exist (shipped sweeps: {', '.join(sweep_names())})")
        text, source, folder = p.read_text(), str(p), p.parent
    else:
        entry = resources.files("drrac_ctrl").joinpath("sweeps", f"{name_or_path}.toml")
        if not entry.is_file():
            raise SweepError(
                f"no sweep {str(name_or_path)!r} (sweeps: {', '.join(sweep_names())}, or give a .toml path)"
            )
        text, source, folder = entry.read_text(), f"{name_or_path}.toml", None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{source}: not valid TOML: {e}") from None
    return parse_sweep(data, source, folder)
