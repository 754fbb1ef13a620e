"""Random two-link cases for the robustness of the schemes: targets inside, on and beyond the workspace
boundaries (the outer circle |p| = l1 + l2 and the inner one |p| = |l1 - l2|), random starts at rest.

Each case is ``two-link-outside`` (controller FMU, ideal computed torque q'' = q''*, eq. 5) with another
start and target. A run *diverged* when a joint speed reached 50 rad/s (the run stops there); it *ends at
rest* when every joint speed is below 1e-3 rad/s at its end, 5 s. ``python tests/robustness.py [N]`` prints
the counts of N cases (default 200) for each scheme.

Near the base axis, inside the inner circle, the nearest reachable point is hardly determined (for a target on
the axis every point of the inner circle is nearest): at a target distance rho from the axis the arm slides
along the inner circle with the time constant |l1 - l2| / (r rho), r the PD loop's slow pole, whatever the
scheme. :func:`slow_valley` marks the cases where that exceeds a tenth of the run, so that coming to rest
within it is not to be expected.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings
from typing import NamedTuple

import numpy as np

DIVERGED = 50.0  # rad/s
AT_REST = 1e-3  # rad/s
DURATION = 5.0  # s
REGIONS = ("inside", "on the boundary", "beyond the boundary")


class Case(NamedTuple):
    q0_deg: tuple[float, float]
    target: tuple[float, float]
    region: str


def cases(n: int, seed: int = 1) -> list[Case]:
    """n cases cycling through REGIONS; 'on' and 'beyond' alternate between the outer and the inner circle
    (3 of 4 on the outer one), 'beyond' up to 0.6 m past the outer circle and anywhere inside the inner one."""
    from plant import load_robot

    l1, l2 = (abs(link.a) for link in load_robot("two_link").links)
    outer, inner = l1 + l2, abs(l1 - l2)
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        region = REGIONS[i % 3]
        at_outer = rng.random() < 0.75
        if region == "inside":
            radius = rng.uniform(inner, outer)
        elif region == "on the boundary":
            radius = outer if at_outer else inner
        else:
            radius = outer + rng.uniform(0.0, 0.6) if at_outer else rng.uniform(0.0, inner)
        angle = rng.uniform(-math.pi, math.pi)
        q0 = tuple(float(x) for x in np.degrees(rng.uniform(-math.pi, math.pi, 2)))
        out.append(Case(q0, (radius * math.cos(angle), radius * math.sin(angle)), region))
    return out


def slow_valley(case: Case) -> bool:
    """The target is inside the inner circle so near the base axis that the slide along that circle, time
    constant |l1 - l2| / (r rho), takes longer than a tenth of the run (module docstring)."""
    from drrac_ctrl.controller import ControllerParams
    from drrac_ctrl.laws import slow_pole
    from drrac_ctrl.scenario import load_scenario
    from plant import load_robot

    l1, l2 = (abs(link.a) for link in load_robot("two_link").links)
    p = ControllerParams(**load_scenario("two-link-outside").controller)
    rho = math.hypot(*case.target)
    return rho < abs(l1 - l2) and abs(l1 - l2) > 0.1 * DURATION * float(slow_pole(p.kp_pos, p.kd_pos)) * rho


class Outcome(NamedTuple):
    diverged: bool
    at_rest: bool
    peak_speed: float  # rad/s
    final_speed: float  # rad/s
    passes: int  # through the singular configuration (drrac_ctrl.summary)


def run_case(case: Case, scheme: str) -> Outcome:
    from drrac_ctrl.results import columns
    from drrac_ctrl.scenario import load_scenario, run_scenario

    base = load_scenario("two-link-outside")
    sc = dataclasses.replace(
        base,
        start={"q_deg": list(case.q0_deg)},
        setpoint={"kind": "step", "target": list(case.target)},
        max_joint_speed=DIVERGED,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = run_scenario(sc, scheme, stop_time=DURATION)
    speeds = np.abs(columns(run.result, "plant.qd"))
    final = float(speeds[-1].max())
    return Outcome(
        run.stopped is not None,
        run.stopped is None and final < AT_REST,
        float(speeds.max()),
        final,
        run.summary().passes,
    )


def main(argv: list[str]) -> int:
    from drrac_ctrl.laws import SCHEMES

    n = int(argv[0]) if argv else 200
    todo = cases(n)
    slow = [slow_valley(c) for c in todo]
    print(
        f"{n} cases ({', '.join(f'{sum(c.region == r for c in todo)} {r}' for r in REGIONS)}); {sum(slow)} of "
        f"them with the target so near the base axis that coming to rest within {DURATION:g} s is not expected"
    )
    for scheme in (s for s in SCHEMES if s != "RAC"):
        outcomes = [run_case(c, scheme) for c in todo]
        diverged = {r: sum(1 for c, o in zip(todo, outcomes) if c.region == r and o.diverged) for r in REGIONS}
        rest = sum(o.at_rest for o in outcomes)
        rest_expected = sum(o.at_rest for o, sl in zip(outcomes, slow) if not sl)
        calm = [o for o in outcomes if not o.diverged]
        print(
            f"{scheme}: {sum(o.diverged for o in outcomes)} diverged "
            f"({', '.join(f'{r} {k}' for r, k in diverged.items())}); at rest at {DURATION:g} s: {rest} "
            f"({rest_expected} of the {n - sum(slow)} others); of the runs that did not diverge: peak joint "
            f"speed {max((o.peak_speed for o in calm), default=0):.1f} rad/s, passes through the singular "
            f"configuration {sum(o.passes for o in calm)} in all, at most {max((o.passes for o in calm), default=0)}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
