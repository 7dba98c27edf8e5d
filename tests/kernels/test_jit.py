"""The kernels' compile step: numba's inliner with one copy of the callee's IR
(``kernels.jit.ONE_COPY``) gives the same machine code as numba's own copy."""

import re

import numpy as np
from numba import njit
from numba.core import inline_closurecall

from qlearn.kernels import jit
from qlearn.kernels.greedy import greedy_cache, refresh_all
from qlearn.kernels.pcg import pcg_state
from qlearn.kernels.rules import learn
from qlearn.kernels.td import learn_step

_SYMBOL = re.compile(r"_ZN[\w$.]+|@\"[^\"]+\"|@[\w$.]+")


def _normalized(asm: str) -> list[str]:
    """The assembly's lines with every symbol named by its order of first use (two
    compiles of one function get different unique names, and a string holding one
    a different size)."""
    names: dict[str, str] = {}
    lines = []
    for line in asm.splitlines():
        line = _SYMBOL.sub(lambda m: names.setdefault(m.group(), f"sym{len(names)}"), line)
        if line.lstrip().startswith('.size\t".const.'):
            line = line.rsplit(",", 1)[0]
        if line.strip() and not line.lstrip().startswith((".file", ".ident", "#")):
            lines.append(line)
    return lines


def _learn_step_args():
    S, A = 4, 3
    Q = np.linspace(-1.0, 1.0, 2 * S * A).reshape(2, S * A)
    allowed = np.ones(S * A, bool)
    cache = greedy_cache(S, A)
    refresh_all(Q, np.uint64(A), allowed, True, cache)
    agent_st = pcg_state(np.random.default_rng(0))
    return (3, Q, cache, A, allowed, 1, 2, -1.0, 2, 0, False, 0.9, 0.5, 0.1, agent_st)


def _compile(one_copy: bool) -> list[str]:
    """``learn_step`` (every rule's unit inlined, helpers inside helpers) compiled
    afresh, without numba's cache."""
    kernel = njit(nogil=True, error_model="numpy", _nrt=False)(learn_step.py_func)
    args = _learn_step_args()
    if one_copy:
        with jit.one_copy_inlining():
            kernel(*args)
    else:
        kernel(*args)
    (signature,) = kernel.signatures
    return _normalized(kernel.inspect_asm(signature))


def test_the_one_copy_applies_to_the_installed_numba():
    # None would mean numba's method no longer has the text ONE_COPY replaces: check
    # whether numba now copies once itself, and update or drop the replacement.
    assert jit.ONE_COPY is not None


def test_one_copy_gives_the_same_machine_code():
    with_one_copy = _compile(True)
    assert inline_closurecall.InlineWorker.inline_ir is not jit.ONE_COPY  # put back
    assert with_one_copy == _compile(False)
    assert len(with_one_copy) > 500  # a real kernel, inlined


def test_the_kernels_compile_with_one_copy():
    # the compile step of every qlearn kernel and helper goes through it
    assert learn_step.compile.__name__ == "compile_with_one_copy"
    assert learn.compile.__name__ == "compile_with_one_copy"
