"""The plant FMUs in Model Exchange under fmusim, the Modelica Association's reference simulator, with CVODE.

fmusim restarts CVODE after an event only when fmi2NewDiscreteStates (fmi3UpdateDiscreteStates) reports
valuesOfContinuousStatesChanged, and CVODE integrates past a root before it reports it: without a restart
the rest of that step keeps the old modes. FMPy restarts after every event, so these runs see what FMPy
cannot. Runs where joints stick and slip, checked against the hybrid model of fmu_src/core/plant.h
evaluated with plant.dynamics, and against FMPy's CVODE on the same run; each for the FMI 2.0 and the FMI
3.0 FMUs.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmu_support import fmus
from importers import read_csv, require_tool

import plant
from drrac_ctrl.fmu import build_fmus
from plant.dynamics import bias, gravity_torque, kinetic_energy, mass_matrix, potential_energy

pytestmark = pytest.mark.slow  # whole experiments and external tools

Columns = dict[str, np.ndarray]  # fmusim's CSV by column name; FMPy's structured result reads alike

RTOL = 1e-8  # both integrators for the comparison: CVODE BDF, atol = rtol (nominals 1), global error ~100 rtol
OUTPUT = 1e-3  # output interval of both (and fmusim's Euler step)
PUMA_HELD = [0.0, -1.5, 1.6, 0.0, 0.0, 0.0]  # gravity torques within every Coulomb band: the arm rests


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def fmi(request) -> int:
    """The FMI version of the FMUs under test."""
    return request.param


@pytest.fixture(scope="module")
def friction_arm(tmp_path_factory, fmi) -> tuple[plant.Robot, Path]:
    """The two-link arm with Coulomb and viscous friction added (its published data has none), and its plant
    FMU."""
    d = tmp_path_factory.mktemp("friction_arm")
    text = (plant.robot.ROBOTS_DIR / "two_link.toml").read_text()
    text = text.replace('"TwoLinkArm"', '"TwoLinkFriction"').replace("Tc = [0.0, 0.0]", "Tc = [3.0, -2.0]")
    (d / "arm.toml").write_text(text.replace("B = 0.0", "B = 0.2"))
    return plant.load_robot(d / "arm.toml"), build_fmus([d / "arm.toml"], d, kinds=["plant"], fmi=fmi)[
        "TwoLinkFriction"
    ]["plant"]


def _fmusim(
    tmp_path: Path,
    fmu: Path,
    stop: float,
    *,
    tol: float | None = None,
    start: dict | None = None,
    tau: dict | None = None,
    log: bool = False,
    solver: str = "cvode",
) -> tuple[Columns, str]:
    """fmusim --interface-type me --solver cvode (or euler); tau = {name: [(time, value), ...]} becomes its
    --input-file. Checks what its exit code does not: the results are finite and reach the stop time."""
    out = tmp_path / f"{fmu.stem}.csv"
    cmd = [
        str(require_tool("fmusim/fmusim")),
        "--interface-type",
        "me",
        "--solver",
        solver,
        "--stop-time",
        repr(stop),
        "--output-interval",
        repr(OUTPUT),
        "--output-file",
        str(out),
    ]
    if tol:
        cmd += ["--tolerance", repr(tol)]
    for name, value in (start or {}).items():
        cmd += ["--start-value", name, str(value)]
    if tau:
        ((name, points),) = tau.items()
        (tmp_path / "in.csv").write_text(f'"time","{name}"\n' + "".join(f"{t!r},{v!r}\n" for t, v in points))
        cmd += ["--input-file", str(tmp_path / "in.csv")]
    if log:
        cmd += ["--log-fmi-calls"]
    run = subprocess.run([*cmd, str(fmu)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr
    res = read_csv(out)
    assert all(np.all(np.isfinite(column)) for column in res.values())
    assert res["time"][-1] == pytest.approx(stop, abs=1e-12) and len(res["time"]) > 100
    return res, run.stdout


def _fmpy(fmu: Path, stop: float, *, start: dict | None = None, tau: dict | None = None) -> np.ndarray:
    """The same run in FMPy's CVODE at RTOL."""
    import fmpy

    signal = None
    if tau:
        ((name, points),) = tau.items()
        signal = np.array(points, dtype=[("time", float), (name, float)])
    return fmpy.simulate_fmu(
        str(fmu),
        fmi_type="ModelExchange",
        solver="CVode",
        stop_time=stop,
        relative_tolerance=RTOL,
        output_interval=OUTPUT,
        start_values=start or {},
        input=signal,
    )


def _states(res: Columns | np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    return tuple(np.array([res[f"{b}[{i + 1}]"] for i in range(n)]).T for b in ("q", "qd"))


def _events(res: Columns | np.ndarray) -> np.ndarray:
    """Rows recorded just before an event (the next row is the same instant after it)."""
    return np.flatnonzero(np.diff(res["time"]) == 0)


def _held(robot: plant.Robot, q, qd, tau, rest: np.ndarray) -> np.ndarray:
    """The hybrid model's holding torques (core/plant.h) from plant.dynamics: the joints in rest stay still,
    the others obey M_FF qdd_F = (tau - f)_F, and static friction must supply hold = tau - f - M qdd."""
    f = bias(robot, q, np.where(rest, 0.0, qd))  # no Coulomb torque on a joint at rest
    M, free = mass_matrix(robot, q), ~rest
    qdd = np.zeros(robot.n)
    qdd[free] = np.linalg.solve(M[np.ix_(free, free)], (tau - f)[free])
    return tau - f - M @ qdd


def _check_hybrid(robot: plant.Robot, res: Columns, tau=lambda t: 0.0) -> dict[str, int]:
    """Every stretch between events obeys the hybrid model: a joint at rest stays exactly still and is held
    within its Coulomb levels, or, released at the event, slips from the next sample on the way of the
    torque that held it, beyond its Coulomb level (at the level itself where it broke away from rest: the
    root of its indicator); a slipping joint keeps its direction and comes to rest only at an event, where
    its velocity crosses zero. tau(t): the joint torques. Returns how many times a joint broke away from
    rest, came to rest, and came to rest and slipped away again at once."""
    hi, lo = np.array([L.coulomb for L in robot.links]).T
    q, qd = _states(res, robot.n)
    t, ev = res["time"], _events(res)
    counts = {"break-away": 0, "rest": 0, "reversal": 0}
    for a, b in zip(np.r_[0, ev + 1], np.r_[ev, len(t) - 1]):  # rows a..b between two events
        rest = qd[a] == 0
        released = rest & np.any(qd[a + 1 : b + 1] != 0, axis=0)
        stuck, torque = rest & ~released, np.broadcast_to(tau(t[a]), (robot.n,))
        held = _held(robot, q[a], qd[a], torque, stuck)
        assert np.all(~stuck | ((lo - 1e-9 <= held) & (held <= hi + 1e-9))), (t[a], held)
        for i in range(robot.n):
            if stuck[i]:
                assert np.all(q[a : b + 1, i] == q[a, i]) and np.all(qd[a : b + 1, i] == 0), (t[a], i)
                continue
            first = a + 1 if rest[i] else a
            s = np.sign(qd[first, i])
            assert np.all(np.sign(qd[first:b, i]) == s) and s * qd[b, i] > -1e-9, (t[a], i)
            if b + 1 < len(t) and qd[b + 1, i] == 0:  # it comes to rest at the next event
                assert abs(qd[b, i]) < 1e-9, (t[b], i)
                counts["rest"] += 1
        if released.sum() == 1:  # Karnopp's first round: held with every joint at rest, it was beyond its level
            (i,) = np.flatnonzero(released)
            hold = _held(robot, q[a], qd[a], torque, rest)[i]
            level = hi[i] if hold > 0 else lo[i]
            assert np.sign(qd[a + 1, i]) == np.sign(hold) and abs(hold) > abs(level) * (1 - 1e-9), (t[a], i)
            if a > 0 and qd[a - 1, i] == 0:  # it broke away from rest: at the root the held torque is the level
                assert hold == pytest.approx(level, rel=1e-9), (t[a], i)
                counts["break-away"] += 1
            elif a > 0:
                counts["reversal"] += 1
    return counts


def _compare_with_fmpy(robot: plant.Robot, a: Columns, b: np.ndarray, trajectories: bool = True) -> None:
    """fmusim (a) and FMPy (b), both CVODE at RTOL from the same state: the same events at the same times,
    and trajectories within the sum of their global errors, 100 RTOL max|x| each (integrating the rest of
    a step in the old modes leaves that margin by orders of magnitude). With a time-varying input only the
    events are compared: both importers set the input in the root function alone, so their right-hand
    sides hold tau over an internal step, and their steps differ."""
    ea, eb = a["time"][_events(a)], b["time"][_events(b)]
    assert len(ea) == len(eb) and np.allclose(ea, eb, rtol=0, atol=1e-6 if trajectories else 1e-9), (ea, eb)
    if trajectories:
        xa, xb = (np.hstack(_states(r, robot.n)) for r in (a, b))
        assert xa.shape == xb.shape
        assert np.max(np.abs(xa - xb)) < 200 * RTOL * max(1.0, np.max(np.abs(xb)))


def _restarts_at_every_mode_change(log: str, n_events: int, euler: bool = False) -> None:
    """From fmusim's log of FMI calls: initialization changes nothing, every event of the run changes a
    mode and asks for the restart, and no event indicator restarts at exactly 0. fmusim's Euler detects a
    crossing as FMI defines it, z > 0 against z <= 0, so an indicator restarting at 0 on the positive side
    would cross as soon as it moves: an event that changes nothing. (Its first step has such an event
    whatever the FMU does: it starts from indicators of 0.)"""
    flags = re.findall(r"fmi(?:2NewDiscreteStates|3UpdateDiscreteStates)\(.*valuesOfContinuousStatesChanged=(\d)", log)
    assert flags == ["0"] * (1 + euler) + ["1"] * (n_events - euler)
    for after in re.split(r"fmi[23]EnterContinuousTimeMode\(\)", log)[1:]:
        z = re.search(r"fmi[23]GetEventIndicators\(eventIndicators=\{([^}]*)\}", after).group(1)
        assert 0.0 not in [float(v) for v in z.split(",")]


# ---- (a) falling under gravity, friction on, fmusim's default settings ----


def test_puma_falls_through_stick_and_slip(tmp_path, fmi):
    """From q = 0 the upper arm falls; the forearm, held at first, breaks away at the root of its holding
    torque (unless that release asks for a restart, fmusim's CVODE stops there: "root found at and very near
    t"), and the arm comes to rest with every joint stuck. Joint 1's axis is vertical: nothing turns it."""
    robot, fmu = plant.load_robot("puma560"), fmus(fmi)["Puma560"]["plant"]
    res, log = _fmusim(tmp_path, fmu, 2.0, log=True)
    counts = _check_hybrid(robot, res)
    assert counts["break-away"] >= 1 and counts["rest"] >= 2
    assert np.all(res["q[1]"] == 0.0)
    _restarts_at_every_mode_change(log, len(_events(res)))
    euler, log = _fmusim(tmp_path, fmu, 2.0, log=True, solver="euler")
    _restarts_at_every_mode_change(log, len(_events(euler)), euler=True)
    q, qd = _states(res, robot.n)
    assert np.all(qd[-1] == 0.0)
    hi, lo = np.array([L.coulomb for L in robot.links]).T
    hold = -gravity_torque(robot, q[-1])  # at rest every joint holds its gravity torque
    assert np.all((lo <= hold) & (hold <= hi))
    _compare_with_fmpy(robot, _fmusim(tmp_path, fmu, 2.0, tol=RTOL)[0], _fmpy(fmu, 2.0))


def test_friction_arm_falls_through_reversals(tmp_path, friction_arm):
    """The two-link arm with friction swings down from horizontal: its joints reverse, each reversal an
    event where the joint comes to rest and slips away again at once (qd = 0 after the event)."""
    robot, fmu = friction_arm
    res, log = _fmusim(tmp_path, fmu, 2.0, log=True)
    counts = _check_hybrid(robot, res)
    assert counts["reversal"] >= 2 and counts["rest"] >= 3
    _restarts_at_every_mode_change(log, len(_events(res)))
    euler, log = _fmusim(tmp_path, fmu, 2.0, log=True, solver="euler")
    _restarts_at_every_mode_change(log, len(_events(euler)), euler=True)
    _compare_with_fmpy(robot, _fmusim(tmp_path, fmu, 2.0, tol=RTOL)[0], _fmpy(fmu, 2.0))


def test_panda_falls_through_slip_events(tmp_path, fmi):
    """The Panda, with the Coulomb levels of its identified friction, collapses from q = 0: its joints come to
    rest and slip away again at events, fmusim restarts at each, and its CVODE run agrees with FMPy's."""
    robot, fmu = plant.load_robot("panda"), fmus(fmi)["Panda"]["plant"]
    res, log = _fmusim(tmp_path, fmu, 1.0, log=True)
    counts = _check_hybrid(robot, res)
    assert sum(counts.values()) >= 1, counts
    _restarts_at_every_mode_change(log, len(_events(res)))
    _compare_with_fmpy(robot, _fmusim(tmp_path, fmu, 1.0, tol=RTOL)[0], _fmpy(fmu, 1.0))


@pytest.mark.parametrize("name", ["two_link", "ur5e"])
def test_frictionless_arm_falls_conserving_energy(tmp_path, fmi, name):
    """The published two-link arm and the UR5e have no friction: each falls without events and keeps its
    energy T + V (plant.dynamics, independent of the Newton-Euler model) to the solver's tolerance."""
    robot = plant.load_robot(name)
    fmu = fmus(fmi)[robot.name]["plant"]
    runs = {tol: _fmusim(tmp_path, fmu, 2.0, tol=tol)[0] for tol in (1e-4, RTOL)}  # 1e-4: fmusim's default
    for tol, res in runs.items():
        assert len(_events(res)) == 0
        q, qd = _states(res, robot.n)
        energy = np.array([kinetic_energy(robot, *x) + potential_energy(robot, x[0]) for x in zip(q, qd)])
        swing = np.ptp([potential_energy(robot, x) for x in q])
        assert np.max(np.abs(energy - energy[0])) < 100 * tol * swing
    _compare_with_fmpy(robot, runs[RTOL], _fmpy(fmu, 2.0))


# ---- (b) torque ramps through break-away and through the torque limit ----


@pytest.mark.parametrize("slope", [40.0, -10.0])
def test_puma_breaks_away_where_the_ramp_reaches_the_coulomb_level(tmp_path, fmi, slope):
    """PUMA at rest where static friction holds every gravity torque, tau_2 = slope t: at rest the held
    torque is tau - g(q0), so joint 2 breaks away at t* = (|G| Tc + g_2(q0)) / slope (Tc_pos rising,
    Tc_neg falling), and slips the ramp's way."""
    robot, fmu = plant.load_robot("puma560"), fmus(fmi)["Puma560"]["plant"]
    q0 = np.array(PUMA_HELD)
    g2 = gravity_torque(robot, q0)[1]
    level = robot.links[1].coulomb[0 if slope > 0 else 1]
    t_star = (level + g2) / slope
    assert 0.3 < t_star < 0.6
    start = {f"q0[{i + 1}]": v for i, v in enumerate(q0)}
    tau = {"tau[2]": [(0.0, 0.0), (1.0, slope)]}

    def tau_of_t(t):
        return np.r_[0.0, slope * t, np.zeros(4)]

    res, log = _fmusim(tmp_path, fmu, 1.0, start=start, tau=tau, log=True)
    t = res["time"]
    assert t[_events(res)[0]] == pytest.approx(t_star, abs=1e-9)
    assert np.all(res["qd[2]"][t <= t_star + 1e-9] == 0.0)
    assert np.all(np.sign(res["qd[2]"][t > t_star + 1e-9]) == np.sign(slope))
    assert _check_hybrid(robot, res, tau_of_t)["break-away"] >= 1
    _restarts_at_every_mode_change(log, len(_events(res)))
    _compare_with_fmpy(
        robot,
        _fmusim(tmp_path, fmu, 1.0, tol=RTOL, start=start, tau=tau)[0],
        _fmpy(fmu, 1.0, start=start, tau=tau),
        trajectories=False,
    )


def test_two_link_torque_ramp_through_the_limit_and_held_on_it(tmp_path, fmi):
    """Two-link arm without gravity, tau_1 rising to tau_max = 200 N m at t = 0.5 s, held there exactly until
    1 s (on the limit either mode applies the same torque: no event, however long it stays), then on to
    300 N m at 1.5 s and down to -300 N m at 2.5 s: 'saturated' switches at the crossings of +-200 N m, at
    t = 1, 5/3 and 7/3 s, at events and nowhere else."""
    robot, fmu = plant.load_robot("two_link"), fmus(fmi)["TwoLinkArm"]["plant"]
    tau = {"tau[1]": [(0.0, 0.0), (0.5, 200.0), (1.0, 200.0), (1.5, 300.0), (2.5, -300.0)]}
    res, log = _fmusim(tmp_path, fmu, 2.5, start={"gravity": "false"}, tau=tau, log=True)
    t, sat = res["time"], res["saturated"]
    ev = _events(res)
    np.testing.assert_allclose(t[ev], [1.0, 5 / 3, 7 / 3], rtol=0, atol=1e-9)
    flips = np.flatnonzero(sat[1:] != sat[:-1])
    assert np.array_equal(flips, ev) and list(sat[ev + 1]) == [1, 0, 1]
    _restarts_at_every_mode_change(log, len(ev))
    _compare_with_fmpy(
        robot,
        _fmusim(tmp_path, fmu, 2.5, tol=RTOL, start={"gravity": "false"}, tau=tau)[0],
        _fmpy(fmu, 2.5, start={"gravity": False}, tau=tau),
        trajectories=False,
    )
