"""NumPy's PCG64 inside the kernels: the same stream, without a call per draw.

``numpy.random.PCG64`` is a 128-bit linear congruential generator with the
XSL-RR output function (O'Neill 2014). ``Generator.random()`` steps the state,
then turns the output's top 53 bits into a double in [0, 1). Written out here,
a draw costs about 2 ns instead of about 5 ns through the Generator, and the
numbers are the same bit for bit: the kernels take a generator's state as a
uint64 array ``[state_hi, state_lo, inc_hi, inc_lo]`` and the caller writes it
back afterwards, so a run can continue with the Generator (or Gymnasium's
``np_random``) where the kernel left off.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from numpy.typing import NDArray

from qlearn.kernels.jit import inline

_MULT_HI = np.uint64(0x2360ED051FC65DA4)  # PCG's default 128-bit multiplier
_MULT_LO = np.uint64(0x4385DF649FCCF645)
_MASK64 = (1 << 64) - 1


@intrinsic
def _mulhi(typingctx, a, b):  # type: ignore[no-untyped-def]
    """The high 64 bits of the 128-bit product a * b (one machine multiply)."""
    if a != types.uint64 or b != types.uint64:
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


@inline
def step(st):  # type: ignore[no-untyped-def]
    """state <- state * MULT + inc (mod 2^128), on the (hi, lo) halves."""
    hi = st[0]
    lo = st[1]
    new_hi = _mulhi(lo, _MULT_LO) + hi * _MULT_LO + lo * _MULT_HI
    new_lo = lo * _MULT_LO
    total_lo = new_lo + st[3]
    carry = np.uint64(1) if total_lo < new_lo else np.uint64(0)
    st[0] = new_hi + st[2] + carry
    st[1] = total_lo


@inline
def output(st):  # type: ignore[no-untyped-def]
    """The double that the current state stands for (XSL-RR, top 53 bits)."""
    hi = st[0]
    xored = hi ^ st[1]
    rot = hi >> np.uint64(58)
    out = (xored >> rot) | (xored << ((np.uint64(64) - rot) & np.uint64(63)))
    return float(out >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@inline
def random(st):  # type: ignore[no-untyped-def]
    """The next ``Generator.random()`` of the stream whose state is ``st``."""
    step(st)
    return output(st)


def pcg_state(rng: np.random.Generator) -> NDArray[np.uint64]:
    """The state of a PCG64-backed Generator as the kernels' uint64 array.

    Example:
        >>> rng = np.random.default_rng(0)
        >>> pcg_state(rng).dtype, pcg_state(rng).shape
        (dtype('uint64'), (4,))
    """
    state = rng.bit_generator.state
    if state.get("bit_generator") != "PCG64":
        raise ValueError(f"the kernels need a PCG64 generator, got {state.get('bit_generator')}")
    s, inc = int(state["state"]["state"]), int(state["state"]["inc"])
    return np.array([s >> 64, s & _MASK64, inc >> 64, inc & _MASK64], dtype=np.uint64)


def set_pcg_state(rng: np.random.Generator, st: NDArray[np.uint64]) -> None:
    """Write a kernel's uint64 state back into the Generator it came from.

    Example:
        >>> rng = np.random.default_rng(0)
        >>> st = pcg_state(rng)
        >>> first = rng.random()
        >>> set_pcg_state(rng, st)
        >>> rng.random() == first
        True
    """
    state = dict(rng.bit_generator.state)
    state["state"] = {
        "state": (int(st[0]) << 64) | int(st[1]),
        "inc": (int(st[2]) << 64) | int(st[3]),
    }
    rng.bit_generator.state = state
