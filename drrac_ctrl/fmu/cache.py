"""FMUs built on first use into a per-user cache.

Packaging choice: an installed package ships the C sources (fmu_src/ as package data) and this generator,
and builds the FMUs on first use into a cache keyed by their content. Bundling prebuilt FMUs would make
the wheel platform-specific, could not cover robot descriptions a user writes (they need a compile
anyway), and would go stale silently; a build takes seconds and needs only a C compiler.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import plant

from .build import build_fmus, source_hash
from .spec import KINDS, FmuSpec, load


def cache_dir() -> Path:
    """Where ensure_fmus keeps FMUs: $DRRAC_FMU_CACHE, else $XDG_CACHE_HOME/drrac/fmu (~/.cache/drrac/fmu)."""
    if os.environ.get("DRRAC_FMU_CACHE"):
        return Path(os.environ["DRRAC_FMU_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "drrac" / "fmu"


def ensure_fmus(robot: str | Path | plant.Robot, fmi: int = 2) -> dict[str, Path]:
    """{"controller": path, "plant": path} of the robot's FMUs for FMI version ``fmi`` (2 or 3), built on first
    use into cache_dir().

    Each build lives in a folder named after the hash of its sources (robot, C, generated files, flags),
    so a changed source or robot description gets fresh FMUs while unchanged ones are found again without
    compiling, and without a compiler. In that folder another compiler replaces them with its own build
    (:func:`~drrac_ctrl.fmu.build.build_fmus` compares GUIDs, which cover the compiler).
    """
    robot = load(robot)
    key = hashlib.sha256("".join(source_hash(FmuSpec(robot, k, fmi)) for k in KINDS).encode()).hexdigest()[:16]
    return build_fmus([robot], cache_dir() / f"{robot.name}-{key}", fmi=fmi)[robot.name]
