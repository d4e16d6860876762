"""numpy's standard normal, bit for bit, drawn in compiled code from a Generator's bit generator.

`standard_normal` is numpy's ziggurat (``random_standard_normal`` in
numpy/random/src/distributions/distributions.c, as numba translates it, with
numba's copy of its tables) calling the bit generator's own C functions
through its ctypes interface, so it advances the Generator's state in place:
n draws here, then more from the Generator, give the same stream as the
Generator alone. `addresses` gives what compiled code needs to call it.
"""

from __future__ import annotations

import ctypes

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from numba.np.random._constants import (
    fi_double,
    ki_double,
    wi_double,
    ziggurat_nor_inv_r,
    ziggurat_nor_r,
)

_KI = ki_double.astype(np.int64)  # < 2**52: signed, so no float comparison with rabs

STATE, NEXT_UINT64, NEXT_DOUBLE, NADDRESSES = range(4)
"""Entries of a generator's row of `addresses`."""


def addresses(generator: np.random.Generator) -> np.ndarray:
    """(NADDRESSES,) int64: its bit generator's state and next_uint64, next_double functions.

    The caller keeps the generator alive, and no other thread may draw from
    it while compiled code does.
    """
    c = generator.bit_generator.ctypes
    return np.array([c.state_address, ctypes.cast(c.next_uint64, ctypes.c_void_p).value,
                     ctypes.cast(c.next_double, ctypes.c_void_p).value], dtype=np.int64)


@intrinsic
def _next_uint64(typingctx, function, state):  # noqa: ARG001 (numba's signature)
    """Call the C function uint64_t f(void *state) at address `function`."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        fnty = ir.FunctionType(ir.IntType(64), [ir.IntType(8).as_pointer()])
        pointer = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(pointer, [builder.inttoptr(args[1], ir.IntType(8).as_pointer())])
    return types.uint64(types.int64, types.int64), codegen


@intrinsic
def _next_double(typingctx, function, state):  # noqa: ARG001 (numba's signature)
    """Call the C function double f(void *state) at address `function`."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        fnty = ir.FunctionType(ir.DoubleType(), [ir.IntType(8).as_pointer()])
        pointer = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(pointer, [builder.inttoptr(args[1], ir.IntType(8).as_pointer())])
    return types.float64(types.int64, types.int64), codegen


@numba.njit(cache=True, inline="always")
def standard_normal(generator):
    """One draw of Generator.standard_normal from a row of `addresses` (int64 array)."""
    state, next_u64, next_dbl = generator[STATE], generator[NEXT_UINT64], generator[NEXT_DOUBLE]
    while True:
        r = _next_uint64(next_u64, state)
        idx = np.int64(r & np.uint64(0xFF))
        r >>= np.uint64(8)
        rabs = np.int64((r >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF))
        x = rabs * wi_double[idx]
        if r & np.uint64(1):
            x = -x
        if rabs < _KI[idx]:
            return x  # 99.3 % of draws
        if idx == 0:  # the tail
            while True:
                xx = -ziggurat_nor_inv_r * np.log1p(-_next_double(next_dbl, state))
                yy = -np.log1p(-_next_double(next_dbl, state))
                if yy + yy > xx * xx:
                    return -(ziggurat_nor_r + xx) if (rabs >> 8) & 0x1 else ziggurat_nor_r + xx
        elif ((fi_double[idx - 1] - fi_double[idx]) * _next_double(next_dbl, state)
              + fi_double[idx]) < np.exp(-0.5 * x * x):
            return x
