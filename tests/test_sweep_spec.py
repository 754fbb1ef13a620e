"""Sweep files: their runs (grids, seeded draws, regions, schemes) and errors that name the key to fix."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drrac_ctrl.laws import SCHEMES
from drrac_ctrl.scenario import load_scenario
from drrac_ctrl.sweeps import SweepError, load_sweep, parse_sweep, sweep_names


def sweep(**data):
    return parse_sweep({"scenario": "two-link-outside", **data}, "test.toml")


def test_shipped_sweep_is_found_by_name_and_runs_every_scheme():
    assert "two-link-random" in sweep_names()
    s = load_sweep("two-link-random")
    assert s.schemes == tuple(SCHEMES)  # every scheme, a new one included without an edit
    runs = s.runs()
    assert len(runs) == 200 * len(SCHEMES)
    assert [r.scheme for r in runs[: len(SCHEMES)]] == list(SCHEMES)
    regions = [s.workspace().region(r.params["setpoint.target"]) for r in runs[:: len(SCHEMES)]]
    assert regions[:6] == ["inside", "on", "beyond"] * 2
    assert all(r.scenario.stop_time == 3.0 for r in runs)


def test_grid_is_every_combination_and_set_changes_every_run():
    s = sweep(
        set={"stop_time": 0.5},
        grid={"controller": {"rho_max": [0.02, 0.08]}, "plant.friction": [True, False]},
        schemes=["darac", "DRRAC"],
    )
    runs = s.runs()
    assert len(runs) == 2 * 2 * 2 and len({r.run_id for r in runs}) == 8
    combos = {(r.scenario.controller["rho_max"], r.scenario.plant["friction"], r.scheme) for r in runs}
    assert combos == {(a, b, c) for a in (0.02, 0.08) for b in (True, False) for c in ("DARAC", "DRRAC")}
    base = load_scenario("two-link-outside")
    assert all(
        r.scenario.stop_time == 0.5 and r.scenario.controller["kp_pos"] == base.controller["kp_pos"] for r in runs
    )


def test_draws_are_seeded_per_sample_and_key():
    spec = {
        "samples": 5,
        "seed": 3,
        "random": {
            "controller.kp_pos": {"uniform": [50.0, 150.0]},
            "start.q_deg": {"uniform": [[-10.0, 10.0], [170.0, 180.0]]},
            "controller.rho_width": {"log_uniform": [100.0, 10000.0]},
            "plant.friction": {"choice": [True, False]},
        },
    }
    runs = sweep(**spec).runs()
    again = sweep(**spec).runs()
    assert [r.run_id for r in runs] == [r.run_id for r in again]
    more = sweep(**{**spec, "samples": 8}).runs()  # more samples keep the earlier runs
    assert [r.run_id for r in more[: len(runs)]] == [r.run_id for r in runs]
    reordered = sweep(**{**spec, "random": dict(reversed(list(spec["random"].items())))}).runs()
    assert {r.run_id for r in reordered} == {r.run_id for r in runs}
    other = sweep(**{**spec, "seed": 4}).runs()
    assert not {r.run_id for r in other} & {r.run_id for r in runs}
    for r in runs:
        assert 50.0 <= r.params["controller.kp_pos"] <= 150.0
        q = r.params["start.q_deg"]
        assert -10.0 <= q[0] <= 10.0 and 170.0 <= q[1] <= 180.0 and "position" not in r.scenario.start
        assert 100.0 <= r.params["controller.rho_width"] <= 10000.0
    kp = [r.params["controller.kp_pos"] for r in runs[:: len(SCHEMES)]]
    assert len(set(kp)) == 5
    logs = np.log10([r.params["controller.rho_width"] for r in sweep(**{**spec, "samples": 400}).runs()])
    assert abs(np.mean(logs) - 3.0) < 0.15  # uniform in the logarithm: mean log10 halfway between 2 and 4


def test_region_draws_measure_the_target():
    s = sweep(
        samples=9,
        schemes=["DRRAC"],
        random={
            "setpoint.target": {
                "region": ["inside", "on", "beyond"],
                "margin": 0.02,
                "depth": 0.3,
                "surfaces": ["outer"],
            }
        },
    )
    for i, r in enumerate(s.runs()):
        radius = math.hypot(*r.params["setpoint.target"])  # l1 + l2 = 1 m
        assert [radius <= 0.98, abs(radius - 1.0) < 1e-12, 1.02 <= radius <= 1.3][i % 3], (i, radius)


@pytest.mark.parametrize(
    "data, message",
    [
        ({"scenarioo": "x"}, "unknown key(s) ['scenarioo']"),
        ({"schemes": ["DRAC"]}, "schemes must be a non-empty list of"),
        ({"samples": 0}, "samples must be an integer >= 1"),
        ({"set": {"controller.kp_poss": 1.0}}, "[set] controller.kp_poss = 1.0: "),
        ({"set": {"robot": "puma560"}}, "[set] robot: not a key of the base scenario"),
        ({"grid": {"plant.friction": []}}, "[grid] plant.friction: needs a non-empty list"),
        ({"grid": {"plant.friction": [True, True]}}, "[grid] plant.friction: True is listed twice"),
        ({"samples": 3}, "samples: without [random] every sample is the same run"),
        ({"grid": {"plant.friction": ["yes"]}}, "[grid] plant.friction = 'yes': "),
        ({"grid": {"controller.kd_pos": [20.0, -1.0]}}, "[grid] controller.kd_pos = -1.0: "),
        ({"random": {"controller.kp_pos": {"uniform": [1.0, 2.0]}}}, "samples: give the number of random draws"),
        (
            {"samples": 2, "random": {"controller.kp_pos": {"uniform": [2.0, 1.0]}}},
            "[random] controller.kp_pos: needs [low, high]",
        ),
        (
            {"samples": 2, "random": {"controller.kp_pos": {"normal": [2.0, 1.0]}}},
            "[random] controller.kp_pos: needs a table with one of",
        ),
        (
            {"samples": 2, "random": {"controller.kp_pos": [1.0, 2.0]}},
            "[random] controller.kp_pos: needs a table with one of",
        ),
        (
            {"samples": 2, "random": {"start.q_deg": {"uniform": [[0.0, 1.0]]}}},
            "[random] start.q_deg: needs [low, high]",
        ),
        (
            {"samples": 2, "random": {"controller.kp_pos": {"region": "inside"}}},
            "[random] controller.kp_pos: region draws a position",
        ),
        (
            {"samples": 2, "random": {"setpoint.target": {"region": "outside"}}},
            "[random] setpoint.target: region must be one of",
        ),
        (
            {"samples": 2, "random": {"setpoint.target": {"region": "on", "surfaces": ["cylinder"]}}},
            "[random] setpoint.target: surfaces",
        ),
        (
            {"samples": 2, "random": {"setpoint.target": {"region": "on", "depht": 1}}},
            "[random] setpoint.target: unknown option",
        ),
        (
            {"set": {"plant.model": "ideal"}, "grid": {"plant.model": ["ideal"]}},
            "plant.model is in [set] and in [grid]",
        ),
        ({"samples": 2, "random": {"controller.kp_pos": {"uniform": [-5.0, -1.0]}}}, "[random] controller.kp_pos = -"),
    ],
)
def test_errors_name_the_key(data, message):
    with pytest.raises(SweepError) as e:
        sweep(**data)
    assert str(e.value).startswith("test.toml: ") and message in str(e.value)


def test_missing_files_and_scenarios_are_named(tmp_path):
    with pytest.raises(SweepError, match="no sweep 'nope'.*two-link-random"):
        load_sweep("nope")
    (tmp_path / "s.toml").write_text('scenario = "no-such-scenario"\n')
    with pytest.raises(SweepError, match="s.toml: scenario = 'no-such-scenario': no scenario"):
        load_sweep(tmp_path / "s.toml")
    (tmp_path / "s.toml").write_text('scenario = "two-link-outside"\n[grid\n')
    with pytest.raises(SweepError, match="not valid TOML"):
        load_sweep(tmp_path / "s.toml")


def test_base_scenario_file_is_relative_to_the_sweep_file(tmp_path):
    base = load_scenario("two-link-singular").source
    from importlib import resources

    (tmp_path / "base.toml").write_text(resources.files("drrac_ctrl").joinpath("scenarios", base).read_text())
    (tmp_path / "s.toml").write_text('scenario = "base.toml"\nschemes = ["DRRAC"]\n')
    (run,) = load_sweep(tmp_path / "s.toml").runs()
    assert run.scenario.name == "two-link-singular" and run.scheme == "DRRAC"
