"""What one FMU is made of: a robot and a kind, its model identifier, interface and C sources."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import plant

from .. import interface
from ..laws import SCHEMES

# The project: a source checkout, or site-packages where fmu_src/ is installed next to drrac_ctrl/.
ROOT = Path(__file__).resolve().parents[2]
FMU_SRC = ROOT / "fmu_src"
# In a source checkout the FMUs go into its build/ (git-ignored); installed, under the current directory.
DEFAULT_OUT = (ROOT if (ROOT / "pyproject.toml").exists() else Path()) / "build" / "fmu"
KINDS: tuple[str, ...] = ("controller", "plant")
FMI_VERSIONS: tuple[int, ...] = (2, 3)
# Sources of each FMU inside its sources/ folder, besides its FMI layer fmiN/fmiN_<kind>.c; the generated
# files are added to these.
_SOURCES = {
    "controller": [
        "core/linalg.c",
        "core/kinematics.c",
        "core/dynamics.c",
        "core/joint.c",
        "core/control.c",
        "model/model.c",
        "model/instance.c",
        "model/controller.c",
    ],
    "plant": [
        "core/linalg.c",
        "core/kinematics.c",
        "core/dynamics.c",
        "core/plant.c",
        "model/model.c",
        "model/instance.c",
        "model/plant.c",
    ],
}
GENERATED_C = ["core/robot_data.c", "fmu_vars.c"]
# The files that include no per-robot generated header (the robot's sizes and data, the variable table): compiled
# once for all FMUs of a build. Every other one is compiled per FMU.
ROBOT_INDEPENDENT = {"model/model.c", "model/instance.c"}


@dataclass(frozen=True, eq=False)  # identity hash: a Robot holds arrays
class FmuSpec:
    """Everything that defines one FMU."""

    robot: plant.Robot
    kind: str  # "controller" or "plant"
    fmi: int = 2  # the FMI version: 2 or 3

    @property
    def model_identifier(self) -> str:
        return f"DRRAC_{self.robot.name}" if self.kind == "controller" else self.robot.name

    @property
    def variables(self) -> list[interface.Scalar]:
        """The interface (value reference = position in this list)."""
        return interface.variables(self.kind, self.robot)

    @property
    def model_exchange(self) -> bool:
        return self.kind == "plant"

    @property
    def n_event_indicators(self) -> int:
        """Model Exchange event indicators: 4 per joint of the plant (DRC_PLANT_N_INDICATORS, core/plant.h)."""
        return 4 * self.robot.n if self.kind == "plant" else 0

    @property
    def fmi_layer(self) -> str:
        """The folder of its FMI layer in fmu_src/ (and sources/): fmi2 or fmi3."""
        return f"fmi{self.fmi}"

    @property
    def sources(self) -> list[str]:
        """The C files compiled into the binary, relative to sources/."""
        return [*_SOURCES[self.kind], f"{self.fmi_layer}/{self.fmi_layer}_{self.kind}.c", *GENERATED_C]

    @property
    def enumerations(self) -> dict[str, tuple[tuple[str, int, str], ...]]:
        """The enumeration types the variables use: declared type -> items (name, value, description)."""
        return {v.declared_type: v.items for v in self.variables if v.declared_type}

    @property
    def description(self) -> str:
        what = self.robot.description or self.robot.name
        if self.kind == "controller":
            return f"Sampled singularity-robust Cartesian controller ({'/'.join(SCHEMES)}) for the {what}"
        return f"Rigid-body model with torque saturation of the {what}"


def load(robot: str | Path | plant.Robot) -> plant.Robot:
    """A robot from its built-in name, a .toml path, or as given."""
    return robot if isinstance(robot, plant.Robot) else plant.load_robot(robot)
