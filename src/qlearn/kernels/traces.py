"""Eligibility traces (Sutton and Barto, 2nd edition, chapter 12): the trace's units,
one each, and the tabular episode loop of Sarsa(lambda) and Watkins's Q(lambda).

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

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from qlearn.kernels.codes import NO_LIMIT, Ending, Multistep, Rule, ScheduleKind, Trace
from qlearn.kernels.greedy import action_value, choose, recache, refresh_all
from qlearn.kernels.jit import inline, jit
from qlearn.kernels.model import U, bucket_shift, record_episode, start_state, step_outcome
from qlearn.kernels.pcg import below53, skip, top53
from qlearn.kernels.rules import bootstrap
from qlearn.kernels.schedule import ScheduleArgs, value_at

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
def trace_decay(tr, factor):  # type: ignore[no-untyped-def]
    """z <- factor z, dropping the entries that fall under TRACE_FLOOR (every one
    when factor is 0); a dropped entry's place takes the last one's."""
    n = tr.length[0]
    j = 0
    while j < n:
        v = tr.value[j] * factor
        if abs(v) < TRACE_FLOOR:
            tr.where[tr.index[j]] = 0
            n -= 1
            if j < n:
                tr.index[j] = tr.index[n]
                tr.value[j] = tr.value[n]
                tr.where[tr.index[j]] = j + 1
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
            tr.where[tr.index[j]] = 0
            n -= 1
            if j < n:  # the last entry, not yet applied, takes this place
                tr.index[j] = tr.index[n]
                tr.value[j] = tr.value[n]
                tr.where[tr.index[j]] = j + 1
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


def _make_train(method: Multistep) -> Any:
    """The episode loop of Sarsa(lambda) or Watkins's Q(lambda) on a model."""
    watkins = method == Multistep.WATKINS_Q_LAMBDA

    # One loop, longer than a screen, as the TD kernel's (kernels/td.py) and for its
    # reason: the streams live in locals and every helper is inlined.
    @jit
    def train(  # type: ignore[no-untyped-def]
        model, after, change_at, params, Q, cache, tr, first_episode, env_st, agent_st, log
    ):
        """Run ``len(log.returns)`` episodes on ``model`` (``after`` from this call's
        step ``change_at`` on), updating Q (1, S*A) in place through the trace ``tr``;
        returns the steps. The draws are the one-step kernel's (kernels/td.py), in its
        order: Sarsa(lambda) picks A' before the update, Watkins's Q(lambda) after it."""
        A = U(model.n_actions)
        allowed = model.allowed
        limit = model.max_steps if model.max_steps > 0 else NO_LIMIT
        one_outcome = model.prob.shape[1] == 1 and after.prob.shape[1] == 1
        refresh_all(Q, A, allowed, False, cache)
        e_hi, e_lo, e_inc_hi, e_inc_lo = env_st[0], env_st[1], env_st[2], env_st[3]
        a_hi, a_lo, a_inc_hi, a_inc_lo = agent_st[0], agent_st[1], agent_st[2], agent_st[3]
        constant = params.alpha.kind == ScheduleKind.CONSTANT
        constant &= params.epsilon.kind == ScheduleKind.CONSTANT
        alpha = value_at(params.alpha, first_episode)
        epsilon = value_at(params.epsilon, first_episode)
        below = below53(epsilon)
        skipped = 0
        total = 0
        for i in range(log.returns.shape[0]):
            if not constant:
                alpha = value_at(params.alpha, first_episode + i)
                epsilon = value_at(params.epsilon, first_episode + i)
                below = below53(epsilon)
            e_hi, e_lo = skip(e_hi, e_lo, e_inc_hi, e_inc_lo, skipped + 1)
            world = after if total >= change_at else model
            s = start_state(world, top53(e_hi, e_lo), bucket_shift(world))
            trace_clear(tr)
            G, n_penalties, t = 0.0, 0, 0
            rng = (a_hi, a_lo, a_inc_hi, a_inc_lo)
            a, a_hi, a_lo = choose(Q, s, A, allowed, False, below, rng, cache)
            while True:
                sa = s * A + a
                if total + t >= change_at:
                    world = after
                env = (e_hi, e_lo, e_inc_hi, e_inc_lo)
                s_next, r, terminated, e_hi, e_lo = step_outcome(world, sa, one_outcome, env)
                t += 1
                ended = terminated or t >= limit
                rng = (a_hi, a_lo, a_inc_hi, a_inc_lo)
                a_next, a_hi, a_lo = lambda_step(
                    watkins, params, Q, cache, A, allowed, tr, s, a, r, s_next, terminated,
                    ended, alpha, epsilon, below, rng,
                )  # fmt: skip
                G += r
                n_penalties += r <= params.penalty_threshold
                if ended:
                    break
                a, s = a_next, s_next
            if one_outcome:
                skipped = t
            ending = Ending.TERMINATED if terminated else Ending.TRUNCATED
            record_episode(log, i, G, t, n_penalties, ending)
            total += t
        e_hi, e_lo = skip(e_hi, e_lo, e_inc_hi, e_inc_lo, skipped)
        env_st[0], env_st[1] = e_hi, e_lo
        agent_st[0], agent_st[1] = a_hi, a_lo
        return total

    return train


TRAIN = {m: _make_train(m) for m in (Multistep.SARSA_LAMBDA, Multistep.WATKINS_Q_LAMBDA)}


@jit
def lambda_learn_step(  # type: ignore[no-untyped-def]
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
    agent_st,
):
    """``lambda_step``, compiled, for the plain-Python loop on a live env: the stream's
    state read from and written back to ``agent_st``; returns A'."""
    rng = (agent_st[0], agent_st[1], agent_st[2], agent_st[3])
    a_next, agent_st[0], agent_st[1] = lambda_step(
        watkins, params, Q, cache, U(A), allowed, tr, U(s), U(a), r, U(s_next), terminated,
        ended, alpha, epsilon, below53(epsilon), rng,
    )  # fmt: skip
    return a_next


@jit
def trace_reset(tr):  # type: ignore[no-untyped-def]
    """z <- 0, compiled (an episode of the Python loop starts)."""
    trace_clear(tr)
