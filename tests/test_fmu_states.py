"""FMU states belong to the instance that made them: a state of another instance or another FMU is refused
without being read, states move between instances of one FMU serialized, a changed or truncated serialized
state is refused, and every state an instance still owns goes with fmi2FreeInstance."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from fmpy.fmi2 import fmi2FMUstate
from fmu_support import FMICallException, Instance, fmus

FMUS = [(robot, kind) for robot in ("Puma560", "TwoLinkArm") for kind in ("controller", "plant")]
H = 0.003  # the controller's default Ts: every step starts at a sample instant


def _instance(fmu: tuple[str, str], name: str = "instance", **kw) -> Instance:
    return Instance(fmus()[fmu[0]][fmu[1]], name=name, **kw)


def _advance(inst: Instance, t0: float, steps: int) -> np.ndarray:
    """Outputs after each of `steps` steps of H from t0, the inputs varying smoothly with time."""
    inputs = [v for v in inst.md.modelVariables if v.causality == "input"]
    outputs = [v.valueReference for v in inst.md.modelVariables if v.causality == "output" and v.type == "Real"]
    out = []
    for j in range(steps):
        t = t0 + j * H
        inst.fmu.setReal(
            [v.valueReference for v in inputs],
            [0.3 * math.sin(3.0 * t + v.valueReference) + (v.name == "quat_d[1]") for v in inputs],
        )
        inst.fmu.doStep(t, H)
        out.append(inst.fmu.getReal(outputs))
    return np.array(out)


def _refused(inst: Instance, call, *args, reason: str) -> None:
    """call(*args) fails with fmi2Error and logs, in that call, a message containing reason."""
    before = len(inst.log)
    with pytest.raises(FMICallException):
        call(*args)
    new = [m for status, _, m in inst.log[before:] if status >= 3]
    assert any(reason in m for m in new), new


def _freed(*instances: Instance) -> None:
    """Free each instance; afterwards it holds no memory block and freed none it did not allocate."""
    for inst in instances:
        inst.free()
        assert inst.allocations == {} and inst.bad_frees == [], inst.allocations


@pytest.mark.parametrize("fmu", FMUS)
def test_a_state_moves_between_instances_only_serialized(fmu):
    a = _instance(fmu, "a").start()
    _advance(a, 0.0, 3)
    state = a.fmu.getFMUstate()
    later = _advance(a, 3 * H, 4)
    b = _instance(fmu, "b").start()
    for call in (b.fmu.setFMUstate, b.fmu.freeFMUstate, b.fmu.serializeFMUstate):
        _refused(b, call, state, reason="is not one of this instance's")
    restored = b.fmu.deSerializeFMUstate(a.fmu.serializeFMUstate(state))
    b.fmu.setFMUstate(restored)  # also ends the error state b's refusals left: it is the state's call state
    assert np.array_equal(_advance(b, 3 * H, 4), later)
    a.fmu.setFMUstate(state)  # untouched by b's refusals
    assert np.array_equal(_advance(a, 3 * H, 4), later)
    _freed(a, b)  # both states left unfreed


FOREIGN = [
    (("Puma560", "plant"), ("Puma560", "controller"), "not made by this FMU"),  # another size
    (("UR5e", "controller"), ("Puma560", "controller"), "GUID"),
]  # the same size (six joints), another robot


@pytest.mark.parametrize("source, target, serialized_reason", FOREIGN)
def test_a_state_of_another_fmu_is_refused(source, target, serialized_reason):
    src, dst = _instance(source, "src").start(), _instance(target, "dst").start()
    _advance(src, 0.0, 2)
    _advance(dst, 0.0, 4)
    state = src.fmu.getFMUstate()
    own = dst.fmu.getFMUstate()
    for call in (dst.fmu.setFMUstate, dst.fmu.freeFMUstate, dst.fmu.serializeFMUstate):
        _refused(dst, call, state, reason="is not one of this instance's")
    blob = src.fmu.serializeFMUstate(state)
    _refused(dst, dst.fmu.deSerializeFMUstate, blob, reason=serialized_reason)
    dst.fmu.setFMUstate(own)  # its own state is intact and runs on as a fresh instance does
    fresh = _instance(target, "fresh").start()
    assert np.array_equal(_advance(dst, 4 * H, 3), _advance(fresh, 0.0, 7)[4:])
    _freed(src, dst, fresh)


def test_a_foreign_pointer_is_never_read():
    """A pointer into the never-mapped first page: reading through it would crash the process."""
    inst = _instance(("Puma560", "controller")).start()
    bogus = fmi2FMUstate(64)
    for call in (inst.fmu.setFMUstate, inst.fmu.freeFMUstate, inst.fmu.serializeFMUstate):
        _refused(inst, call, bogus, reason="is not one of this instance's")
    _refused(
        inst,
        inst.fmu.deSerializeFMUstate,
        inst.fmu.serializeFMUstate(inst.fmu.getFMUstate()),
        bogus,
        reason="neither NULL nor an FMU state of this instance",
    )
    _freed(inst)


@pytest.mark.parametrize("fmu", FMUS)
def test_a_serialized_state_with_any_byte_changed_or_truncated_is_refused(fmu):
    inst = _instance(fmu).start()
    _advance(inst, 0.0, 2)
    blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
    for i in range(len(blob)):  # header and model part, every byte
        changed = bytearray(blob)
        changed[i] ^= 0x10 if i % 2 else 0xFF
        with pytest.raises(FMICallException):
            inst.fmu.deSerializeFMUstate(bytes(changed))
    assert sum("checksum does not match" in m for m in inst.errors()) > len(blob) - 80  # the rest: header fields
    for wrong in (blob[:-1], blob + b"\0", blob[: len(blob) // 2], b""):
        _refused(inst, inst.fmu.deSerializeFMUstate, wrong, reason="truncated, or not made by this FMU")
    state = inst.fmu.deSerializeFMUstate(blob)  # the unchanged bytes still are a state
    inst.fmu.setFMUstate(state)
    _advance(inst, 2 * H, 1)
    _freed(inst)


def test_a_state_of_the_other_interface_type_is_refused():
    me = _instance(("TwoLinkArm", "plant"), "me", model_exchange=True).start()
    cs = _instance(("TwoLinkArm", "plant"), "cs").start()
    _refused(
        cs, cs.fmu.deSerializeFMUstate, me.fmu.serializeFMUstate(me.fmu.getFMUstate()), reason="other interface type"
    )
    _freed(me, cs)


@pytest.mark.parametrize("fmu", FMUS)
def test_a_state_changed_in_memory_is_refused(fmu):
    inst = _instance(fmu).start()
    state = inst.fmu.getFMUstate()
    size = inst.allocations[state.value]  # the state is a block of the importer's allocator
    last = ctypes.c_ubyte.from_address(state.value + size - 1)  # the last byte of the model part
    last.value ^= 1
    for call in (inst.fmu.setFMUstate, inst.fmu.serializeFMUstate, inst.fmu.freeFMUstate):
        _refused(inst, call, state, reason="is corrupted: its checksum does not match")
    last.value ^= 1
    inst.fmu.setFMUstate(state)
    last.value ^= 1  # corrupted again and left to fmi2FreeInstance
    _freed(inst)


def test_states_left_unfreed_go_with_the_instance():
    inst = _instance(("Puma560", "plant")).start()
    states = [inst.fmu.getFMUstate() for _ in range(10)]  # more than the list first holds
    blob = inst.fmu.serializeFMUstate(states[3])
    states += [inst.fmu.deSerializeFMUstate(blob) for _ in range(3)]
    for s in states[::2]:
        inst.fmu.freeFMUstate(s)
        assert s.value is None  # *FMUstate = NULL
    live = [s.value for s in states if s.value]
    assert set(live) <= set(inst.allocations) and len(inst.allocations) == len(live) + 2  # instance, list
    _freed(inst)


@pytest.mark.parametrize("fmu", FMUS)
def test_states_stay_valid_over_reset(fmu):
    inst = _instance(fmu).start()
    _advance(inst, 0.0, 2)
    state = inst.fmu.getFMUstate()
    later = _advance(inst, 2 * H, 3)
    inst.fmu.reset()
    inst.fmu.setFMUstate(state)  # back in step mode at t = 2H, not instantiated
    assert np.array_equal(_advance(inst, 2 * H, 3), later)
    _freed(inst)


def test_deserializing_into_an_own_state_overwrites_it():
    inst = _instance(("Puma560", "controller")).start()
    _advance(inst, 0.0, 2)
    early = inst.fmu.getFMUstate()
    later = _advance(inst, 2 * H, 3)
    other = inst.fmu.getFMUstate()
    address = other.value
    inst.fmu.deSerializeFMUstate(inst.fmu.serializeFMUstate(early), other)
    assert other.value == address
    inst.fmu.setFMUstate(other)
    assert np.array_equal(_advance(inst, 2 * H, 3), later)
    _freed(inst)
