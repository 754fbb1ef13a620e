"""The FMUs under random call sequences, FMI 2.0 (tests/fuzz/fmi2_fuzz.c) and FMI 3.0 (tests/fuzz/fmi3_fuzz.c):
built with AddressSanitizer and UndefinedBehaviorSanitizer, no sanitizer report (LeakSanitizer's included),
crash or hang, every refused call logged, FMU states accepted only by their owner; and legal lifecycles of the
normal build under valgrind without a leak or error.

DRRAC_FUZZ_SEQUENCES (default 2000) sets the number of fuzz sequences per FMU of the paper's arms, a quarter of
it runs on the UR5e's and the Panda's (their C is the same, sized differently); DRRAC_FUZZ_SEED sets the seed.
"""

from __future__ import annotations

import functools
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmu_support import fmus

from drrac_ctrl.fmu import DEFAULT_OUT, SANITIZE_FLAGS, SANITIZED_SUBDIR, build_fmus, compiler, fmi_headers_dir

pytestmark = pytest.mark.slow  # whole experiments and external tools

DRIVERS = {fmi: Path(__file__).parent / "fuzz" / f"fmi{fmi}_fuzz.c" for fmi in (2, 3)}
SEQUENCES = int(os.environ.get("DRRAC_FUZZ_SEQUENCES", "2000"))
SEED = int(os.environ.get("DRRAC_FUZZ_SEED", "20250101"), 0)
LIFECYCLES = 100
# Each group of FMUs is fuzzed together (a sequence mixes instances of the group's FMUs), with its count.
GROUPS = {"paper": (("puma560", "two_link"), SEQUENCES), "new arms": (("ur5e", "panda"), max(1, SEQUENCES // 4))}
NAMES = ["DRRAC_Puma560", "Puma560", "DRRAC_TwoLinkArm", "TwoLinkArm", "DRRAC_UR5e", "UR5e", "DRRAC_Panda", "Panda"]
_TYPE = {"Real": "R", "Float64": "R", "Integer": "I", "Enumeration": "I", "Boolean": "B", "String": "S"}
_CAUSALITY = {
    "parameter": "p",
    "input": "i",
    "output": "o",
    "local": "l",
    "calculatedParameter": "c",
    "independent": "t",
}


def _number(x) -> float:
    if x is None:
        return math.nan
    if isinstance(x, str) and x in ("true", "false"):
        return float(x == "true")
    return float(x)


def write_spec(paths: list[Path], folder: Path) -> Path:
    """The driver's description of each FMU: interface sizes, GUID, extracted binary, variables."""
    lines = []
    for path in paths:
        md = read_model_description(str(path))
        unzipped = Path(extract(str(path), unzipdir=str(folder / path.stem)))
        ident = md.coSimulation.modelIdentifier
        platform = "linux64" if md.fmiVersion == "2.0" else "x86_64-linux"
        binary = unzipped / "binaries" / platform / f"{ident}.so"
        lines.append(
            f"fmu {ident} {int(md.modelExchange is not None)} {len(md.derivatives)} "
            f"{md.numberOfEventIndicators} {len(md.modelVariables)} {md.guid} {binary}"
        )
        for v in md.modelVariables:
            lo, hi = _number(v.min), _number(v.max)
            if v.type == "Enumeration":
                values = [int(item.value) for item in v.declaredType.items]
                lo, hi = min(values), max(values)
            lines.append(
                f"var {v.valueReference} {_TYPE[v.type]} {_CAUSALITY[v.causality]} {_number(v.start)!r} {lo!r} {hi!r}"
            )
    spec = folder / "fmus.spec"
    spec.write_text("\n".join(lines) + "\n")
    return spec


def compile_driver(out: Path, sanitize: bool, fmi: int = 2) -> Path:
    cc = compiler()
    flags = SANITIZE_FLAGS if sanitize else ["-g"]
    run = subprocess.run(
        [
            cc,
            "-std=c99",
            "-O1",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            *flags,
            "-I",
            str(fmi_headers_dir()),
            str(DRIVERS[fmi]),
            "-o",
            str(out),
            "-ldl",
            "-lm",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    return out


@functools.cache
def _sanitized(robots: tuple[str, ...], fmi: int) -> dict[str, dict[str, Path]]:
    return build_fmus(list(robots), DEFAULT_OUT, sanitize=True, fmi=fmi)


def _paths(built: dict[str, dict[str, Path]]) -> list[Path]:
    return [p for fm in built.values() for p in fm.values()]


def _figures(stdout: str, what: str) -> dict[str, tuple[int, int, int]]:
    """{FMU: (sequences, calls, refused)} from the driver's summary."""
    found = re.findall(rf"^(\w+): (\d+) {what}, (\d+) calls, (\d+) refused$", stdout, re.M)
    return {name: (int(n), int(calls), int(refused)) for name, n, calls, refused in found}


@pytest.mark.parametrize("group", GROUPS)
@pytest.mark.parametrize("fmi", [2, 3])
def test_fuzz_under_sanitizers(tmp_path, fmi, group):
    robots, sequences = GROUPS[group]
    paths = _paths(_sanitized(robots, fmi))
    assert all(SANITIZED_SUBDIR in p.parts for p in paths)
    driver = compile_driver(tmp_path / f"fmi{fmi}_fuzz", sanitize=True, fmi=fmi)
    spec = write_spec(paths, tmp_path)
    env = dict(
        os.environ,
        ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=0",
        UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1",
    )
    cmd = [str(driver), str(spec), "fuzz", str(SEED), str(sequences)]
    run = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120 + 0.05 * sequences)
    print(run.stdout)
    assert run.returncode == 0, run.stderr[-6000:]
    assert "Sanitizer" not in run.stderr and "runtime error" not in run.stderr, run.stderr[-6000:]
    figures = _figures(run.stdout, "sequences")
    assert sorted(figures) == sorted(p.stem for p in paths)
    for name, (n, calls, refused) in figures.items():
        assert n == sequences and calls > 20 * sequences and 0 < refused < calls, (name, n, calls, refused)


@pytest.mark.parametrize("fmi", [2, 3])
def test_lifecycles_under_valgrind(tmp_path, fmi):
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        if os.environ.get("CI"):
            pytest.fail("valgrind is not installed: .ci/run must apt-get install it")
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    driver = compile_driver(tmp_path / f"fmi{fmi}_fuzz", sanitize=False, fmi=fmi)
    spec = write_spec(_paths(fmus(fmi)), tmp_path)
    run = subprocess.run(
        [
            valgrind,
            "--leak-check=full",
            "--show-leak-kinds=definite,indirect",
            "--errors-for-leak-kinds=definite,indirect",
            "--error-exitcode=99",
            str(driver),
            str(spec),
            "lifecycle",
            str(SEED),
            str(LIFECYCLES),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    summary = run.stderr
    print(run.stdout, *re.findall(r"^==\d+== ((?:HEAP|ERROR|All heap|.*lost:).*)$", summary, re.M), sep="\n")
    assert run.returncode == 0, summary[-6000:]
    assert re.search(r"ERROR SUMMARY: 0 errors", summary), summary[-3000:]
    for kind in ("definitely", "indirectly"):
        lost = re.search(rf"{kind} lost: ([\d,]+) bytes", summary)
        assert lost is None or lost.group(1) == "0", summary[-3000:]  # absent: no leak at all
    assert "All heap blocks were freed" in summary or re.search(r"definitely lost: 0 bytes", summary), summary
    figures = _figures(run.stdout, "lifecycles")
    assert sorted(figures) == sorted(NAMES) and all(f[0] == LIFECYCLES for f in figures.values()), figures
