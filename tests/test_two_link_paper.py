"""The paper's two-link simulations (Section 3.3, Figs. 1, 3-5) with the ideal sampled loop.

l1 = 0.55 m, l2 = 0.45 m, tip starting at (0, 0.5), K_P = 100 I, K_D = 20 I, sampling 5 ms, rho by eq. (28).
Elbow: on the way out along +y link 1 must turn counter-clockwise and link 2 clockwise (Fig. 1), i.e. q1
increases while q2 decreases towards the stretched arm q2 = 0; that is the branch q2 > 0 (elbow = +1).

Definitions used below:
* "reaches the singular point": the first instant at which q2(t) = 0 (arm stretched, sigma_min = 0), found
  exactly on the piecewise-quadratic joint trajectory of the ideal loop (q''* is constant over a sample).
* "a pass through the singular point": q2 goes from beyond +delta to beyond -delta or back, delta = 0.01 rad
  (hysteresis, so that creeping of q2 ~ 1e-9 around zero at rest does not count as a pass).
"""

import numpy as np
import pytest
from ideal_loop import simulate

from plant import load_robot
from plant.ik import two_link_ik

ROBOT = load_robot("two_link")
TS = 0.005
DELTA = 0.01


def run(scheme, target, duration=3.0):
    q0 = two_link_ik(ROBOT, np.array([0.0, 0.5]), elbow=+1)
    return simulate(ROBOT, scheme, q0, np.array(target), 100.0, 20.0, TS, duration)


@pytest.fixture(scope="module")
def outside():
    return {s: run(s, (0.0, 1.2)) for s in ("DARAC", "DRRAC")}


@pytest.fixture(scope="module")
def at_singular_point():
    return {s: run(s, (0.0, 1.0)) for s in ("DARAC", "DRRAC")}


def first_reach(res):
    """First t with q2(t) = 0 on q2(t_k + s) = q2 + q2' s + q2''* s^2 / 2, 0 <= s < Ts."""
    for k in range(len(res.t) - 1):
        roots = np.roots([0.5 * res.qdd[k, 1], res.qd[k, 1], res.q[k, 1]])
        s = [r.real for r in roots if abs(r.imag) < 1e-12 and 0.0 <= r.real < TS]
        if s:
            return res.t[k] + min(s)
    return None


def passes(res):
    """Times of the passes of q2 through zero (hysteresis DELTA)."""
    out, side = [], 0
    for t, q2 in zip(res.t, res.q[:, 1]):
        s = 1 if q2 > DELTA else -1 if q2 < -DELTA else 0
        if s and side and s != side:
            out.append(t)
        side = s or side
    return np.array(out)


def test_elbow_branch_of_fig1(outside):
    q = outside["DARAC"].q[:41]  # the first 0.2 s, before the boundary
    assert q[0, 1] > 0
    assert np.all(np.diff(q[:, 0]) > 0)  # link 1 counter-clockwise
    assert np.all(np.diff(q[:, 1]) < 0)  # link 2 clockwise (relative to link 1)


def test_darac_target_outside_fluctuates(outside):
    res = outside["DARAC"]
    # Paper: the tip first reaches the singular point at 0.252 s; its 5 ms sampling resolves no finer.
    assert first_reach(res) == pytest.approx(0.252, abs=TS)
    # ...and keeps passing through it: v2^T q' is not removed (eq. 19, sigma_2 = 0 forces only v2^T q'' to 0).
    p = passes(res)
    assert np.sum(p > 1.0) >= 10 and p[-1] > 2.5
    late = res.t >= 2.0
    assert np.max(np.abs(res.v_qd[late])) > 1.0
    assert np.min(res.pos_err[late]) > 0.2 - 1e-9  # outside the workspace the error cannot drop below 0.2 m


def test_drrac_target_outside_stops_on_the_boundary(outside):
    res, darac = outside["DRRAC"], outside["DARAC"]
    # The extra term of eq. (25) only removes velocity, so DRRAC cannot reach the boundary earlier.
    assert first_reach(res) >= first_reach(darac)
    # Passes end within the transient that follows the arrival, then the arm stays at the singular point
    # nearest to the target (Section 4, case 2), with v2^T q' and v2^T q'' damped to zero (eqs. 26-27).
    p = passes(res)
    assert np.all(p < 0.6)
    assert len(passes(darac)) >= 5 * len(p)
    late = res.t >= 2.0
    assert np.max(np.abs(res.v_qd[late])) < 1e-6
    assert np.max(np.abs(res.v_qdd[late])) < 1e-6
    np.testing.assert_allclose(res.pos_err[late], 0.2, atol=1e-9)
    np.testing.assert_allclose(res.tip[-1, :2], [0.0, 1.0], atol=1e-9)


def test_target_at_the_singular_point(at_singular_point):
    da, dr = at_singular_point["DARAC"], at_singular_point["DRRAC"]
    k1, k2 = int(round(1.0 / TS)), int(round(2.0 / TS))
    # Fig. 5: DARAC converges faster than DRRAC near the singular point...
    assert da.pos_err[k1] < dr.pos_err[k1]
    t_mm = {name: r.t[np.nonzero(r.pos_err > 1e-3)[0][-1] + 1] for name, r in (("DARAC", da), ("DRRAC", dr))}
    assert t_mm["DARAC"] < t_mm["DRRAC"]
    # ...DRRAC's error is insignificantly small after 2 s but the target is not yet reached.
    assert 1e-4 < dr.pos_err[k2] < 1e-2
    # DRRAC approaches without passing through the singular point, with a decreasing error.
    assert len(passes(dr)) == 0
    assert np.all(np.diff(dr.pos_err[dr.t > 0.6]) <= 0.0)
