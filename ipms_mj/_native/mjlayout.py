"""Byte offsets of the mjData and mjModel fields that compiled code reads through raw pointers.

The apparatus's control callback (`ipms_mj._native.callback`) gets MuJoCo's
``mjModel*`` and ``mjData*`` and reads a few fields at fixed offsets. The
offsets follow the C layout of the installed MuJoCo's structs, which
`mujoco.introspect` describes field by field; `ctypes` lays them out by the
platform's C rules. `check` confirms them on live objects before they are
used, so a MuJoCo whose structs differ fails with a clear error instead of
reading the wrong memory.
"""

from __future__ import annotations

import ctypes
import functools

import mujoco
from mujoco.introspect import ast_nodes, structs

_SCALARS = {  # the scalar types up to the fields read; another one raises LayoutError
    "int": ctypes.c_int,
    "mjtSize": ctypes.c_int64,
    "size_t": ctypes.c_size_t,
    "uintptr_t": ctypes.c_size_t,
    "mjtBool": ctypes.c_ubyte,
    "mjtNum": ctypes.c_double,
}

DATA_POINTERS = ("qpos", "qvel", "ctrl", "userdata", "sensordata")
"""mjData array fields (pointers) whose offsets `data_offsets` gives."""

DATA_FIELDS = ("time", "flg_rnepost", *DATA_POINTERS)
"""mjData fields whose offsets `data_offsets` gives."""

MODEL_FIELDS = ("nuserdata",)
"""mjModel fields whose offsets `model_offsets` gives."""


class LayoutError(RuntimeError):
    """The installed MuJoCo's structs are not laid out as computed."""


def _ctype(node: object) -> type:
    if isinstance(node, ast_nodes.PointerType):
        return ctypes.c_void_p
    if isinstance(node, ast_nodes.ArrayType):
        ctype = _ctype(node.inner_type)
        for extent in reversed(node.extents):
            ctype = ctype * extent
        return ctype
    if isinstance(node, ast_nodes.ValueType):
        if node.name in _SCALARS:
            return _SCALARS[node.name]
        if node.name in structs.STRUCTS:
            return _struct(node.name, None)
    raise LayoutError(f"cannot lay out the C type {node}")


@functools.cache
def _struct(name: str, last: str | None) -> type[ctypes.Structure]:
    """The ctypes struct of `name`'s fields, up to and including `last` (None: all)."""
    fields = []
    for field in structs.STRUCTS[name].fields:
        fields.append((field.name, _ctype(field.type)))
        if field.name == last:
            break
    return type(f"_{name}", (ctypes.Structure,), {"_fields_": fields})


def _offsets(name: str, names: tuple[str, ...]) -> dict[str, int]:
    order = [f.name for f in structs.STRUCTS[name].fields]
    layout = _struct(name, max(names, key=order.index))
    return {n: getattr(layout, n).offset for n in names}


@functools.cache
def data_offsets() -> dict[str, int]:
    """Byte offset in mjData of each of `DATA_FIELDS`."""
    return _offsets("mjData", DATA_FIELDS)


@functools.cache
def model_offsets() -> dict[str, int]:
    """Byte offset in mjModel of each of `MODEL_FIELDS`."""
    return _offsets("mjModel", MODEL_FIELDS)


def _read(address: int, ctype: type) -> int | float:
    return ctype.from_address(address).value


def check(model: mujoco.MjModel) -> None:
    """Confirm the offsets on `model` and a fresh MjData of it.

    Args:
      model: a model whose qpos, qvel, ctrl, userdata and sensordata are not empty
        (the pointer of an empty array may equal its
        neighbour's).

    Raises:
      ValueError: if one of those arrays is empty.
      LayoutError: if a field read at its offset is not the field.
    """
    data = mujoco.MjData(model)
    empty = [n for n in DATA_POINTERS if getattr(data, n).size == 0]
    if empty:
        raise ValueError(f"mjlayout.check needs a model with non-empty {', '.join(empty)}")
    offsets = data_offsets()
    data.time, data.flg_rnepost = 0.375, 1
    seen = {"time": _read(data._address + offsets["time"], ctypes.c_double),
            "flg_rnepost": _read(data._address + offsets["flg_rnepost"], ctypes.c_ubyte)}
    expected: dict[str, int | float] = {"time": 0.375, "flg_rnepost": 1}
    for name in DATA_POINTERS:
        seen[name] = _read(data._address + offsets[name], ctypes.c_void_p)
        expected[name] = getattr(data, name).ctypes.data
    seen["nuserdata"] = _read(model._address + model_offsets()["nuserdata"], ctypes.c_int64)
    expected["nuserdata"] = model.nuserdata
    wrong = [n for n in expected if seen[n] != expected[n]]
    if wrong:
        raise LayoutError(
            f"MuJoCo {mujoco.__version__}: the mjData/mjModel layout computed from "
            f"mujoco.introspect does not match the library ({', '.join(wrong)}); "
            f"the apparatus's compiled control callback cannot run with this MuJoCo")
