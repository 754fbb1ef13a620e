"""Compile, link and zip FMUs, rebuilding only those whose content hash changed.

The content hash covers everything an FMU is made of: the C sources and FMI headers, every generated
file (robot data, parameter headers, variable table, the XML), this module (how they are compiled), all
flags and, when there is a compiler, its identity (path and `--version`, asked once per process). The
GUID is made from it, so an FMU whose GUID matches is current. Each FMU also records (as its zip
comment) the hash without the compiler: without a compiler an existing FMU of the same sources is used
as it is, and only a missing or outdated one needs a compiler.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import uuid
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .codegen import core_headers, robot_c_source, vars_c_source
from .description import build_description, model_description
from .spec import DEFAULT_OUT, FMI_VERSIONS, FMU_SRC, KINDS, ROBOT_INDEPENDENT, FmuSpec, load

CFLAGS = ["-std=c99", "-O2", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-pedantic"]
LDFLAGS = ["-shared"]
LIBS = ["-lm"]
# Added to compiling and linking for sanitize=True. The binary then needs the sanitizer runtime loaded first,
# by an executable linked with the same flags.
SANITIZE_FLAGS = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=undefined", "-g"]
SANITIZED_SUBDIR = "sanitized"
FMI3_SUBDIR = "fmi3"  # FMI 3.0 FMUs go here, with the names of the FMI 2.0 ones
_STAMP = "drrac sources "  # the zip comment: this, then the hash without the compiler


def fmi_headers_dir() -> Path:
    """The FMI 2.0 and 3.0 headers shipped with FMPy (never copied into this repository)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def find_compiler() -> str | None:
    """$CC, else gcc, cc or clang on PATH; None if there is none."""
    return os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc") or shutil.which("clang")


def compiler() -> str:
    """The C compiler (:func:`find_compiler`), or RuntimeError saying how to get one."""
    cc = find_compiler()
    if not cc:
        raise RuntimeError("no C compiler found: install gcc (e.g. apt-get install gcc) or set CC")
    return cc


def compiler_identity(cc: str) -> str:
    """The compiler's path and what `cc --version` says (which compiler, which release).

    Asked once per process and executable: the answer is kept for the file's path, inode, size and
    modification time, so a compiler replaced in place (an upgrade) is asked again.
    """
    path = shutil.which(cc) or cc
    try:
        st = os.stat(path)
        key = (st.st_ino, st.st_size, st.st_mtime_ns)
    except OSError:
        key = None  # _version says why it does not run
    return _version(cc, os.path.realpath(path), key)


@functools.cache
def _version(cc: str, realpath: str, stat_key: tuple | None) -> str:
    try:
        run = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise RuntimeError(f"the C compiler {cc!r} does not run ({e}): install gcc or set CC") from None
    if run.returncode != 0:
        raise RuntimeError(f"`{cc} --version` failed: {run.stderr.strip()}; set CC to a working C compiler")
    return f"{cc}\n{run.stdout}"


def flags(sanitize: bool) -> tuple[list[str], list[str]]:
    """(compile flags, link flags): CFLAGS and LDFLAGS, with SANITIZE_FLAGS added to both when ``sanitize``."""
    extra = SANITIZE_FLAGS if sanitize else []
    return [*CFLAGS, *extra], [*LDFLAGS, *extra]


def generated_files(spec: FmuSpec, guid: str) -> dict[str, str]:
    """Every file the generator writes into the FMU of ``spec``: path in the archive -> text. ``guid`` goes into
    modelDescription.xml and fmu_vars.c, where the FMU compares it with the GUID it is instantiated with."""
    vars_h, vars_c = vars_c_source(spec, guid)
    return {
        "modelDescription.xml": model_description(spec, guid),
        "sources/buildDescription.xml": build_description(spec),
        **{f"sources/core/{name}": text for name, text in robot_c_source(spec.robot).items()},
        **{f"sources/core/{name}": text for name, text in core_headers().items()},
        "sources/fmu_vars.h": vars_h,
        "sources/fmu_vars.c": vars_c,
    }


def _copied_folders(spec: FmuSpec) -> tuple[str, ...]:
    return "core", "model", spec.fmi_layer


def _copied_sources(spec: FmuSpec) -> list[Path]:
    return sorted(p for d in _copied_folders(spec) for p in (FMU_SRC / d).glob("*.[ch]"))


def source_hash(spec: FmuSpec, sanitize: bool = False) -> str:
    """SHA-256 of what the FMU of ``spec`` is made of, except the compiler: C sources, FMI headers, the generated
    files (without a GUID), this module and every flag, SANITIZE_FLAGS included with ``sanitize``.

    Generating the files takes the robot's default joint inertias (half a second, most of it importing
    scipy.stats), so the hash is remembered in the FMU cache under a hash of everything the generator reads
    (:func:`_generator_inputs`): a process that finds its FMUs in the cache generates nothing."""
    memo = _memo_file(_generator_inputs(spec, sanitize))
    try:
        return memo.read_text()
    except OSError:
        pass
    h = hashlib.sha256()
    for group in flags(sanitize):
        h.update("\0".join(group).encode() + b"\0\0")
    headers = sorted(fmi_headers_dir().glob(f"{spec.fmi_layer}*.h"))
    for p in [*_copied_sources(spec), *headers, Path(__file__).resolve()]:
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    for name, text in generated_files(spec, guid="").items():
        h.update(name.encode() + b"\0" + text.encode() + b"\0")
    h.update(spec.kind.encode())
    digest = h.hexdigest()
    try:  # written whole, then renamed: a reader never sees half of it
        memo.parent.mkdir(parents=True, exist_ok=True)
        tmp = memo.with_name(f"{memo.name}.{os.getpid()}.{threading.get_ident()}")
        tmp.write_text(digest)
        os.replace(tmp, memo)
    except OSError:  # no writable cache (a worker without one): computed again next time
        pass
    return digest


# The generator's Python: these two packages (the robot data, the interface tables and the defaults it computes).
_PACKAGES = (Path(__file__).resolve().parents[1], Path(__file__).resolve().parents[2] / "plant")


def _generator_inputs(spec: FmuSpec, sanitize: bool) -> str:
    """SHA-256 of everything :func:`source_hash` of ``spec`` (with ``sanitize``) is computed from: the flags, the
    C sources and FMI headers, the Python sources of the packages plant and drrac_ctrl (the generator and what it
    calls), numpy's and scipy's versions (their numerics give the robot defaults), the robot data, kind and FMI
    version. The same inputs give the same generated files."""
    import numpy
    import scipy

    h = hashlib.sha256()
    for group in flags(sanitize):
        h.update("\0".join(group).encode() + b"\0\0")
    headers = sorted(fmi_headers_dir().glob(f"{spec.fmi_layer}*.h"))
    python = sorted(p for pkg in _PACKAGES for p in pkg.rglob("*.py"))
    for p in [*_copied_sources(spec), *headers, *python]:
        h.update(str(p).encode() + b"\0" + p.read_bytes() + b"\0")
    h.update(f"{numpy.__version__}\0{scipy.__version__}\0{spec.robot!r}\0{spec.kind}\0{spec.fmi}".encode())
    return h.hexdigest()


def _memo_file(inputs: str) -> Path:
    from .cache import cache_dir

    return cache_dir() / "hashes" / inputs[:32]


def _with_compiler(sources: str, cc: str | None) -> str:
    if cc is None:
        return sources
    return hashlib.sha256(sources.encode() + b"\0" + compiler_identity(cc).encode()).hexdigest()


def content_hash(spec: FmuSpec, sanitize: bool = False) -> str:
    """SHA-256 of everything the FMU of ``spec`` is made of: :func:`source_hash` (of ``spec``, ``sanitize``) and,
    when there is a C compiler, its identity (:func:`compiler_identity`). The FMU's GUID is made from it."""
    return _with_compiler(source_hash(spec, sanitize), find_compiler())


def _guid(digest: str) -> str:
    return "{" + str(uuid.UUID(digest[:32])) + "}"


def _stamp(path: Path) -> tuple[str | None, str | None]:
    """(GUID, hash without the compiler) of an existing FMU; None for what is not there."""
    try:
        with zipfile.ZipFile(path) as z:
            head = z.read("modelDescription.xml")[:2000].decode("utf-8", "replace")
            comment = z.comment.decode("ascii", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return None, None
    m = re.search(r'(?:guid|instantiationToken)="([^"]+)"', head)
    return (m.group(1) if m else None), (comment[len(_STAMP) :] if comment.startswith(_STAMP) else None)


def _platform(fmi: int) -> tuple[str, str]:
    """(binaries/ folder, shared-library suffix) of the FMI version for this machine."""
    import fmpy

    if fmpy.platform not in ("linux64", "darwin64"):
        raise RuntimeError(
            f"building FMU binaries is supported on linux64 and darwin64, not {fmpy.platform}; "
            "the FMU's sources/ can be compiled with `fmpy compile`"
        )
    return fmpy.platform if fmi == 2 else fmpy.platform_tuple, fmpy.sharedLibraryExtension


def write_tree(spec: FmuSpec, guid: str, tree: Path) -> None:
    """Write the files of the FMU of ``spec`` without its binary into the folder ``tree`` (the archive's root):
    sources/ (the C files and generated ones) and the XML, with ``guid`` (:func:`generated_files`)."""
    sources = tree / "sources"
    for rel in spec.sources:
        if (FMU_SRC / rel).is_file():
            (sources / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(FMU_SRC / rel, sources / rel)
    for d in _copied_folders(spec):  # the headers the .c files include
        for h in (FMU_SRC / d).glob("*.h"):
            (sources / d).mkdir(parents=True, exist_ok=True)
            shutil.copyfile(h, sources / d / h.name)
    for name, text in generated_files(spec, guid).items():
        (tree / name).parent.mkdir(parents=True, exist_ok=True)
        (tree / name).write_text(text)


def _run_cc(cmd: list[str], what: str) -> None:
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"compiling {what} failed:\n{' '.join(cmd)}\n{run.stderr}")
    if run.stderr:  # warnings: show them, they are bugs
        print(run.stderr, file=sys.stderr, end="")


def _zip_atomically(tree: Path, target: Path, stamp: str) -> None:
    """Zip tree to target through a temporary name: concurrent builds never see a half-written FMU."""
    partial = target.with_name(f".{target.name}.{os.getpid()}.{threading.get_ident()}")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(tree.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(tree).as_posix())
        z.comment = (_STAMP + stamp).encode("ascii")
    os.replace(partial, target)


def fmus_dir(out_dir: str | Path, fmi: int = 2, sanitize: bool = False) -> Path:
    """Where :func:`build_fmus` writes for FMI version ``fmi`` (2 or 3): ``out_dir`` for FMI 2.0, out_dir/fmi3 for
    FMI 3.0; with ``sanitize``, the sanitized/ folder in it."""
    folder = Path(out_dir) / FMI3_SUBDIR if fmi == 3 else Path(out_dir)
    return folder / SANITIZED_SUBDIR if sanitize else folder


def build_fmus(
    robots, out_dir: str | Path = DEFAULT_OUT, kinds=KINDS, sanitize: bool = False, fmi: int = 2
) -> dict[str, dict[str, Path]]:
    """Build the controller and plant FMU (or those of ``kinds``, among KINDS) of each of ``robots`` (built-in
    names, .toml paths or plant.Robot) for FMI version ``fmi`` (2 or 3) into :func:`fmus_dir` of ``out_dir``
    (FMI 3.0: out_dir/fmi3; by default DEFAULT_OUT, build/fmu in a source checkout).

    Returns {robot name: {"controller": path, "plant": path}}. An FMU whose content hash (its GUID) is
    unchanged is not rebuilt; without a C compiler one made from the same sources is kept. The C files that
    do not depend on the robot are compiled once for all FMUs of the call, everything in parallel.
    sanitize=True adds SANITIZE_FLAGS and writes into the sanitized/ folder (their GUIDs differ too).
    """
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"fmi must be one of {FMI_VERSIONS} (the FMI version), got {fmi!r}")
    out_dir = fmus_dir(out_dir, fmi, sanitize)
    if not set(kinds) <= set(KINDS):
        raise ValueError(f"kinds must be among {KINDS}, got {kinds!r}")
    specs = [FmuSpec(r, kind, fmi) for r in map(load, robots) for kind in kinds]
    targets = {spec: out_dir / f"{spec.model_identifier}.fmu" for spec in specs}
    cc = find_compiler()
    stamps = {spec: source_hash(spec, sanitize) for spec in specs}
    guids = {spec: _guid(_with_compiler(stamps[spec], cc)) for spec in specs}

    def current(spec: FmuSpec) -> bool:
        guid, stamp = _stamp(targets[spec])
        return guid == guids[spec] if cc else stamp == stamps[spec]

    todo = [spec for spec in specs if not current(spec)]
    if todo:
        _compile(todo, compiler(), sanitize, fmi, {s: guids[s] for s in todo}, {s: targets[s] for s in todo}, stamps)
    result: dict[str, dict[str, Path]] = {}
    for spec in specs:
        result.setdefault(spec.robot.name, {})[spec.kind] = targets[spec]
    return result


def _compile(todo: list[FmuSpec], cc: str, sanitize: bool, fmi: int, guids: dict, targets: dict, stamps: dict) -> None:
    cflags, ldflags = flags(sanitize)
    binaries, suffix = _platform(fmi)
    includes = ["-I", str(fmi_headers_dir())]
    with (
        tempfile.TemporaryDirectory(prefix="drrac-fmu-") as tmp,
        ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool,
    ):
        tmp = Path(tmp)
        trees, libs = {}, {}
        for spec in todo:
            tree = trees[spec] = tmp / "fmu" / spec.model_identifier
            write_tree(spec, guids[spec], tree)
            libs[spec] = tree / "binaries" / binaries / f"{spec.model_identifier}{suffix}"
            libs[spec].parent.mkdir(parents=True)
        # The files that do not depend on the robot are the same in every tree: compiled once, from the first.
        common = {
            f: next(s for s in todo if f in s.sources)
            for spec in todo
            for f in spec.sources
            if f.endswith(".c") and f in ROBOT_INDEPENDENT
        }

        def obj(spec: FmuSpec | None, f: str) -> Path:
            """The object file of source f, shared by all FMUs (spec None) or of one FMU."""
            folder = tmp / "obj" / (spec.model_identifier if spec else "common")
            folder.mkdir(parents=True, exist_ok=True)
            return folder / f.replace("/", "_").replace(".c", ".o")

        def compile_one(spec: FmuSpec, f: str, out: Path):
            src = trees[spec] / "sources"
            return pool.submit(_run_cc, [cc, *cflags, "-c", "-I", str(src), *includes, str(src / f), "-o", str(out)], f)

        jobs = [compile_one(owner, f, obj(None, f)) for f, owner in sorted(common.items())]
        jobs += [
            compile_one(spec, f, obj(spec, f))
            for spec in todo
            for f in spec.sources
            if f.endswith(".c") and f not in ROBOT_INDEPENDENT
        ]
        for job in jobs:
            job.result()

        def link(spec: FmuSpec) -> None:
            objs = [str(obj(None if f in common else spec, f)) for f in spec.sources if f.endswith(".c")]
            _run_cc([cc, *ldflags, *objs, "-o", str(libs[spec]), *LIBS], spec.model_identifier)
            targets[spec].parent.mkdir(parents=True, exist_ok=True)
            _zip_atomically(trees[spec], targets[spec], stamps[spec])

        for job in [pool.submit(link, spec) for spec in todo]:
            job.result()
