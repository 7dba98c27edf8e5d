"""Two machine instructions the kernels need on a uint64 bit set: how many bits are
set (popcnt) and where the lowest one is (tzcnt). numba has no spelling for them,
so they are LLVM intrinsics, like ``pcg._mulhi``."""

from __future__ import annotations

from typing import Any

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _unary(name: str, *flags: int) -> Any:
    """An intrinsic uint64 -> uint64 that calls ``llvm.<name>`` (with i1 ``flags``)."""

    def typer(typingctx, x):  # type: ignore[no-untyped-def]
        if x != types.uint64:
            return None

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            i64, i1 = ir.IntType(64), ir.IntType(1)
            fnty = ir.FunctionType(i64, [i64] + [i1] * len(flags))
            fn = cgutils.get_or_insert_function(builder.module, fnty, f"llvm.{name}.i64")
            extra = [ir.Constant(i1, f) for f in flags]
            return builder.call(fn, [args[0], *extra])

        return types.uint64(types.uint64), codegen

    typer.__name__ = name
    return intrinsic(typer)


popcount = _unary("ctpop")
"""The number of set bits of a uint64."""

# is_zero_poison false: 64 for 0 (callers pass a nonzero set).
lowest_bit = _unary("cttz", 0)
"""The index of the lowest set bit of a uint64 (64 when none is)."""
