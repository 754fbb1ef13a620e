"""The reachable workspace of a robot's controlled point: its boundary, and random points inside, on and beyond it.

Joint limits are left out, as the plant leaves them out. The models:

* planar two-link arm (two joints, alpha = d = 0, no tool offset): the annulus |l1 - l2| <= |p| <= l1 + l2
  about the base, in the x-y plane; surfaces "outer" (the stretched arm, the paper's singular circle) and
  "inner" (the folded arm; a point when l1 = l2).
* PUMA-type arm (the geometry of :mod:`plant.ik`, controlled point at the wrist centre): with the wrist
  centre p = (r c1 + d3 s1, r s1 - d3 c1, d1 + h) (see :mod:`plant.ik`), |p - c|^2 = r^2 + h^2 + d3^2 about
  the shoulder c = (0, 0, d1), and p is reachable exactly when its distance rho from the base z-axis is at
  least |d3| (r real) and |a2 - L3| <= sqrt(r^2 + h^2) <= a2 + L3 (L3 = sqrt(a3^2 + d4^2)): the shell between
  the spheres "outer" and "inner" of radii sqrt((a2 + L3)^2 + d3^2) and sqrt((a2 - L3)^2 + d3^2) about c,
  less the "cylinder" rho < |d3| about the base z-axis (the singular circle of the paper's experiment 2).
* any other arm: the ball |p - centre| <= reach, with the reach given (:func:`workspace`); surface "outer".
  It is the workspace only as far as the reach given is the arm's.

Signed distance (:meth:`Workspace.distance`): the largest of the signed distances to the surfaces, each
negative on its reachable side. Inside the workspace this is minus the distance to its boundary, exactly
(the unreachable set is the union of the surfaces' unreachable sides); beyond it, it is the distance past
the surface it violates most, which is the distance to the workspace wherever the nearest point of that
surface is reachable (always for the annulus and the ball) and a lower bound of it elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import ik
from .robot import Robot

REGIONS: tuple[str, ...] = ("inside", "on", "beyond")
_TRIES = 10_000  # rejection-sampling attempts before a region is declared empty


@dataclass(frozen=True)
class Sphere:
    """A circle (2-D) or sphere (3-D) bounding the workspace from outside, or from inside (``inner``)."""

    centre: np.ndarray
    radius: float
    inner: bool = False  # the reachable side is outside the sphere

    def distance(self, p: np.ndarray) -> float:
        """Signed distance [m] of the point ``p`` (as many coordinates as the centre) from the sphere, < 0 on its
        reachable side (inside it, or outside it for an ``inner`` one)."""
        d = float(np.linalg.norm(p - self.centre)) - self.radius
        return -d if self.inner else d

    def point(self, rng: np.random.Generator) -> np.ndarray:
        """A point uniformly distributed on the sphere (circle), drawn from ``rng``."""
        u = rng.normal(size=len(self.centre))
        return self.centre + self.radius * u / np.linalg.norm(u)

    def normal(self, p: np.ndarray) -> np.ndarray:
        """Unit normal at p, pointing away from the reachable side."""
        u = (p - self.centre) / np.linalg.norm(p - self.centre)
        return -u if self.inner else u


@dataclass(frozen=True)
class Cylinder:
    """The cylinder of ``radius`` about the base z-axis, the reachable side outside, between heights z_lo and z_hi."""

    radius: float
    z_lo: float
    z_hi: float

    def distance(self, p: np.ndarray) -> float:
        """Signed distance [m] of the point ``p`` (3,) from the cylinder's side, < 0 outside it (the reachable side);
        the heights z_lo, z_hi do not bound it here."""
        return self.radius - math.hypot(p[0], p[1])

    def point(self, rng: np.random.Generator) -> np.ndarray:
        """A point uniformly distributed on the cylinder's side between z_lo and z_hi, drawn from ``rng``."""
        a = rng.uniform(-math.pi, math.pi)
        return np.array([self.radius * math.cos(a), self.radius * math.sin(a), rng.uniform(self.z_lo, self.z_hi)])

    def normal(self, p: np.ndarray) -> np.ndarray:
        """Unit normal (3,) at ``p``, a point off the z-axis: horizontal, pointing to the axis (away from the
        reachable side)."""
        rho = math.hypot(p[0], p[1])
        return -np.array([p[0] / rho, p[1] / rho, 0.0])


@dataclass(frozen=True)
class Workspace:
    """A workspace model: named surfaces whose reachable sides intersect in the workspace."""

    kind: str  # "two-link annulus", "PUMA shell and cylinder", "ball"
    surfaces: dict[str, Sphere | Cylinder]

    @property
    def outer(self) -> Sphere:
        return self.surfaces["outer"]

    def distance(self, p) -> float:
        """Signed distance of p from the boundary [m]: < 0 inside, 0 on it, > 0 beyond (module docstring)."""
        p = np.asarray(p, dtype=float)
        return max(s.distance(p) for s in self.surfaces.values())

    def region(self, p, tolerance: float = 1e-9) -> str:
        """Where the point ``p`` lies: "inside", "on" or "beyond" ("on" within ``tolerance`` m of the boundary)."""
        d = self.distance(p)
        return "on" if abs(d) <= tolerance else ("inside" if d < 0 else "beyond")

    def sample(
        self,
        region: str,
        rng: np.random.Generator,
        *,
        margin: float = 0.0,
        depth: float = 0.5,
        surfaces: tuple[str, ...] | None = None,
    ) -> np.ndarray:
        """A random point in ``region``, drawn from ``rng`` by rejection (ValueError if 10 000 tries find none):

        * "inside": uniform over the workspace at least ``margin`` from its boundary;
        * "on": on one of ``surfaces`` (default all; one chosen at random, then a uniform point of it) where
          that surface bounds the workspace;
        * "beyond": such a boundary point moved out along the surface's normal by a distance uniform in
          [margin, depth], kept if it is then that far beyond the boundary (an inner surface's normal points
          to its centre, so a depth past the centre is refused there).
        """
        names = tuple(self.surfaces) if surfaces is None else surfaces
        unknown = [n for n in names if n not in self.surfaces]
        if region not in REGIONS or unknown or not names:
            raise ValueError(
                f"region must be one of {REGIONS} and surfaces some of {tuple(self.surfaces)}, "
                f"got {region!r}, {names!r}"
            )
        c, R = self.outer.centre, self.outer.radius
        for _ in range(_TRIES):
            if region == "inside":
                p = rng.uniform(c - R, c + R)
                if self.distance(p) <= -margin:
                    return p
                continue
            s = self.surfaces[names[rng.integers(len(names))]]
            p = s.point(rng)
            if any(o.distance(p) > 1e-12 for o in self.surfaces.values() if o is not s):
                continue  # that part of the surface does not bound the workspace
            if region == "on":
                return p
            delta = rng.uniform(margin, depth)
            q = p + delta * s.normal(p)
            if abs(s.distance(q) - delta) < 1e-9 * max(1.0, delta):
                return q
        raise ValueError(
            f"no point {region} the {self.kind} workspace found in {_TRIES} tries (surfaces {names}, "
            f"margin {margin} m, depth {depth} m): widen the margin or depth, or choose other surfaces"
        )


def workspace(robot: Robot, reach: float | None = None, centre=None) -> Workspace:
    """The workspace model of a robot's controlled point (module docstring); ``reach`` (m, about ``centre``,
    default the base origin) makes it the ball of that radius, for any arm."""
    if reach is not None:
        dims = max((r for rows in robot.tasks.values() for r in rows if r < 3), default=2) + 1  # x, y (, z)
        if not (reach > 0 and math.isfinite(reach)):
            raise ValueError(f"reach must be a finite number > 0 m, got {reach!r}")
        c = np.zeros(dims) if centre is None else np.asarray(centre, dtype=float)
        return Workspace("ball", {"outer": Sphere(c, float(reach))})
    if ik.is_planar_two_link(robot):
        l1, l2 = robot.links[0].a, robot.links[1].a
        o = np.zeros(2)
        return Workspace(
            "two-link annulus", {"outer": Sphere(o, l1 + l2), "inner": Sphere(o, abs(l1 - l2), inner=True)}
        )
    if ik.is_puma_type(robot) and not np.any(robot.tool):
        d1, a2, a3, d3, d4 = ik._puma_dims(robot)
        L3 = math.hypot(a3, d4)
        c = np.array([0.0, 0.0, d1])
        outer = math.hypot(a2 + L3, d3)
        return Workspace(
            "PUMA shell and cylinder",
            {
                "outer": Sphere(c, outer),
                "inner": Sphere(c, math.hypot(a2 - L3, d3), inner=True),
                "cylinder": Cylinder(abs(d3), d1 - outer, d1 + outer),
            },
        )
    raise ValueError(
        f"robot {robot.name!r} has no workspace model (planar two-link and PUMA-type arms have one): "
        "give its reach (m) for a ball about the base"
    )
