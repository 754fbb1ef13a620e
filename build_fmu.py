"""Build the FMUs of robots, FMI 2.0 and FMI 3.0: the command over the generator package ``drrac_ctrl.fmu``.

    python build_fmu.py [--robot puma560|two_link|PATH.toml ...] [--out build/fmu] [--fmi 2|3 ...] [--sanitize]

FMI 2.0 FMUs go into OUT, FMI 3.0 ones (the same names) into OUT/fmi3. From Python:
``drrac_ctrl.fmu.build_fmus(robots, out_dir, fmi=2)`` and ``drrac_ctrl.fmu.ensure_fmus(robot, fmi=2)``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import plant
from drrac_ctrl.fmu import DEFAULT_OUT, FMI3_SUBDIR, SANITIZE_FLAGS, SANITIZED_SUBDIR, build_fmus


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Build the controller and plant FMUs of robots.")
    parser.add_argument(
        "--robot",
        action="append",
        metavar="NAME|PATH.toml",
        help=f"robot to build (repeatable); default: all built-ins {plant.builtin_robots()}",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: %(default)s)")
    parser.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        action="append",
        help=f"FMI version (repeatable: --fmi 2 --fmi 3 builds both; default: 2); FMI 3.0 into OUT/{FMI3_SUBDIR}/",
    )
    parser.add_argument(
        "--sanitize", action="store_true", help=f"build with {' '.join(SANITIZE_FLAGS)} into OUT/{SANITIZED_SUBDIR}/"
    )
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    try:
        built = [
            build_fmus(args.robot or plant.builtin_robots(), args.out, sanitize=args.sanitize, fmi=fmi)
            for fmi in dict.fromkeys(args.fmi or [2])
        ]
    except (RuntimeError, ValueError, FileNotFoundError) as e:
        print(f"build_fmu: {e}", file=sys.stderr)
        return 1
    for version in built:
        for fmus in version.values():
            for path in fmus.values():
                print(path)
    print(f"done in {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
