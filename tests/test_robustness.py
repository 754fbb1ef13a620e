"""VRRAC on random two-link cases (tests/robustness.py): targets inside, on and beyond the workspace boundaries,
random starts, controller FMU on ideal computed torque. The README's figure is the same measurement with 200
cases (``python tests/robustness.py``)."""

import pytest
import robustness

N = 12  # 4 per region


@pytest.mark.parametrize("case", robustness.cases(N), ids=lambda c: f"{c.region.replace(' ', '-')}")
def test_vrrac_does_not_diverge_fluctuate_or_keep_moving(case):
    out = robustness.run_case(case, "VRRAC")
    assert not out.diverged and out.peak_speed < robustness.DIVERGED
    assert out.passes <= 1, out  # at most a transit through the singular configuration, no fluctuation
    if not robustness.slow_valley(case):
        assert out.at_rest, out
