"""The FMU generator: from the robot descriptions (plant/robots), the interface tables
(:mod:`drrac_ctrl.interface`) and the C sources (fmu_src/) to the FMUs of each robot, a sampled
controller (DRRAC_<Robot>.fmu, Co-Simulation) and a plant (<Robot>.fmu, Co-Simulation with the core's
fixed-step RK4 and Model Exchange), in FMI 2.0 and (into a folder fmi3/ of their own) FMI 3.0.

Each FMU is a source-code FMU (sources/: fmu_src/core, fmu_src/model, its FMI layer fmu_src/fmi2 or
fmu_src/fmi3 and the generated files, buildDescription.xml) that also carries the binary for this platform.

- :mod:`.spec`: what one FMU is made of (:class:`FmuSpec`: robot, kind, interface, C sources)
- :mod:`.codegen`: generated C (robot data, the core's parameter structs, the variable table)
- :mod:`.description`: modelDescription.xml (FMI 2.0, FMI 3.0) and buildDescription.xml
- :mod:`.build`: compile, link, zip, with the content hash that decides what to rebuild (:func:`build_fmus`)
- :mod:`.cache`: build on first use into a per-user cache (:func:`ensure_fmus`)
- :mod:`.readme`: the README's interface section

The command ``python build_fmu.py`` (a checkout) and ``drrac build`` run :func:`build_fmus`.
"""

from .build import (
    CFLAGS,
    FMI3_SUBDIR,
    SANITIZE_FLAGS,
    SANITIZED_SUBDIR,
    build_fmus,
    compiler,
    compiler_identity,
    content_hash,
    fmi_headers_dir,
    fmus_dir,
    source_hash,
)
from .cache import cache_dir, ensure_fmus
from .codegen import core_headers, robot_c_source
from .spec import DEFAULT_OUT, FMI_VERSIONS, FMU_SRC, KINDS, FmuSpec

__all__ = [
    "CFLAGS",
    "DEFAULT_OUT",
    "FMI3_SUBDIR",
    "FMI_VERSIONS",
    "FMU_SRC",
    "KINDS",
    "SANITIZED_SUBDIR",
    "SANITIZE_FLAGS",
    "FmuSpec",
    "build_fmus",
    "cache_dir",
    "compiler",
    "compiler_identity",
    "content_hash",
    "core_headers",
    "ensure_fmus",
    "fmi_headers_dir",
    "fmus_dir",
    "robot_c_source",
    "source_hash",
]
