"""The one set of numba options every kernel is compiled with, and the index type
they all use."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

# cache: a second process loads the machine code instead of compiling again.
# nogil: independent runs go in parallel on threads.
# error_model="numpy": no division checks that would block inlining.
# _nrt=False: no reference counting. The kernels allocate nothing, and with it
# every array handed to a helper cost an atomic increment and decrement, more
# than half the time of a Taxi step.
_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy", "_nrt": False}

jit = njit(**_OPTIONS)
# Small helpers are inlined by numba itself, so LLVM sees one loop.
inline = njit(**_OPTIONS, inline="always")

U = np.uint64  # the kernels' index type: unsigned, so no wrap-around code on each access
