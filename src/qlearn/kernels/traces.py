"""Eligibility traces (Sutton and Barto, 2nd edition, chapter 12): the trace's units,
one each, and the tabular learners Sarsa(lambda) and Watkins's Q(lambda) of the
episode engine (``kernels.engine``).

The trace z is sparse: only the weights it holds (the (s, a) pairs, or tile
features, met since it was last cut), so a step costs what it holds, not S x A.
Each step, with F the features of (S, A) (one pair in a table, T tiles in a tile
coder)::

    delta <- R + gamma v(S') - q(S, A)       v(S') the one-step rule's (rules.py):
                                              Q(S', A') for Sarsa, max_a Q(S', a)
                                              for Q-learning; 0 where S' terminates
    z_i  <- 1, z_i + 1, or z_i + 1 - alpha sum_F z    for i in F (replacing,
                                              accumulating, dutch (12.11))
    w    <- w + alpha delta z
    z    <- gamma lambda z     (Watkins: z <- 0 where A' is not greedy)

A trace that falls under ``TRACE_FLOOR`` (1e-6) is dropped: what it would still add
is a millionth of each later alpha delta, and the trace stays as short as the steps
whose credit matters (at gamma lambda = 0.9, some 130). With lambda = 0 every trace is dropped
after its step and the update is the one-step rule's, bit for bit.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from qlearn.kernels.codes import Multistep, Rule, Trace
from qlearn.kernels.engine import LearnerUnits
from qlearn.kernels.greedy import action_value, choose, recache, refresh_all
from qlearn.kernels.jit import inline
from qlearn.kernels.model import U
from qlearn.kernels.rules import bootstrap
from qlearn.kernels.schedule import ScheduleArgs

TRACE_FLOOR = 1e-6


class SparseTrace(NamedTuple):
    """The trace's entries: ``value[j]`` of weight ``index[j]`` for j < ``length[0]``;
    ``where[i]`` = j + 1 where weight i is held, else 0."""

    index: NDArray[np.int64]  # type: ignore[assignment]  # (n_weights,)
    value: NDArray[np.float64]  # (n_weights,)
    where: NDArray[np.int64]  # (n_weights,)
    length: NDArray[np.int64]  # (1,)


def sparse_trace(n_weights: int) -> SparseTrace:
    """An empty trace over ``n_weights`` weights.

    Examples
    --------
    >>> sparse_trace(6).length
    array([0])
    """
    return SparseTrace(
        np.zeros(n_weights, np.int64),
        np.zeros(n_weights),
        np.zeros(n_weights, np.int64),
        np.zeros(1, np.int64),
    )


class TracesParams(NamedTuple):
    """The hyperparameters as the kernels take them."""

    alpha: ScheduleArgs
    epsilon: ScheduleArgs
    gamma: float
    lam: float
    trace: int  # a Trace code
    penalty_threshold: float


@inline
def _drop(tr, j, n):  # type: ignore[no-untyped-def]
    """Entry j out of a trace of n entries, the last one in its place; returns n - 1."""
    tr.where[tr.index[j]] = 0
    n -= 1
    if j < n:
        tr.index[j] = tr.index[n]
        tr.value[j] = tr.value[n]
        tr.where[tr.index[j]] = j + 1
    return n


@inline
def trace_decay(tr, factor):  # type: ignore[no-untyped-def]
    """z <- factor z, dropping the entries that fall under TRACE_FLOOR (every one
    when factor is 0); a dropped entry's place takes the last one's."""
    n = tr.length[0]
    j = 0
    while j < n:
        v = tr.value[j] * factor
        if abs(v) < TRACE_FLOOR:
            n = _drop(tr, j, n)
        else:
            tr.value[j] = v
            j += 1
    tr.length[0] = n


@inline
def trace_clear(tr):  # type: ignore[no-untyped-def]
    """z <- 0."""
    for j in range(tr.length[0]):
        tr.where[tr.index[j]] = 0
    tr.length[0] = 0


@inline
def trace_of(tr, i):  # type: ignore[no-untyped-def]
    """z_i (0 where not held)."""
    j = tr.where[i] - 1
    return tr.value[j] if j >= 0 else 0.0


@inline
def trace_mark(tr, i, kind, coef):  # type: ignore[no-untyped-def]
    """Mark feature i as just used: replacing z_i <- 1, accumulating z_i <- z_i + 1,
    dutch z_i <- z_i + coef (``coef`` = 1 - alpha sum_F z, ``dutch_coefficient``)."""
    j = tr.where[i] - 1
    if j < 0:
        j = tr.length[0]
        tr.length[0] = j + 1
        tr.index[j] = i
        tr.value[j] = 0.0
        tr.where[i] = j + 1
    if kind == Trace.REPLACING:
        tr.value[j] = 1.0
    elif kind == Trace.ACCUMULATING:
        tr.value[j] += 1.0
    else:
        tr.value[j] += coef


@inline
def dutch_coefficient(tr, F, alpha):  # type: ignore[no-untyped-def]
    """1 - alpha z^T x for the binary x of features F (z already decayed): what the
    dutch trace (12.11) adds to each of them."""
    total = 0.0
    for k in range(F.shape[0]):
        total += trace_of(tr, F[k])
    return 1.0 - alpha * total


@inline
def trace_apply_decay(w, tr, step, factor):  # type: ignore[no-untyped-def]
    """w <- w + step z (step = alpha delta), then ``trace_decay`` by ``factor``, in one
    pass over the trace (the same numbers: each weight's update reads its trace before
    the decay)."""
    n = tr.length[0]
    j = 0
    while j < n:
        z = tr.value[j]
        w[tr.index[j]] += step * z
        v = z * factor
        if abs(v) < TRACE_FLOOR:
            n = _drop(tr, j, n)  # the last entry, not yet applied, takes this place
        else:
            tr.value[j] = v
            j += 1
    tr.length[0] = n


@inline
def trace_apply_table(Q, cache, A, allowed, tr, step):  # type: ignore[no-untyped-def]
    """w <- w + step z on a Q-table (1, S*A), keeping its greedy cache true."""
    for j in range(tr.length[0]):
        sa = U(tr.index[j])
        s = sa // A
        old = action_value(Q, sa, False)
        Q[0, sa] += step * tr.value[j]
        recache(Q, s, sa - s * A, old, Q[0, sa], A, allowed, False, cache)


@inline
def lambda_step(  # type: ignore[no-untyped-def]
    watkins,
    params,
    Q,
    cache,
    A,
    allowed,
    tr,
    s,
    a,
    r,
    s_next,
    terminated,
    ended,
    alpha,
    epsilon,
    below,
    rng,
):
    """One step of Sarsa(lambda) (``watkins`` False) or Watkins's Q(lambda) on a table,
    from (s, a) with reward r to s' (``ended``: terminated or cut by a limit): A'
    chosen (Sarsa: before the update, unless s' terminates; Watkins: after it, unless
    the episode ended), delta from the one-step rule's unit, the trace marked, Q moved,
    the trace decayed or cut. Returns (A', hi, lo), the agent stream's state after."""
    hi, lo, inc_hi, inc_lo = rng
    rule = Rule.Q_LEARNING if watkins else Rule.SARSA
    sa = s * A + a
    a_next = U(0)
    if not watkins and not terminated:
        a_next, hi, lo = choose(
            Q, s_next, A, allowed, False, below, (hi, lo, inc_hi, inc_lo), cache
        )
    v_next = 0.0
    if not terminated:
        v_next, hi, lo = bootstrap(
            rule, Q, 0, s_next * A, A, allowed, cache[s_next], a_next, epsilon,
            (hi, lo, inc_hi, inc_lo),
        )  # fmt: skip
    delta = r + params.gamma * v_next - Q[0, sa]
    i = np.int64(sa)
    trace_mark(tr, i, params.trace, 1.0 - alpha * trace_of(tr, i))
    trace_apply_table(Q, cache, A, allowed, tr, alpha * delta)
    if ended:
        return a_next, hi, lo
    if watkins:
        a_next, hi, lo = choose(
            Q, s_next, A, allowed, False, below, (hi, lo, inc_hi, inc_lo), cache
        )
        if Q[0, s_next * A + a_next] == cache[s_next].best:
            trace_decay(tr, params.gamma * params.lam)
        else:
            trace_clear(tr)  # an exploratory action: the greedy return ends here
    else:
        trace_decay(tr, params.gamma * params.lam)
    return a_next, hi, lo


class TracesLearner(NamedTuple):
    """A trace learner's arrays as the engine takes them (its ``L``)."""

    params: TracesParams
    Q: Any  # (1, S*A)
    cache: Any
    allowed: Any
    trace: SparseTrace


@functools.cache
def traces_learner(method: Multistep) -> LearnerUnits:
    """The engine's learner for Sarsa(lambda) or Watkins's Q(lambda) on a table, Q
    updated through the trace. The draws are the one-step learner's, in its order:
    Sarsa(lambda) picks A' before the update, Watkins's Q(lambda) after it.

    Examples
    --------
    >>> traces_learner(Multistep.SARSA_LAMBDA).picks_in_step
    True
    """
    watkins = method == Multistep.WATKINS_Q_LAMBDA

    @inline
    def prepare(L, A):  # type: ignore[no-untyped-def]
        refresh_all(L.Q, A, L.allowed, False, L.cache)

    @inline
    def start(L, s):  # type: ignore[no-untyped-def]
        trace_clear(L.trace)

    @inline
    def act(L, A, s, epsilon, below, rng):  # type: ignore[no-untyped-def]
        return choose(L.Q, s, A, L.allowed, False, below, rng, L.cache)

    @inline
    def step(L, A, t, s, a, r, s_next, terminated, ended, alpha, epsilon, below, rng):  # type: ignore[no-untyped-def]
        return lambda_step(
            watkins, L.params, L.Q, L.cache, A, L.allowed, L.trace, s, a, r, s_next,
            terminated, ended, alpha, epsilon, below, rng,
        )  # fmt: skip

    return LearnerUnits(prepare, start, act, step, True)
