"""Every benchmark, one table: the C core in C loops against Pinocchio, the FMUs against numpy, the master.

    python -m benchmarks [--repeat R] [--quick] [--fmu-dir DIR]

Each benchmark interleaves its own cases and forms its ratios per repeat (benchmarks/README.md); this runs
them one after the other and prints their checks, then one Markdown table of all rows.
"""

from __future__ import annotations

import sys

from benchmarks import bench_components, bench_core, bench_master
from benchmarks.common import parse_args, print_environment, print_table


def main(argv: list[str] | None = None) -> int:
    opts = parse_args(__doc__.splitlines()[0], argv)
    print_environment(opts)
    print_table([bench.run(opts) for bench in (bench_core, bench_components, bench_master)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
