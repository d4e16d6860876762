"""Raw memory access for compiled code: numba intrinsics on integer addresses and C structs.

The control callbacks get MuJoCo's ``mjModel*`` and ``mjData*`` as void
pointers, and their context as an integer address; these read and write
through them (at offsets `mjlayout` computes and checks) and call C functions
by address. numba inlines them into its callers.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic


@intrinsic
def call(typingctx, function, m, d):  # noqa: ARG001 (numba's signature)
    """Call the C function void f(const mjModel*, mjData*) at address `function`."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        fnty = ir.FunctionType(ir.VoidType(), [ir.IntType(8).as_pointer()] * 2)
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), [args[1], args[2]])
        return context.get_dummy_value()
    return types.void(types.int64, types.voidptr, types.voidptr), codegen


@intrinsic
def f64_at(typingctx, base, offset):  # noqa: ARG001 (numba's signature)
    """The float64 at base + offset bytes."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        address = builder.add(builder.ptrtoint(args[0], ir.IntType(64)), args[1])
        return builder.load(builder.inttoptr(address, ir.PointerType(ir.DoubleType())))
    return types.float64(types.voidptr, types.int64), codegen


@intrinsic
def i64_at(typingctx, base, offset):  # noqa: ARG001
    """The int64 at base + offset bytes."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        address = builder.add(builder.ptrtoint(args[0], ir.IntType(64)), args[1])
        return builder.load(builder.inttoptr(address, ir.PointerType(ir.IntType(64))))
    return types.int64(types.voidptr, types.int64), codegen


@intrinsic
def clear_byte(typingctx, base, offset):  # noqa: ARG001
    """Set the byte at base + offset to 0."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        address = builder.add(builder.ptrtoint(args[0], ir.IntType(64)), args[1])
        byte = builder.inttoptr(address, ir.IntType(8).as_pointer())
        builder.store(ir.Constant(ir.IntType(8), 0), byte)
        return context.get_dummy_value()
    return types.void(types.voidptr, types.int64), codegen


@intrinsic
def f64_field(typingctx, base, offset):  # noqa: ARG001
    """The (double *) pointer stored at base + offset bytes."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        address = builder.add(builder.ptrtoint(args[0], ir.IntType(64)), args[1])
        slot = builder.inttoptr(address, ir.PointerType(ir.PointerType(ir.DoubleType())))
        return builder.load(slot)
    return types.CPointer(types.float64)(types.voidptr, types.int64), codegen


@intrinsic
def f64_ptr(typingctx, address):  # noqa: ARG001
    """An integer address as a (double *)."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        return builder.inttoptr(args[0], ir.PointerType(ir.DoubleType()))
    return types.CPointer(types.float64)(types.int64), codegen


@intrinsic
def i64_ptr(typingctx, address):  # noqa: ARG001
    """An integer address as an (int64 *)."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        return builder.inttoptr(args[0], ir.PointerType(ir.IntType(64)))
    return types.CPointer(types.int64)(types.int64), codegen
