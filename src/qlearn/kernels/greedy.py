"""Epsilon-greedy choice over the allowed actions, and the cache that makes it O(1).

Q has shape (tables, S*A) (two tables for Double Q-learning, which acts on their
sum), ``allowed`` (S*A,); a state's row starts at ``base = s * A``. Ties for the
best value are broken uniformly at random: with a table of zeros, a first-index
argmax would bias exploration.
"""

from __future__ import annotations

import numpy as np

from qlearn.kernels.bits import lowest_bit, popcount
from qlearn.kernels.jit import inline
from qlearn.kernels.model import U
from qlearn.kernels.pcg import advance, as_double, top53

# One record per state: its greedy scan, kept true through every update, so a
# step reads s' in O(1) instead of scanning its actions. One record is 16 bytes,
# four to a cache line (measured: 3-4% a step on models past the caches, against
# 32-byte records); past 65,535 actions the counts need the wide record.
GREEDY_CACHE = np.dtype(
    [
        ("best", np.float64),  # the highest value the agent acts on
        ("ties", np.uint16),  # how many allowed actions have it
        ("first", np.uint16),  # the first of them
        ("n_allowed", np.uint16),  # how many actions are allowed
        ("allowed_bits", np.uint16),  # bit b: action b is allowed (up to SMALL_A actions)
    ]
)
WIDE_GREEDY_CACHE = np.dtype(
    [
        ("best", np.float64),
        ("ties", np.int64),
        ("first", np.uint64),
        ("n_allowed", np.int32),
        ("allowed_bits", np.uint32),  # unused: past SMALL_A actions
    ]
)
# Up to this many actions a rescan is one branch-free tree over the row (``rescan``).
SMALL_A = 8


def greedy_cache(n_states: int, n_actions: int = 1) -> np.ndarray:
    """Scratch space for the cache of ``n_states`` states (the kernel fills it).

    Examples
    --------
    >>> greedy_cache(3, 4).dtype.itemsize, greedy_cache(3, 70_000).dtype.itemsize
    (16, 32)
    """
    wide = n_actions > np.iinfo(np.uint16).max
    return np.empty(n_states, WIDE_GREEDY_CACHE if wide else GREEDY_CACHE)


@inline
def action_value(Q, i, double):  # type: ignore[no-untyped-def]
    """The value the agent acts on: Q[0, i], or Q_A + Q_B for Double Q (same argmax
    as their mean)."""
    if double:
        return Q[0, i] + Q[1, i]
    return Q[0, i]


@inline
def refresh(Q, s, A, allowed, double, cache):  # type: ignore[no-untyped-def]
    """Scan state s's allowed actions into its cache record (all of its fields)."""
    base = s * A
    best = -np.inf
    ties = 0
    first = U(0)
    n_allowed = 0
    bits = U(0)
    for b in range(A):
        i = base + U(b)
        if allowed[i]:
            n_allowed += 1
            if b < SMALL_A:
                bits |= U(1) << U(b)
            q = action_value(Q, i, double)
            if q > best:
                best = q
                first = U(b)
                ties = 1
            elif q == best:
                ties += 1
    c = cache[s]
    c.best = best
    c.ties = ties
    c.first = first
    c.n_allowed = n_allowed
    c.allowed_bits = bits


@inline
def refresh_all(Q, A, allowed, double, cache):  # type: ignore[no-untyped-def]
    """``refresh`` every state's record."""
    for x in range(cache.shape[0]):
        refresh(Q, U(x), A, allowed, double, cache)


@inline
def _leftmost_max(a, b):  # type: ignore[no-untyped-def]
    return a if a >= b else b


@inline
def _value_or_floor(Q, base, b, A, bits, double):  # type: ignore[no-untyped-def]
    """Action b's value where it exists and is allowed, else -inf (no branch: the
    index is clamped into the row, the value chosen)."""
    q = action_value(Q, base + min(U(b), A - U(1)), double)
    return q if (bits >> U(b)) & U(1) else -np.inf


@inline
def rescan(Q, s, A, allowed, double, cache):  # type: ignore[no-untyped-def]
    """``refresh`` of best, ties and first after a value changed. Up to SMALL_A
    actions without a data-dependent branch: a tree of leftmost maxima (the value a
    scan in order keeps, signed zeros included) and a bit per tie; a scan's
    unpredictable comparisons cost more than the whole tree (measured on Taxi: a
    step 12 ns instead of 13)."""
    if A > SMALL_A:
        refresh(Q, s, A, allowed, double, cache)
        return
    c = cache[s]
    base = s * A
    bits = U(c.allowed_bits)
    q0 = _value_or_floor(Q, base, 0, A, bits, double)
    q1 = _value_or_floor(Q, base, 1, A, bits, double)
    q2 = _value_or_floor(Q, base, 2, A, bits, double)
    q3 = _value_or_floor(Q, base, 3, A, bits, double)
    q4 = _value_or_floor(Q, base, 4, A, bits, double)
    q5 = _value_or_floor(Q, base, 5, A, bits, double)
    q6 = _value_or_floor(Q, base, 6, A, bits, double)
    q7 = _value_or_floor(Q, base, 7, A, bits, double)
    best = _leftmost_max(
        _leftmost_max(_leftmost_max(q0, q1), _leftmost_max(q2, q3)),
        _leftmost_max(_leftmost_max(q4, q5), _leftmost_max(q6, q7)),
    )
    hits = (
        U(q0 == best)
        | (U(q1 == best) << U(1))
        | (U(q2 == best) << U(2))
        | (U(q3 == best) << U(3))
        | (U(q4 == best) << U(4))
        | (U(q5 == best) << U(5))
        | (U(q6 == best) << U(6))
        | (U(q7 == best) << U(7))
    ) & bits
    c.best = best
    c.ties = popcount(hits)
    c.first = lowest_bit(hits) if hits != U(0) else U(0)


@inline
def _sole_best(c, value, a):  # type: ignore[no-untyped-def]
    """Record c: action a alone has the best value, ``value``."""
    c.best = value
    c.ties = 1
    c.first = a


@inline
def recache(Q, s, a, old, new, A, allowed, double, cache):  # type: ignore[no-untyped-def]
    """Keep state s's record true after its action a's value went from old to new:
    an O(1) change, except when one of the best actions lost value (then a rescan).

    Whether a was a best action is asked first: old and the record are read before
    the update is computed, so that branch is settled early, and a misprediction of
    the later ones (new against best, which waits for the update's arithmetic)
    throws away less work (measured on Taxi: 0.3-0.5 ns of a 12.5 ns step)."""
    c = cache[s]
    best = c.best
    if old == best:
        if new > best:
            _sole_best(c, new, a)
        elif new < best:
            rescan(Q, s, A, allowed, double, cache)
    elif new > best:
        _sole_best(c, new, a)
    elif new == best:  # a joins the tie
        c.ties += 1
        if a < c.first:
            c.first = a


@inline
def nth_allowed(allowed, base, A, n):  # type: ignore[no-untyped-def]
    """The n-th (from 0) allowed action of the state whose row starts at ``base``."""
    for b in range(A):
        if allowed[base + U(b)]:
            if n == 0:
                return U(b)
            n -= 1
    return U(0)


@inline
def nth_best(Q, base, A, allowed, double, best, n):  # type: ignore[no-untyped-def]
    """The n-th (from 0) allowed action whose value equals ``best``."""
    for b in range(A):
        i = base + U(b)
        if allowed[i] and action_value(Q, i, double) == best:
            if n == 0:
                return U(b)
            n -= 1
    return U(0)


@inline
def random_allowed(allowed, base, A, v):  # type: ignore[no-untyped-def]
    """The int(v * n)-th of the n allowed actions: uniform for v ~ U[0, 1)."""
    n = 0
    for b in range(A):
        n += allowed[base + U(b)]
    return nth_allowed(allowed, base, A, int(v * n))


@inline
def choose(Q, s, A, allowed, double, below, rng, cache):  # type: ignore[no-untyped-def]
    """Epsilon-greedy in state s from its cache record, with two draws u, v from the
    stream rng = (hi, lo, inc_hi, inc_lo); returns (action, hi, lo), the stream's
    state after the draws. ``below`` is ``pcg.below53(epsilon)``.

    u < epsilon: the int(v * n)-th of the n allowed actions (exploration);
    otherwise the int(v * m)-th of the m allowed actions that tie for the best
    value (greedy, ties broken uniformly at random). The second draw v is
    stepped always, but turned into a number only when it is used.
    """
    hi, lo, inc_hi, inc_lo = rng
    hi, lo = advance(hi, lo, inc_hi, inc_lo)
    explore = top53(hi, lo) < below
    hi, lo = advance(hi, lo, inc_hi, inc_lo)
    base = s * A
    c = cache[s]
    if explore:
        n = int(as_double(hi, lo) * c.n_allowed)
        if c.n_allowed == A:  # the n-th action itself: no read of a mask row far away
            return U(n), hi, lo
        return nth_allowed(allowed, base, A, n), hi, lo
    if c.ties == 1:
        return U(c.first), hi, lo
    n = int(as_double(hi, lo) * c.ties)
    return nth_best(Q, base, A, allowed, double, c.best, n), hi, lo
