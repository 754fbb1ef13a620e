"""The figures name what they show for any arm: the controlled point, sigma_min; PUMA geometry only for a PUMA."""

import matplotlib.pyplot as plt
import pytest

from drrac_ctrl.plots import _rows, _top_view
from drrac_ctrl.scenario import load_scenario, parse_scenario, run_scenario

UR5E_REACH = {
    "name": "t",
    "robot": "ur5e",
    "stop_time": 0.03,
    "plot": "position",
    "controller": {"task": "pose"},
    "start": {"position": [-0.45, -0.2, 0.35], "orientation": [0, 1, 0, 0], "seed_deg": [0, -60, 90, -120, -90, 0]},
    "setpoint": {"target": [-0.95, -0.35, 0.45]},
}


@pytest.mark.parametrize(
    "scenario, circle", [(load_scenario("puma-exp2"), True), (parse_scenario(UR5E_REACH, "t.toml"), False)]
)
def test_top_view_draws_the_d3_circle_only_for_a_puma_type_arm(scenario, circle):
    runs = [run_scenario(scenario, "DRRAC", controller="reference", plant="reference", stop_time=0.03)]
    fig, ax = plt.subplots()
    _top_view(ax, scenario, runs)
    labels = ax.get_legend_handles_labels()[1]
    plt.close(fig)
    assert "controlled point, DRRAC" in labels and not any("wrist" in label for label in labels)
    assert any(label.startswith("singular circle, radius d3 = 0.15005 m") for label in labels) == circle
    titles = [title for title, _, _ in _rows(scenario, runs[0])]
    assert titles[-1] == "smallest singular value of the task Jacobian"
    assert ("orientation error (rotation angle to the target)" in titles) == (scenario.task == "pose")
