"""Scenarios: the paper's simulations and experiments as data (``drrac_ctrl/scenarios/*.toml``), and runs.

A scenario names a robot, the controller settings (:class:`~drrac_ctrl.controller.ControllerParams`
fields except the scheme), the plant options, the start (controlled point plus branch, or joint angles)
and the setpoint. :func:`build_master` wires it as a co-simulation - setpoint source (only when the
setpoint changes during the run; a constant one is set as start values of the controller's inputs),
controller, plant, in this Gauss-Seidel order - with each of controller and plant either the FMU or the
numpy reference; :func:`run_scenario` runs it for one scheme.

File format (all lengths in m, angles in degrees where the key says ``_deg``)::

    name = "puma-exp2"                 # the file name without .toml
    title = "..."                       # one line
    figures = "Figs. 8, 9"              # what of the paper it reproduces
    description = "..."
    robot = "puma560"                   # built-in robot name or .toml path
    stop_time = 6.0                     # s; a run ends at the first sample instant k Ts >= stop_time
    schemes = ["DARAC", "DRRAC"]        # run by default
    singular_threshold = 0.005          # sigma_min below this counts as singular (summary)
    max_joint_speed = 100.0             # rad/s; a run whose |q'| exceeds it is stopped as diverged
    plot = "position"                   # "two-link" (Figs. 3-5), "position" (Figs. 7, 9), "wrist" (Fig. 10)
    wrist_joints = [4, 5, 6]            # "wrist" plot and summary: the joints whose axes align at the wrist
                                        # singularity, the outer two turning against each other (default 4, 5, 6)
    [controller]                        # ControllerParams fields: task, Ts, kp_pos, kd_pos, v_max, ...
    [plant]                             # model = "dynamics" (default: eq. 3, the plant FMU) or "ideal"
                                        # (q'' = q''*, eq. 5); for "dynamics": gravity, friction, armature,
                                        # saturation (bool), h_int (s)
    [start]                             # q_deg = [...]; or position = [...] and optionally orientation =
                                        # [w, x, y, z] (the tool frame, base axes) by numeric inverse kinematics
                                        # from seed_deg = [...] (default: the middle of the joint ranges), the
                                        # seed choosing the branch (any robot); or by the closed forms: position
                                        # with elbow = +1/-1 (planar two-link arm), or with arm = "righty"/"lefty",
                                        # elbow = "up"/"down" and wrist = "tool-z-up", wrist_deg = [q4, q5, q6]
                                        # or orientation (PUMA-type arms), used when no seed_deg is given
    [setpoint]                          # kind = "step" | "line" | "min_jerk"; target = [...] or
                                        # target_q_deg = [...] (the controlled point of those joint angles);
                                        # t0, duration (s); orientation = "initial" or [w, x, y, z]
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from plant import ik
from plant.kinematics import link_frames, tool_pose
from plant.parameters import declared
from plant.robot import Robot, load_robot
from plant.simulate import PlantOptions

from .components import FMUPool, IdealPlant, ReferenceController, ReferencePlant, SetpointSource
from .controller import ControllerParams, check_controller_gains, sample_tolerance
from .interface import has_orientation, position_size
from .laws import SCHEMES
from .master import Master, SimulationStopped
from .orientation import quat_to_rot, rot_to_quat
from .schedule import Schedule
from .summary import Summary, summarize

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PLOTS: tuple[str, ...] = ("two-link", "position", "wrist")
CONTROLLERS: tuple[str, ...] = ("fmu", "reference")
PLANTS: tuple[str, ...] = ("fmu", "reference", "ideal")  # ideal: q'' = q''* (eq. 5), no dynamics model
RECORDED: tuple[str, ...] = (
    "plant.q",
    "plant.qd",
    "plant.saturated",
    "controller.tau",
    "controller.qdd_cmd",
    "controller.pos_err",
    "controller.ori_err",
    "controller.sigma_min",
    "controller.rho",
    "controller.r",
)
_TOP_KEYS = {
    "name",
    "title",
    "figures",
    "description",
    "robot",
    "stop_time",
    "schemes",
    "singular_threshold",
    "max_joint_speed",
    "plot",
    "wrist_joints",
    "controller",
    "plant",
    "start",
    "setpoint",
}
_PLANT_KEYS = {"model"} | {f.name for f, _ in declared(PlantOptions)}
PLANT_MODELS: tuple[str, ...] = ("dynamics", "ideal")
_START_KEYS = {"q_deg", "position", "orientation", "seed_deg", "elbow", "arm", "wrist", "wrist_deg"}
_BRANCH_KEYS = ("elbow", "arm", "wrist", "wrist_deg")  # of the closed forms
_SETPOINT_KEYS = {"kind", "target", "target_q_deg", "t0", "duration", "orientation"}


class ScenarioError(ValueError):
    """A scenario file is malformed; the message says which key to fix."""


def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")


def _number(table: dict, key: str, where: str, default: float | None = None) -> float:
    """table[key] (or default) as a finite float; TOML booleans and strings are refused."""
    if key not in table and default is not None:
        return float(default)
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where}: {key} must be a finite number, got {value!r}")
    return float(value)


def _floats(table: dict, key: str, size: int, where: str) -> np.ndarray:
    """table[key] as a (size,) array of finite floats."""
    value = table[key]
    ok = (
        isinstance(value, list)
        and len(value) == size
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    )
    if not ok:
        raise ScenarioError(f"{where}: {key} needs {size} numbers, got {value!r}")
    return np.array(value, dtype=float)


def run_steps(stop_time: float, Ts: float) -> int:
    """Sampling periods in a run to stop_time: it ends at the first sample instant k Ts >= stop_time.

    A stop time within :func:`~drrac_ctrl.controller.sample_tolerance` of a sample instant ends there
    (the controller's own rule for what a sample instant is), so 1.5 s at Ts = 5 ms is 300 periods while 8 s at
    Ts = 3 ms is 2667 periods, ending at 8.001 s.
    """
    if not (stop_time > 0.0 and math.isfinite(stop_time)):
        raise ValueError(f"stop time must be a finite number > 0 s, got {stop_time}")
    return math.ceil((stop_time - sample_tolerance(stop_time, Ts)) / Ts)


@dataclass(frozen=True)
class Scenario:
    """One experiment of the paper, as loaded from its TOML file."""

    name: str
    title: str
    robot_name: str
    stop_time: float
    controller: dict[str, Any]
    start: dict[str, Any]
    setpoint: dict[str, Any]
    plant: dict[str, Any] = field(default_factory=dict)
    schemes: tuple[str, ...] = ("DARAC", "DRRAC")
    singular_threshold: float = 0.005
    max_joint_speed: float = 100.0
    plot: str = "position"
    wrist: tuple[int, ...] | None = None  # the file's wrist_joints (1-based), None: the default
    figures: str = ""
    description: str = ""
    source: str = ""

    @property
    def plant_model(self) -> str:
        """ "dynamics" (eq. 3 under the held torque) or "ideal" (q'' = q''*, eq. 5)."""
        return self.plant.get("model", "dynamics")

    @property
    def plant_options(self) -> dict[str, Any]:
        """The plant FMU's parameters set by the scenario."""
        return {k: v for k, v in self.plant.items() if k != "model"}

    def with_plant(self, **options: Any) -> Scenario:
        """This scenario with plant options changed (e.g. ``payload_mass=2.0``), checked as :class:`PlantOptions`."""
        if self.plant_model == "ideal":
            raise ScenarioError(
                f"{self.source or self.name}: the ideal plant (q'' = q''*) has no options such as "
                f"{sorted(options)}; they need the plant dynamics"
            )
        plant = {**self.plant, **options}
        _check_plant_options(plant, self.source or self.name)
        return dataclasses.replace(self, plant=plant)

    def default_plant(self) -> str:
        """The plant component a run uses unless told otherwise: "ideal" or "fmu"."""
        return "ideal" if self.plant_model == "ideal" else "fmu"

    @cached_property
    def robot(self) -> Robot:
        """The robot description the scenario names."""
        path = Path(self.robot_name)
        if path.suffix == ".toml" and not path.is_absolute() and self.source and Path(self.source).is_file():
            path = Path(self.source).parent / path  # a robot file is named relative to the scenario file
        try:
            return load_robot(path if path.suffix == ".toml" else self.robot_name)
        except (FileNotFoundError, ValueError) as e:
            raise ScenarioError(f"{self.source or self.name}: robot = {self.robot_name!r}: {e}") from None

    @property
    def wrist_joints(self) -> tuple[int, ...]:
        """The joints (1-based) whose axes align at the wrist singularity, the outer two turning against each other
        in self-motion: the file's wrist_joints, by default (4, 5, 6) for an arm of six or more joints, else none."""
        if self.wrist is None:
            return (4, 5, 6) if self.robot.n >= 6 else ()
        if max(self.wrist) > self.robot.n:
            raise ScenarioError(
                f"{self.source or self.name}: wrist_joints {list(self.wrist)} name a joint beyond the "
                f"robot's {self.robot.n}"
            )
        return self.wrist

    @property
    def Ts(self) -> float:
        """The sampling period: the communication step of the co-simulation."""
        return float(self.controller.get("Ts", ControllerParams.Ts))

    @property
    def task(self) -> str:
        """The controlled task ("position" or "pose")."""
        return str(self.controller.get("task", ControllerParams.task))

    def end_time(self, stop_time: float | None = None) -> float:
        """Where a run to stop_time (default: the scenario's) ends: the first sample instant >= it
        (:func:`run_steps`)."""
        stop = self.stop_time if stop_time is None else float(stop_time)
        return run_steps(stop, self.Ts) * self.Ts

    def initial_state(self, robot: Robot | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(q0, q'0) of ``robot`` (by default the scenario's, :attr:`Scenario.robot`): joint angles [rad], shape
        (n,), from the start specification, at rest (see the module docstring)."""
        robot = robot or self.robot
        s, where = self.start, f"{self.source or self.name}: [start]"
        if "q_deg" in s:
            return np.radians(_floats(s, "q_deg", robot.n, where)), np.zeros(robot.n)
        if "position" not in s:
            raise ScenarioError(
                f"{where}: give q_deg, or position (with orientation and seed_deg, or the branch of a closed form)"
            )
        p = _floats(s, "position", position_size(robot), where)
        closed_form = ik.is_planar_two_link(robot) or ik.is_puma_type(robot)
        try:
            R = quat_to_rot(*_floats(s, "orientation", 4, where)) if "orientation" in s else None
            if "seed_deg" in s or not closed_form:
                branch = [key for key in _BRANCH_KEYS if key in s]
                if branch:
                    raise ScenarioError(
                        f"{where}: {', '.join(branch)} name(s) a branch of a closed form"
                        + (", which this robot has not" if not closed_form else "")
                        + ": numeric inverse kinematics takes the branch from seed_deg instead"
                    )
                seed = np.radians(_floats(s, "seed_deg", robot.n, where)) if "seed_deg" in s else None
                q = ik.numeric_ik(robot, p, R, seed)
            elif robot.n == 2:
                if R is not None:
                    raise ScenarioError(f"{where}: the planar two-link arm controls no orientation; drop orientation")
                q = ik.two_link_ik(robot, p, elbow=s.get("elbow", 1))
            else:
                q123 = ik.puma_ik(robot, p, arm=s.get("arm", "righty"), elbow=s.get("elbow", "up"))
                q = np.concatenate([q123, self._wrist(robot, q123, s, R, where)])
        except ScenarioError:
            raise
        except ValueError as e:  # out of reach, unknown branch, a zero quaternion
            raise ScenarioError(f"{where}: {e}") from None
        return q, np.zeros(robot.n)

    @staticmethod
    def _wrist(robot: Robot, q123: np.ndarray, s: dict, R: np.ndarray | None, where: str) -> np.ndarray:
        given = [key for key in ("wrist", "wrist_deg", "orientation") if key in s]
        if len(given) > 1:
            raise ScenarioError(f"{where}: give one of wrist, wrist_deg and orientation, got {', '.join(given)}")
        if "wrist_deg" in s:
            return np.radians(_floats(s, "wrist_deg", 3, where))
        if R is not None:
            return np.array(ik.puma_wrist_angles(robot, q123, R))
        if s.get("wrist", "tool-z-up") != "tool-z-up":
            raise ScenarioError(f"{where}: wrist must be 'tool-z-up' (or give wrist_deg), got {s['wrist']!r}")
        # q4 = q6 = 0 and q5 turning the tool z-axis onto +Z: with q4 = 0 the tool axis is
        # -sin(q5) x3 + cos(q5) z3, so q5 = atan2(-(x3 . Z), z3 . Z); it exists because y3 is horizontal.
        R3 = link_frames(robot, np.concatenate([q123, np.zeros(robot.n - 3)]))[3, :3, :3]
        q5 = math.atan2(-R3[2, 0], R3[2, 2])
        w = np.array([0.0, q5, 0.0])
        z_tool = tool_pose(robot, np.concatenate([q123, w]))[:3, 2]
        if not np.allclose(z_tool, [0.0, 0.0, 1.0], atol=1e-9):
            raise ScenarioError(f"{where}: the tool z-axis cannot be turned onto +Z with q4 = q6 = 0 on this robot")
        return w

    def schedule(self, q0: np.ndarray, robot: Robot | None = None) -> Schedule:
        """The setpoint history, starting from the controlled point of ``robot`` (by default the scenario's,
        :attr:`Scenario.robot`) at the joint angles ``q0`` [rad], shape (n,)."""
        robot = robot or self.robot
        sp, where = self.setpoint, f"{self.source or self.name}: [setpoint]"
        k = position_size(robot)
        T0 = tool_pose(robot, q0)
        if "target_q_deg" in sp:
            target = tool_pose(robot, np.radians(_floats(sp, "target_q_deg", robot.n, where)))[:k, 3]
        elif "target" in sp:
            target = _floats(sp, "target", k, where)
        else:
            raise ScenarioError(f"{where}: give target = [...] or target_q_deg = [...]")
        orientation = sp.get("orientation", "initial")
        quat = rot_to_quat(T0[:3, :3]) if orientation == "initial" else _floats(sp, "orientation", 4, where)
        try:
            return Schedule(
                kind=sp.get("kind", "step"),
                target=target,
                start=T0[:k, 3],
                t0=_number(sp, "t0", where, 0.0),
                duration=_number(sp, "duration", where, 0.0),
                quat=quat,
            )
        except ScenarioError:
            raise
        except ValueError as e:  # unknown kind, missing duration, zero quaternion
            raise ScenarioError(f"{where}: {e}") from None


def _check_plant_options(plant: dict, source: str) -> None:
    try:
        PlantOptions(**{k: v for k, v in plant.items() if k != "model"})
    except (TypeError, ValueError) as e:
        raise ScenarioError(f"{source}: [plant]: {e}") from None


def parse_scenario(data: dict, source: str = "<dict>") -> Scenario:
    """Build a :class:`Scenario` from ``data``, the parsed TOML table, checking keys and types. ``source`` says
    where it came from: error messages name it, and a relative robot .toml path is taken relative to it when it
    is a file."""
    _check_keys(data, _TOP_KEYS, source)
    for key in ("name", "robot", "stop_time", "controller", "start", "setpoint"):
        if key not in data:
            raise ScenarioError(f"{source}: missing key {key!r}")
    ctrl = dict(data["controller"])
    allowed = {f.name for f in dataclasses.fields(ControllerParams)} - {"scheme"}
    _check_keys(ctrl, allowed, f"{source}: [controller]")
    try:
        ControllerParams(**ctrl)
    except (TypeError, ValueError) as e:
        raise ScenarioError(f"{source}: [controller]: {e}") from None
    plant = dict(data.get("plant", {}))
    _check_keys(plant, _PLANT_KEYS, f"{source}: [plant]")
    if plant.get("model", "dynamics") not in PLANT_MODELS:
        raise ScenarioError(f"{source}: [plant] model must be one of {PLANT_MODELS}, got {plant['model']!r}")
    _check_plant_options(plant, source)
    _check_keys(data["start"], _START_KEYS, f"{source}: [start]")
    _check_keys(data["setpoint"], _SETPOINT_KEYS, f"{source}: [setpoint]")
    schemes = tuple(s.upper() for s in data.get("schemes", ("DARAC", "DRRAC")))
    bad = [s for s in schemes if s not in SCHEMES]
    if bad:
        raise ScenarioError(f"{source}: unknown scheme(s) {bad}; choose from {SCHEMES}")
    plot = data.get("plot", "position")
    if plot not in PLOTS:
        raise ScenarioError(f"{source}: plot must be one of {PLOTS}, got {plot!r}")
    wrist = data.get("wrist_joints")
    if wrist is not None and not (
        isinstance(wrist, list)
        and len(wrist) == 3
        and len(set(wrist)) == 3
        and all(isinstance(j, int) and not isinstance(j, bool) and j >= 1 for j in wrist)
    ):
        raise ScenarioError(f"{source}: wrist_joints must be three distinct joint numbers (1-based), got {wrist!r}")
    numbers = {
        key: _number(data, key, source, default)
        for key, default in (("stop_time", None), ("singular_threshold", 0.005), ("max_joint_speed", 100.0))
    }
    for key, value in numbers.items():
        if not value > 0:
            raise ScenarioError(f"{source}: {key} must be > 0, got {value}")
    return Scenario(
        name=str(data["name"]),
        title=str(data.get("title", data["name"])),
        robot_name=str(data["robot"]),
        controller=ctrl,
        start=dict(data["start"]),
        setpoint=dict(data["setpoint"]),
        plant=plant,
        schemes=schemes,
        plot=plot,
        wrist=None if wrist is None else tuple(wrist),
        figures=str(data.get("figures", "")),
        description=str(data.get("description", "")).strip(),
        source=source,
        **numbers,
    )


def scenario_names() -> list[str]:
    """The scenarios shipped with the package."""
    return sorted(
        p.name[:-5] for p in resources.files("drrac_ctrl").joinpath("scenarios").iterdir() if p.name.endswith(".toml")
    )


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load the scenario ``name_or_path``: a shipped one by name (``drrac list``), or a file by a path ending in
    .toml."""
    return parse_scenario(*scenario_data(name_or_path))


def scenario_data(name_or_path: str | Path) -> tuple[dict, str]:
    """The TOML table of the scenario ``name_or_path`` (a shipped one by name, or a file by a path ending in
    .toml), and where it came from (the path, or "<name>.toml")."""
    p = Path(name_or_path)
    if p.suffix == ".toml":
        if not p.is_file():
            raise ScenarioError(f"scenario file {p} does not exist (shipped scenarios: {', '.join(scenario_names())})")
        text, source = p.read_text(), str(p)
    else:
        entry = resources.files("drrac_ctrl").joinpath("scenarios", f"{name_or_path}.toml")
        if not entry.is_file():
            import difflib

            close = difflib.get_close_matches(str(name_or_path), scenario_names(), n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ScenarioError(
                f"no scenario {str(name_or_path)!r}{hint} (scenarios: {', '.join(scenario_names())}, "
                "or give a .toml path)"
            )
        text, source = entry.read_text(), f"{name_or_path}.toml"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{source}: not valid TOML: {e}") from None
    return data, source


def fmu_paths(robot: Robot, fmu_dir: str | Path | None = None, fmi: int = 2) -> dict[str, Path]:
    """{"controller": path, "plant": path} of the FMUs of ``robot`` in FMI version ``fmi`` (2 or 3): built into
    ``fmu_dir`` if given (FMI 3.0: fmu_dir/fmi3), else into a cache on first use
    (:func:`~drrac_ctrl.fmu.ensure_fmus`)."""
    from .fmu import build_fmus, ensure_fmus

    if fmu_dir is None:
        return ensure_fmus(robot, fmi)
    return build_fmus([robot], fmu_dir, fmi=fmi)[robot.name]


def build_master(
    scenario: Scenario,
    scheme: str,
    *,
    controller: str = "fmu",
    plant: str | None = None,
    fmu_dir: str | Path | None = None,
    robot: Robot | None = None,
    fmi: int = 2,
    fmu_pool: FMUPool | None = None,
    starts: bool = True,
) -> Master:
    """The co-simulation of ``scenario`` with ``scheme``.

    ``controller`` is "fmu" or "reference"; ``plant`` is "fmu", "reference" (the numpy plant, eq. 3) or
    "ideal" (q'' = q''*, eq. 5), by default the scenario's (:meth:`Scenario.default_plant`). ``fmi``: the
    FMI version of the FMUs, 2 or 3, built into ``fmu_dir`` if given, else into a cache (:func:`fmu_paths`).
    With ``fmu_pool`` the FMUs are the pool's (its ``paths``), extracted once and their instances reused.
    ``robot``: the robot description the parts (FMUs included), the start and the setpoint are made for, by
    default the scenario's (:attr:`Scenario.robot`). With ``starts`` False the reference parts' start values
    computed from the robot are NaN: a master to count its result (:func:`run_result_bytes`), not to run.
    """
    plant = scenario.default_plant() if plant is None else plant
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
    robot = robot or scenario.robot
    q0, qd0 = scenario.initial_state(robot)
    schedule = scenario.schedule(q0, robot)
    paths = (fmu_pool.paths if fmu_pool else fmu_paths(robot, fmu_dir, fmi)) if "fmu" in (controller, plant) else {}
    m = Master()
    if not schedule.is_constant:
        m.add(SetpointSource("setpoint", schedule, robot))
    if controller == "fmu":
        # The reference controller checks its gains when it is built; the FMU does not, so check here.
        check_controller_gains(robot, ControllerParams(scheme=scheme, **scenario.controller))
        m.add_fmu("controller", paths["controller"], pool=fmu_pool)
    else:
        m.add(ReferenceController("controller", robot, starts=starts))
    if plant == "fmu":
        m.add_fmu("plant", paths["plant"], pool=fmu_pool)
    elif plant == "reference":
        m.add(ReferencePlant("plant", robot, starts=starts))
    else:
        m.add(IdealPlant("plant", robot))
    m.connect("plant.q", "controller.q")
    m.connect("plant.qd", "controller.qd")
    if plant == "ideal":
        m.connect("controller.qdd_cmd", "plant.qdd")
    else:
        m.connect("controller.tau", "plant.tau")
    orientation = has_orientation(robot)
    if schedule.is_constant:
        m.set("controller", r_d=schedule.target, **({"quat_d": schedule.quat} if orientation else {}))
    else:
        for name in ("r_d", "v_d", "a_d", "omega_d", "alpha_d") + (("quat_d",) if orientation else ()):
            m.connect(f"setpoint.{name}", f"controller.{name}")
    m.set("controller", scheme=scheme, **scenario.controller)
    m.set("plant", q0=q0, qd0=qd0, **({} if plant == "ideal" else scenario.plant_options))
    m.record(*[ref for ref in RECORDED if not (plant == "ideal" and ref == "plant.saturated")])
    return m


@dataclass
class RunResult:
    """One run of a scenario with one scheme."""

    scenario: Scenario
    scheme: str
    result: np.ndarray
    stopped: str | None  # why the run ended before stop_time (diverged), else None
    controller: str
    plant: str
    wall_time: float
    units: dict[str, str] = field(default_factory=dict)  # of the result's fields (Master.units)

    def summary(self) -> Summary:
        """The numbers ``drrac run`` prints for this run (:func:`~drrac_ctrl.summary.summarize`)."""
        sc = self.scenario
        return summarize(self.result, sc.robot, sc.task, self.scheme, sc.singular_threshold, self.stopped)


def run_scenario(
    scenario: Scenario,
    scheme: str,
    *,
    controller: str = "fmu",
    plant: str | None = None,
    stop_time: float | None = None,
    ordering: str = "gauss-seidel",
    fmu_dir: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    fmi: int = 2,
    fmu_pool: FMUPool | None = None,
) -> RunResult:
    """Run ``scenario`` with ``scheme`` ("DARAC", "DRRAC", "RAC"); a diverging run ends early with ``stopped`` set.

    ``controller``, ``plant``, ``fmu_dir``, ``fmi``, ``fmu_pool``: see :func:`build_master`. The run ends at
    the first sample instant at or after ``stop_time`` [s] (by default the scenario's, :meth:`Scenario.end_time`).
    ``ordering`` and ``progress``: see :meth:`~drrac_ctrl.master.Master.run`. Ctrl-C raises
    :class:`~drrac_ctrl.master.SimulationInterrupted`, which holds the rows computed until then.
    """
    scheme = scheme.upper()
    plant = scenario.default_plant() if plant is None else plant
    stop = scenario.end_time(stop_time)
    t0 = time.perf_counter()
    with build_master(
        scenario, scheme, controller=controller, plant=plant, fmu_dir=fmu_dir, fmi=fmi, fmu_pool=fmu_pool
    ) as m:
        try:
            result = m.run(stop, scenario.Ts, ordering=ordering, progress=progress, limits=_limits(scenario))
            stopped = None
        except SimulationStopped as e:
            result, stopped = e.result, str(e)
        units = m.units(result.dtype.names)
    return RunResult(scenario, scheme, result, stopped, controller, plant, time.perf_counter() - t0, units)


def _limits(scenario: Scenario) -> dict[str, float]:
    """What stops a run as diverged: a joint speed beyond the scenario's max_joint_speed."""
    return {"plant.qd": scenario.max_joint_speed}


def run_result_bytes(scenario: Scenario, *, plant: str | None = None, stop_time: float | None = None) -> int:
    """Bytes of the result of one :func:`run_scenario` of ``scenario`` with ``plant`` and ``stop_time`` as there
    (:meth:`~drrac_ctrl.master.Master.result_bytes`), with either controller. Counted on the reference parts,
    which declare the FMUs' variables from the same interface tables (:mod:`drrac_ctrl.interface`), so that no
    FMU is looked up or extracted for it."""
    plant = scenario.default_plant() if plant is None else plant
    with warnings.catch_warnings():  # about the gains: the run itself warns
        warnings.simplefilter("ignore")
        m = build_master(
            scenario,
            scenario.schemes[0],
            controller="reference",
            plant="ideal" if plant == "ideal" else "reference",
            starts=False,
        )
    with m:
        return m.result_bytes(scenario.end_time(stop_time), scenario.Ts, limits=_limits(scenario))
