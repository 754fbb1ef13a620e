"""Parameters declared once: a dataclass field holds a parameter's default, and its metadata the unit,
description and valid range, so that the validation here, the FMUs' interface tables
(``drrac_ctrl.interface``) and the documentation generated from them all read one declaration.

    @dataclass
    class Gains:
        kp: float = parameter(64.0, "proportional gain", unit="1/s2", min=0.0)

        def __post_init__(self) -> None:
            validate(self)

An enumeration is a :class:`Choices`: names in order, each with a description; its FMI value is the
position + 1. An array is declared per joint (``per_joint=True``: one number per joint, or one for all) or
of a fixed size (``size=3``); a default that depends on the robot is ``None`` with ``robot_default``, a
function of the :class:`~plant.robot.Robot` that gives it (:func:`robot_value`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .robot import Robot

_KEY = "parameter"


class Choices(tuple):
    """The names of an enumeration in order (FMI value = position + 1), each with a description."""

    descriptions: dict[str, str]

    def __new__(cls, items: Mapping[str, str]) -> Choices:
        self = super().__new__(cls, items)
        self.descriptions = dict(items)
        return self

    def value(self, name: str) -> int:
        """The FMI value (position + 1) of the item ``name``; ValueError if it is not one of the names."""
        return self.index(name) + 1


@dataclass(frozen=True)
class Spec:
    """What a parameter's field declares beyond its default."""

    description: str  # "{i}" stands for the joint number of a per-joint parameter
    unit: str = ""  # as FMI spells it ("rad/s2", "N.m", "1" dimensionless); "" for Booleans and enumerations
    min: float | None = None
    min_open: bool = False  # the value must be > min (else >= min)
    max: float | None = None
    items: tuple[str, ...] | None = None  # the names a str parameter may take (a Choices: with descriptions)
    per_joint: bool = False  # one number per joint (a single number applies to all)
    size: int | None = None  # an array of this many numbers
    robot_default: Callable[[Robot], Any] | None = None  # the value of a default None, from the robot


def parameter(default: Any, description: str, **spec: Any) -> Any:
    """A dataclass field with this ``default`` and, in its metadata, a :class:`Spec` of ``description`` and ``spec``.

    ``description`` says what the parameter is; in an array's, "{i}" stands for an element's number (a joint's,
    per joint) and "{axis}" for its axis. The keyword arguments ``spec`` are the other fields of :class:`Spec`
    (unit, min, max, items, per_joint, size, robot_default).
    """
    return dataclasses.field(default=default, metadata={_KEY: Spec(description, **spec)})


def declared(cls_or_obj: Any) -> list[tuple[dataclasses.Field, Spec]]:
    """(field, spec) of every declared parameter of ``cls_or_obj``, a dataclass or an instance of one, in field
    order; fields not made by :func:`parameter` are left out."""
    return [(f, f.metadata[_KEY]) for f in dataclasses.fields(cls_or_obj) if _KEY in f.metadata]


def robot_value(obj: Any, name: str, robot: Robot) -> Any:
    """The value of parameter ``name`` of ``obj`` for ``robot``: its own, or its declared robot default."""
    value = getattr(obj, name)
    if value is None:
        spec = next(spec for f, spec in declared(obj) if f.name == name)
        return np.asarray(spec.robot_default(robot), dtype=float)
    return value


def _range_error(value: float, spec: Spec) -> str | None:
    if spec.min is not None and (value <= spec.min if spec.min_open else value < spec.min):
        return f"must be {'>' if spec.min_open else '>='} {spec.min:g}"
    if spec.max is not None and value > spec.max:
        return f"must be <= {spec.max:g}"
    return None


def _number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def validate(obj: Any) -> None:
    """Check every declared parameter of the dataclass instance ``obj`` against its declaration.

    The kind of a parameter is that of its default: a str takes one of ``items``, a bool True or False, a
    number a finite number within [min, max] (stored as float); a per-joint one a number or a sequence of
    them (stored as an array), an array of ``size`` exactly that many (stored as a tuple), each within
    [min, max]; None stands for the robot's
    default where one is declared. Raises ValueError naming the field, what it must be and what it describes.
    """
    where = type(obj).__name__
    for f, spec in declared(obj):
        value = getattr(obj, f.name)
        name = f"{where}.{f.name}"
        if isinstance(f.default, str):
            if value not in spec.items:
                raise ValueError(f"{name} = {value!r} is unknown; choose one of {spec.items}")
        elif isinstance(f.default, bool):
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f"{name} must be True or False, got {value!r}")
            object.__setattr__(obj, f.name, bool(value))
        elif value is None and spec.robot_default is not None:
            continue
        elif spec.per_joint or spec.size is not None:
            if spec.per_joint:
                ok, what = _number(value) or (np.ndim(value) == 1 and all(_number(x) for x in value)), "one per joint"
            else:
                ok = np.ndim(value) == 1 and len(value) == spec.size and all(_number(x) for x in value)
                what = f"{spec.size} of them"
            array = np.asarray(value, dtype=float) if ok else None
            if array is None or not np.all(np.isfinite(array)):
                raise ValueError(f"{name} must be finite numbers [{spec.unit}], {what}, got {value!r}")
            problems = [_range_error(float(x), spec) for x in np.atleast_1d(array)]
            if any(problems):
                raise ValueError(f"{name}: each {next(p for p in problems if p)} ({spec.description}), got {value!r}")
            if spec.size is not None:  # a tuple, so that the dataclass still compares and hashes
                object.__setattr__(obj, f.name, tuple(float(x) for x in array))
            else:
                object.__setattr__(obj, f.name, array if array.ndim else float(array))
        else:
            if not _number(value) or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
            problem = _range_error(float(value), spec)
            if problem:
                raise ValueError(f"{name} {problem} ({spec.description}), got {value}")
            object.__setattr__(obj, f.name, float(value))
