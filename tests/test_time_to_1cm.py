"""Time to 1 cm (drrac_ctrl.summary) against the closed-loop response it measures.

With ideal computed torque (eq. 5) away from singularities the tip obeys e'' = -K_P e - K_D e' along the straight
line to a step target: with K_P = 100, K_D = 20 (critically damped, wn = 10 rad/s) the error from e0 is
e(t) = e0 (1 + wn t) exp(-wn t), sampled at Ts = 5 ms with the torque held over each sample.
"""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq

from drrac_ctrl.scenario import load_scenario, parse_scenario, run_scenario, scenario_data


def test_time_to_1cm_is_where_the_pd_response_enters_the_band():
    data, source = scenario_data("two-link-singular")
    data["setpoint"]["target"] = [0.3, 0.5]  # from (0, 0.5): 0.3 m along x, well inside the workspace
    run = run_scenario(parse_scenario(data, source), "DRRAC")
    s = run.summary()
    wn, e0 = 10.0, 0.3
    t = brentq(lambda t: e0 * (1 + wn * t) * math.exp(-wn * t) - 0.01, 0.05, 2.0)
    assert s.t_1cm == pytest.approx(t, abs=0.006)  # the sampled loop: within a sample
    assert s.final_pos_err < 1e-9
    err = run.result["controller.pos_err"]
    k = list(run.result["time"]).index(s.t_1cm)
    assert err[k - 1] >= 0.01 and max(err[k:]) < 0.01


def test_no_time_to_1cm_when_the_run_ends_farther():
    s = run_scenario(load_scenario("two-link-outside"), "DRRAC").summary()  # stops 0.2 m short, on the boundary
    assert s.t_1cm is None and s.final_pos_err > 0.19
