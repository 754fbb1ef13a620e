"""The XML of an FMU: modelDescription.xml (FMI 2.0 or 3.0) and sources/buildDescription.xml."""

from __future__ import annotations

import math
from xml.etree import ElementTree as ET

from ..interface import BOOLEAN, ENUMERATION, REAL, UNITS, VENDOR_TOOL
from .spec import FmuSpec

GENERATION_TOOL = "drrac (drrac_ctrl.fmu)"
# FMI 3.0: the unit an importer shows a variable in, if not its own (factor: shown = factor * value).
DISPLAY_UNITS: dict[str, tuple[str, float]] = {
    "rad": ("deg", 180.0 / math.pi),
    "rad/s": ("deg/s", 180.0 / math.pi),
    "rad/s2": ("deg/s2", 180.0 / math.pi),
}
_LOG_CATEGORIES = (
    ("logEvents", "controller samples computed"),
    ("logStatusError", "errors (always logged)"),
    ("logCalls", "every FMI function call"),
)


def _fmt(x: float | int | bool) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    return repr(x) if isinstance(x, float) else str(x)


def _xml(root: ET.Element) -> str:
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _units(root: ET.Element, units: set[str], display: bool) -> None:
    """UnitDefinitions of the units used, in the order of interface.UNITS; with their display units."""
    el = ET.SubElement(root, "UnitDefinitions")
    for u in sorted(units, key=list(UNITS).index):
        unit = ET.SubElement(el, "Unit", name=u)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNITS[u].items()})
        if display and u in DISPLAY_UNITS:
            ET.SubElement(unit, "DisplayUnit", name=DISPLAY_UNITS[u][0], factor=repr(DISPLAY_UNITS[u][1]))


def _variable_attributes(vr: int, v) -> dict[str, str]:
    """The attributes a variable ``v`` (an interface Scalar) with value reference ``vr`` has in FMI 2.0 and 3.0
    alike; outputs and locals are calculated from the start values."""
    attrs = dict(
        name=v.name, valueReference=str(vr), description=v.description, causality=v.causality, variability=v.variability
    )
    if v.causality in ("output", "local"):
        attrs["initial"] = "calculated"
    return attrs


def _categories_and_experiment(root: ET.Element, spec: FmuSpec) -> None:
    cats = ET.SubElement(root, "LogCategories")
    for name, text in _LOG_CATEGORIES:
        ET.SubElement(cats, "Category", name=name, description=text)
    # The controller's natural communication step is its sampling period (the start value of Ts).
    step = next(v.start for v in spec.variables if v.name == "Ts") if spec.kind == "controller" else 1e-3
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="1.0", stepSize=_fmt(float(step)))


def model_description(spec: FmuSpec, guid: str) -> str:
    """modelDescription.xml of ``spec``, in its FMI version, with ``guid`` (FMI 2.0: guid, FMI 3.0:
    instantiationToken)."""
    return _fmi3_description(spec, guid) if spec.fmi == 3 else _fmi2_description(spec, guid)


def _fmi2_description(spec: FmuSpec, guid: str) -> str:
    variables = spec.variables
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    files = [f for f in spec.sources if f.endswith(".c")]
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=spec.model_identifier,
        guid=guid,
        description=spec.description,
        generationTool=GENERATION_TOOL,
        variableNamingConvention="structured",
        numberOfEventIndicators=str(spec.n_event_indicators),
    )
    caps = dict(
        modelIdentifier=spec.model_identifier,
        canGetAndSetFMUstate="true",
        canSerializeFMUstate="true",
        providesDirectionalDerivative="false",
    )
    interfaces = []
    if spec.model_exchange:
        interfaces.append(ET.SubElement(root, "ModelExchange", **caps))
    interfaces.append(
        ET.SubElement(
            root,
            "CoSimulation",
            **caps,
            canHandleVariableCommunicationStepSize="true",
            canInterpolateInputs="false",
            maxOutputDerivativeOrder="0",
        )
    )
    for interface in interfaces:
        sf = ET.SubElement(interface, "SourceFiles")
        for f in files:
            ET.SubElement(sf, "File", name=f)
    _units(root, {v.unit for v in variables if v.unit}, display=False)
    if spec.enumerations:
        types = ET.SubElement(root, "TypeDefinitions")
        for name, items in spec.enumerations.items():
            enum = ET.SubElement(ET.SubElement(types, "SimpleType", name=name), "Enumeration")
            for item, value, text in items:
                ET.SubElement(enum, "Item", name=item, value=str(value), description=text)
    _categories_and_experiment(root, spec)
    if spec.kind == "controller":
        # Tells a master (ours: drrac_ctrl.components) that the outputs after a step from t are the sample
        # taken at t and held; FMI 2.0 has no standard attribute for it, other importers ignore the annotation.
        tool = ET.SubElement(ET.SubElement(root, "VendorAnnotations"), "Tool", name=VENDOR_TOOL)
        ET.SubElement(tool, "ZeroOrderHold", periodVariable="Ts")
    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        sv = ET.SubElement(mv, "ScalarVariable", _variable_attributes(vr, v))
        t = {}
        if v.declared_type:
            t["declaredType"] = v.declared_type
        if v.unit:
            t["unit"] = v.unit
        if v.type == REAL:  # the ranges the C setters enforce (FMI min is inclusive: an open bound has none)
            if v.min is not None and not v.min_open:
                t["min"] = _fmt(float(v.min))
            if v.max is not None:
                t["max"] = _fmt(float(v.max))
        if v.start is not None:
            t["start"] = _fmt(v.start)
        if v.derivative_of:
            t["derivative"] = str(index[v.derivative_of])
        ET.SubElement(sv, v.type, t)
    ms = ET.SubElement(root, "ModelStructure")

    def unknowns(parent: str, names: list[str]) -> None:
        el = ET.SubElement(ms, parent)
        for name in names:
            deps = variables[index[name] - 1].depends
            attrs = {"index": str(index[name])}
            if deps is not None and parent != "InitialUnknowns":
                attrs["dependencies"] = " ".join(str(index[d]) for d in deps)
            ET.SubElement(el, "Unknown", attrs)

    outputs = [v.name for v in variables if v.causality == "output"]
    derivatives = [v.name for v in variables if v.derivative_of]
    unknowns("Outputs", outputs)
    if derivatives:
        unknowns("Derivatives", derivatives)
    # Every output and derivative is calculated, as are the states (q, qd, from q0, qd0).
    initial = sorted(
        {*outputs, *derivatives, *(v.derivative_of for v in variables if v.derivative_of)}, key=index.__getitem__
    )
    unknowns("InitialUnknowns", initial)
    return _xml(root)


def event_indicator_descriptions(spec: FmuSpec) -> list[str]:
    """What each Model Exchange event indicator z[k] of the FMU of ``spec`` watches (core/plant.h orders them);
    none for a controller."""
    n = spec.robot.n if spec.n_event_indicators else 0
    friction = (
        "the velocity of slipping joint {j}, or the torque holding stuck joint {j} below its upper Coulomb level",
        "the torque holding stuck joint {j} above its lower Coulomb level (1 while it slips)",
    )
    saturation = (
        "the torque of joint {j} against its upper limit tau_max",
        "the torque of joint {j} against its lower limit -tau_max",
    )
    return [
        f"event indicator: {text.format(j=j + 1)} (Model Exchange; 1 in Co-Simulation)"
        for texts in (friction, saturation)
        for j in range(n)
        for text in texts
    ]


def _fmi3_description(spec: FmuSpec, guid: str) -> str:
    """FMI 3.0: the variables of FMI 2.0 with the same names and value references (scalars, ``q[1]``), then
    the independent variable time and the event indicators z[k] (the layout fmu_src/fmi3 serves)."""
    variables = spec.variables
    vr = {v.name: i for i, v in enumerate(variables)}
    vr_time = len(variables)
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="3.0",
        modelName=spec.model_identifier,
        instantiationToken=guid,
        description=spec.description,
        generationTool=GENERATION_TOOL,
        variableNamingConvention="structured",
    )
    caps = dict(modelIdentifier=spec.model_identifier, canGetAndSetFMUState="true", canSerializeFMUState="true")
    if spec.model_exchange:
        ET.SubElement(root, "ModelExchange", **caps, needsCompletedIntegratorStep="true")
    # No Event Mode: the controller's samples and the plant's integration happen within fmi3DoStep.
    ET.SubElement(root, "CoSimulation", **caps, canHandleVariableCommunicationStepSize="true", hasEventMode="false")
    _units(root, {v.unit for v in variables if v.unit} | {"s"}, display=True)
    if spec.enumerations:
        types = ET.SubElement(root, "TypeDefinitions")
        for name, items in spec.enumerations.items():
            enum = ET.SubElement(types, "EnumerationType", name=name)
            for item, value, text in items:
                ET.SubElement(enum, "Item", name=item, value=str(value), description=text)
    _categories_and_experiment(root, spec)
    mv = ET.SubElement(root, "ModelVariables")
    tag = {REAL: "Float64", ENUMERATION: "Enumeration", BOOLEAN: "Boolean"}
    for i, v in enumerate(variables):
        attrs = _variable_attributes(i, v)
        if v.declared_type:
            attrs["declaredType"] = v.declared_type
        if v.unit:
            attrs["unit"] = v.unit
            if v.unit in DISPLAY_UNITS:
                attrs["displayUnit"] = DISPLAY_UNITS[v.unit][0]
        if v.type == REAL:  # the ranges the C setters enforce (FMI min is inclusive: an open bound has none)
            if v.min is not None and not v.min_open:
                attrs["min"] = _fmt(float(v.min))
            if v.max is not None:
                attrs["max"] = _fmt(float(v.max))
        if v.start is not None:
            attrs["start"] = _fmt(v.start)
        if v.derivative_of:
            attrs["derivative"] = str(vr[v.derivative_of])
        ET.SubElement(mv, tag[v.type], attrs)
    ET.SubElement(
        mv,
        "Float64",
        name="time",
        valueReference=str(vr_time),
        causality="independent",
        variability="continuous",
        description="simulation time",
        unit="s",
    )
    indicators = event_indicator_descriptions(spec)
    for k, text in enumerate(indicators):
        ET.SubElement(
            mv,
            "Float64",
            name=f"z[{k + 1}]",
            valueReference=str(vr_time + 1 + k),
            description=text,
            causality="local",
            variability="continuous",
            initial="calculated",
        )
    ms = ET.SubElement(root, "ModelStructure")

    def unknown(element: str, name: str, with_dependencies: bool = True) -> None:
        deps = variables[vr[name]].depends
        attrs = {"valueReference": str(vr[name])}
        if deps is not None and with_dependencies:
            attrs["dependencies"] = " ".join(str(vr[d]) for d in deps)
        ET.SubElement(ms, element, attrs)

    outputs = [v.name for v in variables if v.causality == "output"]
    derivatives = [v.name for v in variables if v.derivative_of]
    for name in outputs:
        unknown("Output", name)
    for name in derivatives:
        unknown("ContinuousStateDerivative", name)
    # Every output and derivative is calculated, as are the states (q, qd, from q0, qd0).
    for name in sorted(
        {*outputs, *derivatives, *(variables[vr[d]].derivative_of for d in derivatives)}, key=vr.__getitem__
    ):
        unknown("InitialUnknown", name, with_dependencies=False)
    for k in range(len(indicators)):
        ET.SubElement(ms, "EventIndicator", valueReference=str(vr_time + 1 + k))
    if spec.kind == "controller":
        # As FMI 2.0's vendor annotation: the outputs after a step from t are the sample taken at t, held.
        annotation = ET.SubElement(ET.SubElement(root, "Annotations"), "Annotation", type=VENDOR_TOOL)
        ET.SubElement(annotation, "ZeroOrderHold", periodVariable="Ts")
    return _xml(root)


def build_description(spec: FmuSpec) -> str:
    """sources/buildDescription.xml of ``spec``: the C files of its binary, for importers that read it."""
    files = "".join(f'      <SourceFile name="{f}"/>\n' for f in spec.sources if f.endswith(".c"))
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
        f'  <BuildConfiguration modelIdentifier="{spec.model_identifier}">\n'
        '    <SourceFileSet language="C99">\n' + files + "    </SourceFileSet>\n"
        "  </BuildConfiguration>\n</fmiBuildDescription>\n"
    )
