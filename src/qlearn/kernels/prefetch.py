"""A hint to the memory system: start loading a row now, it is needed soon.

On a model that does not fit in the caches, each TD step waits for memory twice
in a row: for the next state's greedy record (to choose a'), then for the model
row of (s', a'). Both depend only on s', so once s' is known the kernel asks for
all of s''s rows at once (``prefetch``) and the two waits overlap. A prefetch
changes no value: it is LLVM's ``llvm.prefetch``, which the CPU may also ignore.
"""

from __future__ import annotations

from typing import Any

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_I32 = ir.IntType(32)

# Measured (benchmarks/bench_scale.py): on Taxi (75 kB of outcomes) the hints cost
# about 5% a step; from 2 MB (10,000 states x 4 x 2) they gain, 1.5x by 100,000 states.
PREFETCH_FROM_BYTES = 1 << 20


def worth_prefetching(model_bytes: int) -> bool:
    """Whether a model of this many bytes of outcomes is big enough for the hints.

    Examples
    --------
    >>> worth_prefetching(75_000), worth_prefetching(20_000_000)
    (False, True)
    """
    return model_bytes >= PREFETCH_FROM_BYTES


@intrinsic
def prefetch(typingctx: Any, array: Any, row: Any, column: Any) -> Any:
    """Ask for the cache line holding ``array[row, column]`` (a read, kept close)."""
    if not isinstance(array, types.Array) or array.ndim != 2:
        return None
    if not (isinstance(row, types.Integer) and isinstance(column, types.Integer)):
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        array_type = signature.args[0]
        view = context.make_array(array_type)(context, builder, args[0])
        index = [
            context.cast(builder, v, t, types.intp)
            for v, t in zip(args[1:], signature.args[1:], strict=True)
        ]
        pointer = cgutils.get_item_pointer(
            context, builder, array_type, view, index, wraparound=False
        )
        byte_pointer = ir.IntType(8).as_pointer()
        hint = ir.FunctionType(ir.VoidType(), [byte_pointer, _I32, _I32, _I32])
        function = cgutils.get_or_insert_function(builder.module, hint, "llvm.prefetch.p0i8")
        # rw 0: a read; locality 3: keep it in every cache level; 1: data, not code
        flags = [ir.Constant(_I32, v) for v in (0, 3, 1)]
        builder.call(function, [builder.bitcast(pointer, byte_pointer), *flags])
        return context.get_dummy_value()

    return types.void(array, row, column), codegen
