"""SSP export: a valid SSP 1.0 archive that FMPy's own SSP simulator runs to our master's result.

FMPy's simulate_ssp is a Jacobi master with connections starting at zero (see drrac_ctrl/ssp.py), so the
reference here is Master.run(ordering="jacobi", initial_inputs="zero") of the same scenario.
"""

from __future__ import annotations

import dataclasses
import zipfile

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd, read_ssv

from drrac_ctrl.scenario import ScenarioError, build_master, load_scenario
from drrac_ctrl.ssp import PARAMETERS, experiment, export_ssp, run_ssp


@pytest.fixture(scope="module")
def exp2_archive(tmp_path_factory):
    return export_ssp(
        load_scenario("puma-exp2"), tmp_path_factory.mktemp("ssp") / "exp2.ssp", scheme="DARAC", stop_time=0.3
    )


def master_run(name: str, scheme: str, stop: float, **kw) -> np.ndarray:
    sc = load_scenario(name)
    with build_master(sc, scheme) as m:
        return m.run(stop, sc.Ts, **kw)


def test_archive_is_valid_ssp_with_both_fmus_and_parameters(exp2_archive):
    with zipfile.ZipFile(exp2_archive) as z:
        names = set(z.namelist())
    assert names == {"SystemStructure.ssd", PARAMETERS, "resources/DRRAC_Puma560.fmu", "resources/Puma560.fmu"}
    ssd = read_ssd(str(exp2_archive))  # validates against the SSP 1.0 schema
    assert [c.name for c in ssd.system.elements] == ["controller", "plant"]
    assert len(ssd.system.connections) == 6 + 6 + 6  # q, qd -> controller; tau -> plant
    params = {p.name: p for p in read_ssv(str(exp2_archive), resource=PARAMETERS).parameters}  # validates too
    assert params["controller.scheme"].type == "Integer" and params["controller.scheme"].value == "2"  # DARAC
    assert params["controller.friction"].value == "false" and params["plant.saturation"].value == "true"
    assert float(params["controller.r_d[1]"].value) == -0.05 and float(params["controller.Ts"].value) == 0.003
    q0, _ = load_scenario("puma-exp2").initial_state()
    np.testing.assert_array_equal([float(params[f"plant.q0[{i + 1}]"].value) for i in range(6)], q0)
    assert experiment(exp2_archive) == (0.0, pytest.approx(0.3), 0.003)


def test_fmpy_ssp_simulation_equals_the_master(exp2_archive):
    ssp = run_ssp(exp2_archive)
    ours = master_run("puma-exp2", "DARAC", 0.3, ordering="jacobi", initial_inputs="zero")
    n = len(ssp)
    assert n == 100
    np.testing.assert_allclose(ssp["time"], ours["time"][:n], atol=1e-12)
    # FMPy's row i holds the values after the step from t_i: the controller's sample i, the plant at t_(i+1).
    for field in (
        "controller.tau[1]",
        "controller.tau[6]",
        "controller.pos_err",
        "controller.sigma_min",
        "controller.r[3]",
    ):
        np.testing.assert_allclose(ssp[field], ours[field][:n], rtol=0, atol=1e-12)
    for field in ("plant.q[1]", "plant.q[3]", "plant.qd[2]", "plant.qd[6]"):
        np.testing.assert_allclose(ssp[field], ours[field][1 : n + 1], rtol=0, atol=1e-12)


def test_jacobi_ssp_result_differs_from_gauss_seidel(exp2_archive):
    """The documented limitation: one step of delay in the loop and a zero first sample."""
    ssp = run_ssp(exp2_archive)
    gs = master_run("puma-exp2", "DARAC", 0.3)
    dq = np.max(np.abs(ssp["plant.q[1]"] - gs["plant.q[1]"][1:]))
    assert 1e-5 < dq < 1e-2


def test_planar_arm_archive(tmp_path):
    """The two-link arm (no orientation input) exports with the plant FMU and runs the same way."""
    path = export_ssp(load_scenario("two-link-singular"), tmp_path / "tl.ssp", stop_time=0.1)
    ssp = run_ssp(path)
    sc = load_scenario("two-link-singular")
    with build_master(sc, "DRRAC", plant="fmu") as m:
        ours = m.run(0.1, sc.Ts, ordering="jacobi", initial_inputs="zero")
    np.testing.assert_allclose(ssp["plant.q[2]"], ours["plant.q[2]"][1:], rtol=0, atol=1e-12)


def test_changing_setpoints_cannot_be_exported(tmp_path):
    sc = load_scenario("puma-exp1")
    sc = dataclasses.replace(sc, setpoint={"kind": "line", "target": [0.15, -0.15, 0.8], "duration": 4.0})
    with pytest.raises(ScenarioError, match="an SSP holds FMUs only"):
        export_ssp(sc, tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()
