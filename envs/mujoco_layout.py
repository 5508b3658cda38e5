"""Where the fields of MuJoCo's structs sit in memory, for compiled code that reads ``mjModel`` and
``mjData`` through their addresses (``envs.tasks.peg_in_hole.coulomb_compiled``): ctypes
structures built from the bindings' own description of the headers (``mujoco.introspect``), so
that the C compiler's layout rules (ctypes follows them) give each field's offset. ``verify``
checks the offsets against the bindings' values, and code that relies on them checks first."""

from __future__ import annotations

import ctypes
import functools

import mujoco
import numpy as np
from mujoco.introspect import ast_nodes, structs

_SCALARS = {
    "mjtNum": ctypes.c_double,
    "float": ctypes.c_float,
    "int": ctypes.c_int,
    "mjtSize": ctypes.c_int64,
    "size_t": ctypes.c_size_t,
    "uintptr_t": ctypes.c_size_t,
    "uint64_t": ctypes.c_uint64,
    "mjtBool": ctypes.c_bool,
    "mjtByte": ctypes.c_ubyte,
}


def _ctype(node) -> type:
    """The ctypes type of one of introspect's type nodes."""
    if isinstance(node, ast_nodes.PointerType):
        return ctypes.c_void_p
    if isinstance(node, ast_nodes.ArrayType):
        return _ctype(node.inner_type) * int(np.prod(node.extents))
    if isinstance(node, ast_nodes.AnonymousStructDecl):
        return _structure("anonymous", node.fields)
    if node.name in _SCALARS:
        return _SCALARS[node.name]
    return struct(node.name)


def _structure(name: str, fields) -> type:
    return type(name, (ctypes.Structure,), {"_fields_": [(f.name, _ctype(f.type)) for f in fields]})


@functools.cache
def struct(name: str) -> type:
    """MuJoCo's struct ``name`` (``"mjData"``, ``"mjContact"``) as a ctypes structure."""
    if name not in structs.STRUCTS:
        raise ValueError(f"mujoco_layout.struct: no struct {name!r} in mujoco.introspect")
    return _structure(name, structs.STRUCTS[name].fields)


def offset(name: str, field: str) -> int:
    """The byte offset of ``field`` (dotted for a nested struct: ``"opt.timestep"``) in ``name``."""
    kind, total = struct(name), 0
    for part in field.split("."):
        descriptor = getattr(kind, part, None)
        if descriptor is None:
            raise ValueError(f"mujoco_layout.offset: {name} has no field {field!r}")
        total += descriptor.offset
        kind = dict(kind._fields_)[part]
    return total


def _read(address: int, name: str, field: str, kind: type):
    return kind.from_address(address + offset(name, field)).value


_SCALAR_READS = {name: _SCALARS[name] for name in ("mjtNum", "int", "mjtSize", "mjtBool")}

# a box resting on a plane: four contacts with elliptic cones, so the contact and constraint arrays
# (empty in a task's data when it is built) are checked too, and user data (a task may have none)
_PROBE = """<mujoco><option cone="elliptic" jacobian="dense"/><size nuserdata="4"/><worldbody>
<geom type="plane" size="1 1 0.1" friction="0.4"/>
<body pos="0 0 0.099"><freejoint/><geom type="box" size="0.1 0.1 0.1"/></body>
</worldbody></mujoco>"""


def _checks(name: str, address: int, binding) -> list[tuple[str, object, object]]:
    """``(field, read through the offset, the bindings' value)`` for each of ``name``'s fields
    the bindings give: the pointer of every non-empty array (a NULL pointer, where the bindings
    give an array of their own, is skipped), every ``mjtNum``, ``int``, ``mjtSize`` and
    ``mjtBool``, and those of a nested struct (``mjModel.opt``)."""
    found = []
    for field in structs.STRUCTS[name].fields:
        value = getattr(binding, field.name, None)
        kind = field.type
        if isinstance(kind, ast_nodes.PointerType):
            if not isinstance(value, np.ndarray) or value.size == 0:
                continue
            pointer = _read(address, name, field.name, ctypes.c_size_t)
            if pointer:
                found.append((field.name, pointer, value.ctypes.data))
        elif not isinstance(kind, ast_nodes.ValueType) or value is None:
            continue
        elif kind.name in _SCALAR_READS and isinstance(value, (int, float, np.number)):
            read = _read(address, name, field.name, _SCALAR_READS[kind.name])
            found.append((field.name, read, type(read)(value)))
        elif kind.name in structs.STRUCTS and kind.name not in ("mjVisual",):
            inner = _checks(kind.name, address + offset(name, field.name), value)
            found += [(f"{field.name}.{f}", read, expected) for f, read, expected in inner]
    return found


def _contact_checks(data: mujoco.MjData) -> list[tuple[str, object, object]]:
    """Each contact's fields, read at the contact array's address and the struct's size."""
    base = _read(data._address, "mjData", "contact", ctypes.c_size_t)
    found = [("contact", base, data.contact.dist.ctypes.data)]
    if found[0][1] != found[0][2]:
        return found  # not dereferenced: the pointer itself is wrong
    size = ctypes.sizeof(struct("mjContact"))
    for i in range(data.ncon):
        contact = data.contact[i]
        for field in ("dim", "efc_address", "geom1", "geom2"):
            read = _read(base + i * size, "mjContact", field, ctypes.c_int)
            found.append((f"contact[{i}].{field}", read, getattr(contact, field)))
        for field in ("dist", "includemargin", "mu"):
            read = _read(base + i * size, "mjContact", field, ctypes.c_double)
            found.append((f"contact[{i}].{field}", read, getattr(contact, field)))
        for field, length in (("friction", 5), ("pos", 3), ("frame", 9)):
            values = (ctypes.c_double * length).from_address(
                base + i * size + offset("mjContact", field)
            )
            found.append((f"contact[{i}].{field}", list(values), list(getattr(contact, field))))
    return found


@functools.cache
def _probe() -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The probe scene (``_PROBE``), stepped so that its contact and constraint arrays, its sizes
    and its time are not empty or zero: the same for every model, so built once a process."""
    probe_model = mujoco.MjModel.from_xml_string(_PROBE)
    probe = mujoco.MjData(probe_model)
    for _ in range(3):
        mujoco.mj_step(probe_model, probe)
    if probe.ncon < 2 or probe.nefc < 8:
        raise RuntimeError(f"mujoco_layout: the probe scene has {probe.ncon} contacts, not 4")
    return probe_model, probe


def verify(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Raise ``RuntimeError`` unless the offsets read what the bindings read: every array pointer
    and scalar of ``model``'s and ``data``'s structs (``_checks``) and of a probe scene's, a box
    resting on a plane, with each of its contacts' fields (``_probe``)."""
    probe_model, probe = _probe()
    found = _checks("mjModel", model._address, model) + _checks("mjData", data._address, data)
    found += _checks("mjModel", probe_model._address, probe_model)
    found += _checks("mjData", probe._address, probe) + _contact_checks(probe)
    for field, read, expected in found:
        if read != expected:
            raise RuntimeError(
                "mujoco_layout: the struct offsets built from mujoco.introspect do not read what "
                f"the bindings read ({field}: {read!r} against {expected!r}; mujoco "
                f"{mujoco.__version__})"
            )
