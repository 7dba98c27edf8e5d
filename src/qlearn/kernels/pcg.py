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

from qlearn.kernels.jit import U, inline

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
def advance(hi, lo, inc_hi, inc_lo):  # type: ignore[no-untyped-def]
    """The state (hi, lo) one step on: state * MULT + inc (mod 2^128), as values.

    The kernels' hot loops keep a stream's state in locals with this (an array
    would be stored and reloaded around every write to Q, which might alias it).
    """
    return mul_add(hi, lo, _MULT_HI, _MULT_LO, inc_hi, inc_lo)


@inline
def mul_add(hi, lo, m_hi, m_lo, c_hi, c_lo):  # type: ignore[no-untyped-def]
    """(hi, lo) * (m_hi, m_lo) + (c_hi, c_lo) mod 2^128, on 64-bit halves."""
    new_hi = _mulhi(lo, m_lo) + hi * m_lo + lo * m_hi
    new_lo = lo * m_lo
    total_lo = new_lo + c_lo
    carry = np.uint64(1) if total_lo < new_lo else np.uint64(0)
    return new_hi + c_hi + carry, total_lo


@inline
def top53(hi, lo):  # type: ignore[no-untyped-def]
    """The 53 bits (XSL-RR output, top 53) that ``Generator.random()`` scales by 2^-53."""
    xored = hi ^ lo
    rot = hi >> np.uint64(58)
    out = (xored >> rot) | (xored << ((np.uint64(64) - rot) & np.uint64(63)))
    return out >> np.uint64(11)


_TWO_53 = 9007199254740992.0


@inline
def unit(bits):  # type: ignore[no-untyped-def]
    """A draw's 53 bits (``top53``) as the double in [0, 1) they stand for."""
    return float(bits) * (1.0 / _TWO_53)


@inline
def as_double(hi, lo):  # type: ignore[no-untyped-def]
    """The double in [0, 1) that the state (hi, lo) stands for."""
    return unit(top53(hi, lo))


@inline
def below53(p):  # type: ignore[no-untyped-def]
    """The integer t with ``top53 < t`` exactly when the draw is below p (0 <= p <= 1):
    u = top53 / 2^53 < p iff top53 < p * 2^53 (exact: a power of two) iff top53 <
    ceil(p * 2^53), top53 being an integer. A comparison of integers per step instead
    of a conversion and a multiply."""
    return U(np.ceil(p * _TWO_53))


@inline
def step(st):  # type: ignore[no-untyped-def]
    """Advance the stream whose state array is ``st`` by one draw."""
    st[0], st[1] = advance(st[0], st[1], st[2], st[3])


@inline
def output(st):  # type: ignore[no-untyped-def]
    """The double that the current state stands for (XSL-RR, top 53 bits)."""
    return as_double(st[0], st[1])


@inline
def random(st):  # type: ignore[no-untyped-def]
    """The next ``Generator.random()`` of the stream whose state is ``st``."""
    step(st)
    return output(st)


@inline
def random_bits(st):  # type: ignore[no-untyped-def]
    """The next draw of the stream ``st`` as its 53 bits (``random()`` times 2^53)."""
    step(st)
    return top53(st[0], st[1])


def _jump_table(n: int) -> NDArray[np.uint64]:
    """Row j: MULT^j and 1 + MULT + ... + MULT^(j-1) (mod 2^128) as (hi, lo, hi, lo):
    j steps of any stream are state * MULT^j + inc * that sum."""
    mult = (int(_MULT_HI) << 64) | int(_MULT_LO)
    full = (1 << 128) - 1
    rows, power, total = [], 1, 0
    for _ in range(n):
        rows.append([power >> 64, power & _MASK64, total >> 64, total & _MASK64])
        total = (total + power) & full
        power = (power * mult) & full
    return np.array(rows, dtype=np.uint64)


# 8 KiB, frozen into the compiled code: a jump of up to 255 draws is two multiplies.
_JUMP = _jump_table(256)


@inline
def skip(hi, lo, inc_hi, inc_lo, n):  # type: ignore[no-untyped-def]
    """The state (hi, lo) n draws on, in O(1 + n / 255) multiplies: deterministic steps
    leave their draws to be skipped at once (kernels/td.py)."""
    top = U(_JUMP.shape[0] - 1)
    n = U(n)
    while n > U(0):
        j = min(n, top)
        c_hi, c_lo = mul_add(inc_hi, inc_lo, _JUMP[j, 2], _JUMP[j, 3], U(0), U(0))
        hi, lo = mul_add(hi, lo, _JUMP[j, 0], _JUMP[j, 1], c_hi, c_lo)
        n -= j
    return hi, lo


def pcg_state(rng: np.random.Generator) -> NDArray[np.uint64]:
    """The state of a PCG64-backed Generator as the kernels' uint64 array.

    Examples
    --------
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

    Examples
    --------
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
