"""Semi-gradient control with linear function approximation over binary features
(Sutton and Barto, 2nd edition, sections 10.1 and 12.7): Sarsa(lambda) and Watkins's
Q(lambda) with tile-coded states, a learner of the episode engine
(``kernels.engine``) on Mountain Car and CartPole (``kernels.classic``).

q(s, a) = sum_{i in F(s, a)} w_i, F the tile coder's features (``kernels.tiles``).
A step is the book's boxed "Sarsa(lambda) with binary features" with the trace
units of ``kernels.traces`` (lambda = 0: semi-gradient one-step SARSA, eq. 10.2;
Watkins's: one-step semi-gradient Q-learning)::

    delta <- R + gamma v(S') - q(S, A)      v(S') = q(S', A') or max_a q(S', a)
    mark z over F(S, A); w <- w + alpha delta z; z <- gamma lambda z (one pass)
                                            (Watkins: then cut where A' is not greedy)

The step is one set of inline units, the engine's learner ``LINEAR`` (``learn``
its step): the kernel inlines them, and ``engine.step_by_step`` runs them compiled
for the plain-Python loop on any other Box env, so both paths make the same updates
from the same draws. The agent sees what the env returns: observations rounded to
float32, as Gymnasium's classic-control envs give them.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from qlearn.kernels.codes import Rule, Trace
from qlearn.kernels.engine import LearnerUnits
from qlearn.kernels.jit import U, inline, jit
from qlearn.kernels.pcg import advance, as_double, top53
from qlearn.kernels.rules import row_value
from qlearn.kernels.schedule import ScheduleArgs
from qlearn.kernels.tiles import action_features
from qlearn.kernels.traces import (
    dutch_coefficient,
    trace_apply_decay,
    trace_clear,
    trace_mark,
)


class LinearParams(NamedTuple):
    """The hyperparameters as the kernels take them."""

    alpha: ScheduleArgs  # the step size of each weight (the book's alpha, e.g. 0.5/8)
    epsilon: ScheduleArgs
    gamma: float
    lam: float
    trace: int  # a Trace code
    watkins: bool  # Q(lambda)'s target and cut, else Sarsa(lambda)'s
    penalty_threshold: float


class LinearWork(NamedTuple):
    """A learner's scratch: the point and its features and values, now and next."""

    x: NDArray[np.float64]  # (D,)
    x_next: NDArray[np.float64]
    F: NDArray[np.int64]  # (A, T): F[a] the features of (x, a)
    F_next: NDArray[np.int64]
    q: NDArray[np.float64]  # (A,)
    q_next: NDArray[np.float64]
    key: NDArray[np.int64]  # (D + 2,): an IHT key
    ints: NDArray[np.int64]  # (1,)
    state: NDArray[np.float64]  # (4,): CartPole's float64 state
    allowed: NDArray[np.bool_]  # (A,): every action (the rules' units take a mask row)


def linear_work(D: int, A: int, tilings: int) -> LinearWork:
    """Scratch for points of D variables, A actions, T tilings.

    Examples
    --------
    >>> linear_work(2, 3, 8).F.shape
    (3, 8)
    """
    return LinearWork(
        np.zeros(D),
        np.zeros(D),
        np.zeros((A, tilings), np.int64),
        np.zeros((A, tilings), np.int64),
        np.zeros(A),
        np.zeros(A),
        np.zeros(D + 2, np.int64),
        np.zeros(1, np.int64),
        np.zeros(4),
        np.ones(A, np.bool_),
    )


@inline
def feature_values(w, F, q):  # type: ignore[no-untyped-def]
    """q[a] = sum of w over F[a], in tiling order (a feature -1, never numbered, adds
    nothing: its weight is 0)."""
    for a in range(F.shape[0]):
        total = 0.0
        for t in range(F.shape[1]):
            i = F[a, t]
            if i >= 0:
                total += w[i]
        q[a] = total


@inline
def highest(q):  # type: ignore[no-untyped-def]
    """max_a q[a]."""
    best = q[0]
    for a in range(1, q.shape[0]):
        best = max(best, q[a])
    return best


@inline
def choose_value(q, below, rng):  # type: ignore[no-untyped-def]
    """Epsilon-greedy over the values q with two draws u, v from the stream rng = (hi,
    lo, inc_hi, inc_lo) (as ``greedy.choose`` draws them): u < epsilon, the
    int(v A)-th action; else the int(v m)-th of the m tied for the best. Returns
    (action, hi, lo)."""
    hi, lo, inc_hi, inc_lo = rng
    hi, lo = advance(hi, lo, inc_hi, inc_lo)
    explore = top53(hi, lo) < below
    hi, lo = advance(hi, lo, inc_hi, inc_lo)
    A = q.shape[0]
    if explore:
        return int(as_double(hi, lo) * A), hi, lo
    best = highest(q)
    ties = 0
    for a in range(A):
        ties += q[a] == best
    n = int(as_double(hi, lo) * ties)
    for a in range(A):
        if q[a] == best:
            if n == 0:
                return a, hi, lo
            n -= 1
    return 0, hi, lo


@inline
def point_values(spec, iht, w, wk, x, readonly, F, q):  # type: ignore[no-untyped-def]
    """F[a] the features of (x, a) and q[a] their value, for every action (``readonly``:
    a tile the IHT has not numbered counts 0 and stays unnumbered)."""
    action_features(spec, iht, x, q.shape[0], wk.key, wk.ints, readonly, F)
    feature_values(w, F, q)


@inline
def learn(  # type: ignore[no-untyped-def]
    params, spec, iht, w, tr, wk, a, r, terminated, ended, alpha, below, rng
):
    """The step from (wk.x, a) with reward r to wk.x_next (``ended``: terminated or cut
    by the time limit); returns (A', hi, lo), the agent stream's state after (where
    the episode goes on, the next step's state and values are in wk.x, wk.F and wk.q)."""
    A = wk.q.shape[0]
    hi, lo, inc_hi, inc_lo = rng
    a_next = 0
    v_next = 0.0
    if not terminated:
        point_values(spec, iht, w, wk, wk.x_next, False, wk.F_next, wk.q_next)
        if not params.watkins:  # Sarsa(lambda) picks A' before the update, as the box
            a_next, hi, lo = choose_value(wk.q_next, below, (hi, lo, inc_hi, inc_lo))
        # v(S') by the table's own units (kernels.rules): Q-learning's or SARSA's
        rule = Rule.Q_LEARNING if params.watkins else Rule.SARSA
        best = highest(wk.q_next) if params.watkins else 0.0  # (SARSA reads no max)
        v_next, hi, lo = row_value(
            rule, wk.q_next, wk.q_next, wk.allowed, best, A, U(a_next), 0.0,
            (hi, lo, inc_hi, inc_lo),
        )  # fmt: skip
    delta = r + params.gamma * v_next - wk.q[a]
    coef = 1.0
    if params.trace == Trace.DUTCH:
        coef = dutch_coefficient(tr, wk.F[a], alpha)
    for t in range(wk.F.shape[1]):
        trace_mark(tr, wk.F[a, t], params.trace, coef)
    # w <- w + alpha delta z and z <- gamma lambda z in one pass (an ended episode's
    # trace is cut at the next start, so its decay changes nothing)
    trace_apply_decay(w, tr, alpha * delta, params.gamma * params.lam)
    if ended:
        return a_next, hi, lo
    feature_values(w, wk.F_next, wk.q_next)  # q(S', .) under the new weights
    if params.watkins:
        a_next, hi, lo = choose_value(wk.q_next, below, (hi, lo, inc_hi, inc_lo))
        if wk.q_next[a_next] != highest(wk.q_next):
            trace_clear(tr)  # an exploratory action: the greedy return ends here
    for a in range(A):  # (elementwise: a slice copy would allocate)
        wk.q[a] = wk.q_next[a]
        for t in range(wk.F.shape[1]):
            wk.F[a, t] = wk.F_next[a, t]
    for d in range(wk.x.shape[0]):
        wk.x[d] = wk.x_next[d]
    return a_next, hi, lo


@jit
def greedy_values(spec, iht, w, wk, x):  # type: ignore[no-untyped-def]
    """q(x, .) into wk.q, the IHT read only (an unseen tile's weight is 0)."""
    point_values(spec, iht, w, wk, x, True, wk.F, wk.q)


@jit
def value_grid(spec, iht, w, wk, xs, ys, out):  # type: ignore[no-untyped-def]
    """out[j, i] = max_a q((xs[i], ys[j]), a), the IHT read only."""
    for j in range(ys.shape[0]):
        for i in range(xs.shape[0]):
            wk.x[0], wk.x[1] = xs[i], ys[j]
            point_values(spec, iht, w, wk, wk.x, True, wk.F, wk.q)
            out[j, i] = highest(wk.q)


class LinearLearner(NamedTuple):
    """A linear learner's arrays as the engine takes them (its ``L``)."""

    params: LinearParams
    spec: Any  # the tile coder's (kernels.tiles)
    iht: Any
    w: Any
    trace: Any  # traces.SparseTrace
    work: LinearWork


@inline
def _prepare(L, A):  # type: ignore[no-untyped-def]
    pass


@inline
def _start(L, s):  # type: ignore[no-untyped-def]
    trace_clear(L.trace)
    point_values(L.spec, L.iht, L.w, L.work, L.work.x, False, L.work.F, L.work.q)


@inline
def _act(L, A, s, epsilon, below, rng):  # type: ignore[no-untyped-def]
    a, hi, lo = choose_value(L.work.q, below, rng)
    return U(a), hi, lo


@inline
def _step(L, A, t, s, a, r, s_next, terminated, ended, alpha, epsilon, below, rng):  # type: ignore[no-untyped-def]
    # (the stream in locals: kept in an array, read and written around each step, it
    # cost Sarsa(lambda) on Mountain Car 15%)
    a_next, hi, lo = learn(
        L.params, L.spec, L.iht, L.w, L.trace, L.work, np.int64(a), r, terminated, ended,
        alpha, below, rng,
    )  # fmt: skip
    return U(a_next), hi, lo


# The engine's learner over a classic world (kernels/classic.py), whose arrays are the
# learner's own: W = ClassicArrays(work.state, work.x, work.x_next, time limit).
LINEAR = LearnerUnits(_prepare, _start, _act, _step, True)
