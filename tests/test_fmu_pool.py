"""FMU instances reused across runs (FMUPool: fmi2Reset, fmi3Reset) give the runs of fresh instances, bit for bit."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from drrac_ctrl.components import FMUError, FMUPool
from drrac_ctrl.fmu import ensure_fmus
from drrac_ctrl.scenario import load_scenario, run_scenario


def _same(a, b) -> None:
    assert a.result.dtype.names == b.result.dtype.names and a.stopped == b.stopped
    for name in a.result.dtype.names:
        assert np.array_equal(a.result[name], b.result[name]), name


@pytest.mark.parametrize("fmi", [2, 3])
def test_reused_instances_run_as_fresh_ones(fmi):
    sc = dataclasses.replace(load_scenario("two-link-outside"), stop_time=0.6)
    pool = FMUPool(ensure_fmus(sc.robot, fmi))
    # RAC and DARAC stop early here with the plant FMU (a joint beyond 100 rad/s), DRRAC runs to the end
    cases = [(s, p) for p in ("fmu", "ideal") for s in ("RAC", "DARAC", "DRRAC")] * 2
    fresh = {case: run_scenario(sc, case[0], plant=case[1], fmi=fmi) for case in cases[:6]}
    assert fresh[("RAC", "fmu")].stopped and not fresh[("DRRAC", "fmu")].stopped
    for case in cases:
        _same(run_scenario(sc, case[0], plant=case[1], fmu_pool=pool), fresh[case])
    assert pool.instantiations == 2  # one controller and one plant instance did all twelve runs
    folders = [e[2] for e in pool._extracted.values()]
    assert all(os.path.isdir(f) for f in folders)
    pool.close()
    assert not any(os.path.exists(f) for f in folders)


def test_an_instance_in_the_error_state_is_freed_not_reused():
    sc = load_scenario("two-link-outside")
    pool = FMUPool(ensure_fmus(sc.robot))
    unbounded = dataclasses.replace(sc, max_joint_speed=1e308, stop_time=1.0)  # DARAC's plant state diverges
    with pytest.raises(FMUError, match="the state diverged"):
        run_scenario(unbounded, "DARAC", plant="fmu", fmu_pool=pool)
    assert pool.instantiations == 2
    _same(run_scenario(sc, "DRRAC", plant="fmu", fmu_pool=pool), run_scenario(sc, "DRRAC", plant="fmu"))
    assert pool.instantiations == 3  # a new plant instance; the controller's was reused
    pool.close()
