"""Back-to-back: the C FMUs and the numpy reference components give the same co-simulation.

The reference controller (SampledController) and plant (rk4_step) implement the same equations
independently of the C core; a whole experiment run with both FMUs must match a run with both reference
components. DARAC's fluctuation at a singularity amplifies rounding differences, so its comparison
also checks how far they grow.
"""

from __future__ import annotations

import numpy as np
import pytest

from drrac_ctrl.results import columns
from drrac_ctrl.scenario import load_scenario, run_scenario


def compare(name: str, scheme: str, stop_time: float | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    sc = load_scenario(name)
    fmu = run_scenario(sc, scheme, controller="fmu", plant="fmu", stop_time=stop_time).result
    ref = run_scenario(sc, scheme, controller="reference", plant="reference", stop_time=stop_time).result
    assert fmu.dtype.names == ref.dtype.names and len(fmu) == len(ref)
    dq = np.max(np.abs(columns(fmu, "plant.q") - columns(ref, "plant.q")), axis=1)
    dqd = np.max(np.abs(columns(fmu, "plant.qd") - columns(ref, "plant.qd")), axis=1)
    tau = columns(ref, "controller.tau")
    dtau = np.max(np.abs(columns(fmu, "controller.tau") - tau), axis=1) / (1.0 + np.max(np.abs(tau), axis=1))
    return fmu, ref, {"q": dq, "qd": dqd, "tau": dtau}


@pytest.mark.slow
def test_whole_drrac_experiment_fmu_equals_reference():
    """puma-exp3 (pose task, SVD of the 6 x 6 Jacobian, speed constraint, approach to q5 = 0), all 6 s."""
    fmu, ref, d = compare("puma-exp3", "DRRAC")
    assert fmu["time"][-1] == pytest.approx(6.0, abs=0.003)
    assert d["q"].max() < 1e-8 and d["qd"].max() < 1e-8 and d["tau"].max() < 1e-8
    for field in ("controller.pos_err", "controller.ori_err", "controller.sigma_min", "controller.rho"):
        np.testing.assert_allclose(fmu[field], ref[field], rtol=1e-8, atol=1e-12)


@pytest.mark.slow
def test_darac_fluctuation_amplifies_rounding_but_stays_within_tolerance():
    """puma-exp2 with DARAC: joint 1 swings through the boundary from t = 0.8 s; differences of the
    order of the rounding error start to grow only then, and stay far below 1e-8 over 4 s."""
    fmu, ref, d = compare("puma-exp2", "DARAC", stop_time=4.0)
    t = fmu["time"]
    before = t < 0.8
    assert d["q"][before].max() < 1e-13  # before the first contact with the singular circle
    assert d["q"].max() < 1e-8 and d["tau"].max() < 1e-8


def test_two_link_dynamics_run_fmu_equals_reference():
    """The planar arm with the plant dynamics, DRRAC through the boundary singularity (whip and stop)."""
    _, _, d = compare("two-link-outside", "DRRAC", stop_time=0.6)
    assert d["q"].max() < 1e-8 and d["qd"].max() < 1e-8 and d["tau"].max() < 1e-8
