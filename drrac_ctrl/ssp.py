"""SSP 1.0 export of a scenario (controller FMU + plant FMU), and its run with FMPy's SSP simulator.

The archive holds ``SystemStructure.ssd`` (the two components, their connectors and connections, the
default experiment), ``resources/<FMU>.fmu`` and ``resources/parameters.ssv``, bound at system level with
the hierarchical names of SSP 1.0 (``controller.Ts``, ``plant.q0[1]``, ...). It is built from the same
:class:`~drrac_ctrl.master.Master` that ``drrac run`` uses, so it is the same system.

What FMPy's ``fmpy.ssp.simulation.simulate_ssp`` (FMPy 0.3) does with it, and what :func:`run_ssp` does
about it:

* It steps the components Jacobi-style: every component reads the values its connections carried at the
  end of the previous step, so the torque of sample k reaches the plant one step late, and all connected
  inputs start at 0.0 (outputs after initialisation are not propagated). This differs from the
  Gauss-Seidel co-simulation of ``drrac run``; ``Master.run(ordering="jacobi", initial_inputs="zero")``
  reproduces it exactly.
* It does not apply the archive's ParameterBindings; :func:`run_ssp` reads the bound parameter set and
  passes it as ``parameter_set``.
* It sets a Boolean parameter to ``value != 0.0`` of the SSV string, i.e. always true; :func:`run_ssp`
  turns "true"/"false" into Python booleans first.
* It sets enumerations with ``int(value)``, so they are written as ``ssv:Integer`` with the item's number.
* It reads neither the default experiment nor a step size; :func:`run_ssp` takes them from the SSD
  (``DefaultExperiment`` and the ``org.drrac.fixed-step-master`` annotation).
* An input connector without a connection would be wired to the previous connection's source, so only
  connected inputs are declared (the setpoints are bound start values). Its result rows are labelled with
  the start of each step and hold the values after it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np

from .components import BOOLEAN, ENUMERATION, INTEGER, REAL, FMUComponent
from .master import Master
from .scenario import Scenario, ScenarioError, build_master

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
STEP_ANNOTATION = "org.drrac.fixed-step-master"
PARAMETERS = "resources/parameters.ssv"


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _value_element(parent: ET.Element, var_type: str, value) -> None:
    if var_type == REAL:
        ET.SubElement(parent, _q("ssv", "Real"), value=repr(float(value)))
    elif var_type == BOOLEAN:
        ET.SubElement(parent, _q("ssv", "Boolean"), value="true" if value else "false")
    else:  # Integer, and Enumeration by its number (FMPy sets both with int(value))
        ET.SubElement(parent, _q("ssv", "Integer"), value=str(int(value)))


def _xml(root: ET.Element) -> bytes:
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def system_description(
    master: Master, name: str, stop_time: float, step_size: float, sources: dict[str, str], description: str = ""
) -> tuple[bytes, bytes]:
    """(SystemStructure.ssd, parameters.ssv), the XML documents of a master whose components are all FMUs.

    Parameters
    ----------
    master
        The co-simulation: its components become the SSD's, its connections and recorded outputs their
        connectors, its start values (:meth:`~drrac_ctrl.master.Master.start_values`) the parameter set.
    name
        Name of the system structure (and, with ``-parameters`` appended, of the parameter set).
    stop_time
        Stop time [s] of the DefaultExperiment.
    step_size
        Communication step [s] of the fixed-step annotation: the sampling period.
    sources
        Component name -> path of its FMU inside the archive, e.g. ``resources/DRRAC_puma560.fmu``.
    description
        The system's description attribute (default: empty).
    """
    ET.register_namespace("ssd", NS["ssd"])
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=name)
    system = ET.SubElement(root, _q("ssd", "System"), name="drrac", description=description)
    bindings = ET.SubElement(system, _q("ssd", "ParameterBindings"))
    ET.SubElement(bindings, _q("ssd", "ParameterBinding"), source=PARAMETERS)
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    inputs = {(d, dv.name): dv for _, _, d, dv in master.connections}
    outputs = {(s, sv.name): sv for s, sv, _, _ in master.connections}
    outputs.update({(inst, v.name): v for inst, v in master.recorded if v.causality == "output"})
    for comp in master.components:
        el = ET.SubElement(
            elements,
            _q("ssd", "Component"),
            name=comp.name,
            type="application/x-fmu-sharedlibrary",
            source=sources[comp.name],
        )
        connectors = ET.SubElement(el, _q("ssd", "Connectors"))
        for var in comp.variables.values():
            kind = (
                "input" if (comp.name, var.name) in inputs else "output" if (comp.name, var.name) in outputs else None
            )
            if kind:
                c = ET.SubElement(connectors, _q("ssd", "Connector"), name=var.name, kind=kind)
                ET.SubElement(
                    c,
                    _q("ssc", {REAL: "Real", BOOLEAN: "Boolean", INTEGER: "Integer", ENUMERATION: "Integer"}[var.type]),
                )
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for s, sv, d, dv in master.connections:
        ET.SubElement(
            connections,
            _q("ssd", "Connection"),
            startElement=s,
            startConnector=sv.name,
            endElement=d,
            endConnector=dv.name,
        )
    experiment = ET.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0.0", stopTime=repr(float(stop_time)))
    annotations = ET.SubElement(experiment, _q("ssd", "Annotations"))
    ann = ET.SubElement(annotations, _q("ssc", "Annotation"), type=STEP_ANNOTATION)
    ET.SubElement(
        ann,
        "FixedStepMaster",
        stepSize=repr(float(step_size)),
        ordering="gauss-seidel",
        componentOrder=" ".join(c.name for c in master.components),
    )

    pset = ET.Element(_q("ssv", "ParameterSet"), version="1.0", name=f"{name}-parameters")
    params = ET.SubElement(pset, _q("ssv", "Parameters"))
    for comp in master.components:
        for var_name, value in master.start_values(comp.name).items():
            p = ET.SubElement(params, _q("ssv", "Parameter"), name=f"{comp.name}.{var_name}")
            _value_element(p, comp.variables[var_name].type, value)
    return _xml(root), _xml(pset)


def export_ssp(
    scenario: Scenario,
    path: str | Path,
    *,
    scheme: str = "DRRAC",
    stop_time: float | None = None,
    fmu_dir: str | Path | None = None,
) -> Path:
    """Write ``scenario`` as an SSP 1.0 archive of its controller and plant FMUs to ``path``; return the path.

    Parameters
    ----------
    scenario
        A scenario with step setpoints only (a moving setpoint needs a Python component, which an SSP cannot
        hold: :class:`~drrac_ctrl.scenario.ScenarioError`); its plant is the FMU even where the scenario runs
        with ideal computed torque.
    path
        The archive (.ssp) to write; its folder is created if need be.
    scheme
        The controller's scheme, one of :data:`~drrac_ctrl.laws.SCHEMES` in any case (default: DRRAC).
    stop_time
        Stop time [s] of the default experiment, rounded up to a whole number of sampling periods (default: the
        scenario's).
    fmu_dir
        Where the FMI 2.0 FMUs are built or found; None: the cache ``drrac run`` uses.
    """
    stop = scenario.end_time(stop_time)
    m = build_master(scenario, scheme.upper(), controller="fmu", plant="fmu", fmu_dir=fmu_dir)
    try:
        others = [c.name for c in m.components if not isinstance(c, FMUComponent)]
        if others:
            raise ScenarioError(
                f"scenario {scenario.name!r}: an SSP holds FMUs only, but its setpoint changes during the run "
                f"({scenario.setpoint.get('kind')}), which needs the Python component(s) {others}; "
                "export step setpoints"
            )
        sources = {c.name: f"resources/{c.path.name}" for c in m.components}
        ssd, ssv = system_description(
            m,
            scenario.name,
            stop,
            scenario.Ts,
            sources,
            f"{scenario.title} ({scenario.figures}), scheme {scheme.upper()}",
        )
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            z.writestr(PARAMETERS, ssv)
            for c in m.components:
                z.write(c.path, sources[c.name])
    finally:
        m.close()
    return path


def experiment(path: str | Path) -> tuple[float, float, float]:
    """(start time, stop time, step size) [s] stored in the archive at ``path``, written by :func:`export_ssp`;
    a ValueError when its DefaultExperiment lacks the step size annotation."""
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    exp = root.find("ssd:DefaultExperiment", NS)
    ann = None if exp is None else exp.find(f"ssd:Annotations/ssc:Annotation[@type='{STEP_ANNOTATION}']", NS)
    step = None if ann is None else ann.find("FixedStepMaster")
    if step is None:
        raise ValueError(f"{path}: no {STEP_ANNOTATION} annotation with the step size in the DefaultExperiment")
    return float(exp.get("startTime", 0.0)), float(exp.get("stopTime")), float(step.get("stepSize"))


def run_ssp(path: str | Path, *, stop_time: float | None = None) -> np.ndarray:
    """Simulate the archive at ``path``, written by :func:`export_ssp`, with FMPy's ``simulate_ssp`` (see the
    module docstring), from its start to ``stop_time`` [s] (default: its stop time), rounded to the nearest whole
    number of steps.

    Returns FMPy's result unchanged: row i is labelled t_i = i h and holds the connector values after the
    step from t_i, i.e. the controller's sample i and the plant's state at t_(i+1).
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    start, stop, step = experiment(path)
    stop = stop if stop_time is None else float(stop_time)
    ssd = read_ssd(str(path))
    parameter_set = None
    for binding in ssd.system.parameterBindings:
        for pset in binding.parameterValues:
            for p in pset.parameters:
                if p.type == "Boolean":
                    p.value = str(p.value).strip().lower() in ("true", "1")
            parameter_set = pset
    n_steps = round((stop - start) / step)
    # FMPy advances time by repeated addition while time < stop: half a step short gives exactly n_steps.
    return simulate_ssp(
        str(path),
        start_time=start,
        stop_time=start + (n_steps - 0.5) * step,
        step_size=step,
        parameter_set=parameter_set,
    )
