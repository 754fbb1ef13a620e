"""The interface tables (drrac_ctrl.interface) against what is made from them: each FMU and its numpy
reference component expose the same variables, the parameter declarations are enforced alike by the
Python dataclasses and by the FMUs, and the README holds the generated interface section."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_support import Instance, fmus

import plant
from drrac_ctrl.components import FMUComponent, ReferenceController, ReferencePlant
from drrac_ctrl.controller import ControllerParams
from drrac_ctrl.fmu import readme
from drrac_ctrl.master import Master
from plant.parameters import declared
from plant.simulate import PlantOptions

README = Path(__file__).resolve().parents[1] / "README.md"
REFERENCE = {"controller": ReferenceController, "plant": ReferencePlant}


def _described(component) -> list[tuple]:
    return [
        (v.name, v.vr, v.type, v.causality, v.variability, v.unit, v.start, v.items, v.description)
        for v in component.variables.values()
    ]


@pytest.mark.parametrize("robot_name", ["puma560", "two_link"])
@pytest.mark.parametrize("kind", ["controller", "plant"])
def test_fmu_and_reference_component_expose_the_same_variables(robot_name, kind):
    """Names, value references, types, causalities, variabilities, units, starts, enumeration items and
    descriptions: the FMU's as FMPy reads its modelDescription.xml, the reference's as it declares them."""
    robot = plant.load_robot(robot_name)
    fmu = FMUComponent("x", fmus()[robot.name][kind])
    try:
        assert _described(REFERENCE[kind]("x", robot)) == _described(fmu)
    finally:
        fmu.close()


def _beyond(spec) -> float:
    """A value just outside a declared lower bound."""
    return spec.min if spec.min_open else math.nextafter(spec.min, -math.inf)


@pytest.mark.parametrize("kind, declaration", [("controller", ControllerParams), ("plant", PlantOptions)])
def test_declared_ranges_are_enforced_by_the_dataclass_and_the_fmu(kind, declaration):
    bounded = [(f, spec) for f, spec in declared(declaration) if spec.min is not None]
    assert bounded
    for f, spec in bounded:
        bad = _beyond(spec)
        with pytest.raises(ValueError, match=f.name):
            declaration(**{f.name: bad})
        declaration(**{f.name: spec.min if not spec.min_open else math.nextafter(spec.min, math.inf)})
        inst = Instance(fmus()["TwoLinkArm"][kind], name=f.name)
        name = f.name if f.name in inst.vr else f"{f.name}[1]"  # an array: its first element
        inst.fmu.setupExperiment(startTime=0.0)
        with pytest.raises(FMICallException):
            inst.set(**{name: bad})
        assert any(f": {name} = " in m for m in inst.errors()), inst.log  # the FMU names the variable
        inst.free()


def test_reference_plant_computes_der_qd_as_the_fmu_does():
    """The local der(qd) of both plants, after steps under a torque that saturates some joints."""
    robot = plant.load_robot("puma560")
    rows = []
    for fmu in (True, False):
        m = Master()
        if fmu:
            m.add_fmu("plant", fmus()["Puma560"]["plant"])
        else:
            m.add(ReferencePlant("plant", robot))
        m.set("plant", q0=[0.3, -0.5, 0.4, 0.1, 0.6, -0.2], tau=[120.0, -30.0, 10.0, 0.5, -0.3, 0.2])
        m.record("plant.der(qd[1])", "plant.der(qd[2])", "plant.der(qd[3])", "plant.der(qd[6])")
        rows.append(m.run(0.01, 0.002))
        m.close()
    for name in rows[0].dtype.names:
        np.testing.assert_allclose(rows[1][name], rows[0][name], rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(rows[0]["plant.der(qd[2])"][1:]) > 1.0)  # a real acceleration, not a zero start


def test_readme_holds_the_generated_interface_section():
    text = README.read_text()
    assert readme.update(text) == text, "run `python -m drrac_ctrl.fmu.readme README.md`"
    for row in ("`scheme` | parameter | Scheme", "`Ts` | parameter | Real | s | 0.003 | > 0", "`h_int` | parameter"):
        assert row in text
