"""The FMU generator (drrac_ctrl.fmu, the command build_fmu.py): what it builds (valid, self-contained
source-code FMUs with a binary, the interface as specified, FMI 2.0 and FMI 3.0), how fast, when it rebuilds,
the command line, and the build-on-first-use cache."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.model_description import read_build_description
from fmpy.validation import validate_fmu
from fmu_support import Instance, fmus

import plant
from drrac_ctrl.fmu import (
    FMI3_SUBDIR,
    KINDS,
    SANITIZED_SUBDIR,
    FmuSpec,
    build_fmus,
    content_hash,
    ensure_fmus,
    fmi_headers_dir,
)
from drrac_ctrl.fmu.build import _guid

ROOT = Path(__file__).resolve().parents[1]
NAMES = {"puma560": "Puma560", "two_link": "TwoLinkArm"}
FMUS = [(r, k, fmi) for fmi in (2, 3) for r in NAMES.values() for k in ("controller", "plant")]
PLATFORM = {2: "linux64", 3: "x86_64-linux"}  # the binaries/ folder of each FMI version


def _mtimes(built: dict) -> dict:
    return {p: p.stat().st_mtime_ns for fm in built.values() for p in fm.values()}


def test_full_build_then_unchanged_rebuild(tmp_path):
    t0 = time.perf_counter()
    built = build_fmus(["puma560", "two_link"], tmp_path)
    full = time.perf_counter() - t0
    assert sorted(p.name for fm in built.values() for p in fm.values()) == [
        "DRRAC_Puma560.fmu",
        "DRRAC_TwoLinkArm.fmu",
        "Puma560.fmu",
        "TwoLinkArm.fmu",
    ]
    assert sorted(os.listdir(tmp_path)) == sorted(p.name for fm in built.values() for p in fm.values())
    before = _mtimes(built)
    t0 = time.perf_counter()
    again = build_fmus(["puma560", "two_link"], tmp_path)
    unchanged = time.perf_counter() - t0
    assert again == built and _mtimes(again) == before  # nothing rewritten
    print(f"full build of 4 FMUs {full:.2f} s, unchanged rebuild {unchanged * 1e3:.0f} ms")
    assert unchanged < 0.5
    assert full < 60  # a few seconds on an idle two-core machine; generous for a loaded one


def test_content_hash_follows_the_robot_data(tmp_path):
    desc = (plant.robot.ROBOTS_DIR / "two_link.toml").read_text()
    copy = tmp_path / "robot" / "two_link.toml"
    copy.parent.mkdir()
    copy.write_text(desc)
    for kind in KINDS:  # identical data, identical hash (and GUID)
        assert content_hash(FmuSpec(plant.load_robot(copy), kind)) == content_hash(
            FmuSpec(plant.load_robot("two_link"), kind)
        )
    copy.write_text(desc.replace("m = 3.0", "m = 3.5"))
    heavier = build_fmus([copy], tmp_path / "a", kinds=["plant"])["TwoLinkArm"]["plant"]
    original = fmus()["TwoLinkArm"]["plant"]
    assert read_model_description(str(heavier)).guid != read_model_description(str(original)).guid
    inst = Instance(heavier).start()  # the new mass is in the binary: it falls differently
    inst.fmu.doStep(0.0, 0.01)
    ref = Instance(original).start()
    ref.fmu.doStep(0.0, 0.01)
    assert not np.allclose(inst.get("q"), ref.get("q"))
    inst.free()
    ref.free()


def test_a_remembered_source_hash_is_the_computed_one_and_follows_the_robot(tmp_path, monkeypatch):
    """The first source_hash of an FMU generates its files and remembers the hash in the cache; a later one reads
    it without generating anything, and equals what generating gives; other robot data is another entry."""
    from drrac_ctrl.fmu import build

    monkeypatch.setenv("DRRAC_FMU_CACHE", str(tmp_path / "cache"))
    spec = FmuSpec(plant.load_robot("two_link"), "controller")
    first = build.source_hash(spec)
    assert len(list((tmp_path / "cache" / "hashes").iterdir())) == 1

    def no_generation(*args, **kwargs):
        raise AssertionError("generated again")

    with monkeypatch.context() as m:
        m.setattr(build, "generated_files", no_generation)
        assert build.source_hash(spec) == first
    monkeypatch.setenv("DRRAC_FMU_CACHE", str(tmp_path / "fresh"))
    assert build.source_hash(spec) == first  # generated again into an empty cache: the same
    desc = (plant.robot.ROBOTS_DIR / "two_link.toml").read_text().replace("m = 3.0", "m = 3.5")
    (tmp_path / "two_link.toml").write_text(desc)
    assert build.source_hash(FmuSpec(plant.load_robot(tmp_path / "two_link.toml"), "controller")) != first
    assert len(list((tmp_path / "fresh" / "hashes").iterdir())) == 2


def _wrapper(folder: Path, version: str) -> Path:
    """A C compiler: gcc behind a script folder/cc that records its calls (--version ones in
    folder/versions) and answers --version with ``version``. Written anew through a temporary file, as an
    upgrade replaces a compiler."""
    script, new = folder / "cc", folder / "cc.new"
    folder.mkdir(parents=True, exist_ok=True)
    gcc = shutil.which("gcc") or shutil.which("cc")
    new.write_text(
        f'#!/bin/sh\nif [ "$1" = --version ]; then echo . >> {folder / "versions"}; echo "{version}"; '
        f'exit 0; fi\necho "$@" >> {folder / "calls"}\nexec {gcc} "$@"\n'
    )
    new.chmod(0o755)
    os.replace(new, script)
    return script


def test_a_build_is_not_reused_by_another_compiler(tmp_path, monkeypatch):
    spec = FmuSpec(plant.load_robot("two_link"), "plant")
    out = tmp_path / "out"
    first = build_fmus(["two_link"], out, kinds=["plant"])["TwoLinkArm"]["plant"]
    hashes = [content_hash(spec)]
    cc = _wrapper(tmp_path / "a", "wrapped gcc 1.0")
    monkeypatch.setenv("CC", str(cc))
    hashes.append(content_hash(spec))
    again = build_fmus(["two_link"], out, kinds=["plant"])["TwoLinkArm"]["plant"]
    assert again == first and read_model_description(str(again)).guid == _guid(hashes[-1])  # rebuilt
    assert "-shared" in (cc.parent / "calls").read_text()  # by this compiler
    _wrapper(cc.parent, "wrapped gcc 2.0")  # the same path, another release
    hashes.append(content_hash(spec))
    monkeypatch.setenv("CC", str(_wrapper(tmp_path / "b", "wrapped gcc 2.0")))  # the same release elsewhere
    hashes.append(content_hash(spec))
    assert len(set(hashes)) == 4


def test_the_compiler_is_asked_once_and_a_cache_hit_needs_none(tmp_path, monkeypatch):
    cc = _wrapper(tmp_path / "cc", "wrapped gcc 3.0")
    monkeypatch.setenv("CC", str(cc))
    monkeypatch.setenv("DRRAC_FMU_CACHE", str(tmp_path / "cache"))
    paths = ensure_fmus("two_link")
    for kind in KINDS:
        content_hash(FmuSpec(plant.load_robot("two_link"), kind))
    assert (cc.parent / "versions").read_text().split() == ["."]  # one `cc --version` in this process
    stamp = {p: p.stat().st_mtime_ns for p in paths.values()}
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path / "nowhere"))  # no compiler at all
    assert ensure_fmus("two_link") == paths and {p: p.stat().st_mtime_ns for p in paths.values()} == stamp
    heavier = tmp_path / "two_link.toml"
    heavier.write_text((plant.robot.ROBOTS_DIR / "two_link.toml").read_text().replace("m = 3.0", "m = 3.5"))
    with pytest.raises(RuntimeError, match="no C compiler found"):  # new sources do need one
        ensure_fmus(heavier)


@pytest.mark.slow
def test_sanitized_fmus_are_kept_apart(tmp_path):
    run = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--robot", "two_link", "--out", str(tmp_path), "--sanitize"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    folder = tmp_path / SANITIZED_SUBDIR
    assert run.stdout.split() == [str(folder / f) for f in ("DRRAC_TwoLinkArm.fmu", "TwoLinkArm.fmu")]
    sanitized = build_fmus(["two_link"], tmp_path, kinds=["plant"], sanitize=True)["TwoLinkArm"]["plant"]
    assert sanitized == folder / "TwoLinkArm.fmu"
    normal = build_fmus(["two_link"], tmp_path, kinds=["plant"])["TwoLinkArm"]["plant"]
    assert normal == tmp_path / "TwoLinkArm.fmu" and sanitized.is_file()
    assert read_model_description(str(sanitized)).guid != read_model_description(str(normal)).guid
    objdump = shutil.which("objdump")
    if objdump is None:
        pytest.skip("objdump is not on PATH")
    for path, linked in ((normal, False), (sanitized, True)):
        with zipfile.ZipFile(path) as z:
            lib = tmp_path / f"{path.parent.name}.so"
            lib.write_bytes(z.read("binaries/linux64/TwoLinkArm.so"))
        needed = subprocess.run([objdump, "-p", str(lib)], capture_output=True, text=True, check=True).stdout
        assert ("libasan" in needed and "libubsan" in needed) == linked, needed


@pytest.mark.parametrize("fmu", FMUS)
def test_fmpy_validate_finds_no_problem(fmu):
    assert validate_fmu(str(fmus(fmu[2])[fmu[0]][fmu[1]])) == []


@pytest.mark.parametrize("fmi", [2, 3])
def test_fmpy_validate_on_the_command_line(fmi):
    run = subprocess.run(
        [sys.executable, "-m", "fmpy", "validate", str(fmus(fmi)["Puma560"]["controller"])],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0 and "No problems found" in run.stdout, run.stdout + run.stderr


def _variables(path: Path) -> dict:
    return {v.name: v for v in read_model_description(str(path)).modelVariables}


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", list(NAMES))
def test_controller_interface(name, fmi):
    robot = plant.load_robot(name)
    n, k = robot.n, {"puma560": 3, "two_link": 2}[name]
    path = fmus(fmi)[NAMES[name]]["controller"]
    assert path.name == f"DRRAC_{robot.name}.fmu"
    v = _variables(path)
    vec = lambda base, m: [f"{base}[{i}]" for i in range(1, m + 1)]  # noqa: E731
    pose = "pose" in robot.tasks
    inputs = (
        vec("q", n)
        + vec("qd", n)
        + vec("r_d", k)
        + (vec("quat_d", 4) if pose else [])
        + vec("v_d", k)
        + vec("a_d", k)
        + vec("omega_d", 3)
        + vec("alpha_d", 3)
    )
    assert [x for x in v if v[x].causality == "input"] == inputs
    rows = max(len(r) for r in robot.tasks.values())
    outputs = (
        vec("tau", n)
        + vec("qdd_cmd", n)
        + vec("qdd_est", n)
        + vec("r", 3)
        + ["pos_err", "ori_err", "sigma_min", "rho"]
        + vec("sigma", rows)
    )
    assert [x for x in v if v[x].causality == "output"] == outputs
    units = {
        "q": "rad",
        "qd": "rad/s",
        "r_d": "m",
        "v_d": "m/s",
        "a_d": "m/s2",
        "omega_d": "rad/s",
        "alpha_d": "rad/s2",
        "tau": "N.m",
        "qdd_cmd": "rad/s2",
        "r": "m",
        "pos_err": "m",
        "ori_err": "rad",
        "Ts": "s",
        "kp_pos": "1/s2",
        "kd_pos": "1/s",
        "kp_ori": "1/s2",
        "kd_ori": "1/s",
        "v_max": "m/s",
    }
    for x, var in v.items():
        if x.split("[")[0] in units:
            assert var.unit == units[x.split("[")[0]], x
    if pose:
        assert [float(v[x].start) for x in vec("quat_d", 4)] == [1.0, 0.0, 0.0, 0.0]
    defaults = dict(
        Ts=0.003,
        kp_pos=64.0,
        kd_pos=16.0,
        kp_ori=64.0,
        kd_ori=16.0,
        rho_max=0.02,
        sigma_0=0.02,
        rho_width=1250.0,
        v_max=0.0,
    )
    for x, value in defaults.items():
        assert v[x].causality == "parameter" and float(v[x].start) == value, x
    for x in ("kp_pos", "kd_pos", "kp_ori", "kd_ori", "rho_max", "rho_width", "v_max"):  # declared as enforced
        assert float(v[x].min) == 0.0, x
    for x in ("gravity", "friction", "armature"):
        assert v[x].type == "Boolean" and v[x].start in ("true", True), x
    from drrac_ctrl.joint import default_joint_inertia  # a start value made from the robot at generation

    assert [float(v[x].start) for x in vec("joint_inertia", n)] == list(default_joint_inertia(robot))

    def items(var):
        return {i.name: int(i.value) for i in var.declaredType.items}

    assert items(v["scheme"]) == {"RAC": 1, "DARAC": 2, "DRRAC": 3, "VRRAC": 4} and int(v["scheme"].start) == 3
    assert items(v["ori_error"]) == {"theta": 1, "tan_half": 2, "sin": 3, "sin_half": 4}
    assert list(items(v["task"])) == list(robot.tasks)
    assert int(v["task"].start) == items(v["task"])["position"]


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", list(NAMES))
def test_plant_interface(name, fmi):
    robot = plant.load_robot(name)
    n = robot.n
    path = fmus(fmi)[NAMES[name]]["plant"]
    assert path.name == f"{robot.name}.fmu"
    md = read_model_description(str(path))
    assert md.coSimulation and md.modelExchange
    v = {x.name: x for x in md.modelVariables}
    vec = lambda base, m: [f"{base}[{i}]" for i in range(1, m + 1)]  # noqa: E731
    assert [x for x in v if v[x].causality == "input"] == vec("tau", n)
    assert [x for x in v if v[x].causality == "output"] == vec("q", n) + vec("qd", n) + vec("r", 3) + ["saturated"]
    assert [x for x in v if v[x].causality == "parameter"] == vec("q0", n) + vec("qd0", n) + [
        "gravity",
        "friction",
        "armature",
        "saturation",
        "h_int",
        "payload_mass",
    ] + vec("payload_com", 3) + vec("payload_inertia", 6)
    assert float(v["h_int"].start) == 1e-3 and v["saturation"].start in ("true", True)
    # continuous states q, qd, in that order
    assert [d.variable.name for d in md.derivatives] == vec("qd", n) + [f"der(qd[{i}])" for i in range(1, n + 1)]
    assert [d.variable.derivative.name for d in md.derivatives] == vec("q", n) + vec("qd", n)


@pytest.mark.parametrize("fmu", FMUS)
def test_every_variable_is_described_and_every_real_has_a_declared_unit(fmu):
    """FMI 3.0's event indicators excepted: by the joint's mode one is a velocity or a torque."""
    md = read_model_description(str(fmus(fmu[2])[fmu[0]][fmu[1]]))
    declared = {u.name for u in md.unitDefinitions}
    indicators = {u.variable.name for u in md.eventIndicators}
    for var in md.modelVariables:
        assert var.description, var.name
        if var.type in ("Real", "Float64") and var.name not in indicators:
            assert var.unit in declared, var.name


@pytest.mark.parametrize("fmu", FMUS)
def test_value_reference_header_matches_the_model_description(fmu):
    """The C table's value references are the modelDescription's, in both FMI versions; FMI 3.0 adds time and
    the event indicators z[k] after them (fmu_src/fmi3 serves those by that layout)."""
    path = fmus(fmu[2])[fmu[0]][fmu[1]]
    with zipfile.ZipFile(path) as z:
        header = z.read("sources/fmu_vars.h").decode()
    in_header = {m[1]: int(m[0]) for m in re.findall(r"#define DRM_VR_\w+ (\d+)u /\* (.+?) \*/", header)}
    md = read_model_description(str(path))
    described = {v.name: v.valueReference for v in md.modelVariables}
    added = (
        {}
        if fmu[2] == 2
        else {"time": len(in_header), **{f"z[{k + 1}]": len(in_header) + 1 + k for k in range(len(md.eventIndicators))}}
    )
    assert described == {**in_header, **added}
    if fmu[2] == 3:
        assert [u.variable.name for u in md.eventIndicators] == [f"z[{k + 1}]" for k in range(len(md.eventIndicators))]
        robot = plant.load_robot({v: k for k, v in NAMES.items()}[fmu[0]])
        assert len(md.eventIndicators) == (4 * robot.n if fmu[1] == "plant" else 0)


@pytest.mark.parametrize("fmi", [2, 3])
def test_source_fmu_is_self_contained_and_fmpy_compile_builds_it(tmp_path, fmi):
    """sources/ compiles on its own, warning-free under -Werror, and `fmpy compile` produces a working binary."""
    path = fmus(fmi)["Puma560"]["plant"]
    md = read_model_description(str(path))
    ident = md.coSimulation.modelIdentifier
    binary = f"binaries/{PLATFORM[fmi]}/{ident}.so"
    copy = tmp_path / path.name
    with zipfile.ZipFile(path) as z, zipfile.ZipFile(copy, "w") as out:
        names = z.namelist()
        assert binary in names and "sources/buildDescription.xml" in names
        for info in z.infolist():
            if not info.filename.startswith("binaries/"):  # the compile must make the binary
                out.writestr(info, z.read(info))
    sources = [f for f in md.buildConfigurations[0].sourceFileSets[0].sourceFiles]
    assert read_build_description(str(copy))[0].sourceFileSets[0].sourceFiles == sources
    run = subprocess.run(
        [sys.executable, "-m", "fmpy", "compile", str(copy), "--all-warnings", "--warning-as-error"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    with zipfile.ZipFile(copy) as z:
        assert binary in z.namelist()
    if fmi == 3:  # the compiled FMU simulates as the built one
        from fmpy import simulate_fmu

        a, b = (simulate_fmu(str(f), stop_time=0.1, fmi_type="CoSimulation") for f in (path, copy))
        np.testing.assert_allclose(b["q[2]"], a["q[2]"], rtol=1e-12, atol=1e-15)
        return
    a, b = Instance(path).start(), Instance(copy, name="compiled").start()
    for inst in (a, b):
        inst.fmu.doStep(0.0, 0.003)
    np.testing.assert_allclose(b.get("q"), a.get("q"), rtol=1e-12, atol=1e-15)
    a.free()
    b.free()


def test_sources_are_strict_c99(tmp_path):
    """Every FMU's sources/ tree by itself passes the compiler's checks as C99 with -pedantic -Werror (the
    build and `fmpy compile` above link them; this adds the strict language standard)."""
    cc = shutil.which("gcc") or shutil.which("cc")
    for fm in [*fmus(2).values(), *fmus(3).values()]:
        for path in fm.values():
            d = tmp_path / f"{path.parent.name}-{path.stem}"
            with zipfile.ZipFile(path) as z:
                z.extractall(d)
            srcs = read_model_description(str(d)).buildConfigurations[0].sourceFileSets[0].sourceFiles
            run = subprocess.run(
                [
                    cc,
                    "-std=c99",
                    "-pedantic",
                    "-Wall",
                    "-Wextra",
                    "-Werror",
                    "-fsyntax-only",
                    "-I",
                    str(d / "sources"),
                    "-I",
                    str(fmi_headers_dir()),
                    *(str(d / "sources" / s) for s in srcs),
                ],
                capture_output=True,
                text=True,
            )
            assert run.returncode == 0, run.stderr


def test_binaries_have_no_mutable_global_state(tmp_path):
    """Instances share nothing: no object of the FMU code (core, model, FMI layer) is in a writable section."""
    objdump = shutil.which("objdump")
    if objdump is None:
        pytest.skip("objdump is not on PATH")
    startup = {"completed.0", "__dso_handle", "__TMC_END__"}  # the C runtime's own, not the FMU's
    for fm in [*fmus(2).values(), *fmus(3).values()]:
        for path in fm.values():
            with zipfile.ZipFile(path) as z:
                (binary,) = [n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")]
                lib = tmp_path / Path(binary).name
                lib.write_bytes(z.read(binary))
            table = subprocess.run([objdump, "-t", str(lib)], capture_output=True, text=True, check=True).stdout
            writable = [
                line
                for line in table.splitlines()
                if " O " in line
                and line.split()[-1] not in startup
                and line.split()[3] in (".data", ".bss", ".data.rel", ".data.rel.local")
            ]
            assert not writable, f"{path.name} has mutable static data: {writable}"


@pytest.mark.slow
def test_command_line(tmp_path):
    custom = tmp_path / "arm.toml"
    custom.write_text((plant.robot.ROBOTS_DIR / "two_link.toml").read_text().replace('"TwoLinkArm"', '"MyArm"'))
    run = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--robot", str(custom), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert sorted(os.listdir(tmp_path / "out")) == ["DRRAC_MyArm.fmu", "MyArm.fmu"]
    assert run.stdout.split() == [str(tmp_path / "out" / f) for f in ("DRRAC_MyArm.fmu", "MyArm.fmu")]
    run = subprocess.run(
        [
            sys.executable,
            str(ROOT / "build_fmu.py"),
            "--robot",
            str(custom),
            "--out",
            str(tmp_path / "both"),
            "--fmi",
            "2",
            "--fmi",
            "3",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == [
        str(tmp_path / "both" / d / f) for d in ("", FMI3_SUBDIR) for f in ("DRRAC_MyArm.fmu", "MyArm.fmu")
    ]
    assert [read_model_description(f).fmiVersion for f in run.stdout.split()] == ["2.0", "2.0", "3.0", "3.0"]
    run = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--robot", "no_such_robot", "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 1 and "no built-in robot 'no_such_robot'" in run.stderr


def test_ensure_fmus_builds_once_into_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("DRRAC_FMU_CACHE", str(tmp_path))
    paths = ensure_fmus("two_link")
    assert set(paths) == {"controller", "plant"}
    assert all(p.is_file() and tmp_path in p.parents for p in paths.values())
    stamp = {p: p.stat().st_mtime_ns for p in paths.values()}
    t0 = time.perf_counter()
    assert ensure_fmus(plant.load_robot("two_link")) == paths
    assert time.perf_counter() - t0 < 0.5
    assert {p: p.stat().st_mtime_ns for p in paths.values()} == stamp
