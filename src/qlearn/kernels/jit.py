"""The one set of numba options every kernel is compiled with, the index type they
all use, and a faster copy of the IR that numba's inliner makes while they compile."""

from __future__ import annotations

import contextlib
import inspect
import textwrap
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numba import njit
from numba.core import inline_closurecall
from numba.core.compiler_lock import global_compiler_lock

# cache: a second process loads the machine code instead of compiling again.
# nogil: independent runs go in parallel on threads.
# error_model="numpy": no division checks that would block inlining.
# _nrt=False: no reference counting. The kernels allocate nothing, and with it
# every array handed to a helper cost an atomic increment and decrement, more
# than half the time of a Taxi step.
_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy", "_nrt": False}

U = np.uint64  # the kernels' index type: unsigned, so no wrap-around code on each access

# numba's InlineWorker.inline_ir copies the callee's IR before it splices it in, block
# by block, each block with a deepcopy of its own: every block copies the function's
# whole scope (each variable) again, so a copy costs blocks x variables (numba issue
# 8989). The kernels inline helpers inside helpers, and that copy was half the time of
# compiling one (Taxi's Q-learning kernel: 15 s, 6 s with one copy). ONE_COPY is the
# same method copying all the blocks with one deepcopy: the scope once, shared by the
# blocks as in the IR it copies. The machine code is the same (tests/kernels/
# test_jit.py). It is used only while a qlearn kernel compiles, and only where numba's
# method has the text it replaces (else None: numba's own copy, slower, as correct).
_PER_BLOCK_COPY = """\
        kernel_copy.blocks = {}
        for block_label, block in the_ir.blocks.items():
            new_block = copy.deepcopy(the_ir.blocks[block_label])
            kernel_copy.blocks[block_label] = new_block
"""
_ONE_COPY = "        kernel_copy.blocks = copy.deepcopy(the_ir.blocks)\n"


def _one_copy_inline_ir() -> Callable[..., Any] | None:
    numba_method = inline_closurecall.InlineWorker.inline_ir
    try:
        source = textwrap.dedent(inspect.getsource(numba_method))
    except (OSError, TypeError):  # no source shipped
        return None
    if source.count(_PER_BLOCK_COPY) != 1:
        return None
    namespace: dict[str, Any] = {}
    code = compile(source.replace(_PER_BLOCK_COPY, _ONE_COPY), inline_closurecall.__file__, "exec")
    exec(code, vars(inline_closurecall), namespace)
    method: Callable[..., Any] = namespace["inline_ir"]
    return method


ONE_COPY = _one_copy_inline_ir()


@contextlib.contextmanager
def one_copy_inlining() -> Iterator[None]:
    """While inside: numba's inliner copies IR with ``ONE_COPY``. Held under numba's
    compiler lock (re-entrant), so no other thread compiles with it meanwhile."""
    if ONE_COPY is None:
        yield
        return
    with global_compiler_lock:
        numba_method = inline_closurecall.InlineWorker.inline_ir
        inline_closurecall.InlineWorker.inline_ir = ONE_COPY  # type: ignore[method-assign]
        try:
            yield
        finally:
            inline_closurecall.InlineWorker.inline_ir = numba_method  # type: ignore[method-assign]


def _compiling_with_one_copy(dispatcher: Any) -> Any:
    """The dispatcher, its compile step (first call, nested calls, explicit compile)
    wrapped in ``one_copy_inlining``."""
    numba_compile = dispatcher.compile

    def compile_with_one_copy(sig: Any) -> Any:
        with one_copy_inlining():
            return numba_compile(sig)

    dispatcher.compile = compile_with_one_copy
    return dispatcher


def jit(func: Callable[..., Any]) -> Any:
    """A kernel: ``numba.njit`` with the options above."""
    return _compiling_with_one_copy(njit(**_OPTIONS)(func))


def inline(func: Callable[..., Any]) -> Any:
    """A small helper, inlined by numba itself into the kernel that calls it, so LLVM
    sees one loop."""
    return _compiling_with_one_copy(njit(**_OPTIONS, inline="always")(func))
