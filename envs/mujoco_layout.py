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


def verify(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Raise ``RuntimeError`` unless the offsets read what the bindings read, for sizes, scalars
    and pointers of both structs (the contact and constraint arrays where there are any)."""
    m, d = model._address, data._address
    pointers = [("mjModel", m, "dof_damping", model.dof_damping)]
    pointers += [("mjData", d, "qacc", data.qacc), ("mjData", d, "qfrc_smooth", data.qfrc_smooth)]
    if data.nefc:
        pointers.append(("mjData", d, "efc_J", data.efc_J))
    checks = [
        (_read(m, "mjModel", "nv", ctypes.c_int64), model.nv),
        (_read(m, "mjModel", "nu", ctypes.c_int64), model.nu),
        (_read(m, "mjModel", "opt.timestep", ctypes.c_double), model.opt.timestep),
        (_read(m, "mjModel", "opt.integrator", ctypes.c_int), model.opt.integrator),
        (_read(d, "mjData", "ncon", ctypes.c_int), data.ncon),
        (_read(d, "mjData", "nefc", ctypes.c_int), data.nefc),
        (_read(d, "mjData", "time", ctypes.c_double), data.time),
    ]
    checks += [(_read(a, s, f, ctypes.c_size_t), array.ctypes.data) for s, a, f, array in pointers]
    if data.ncon:
        contact = _read(d, "mjData", "contact", ctypes.c_size_t)
        for i in range(min(data.ncon, 2)):
            address = contact + i * ctypes.sizeof(struct("mjContact"))
            for field, value in (
                ("dim", data.contact.dim[i]),
                ("efc_address", data.contact.efc_address[i]),
            ):
                checks.append((_read(address, "mjContact", field, ctypes.c_int), value))
            checks.append(
                (
                    _read(address, "mjContact", "friction", ctypes.c_double),
                    data.contact.friction[i, 0],
                )
            )
    for found, expected in checks:
        if found != expected:
            raise RuntimeError(
                "mujoco_layout: the struct offsets built from mujoco.introspect do not read what "
                f"the bindings read ({found!r} against {expected!r}; mujoco {mujoco.__version__})"
            )
