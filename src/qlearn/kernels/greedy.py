"""Epsilon-greedy choice over the allowed actions, and the cache that makes it O(1).

Q has shape (tables, S*A) (two tables for Double Q-learning, which acts on their
sum), ``allowed`` (S*A,); a state's row starts at ``base = s * A``. Ties for the
best value are broken uniformly at random: with a table of zeros, a first-index
argmax would bias exploration.
"""

from __future__ import annotations

import numpy as np

from qlearn.kernels.jit import inline
from qlearn.kernels.model import U
from qlearn.kernels.pcg import output, random, step

# One record per state: its greedy scan, kept true through every update, so a
# step reads s' in O(1) instead of scanning its actions. One record is 16 bytes,
# four to a cache line (measured: 3-4% a step on models past the caches, against
# 32-byte records); past 65,535 actions the counts need the wide record.
GREEDY_CACHE = np.dtype(
    [
        ("best", np.float64),  # the highest value the agent acts on
        ("ties", np.int32),  # how many allowed actions have it
        ("first", np.uint16),  # the first of them
        ("n_allowed", np.uint16),  # how many actions are allowed
    ]
)
WIDE_GREEDY_CACHE = np.dtype(
    [("best", np.float64), ("ties", np.int64), ("first", np.uint64), ("n_allowed", np.int64)]
)


def greedy_cache(n_states: int, n_actions: int = 1) -> np.ndarray:
    """Scratch space for the cache of ``n_states`` states (the kernel fills it).

    Example:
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
    """Scan state s's allowed actions into its cache record."""
    base = s * A
    best = -np.inf
    ties = 0
    first = U(0)
    n_allowed = 0
    for b in range(A):
        i = base + U(b)
        if allowed[i]:
            n_allowed += 1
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


@inline
def recache(Q, s, a, old, new, A, allowed, double, cache):  # type: ignore[no-untyped-def]
    """Keep state s's record true after its action a's value went from old to new:
    an O(1) change, except when one of the best actions lost value (then a rescan)."""
    c = cache[s]
    best = c.best
    if new > best:
        c.best = new
        c.ties = 1
        c.first = a
    elif new == best:
        if old != best:  # a joins the tie
            c.ties += 1
            if a < c.first:
                c.first = a
    elif old == best:
        refresh(Q, s, A, allowed, double, cache)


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
def choose(Q, s, A, allowed, double, epsilon, st, cache):  # type: ignore[no-untyped-def]
    """Epsilon-greedy in state s from its cache record, with two draws from ``st``.

    u < epsilon: the int(v * n)-th of the n allowed actions (exploration);
    otherwise the int(v * m)-th of the m allowed actions that tie for the best
    value (greedy, ties broken uniformly at random). The second draw v is
    stepped always, but turned into a number only when it is used.
    """
    u = random(st)
    step(st)
    base = s * A
    c = cache[s]
    if u < epsilon:
        n = int(output(st) * c.n_allowed)
        if c.n_allowed == A:  # the n-th action itself: no read of a mask row far away
            return U(n)
        return nth_allowed(allowed, base, A, n)
    if c.ties == 1:
        return c.first
    return nth_best(Q, base, A, allowed, double, c.best, int(output(st) * c.ties))
