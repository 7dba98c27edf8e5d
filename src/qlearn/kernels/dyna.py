"""Dyna (Sutton and Barto, 2nd edition, chapter 8): Q-learning that learns a model of
what it has seen and makes more updates from it after every real step.

The learned model lives in preallocated arrays (``LearnedModel``): per (s, a) the
distinct outcomes seen (s', r, terminated) with their counts, the time it was last
tried, the states acted from in the order they were first seen and, per state,
its actions open to planning, each state's predecessors (the (s, a) seen leading
to it) and the priority queue of prioritized sweeping. Nothing is allocated per
step, so the kernel and the plain-Python loop (which calls ``dyna_step``, the
same compiled update) give the same numbers.

The three planners (``Planner``), after each real step (s, a, r, s')::

    Dyna-Q         Q(s, a) <- Q(s, a) + alpha [r + gamma max_a' Q(s', a') - Q(s, a)];
                   Model(s, a) <- (s', r); then n times: a previously seen state
                   uniformly, one of its tried actions uniformly, (s', r) from the
                   model (drawn by the counts where it had several outcomes), and
                   the same update from it (the book's boxed Tabular Dyna-Q).
    Dyna-Q+        the same, planning with r + kappa sqrt(tau), tau the real steps
                   since (s, a) was last tried; the untried actions of a seen state
                   plan as staying put with reward 0 (the book's footnote).
    Prioritized    no update from the real step itself: P = |r + gamma max Q(s') -
    sweeping       Q(s, a)| queues (s, a) where P > theta; then up to n times the
                   first in the queue is updated from the model and its
                   predecessors are queued by their own |error| (the book's box).
                   A stochastic model's update is the expected one over its counts.

Every update is the Q-learning unit's (``rules.learn`` and ``rules.move_toward``):
one definition of the rule.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from qlearn.kernels.codes import Rule
from qlearn.kernels.engine import LearnerUnits
from qlearn.kernels.greedy import choose, refresh_all
from qlearn.kernels.jit import U, inline, jit
from qlearn.kernels.pcg import advance, as_double
from qlearn.kernels.rules import bootstrap, learn, move_toward
from qlearn.kernels.schedule import ScheduleArgs


class Planner(IntEnum):
    """What a Dyna agent does after each real step."""

    DYNA_Q = 0
    DYNA_Q_PLUS = 1
    PRIORITIZED_SWEEPING = 2


# counters: the model's running counts, one int64 each
N_SEEN, N_EDGES, HEAP_SIZE, PUSHES, NOW, UPDATES = range(6)
# observe's answers: recorded, or which array is full (nothing changed: grow it, retry)
RECORDED, OUTCOMES_FULL, EDGES_FULL = 0, 1, 2


class LearnedModel(NamedTuple):
    """What a Dyna agent has learned of its world, as arrays (rows ``sa = s * A + a``).

    K outcomes an (s, a) and E predecessor links fit; ``observe`` says when one
    more would not (the plain-Python loop grows them, ``grown``)."""

    next_state: NDArray[np.int64]  # (S*A, K): the distinct outcomes, first seen first
    reward: NDArray[np.float64]  # (S*A, K)
    terminated: NDArray[np.bool_]  # (S*A, K)
    counts: NDArray[np.int64]  # (S*A, K): how often each was seen
    n_outcomes: NDArray[np.int64]  # (S*A,): 0 where (s, a) was never tried
    last_tried: NDArray[np.int64]  # (S*A,): the real step (NOW) it was last tried at
    listed: NDArray[np.bool_]  # (S*A,): open to planning (in its state's actions)
    seen: NDArray[np.int64]  # (S,): the states acted from, first seen first
    seen_at: NDArray[np.int64]  # (S,): where s is in ``seen``, -1 if not
    actions: NDArray[np.int64]  # (S, A): each seen state's actions open to planning
    n_listed: NDArray[np.int64]  # (S,)
    starts: NDArray[np.int64]  # (S,): how often each state started an episode
    pred_head: NDArray[np.int64]  # (S,): s''s first predecessor link, -1 if none
    pred_next: NDArray[np.int64]  # (E,): the next link of the same s', -1 at the end
    pred_sa: NDArray[np.int64]  # (E,): the (s, a) of the link
    heap: NDArray[np.int64]  # (S*A,): prioritized sweeping's queue, a binary heap of sa
    heap_pos: NDArray[np.int64]  # (S*A,): where sa is in the heap, -1 if not
    priority: NDArray[np.float64]  # (S*A,): sa's priority while queued
    pushed: NDArray[np.int64]  # (S*A,): when sa was queued (ties: first queued first)
    counters: NDArray[np.int64]  # (6,): N_SEEN, N_EDGES, HEAP_SIZE, PUSHES, NOW, UPDATES


def learned_model(S: int, A: int, K: int = 1, E: int | None = None) -> LearnedModel:
    """An empty model of S states x A actions, room for K outcomes an (s, a) and E
    predecessor links (default S * A * K).

    Examples
    --------
    >>> m = learned_model(3, 2)
    >>> m.next_state.shape, m.pred_sa.shape, int(m.counters[NOW])
    ((6, 1), (6,), 0)
    """
    SA = S * A
    E = SA * K if E is None else E

    def minus_one(*shape: int) -> NDArray[np.int64]:
        return np.full(shape, -1, np.int64)

    return LearnedModel(
        np.zeros((SA, K), np.int64),
        np.zeros((SA, K)),
        np.zeros((SA, K), bool),
        np.zeros((SA, K), np.int64),
        np.zeros(SA, np.int64),
        np.zeros(SA, np.int64),
        np.zeros(SA, bool),
        np.zeros(S, np.int64),
        minus_one(S),
        np.zeros((S, A), np.int64),
        np.zeros(S, np.int64),
        np.zeros(S, np.int64),
        minus_one(S),
        minus_one(E),
        np.zeros(E, np.int64),
        np.zeros(SA, np.int64),
        minus_one(SA),
        np.zeros(SA),
        np.zeros(SA, np.int64),
        np.zeros(6, np.int64),
    )


def grown(m: LearnedModel, outcomes: bool) -> LearnedModel:
    """``m`` with twice the room for outcomes (``outcomes``) or for predecessor links.

    Examples
    --------
    >>> grown(learned_model(3, 2), True).counts.shape
    (6, 2)
    """
    if outcomes:
        K = m.counts.shape[1]

        def wider(a: NDArray[Any]) -> NDArray[Any]:
            out = np.zeros((a.shape[0], 2 * K), a.dtype)
            out[:, :K] = a
            return out

        return m._replace(
            next_state=wider(m.next_state),
            reward=wider(m.reward),
            terminated=wider(m.terminated),
            counts=wider(m.counts),
        )
    E = len(m.pred_sa)
    more = max(E, 16)
    return m._replace(
        pred_next=np.concatenate([m.pred_next, np.full(more, -1, np.int64)]),
        pred_sa=np.concatenate([m.pred_sa, np.zeros(more, np.int64)]),
    )


class DynaParams(NamedTuple):
    """A Dyna agent's settings as the kernels take them."""

    planner: int  # a Planner
    planning_steps: int
    kappa: float  # Dyna-Q+'s bonus weight
    theta: float  # prioritized sweeping's threshold
    last_only: bool  # the model keeps each (s, a)'s latest outcome only (the book's)
    gamma: float
    penalty_threshold: float


class DynaRates(NamedTuple):
    """The engine's reading of a Dyna learner (its ``L[0]``), apart from ``DynaParams``:
    in them, passed to the planners' call at each real step, the two schedules cost
    Dyna-Q 12% of its updates a second."""

    alpha: ScheduleArgs
    epsilon: ScheduleArgs
    penalty_threshold: float


# ------------------------------------------------------------------ the model
@inline
def _outcome_slot(m, sa, s_next, r, terminated):  # type: ignore[no-untyped-def]
    """Which of sa's recorded outcomes is (s', r, terminated), -1 if none."""
    for j in range(m.n_outcomes[sa]):
        if (
            m.next_state[sa, j] == s_next
            and m.reward[sa, j] == r
            and m.terminated[sa, j] == terminated
        ):
            return j
    return -1


@inline
def _has_link(m, sa, s_next):  # type: ignore[no-untyped-def]
    e = m.pred_head[s_next]
    while e >= 0:
        if m.pred_sa[e] == sa:
            return True
        e = m.pred_next[e]
    return False


@inline
def observe(m, A, allowed, s, a, r, s_next, terminated, plus, last_only):  # type: ignore[no-untyped-def]
    """Record the real step (s, a, r, s', terminated) in the model, one more real step
    on its clock (NOW). ``plus``: a state seen for the first time lists all its allowed
    actions for planning (Dyna-Q+), else only those tried. ``last_only``: the outcome
    replaces what (s, a) had (the book's model of a deterministic world); else it is
    counted beside the others. Returns RECORDED, or OUTCOMES_FULL / EDGES_FULL with
    nothing changed where the arrays have no room."""
    c = m.counters
    sa = s * A + a
    j = _outcome_slot(m, sa, s_next, r, terminated)
    new_slot = j < 0 and not last_only and m.n_outcomes[sa] == m.counts.shape[1]
    if new_slot:
        return OUTCOMES_FULL
    new_link = not _has_link(m, sa, s_next)
    if new_link and c[N_EDGES] == m.pred_sa.shape[0]:
        return EDGES_FULL
    c[NOW] += 1
    if m.seen_at[s] < 0:
        m.seen_at[s] = c[N_SEEN]
        m.seen[c[N_SEEN]] = s
        c[N_SEEN] += 1
        if plus:
            for b in range(A):
                if allowed[s * A + b]:
                    m.actions[s, m.n_listed[s]] = b
                    m.n_listed[s] += 1
                    m.listed[s * A + b] = True
    if not m.listed[sa]:
        m.actions[s, m.n_listed[s]] = a
        m.n_listed[s] += 1
        m.listed[sa] = True
    if last_only:
        j = 0
        m.n_outcomes[sa] = 1
        m.counts[sa, 0] = 0
    elif j < 0:
        j = m.n_outcomes[sa]
        m.n_outcomes[sa] += 1
    m.next_state[sa, j] = s_next
    m.reward[sa, j] = r
    m.terminated[sa, j] = terminated
    m.counts[sa, j] += 1
    m.last_tried[sa] = c[NOW]
    if new_link:
        e = c[N_EDGES]
        m.pred_sa[e] = sa
        m.pred_next[e] = m.pred_head[s_next]
        m.pred_head[s_next] = e
        c[N_EDGES] += 1
    return RECORDED


@inline
def _modelled(m, sa, s, u):  # type: ignore[no-untyped-def]
    """An outcome of sa from the model, by its counts (``u`` ~ U[0, 1), read only
    where it has several): (s', r, terminated); an untried action stays put, reward 0."""
    n = m.n_outcomes[sa]
    if n == 0:
        return s, 0.0, False
    j = 0
    if n > 1:
        total = 0
        for i in range(n):
            total += m.counts[sa, i]
        left = int(u * total)
        while left >= m.counts[sa, j]:
            left -= m.counts[sa, j]
            j += 1
    return m.next_state[sa, j], m.reward[sa, j], m.terminated[sa, j]


@inline
def _v(Q, cache, A, allowed, s, epsilon, rng):  # type: ignore[no-untyped-def]
    """v(s) by the Q-learning unit (``rules.bootstrap``): max_a Q(s, a)."""
    v, _, _ = bootstrap(
        Rule.Q_LEARNING, Q, 0, U(s) * U(A), U(A), allowed, cache[s], U(0), epsilon, rng
    )
    return v


@inline
def _expected_target(m, sa, s, Q, cache, A, allowed, gamma, epsilon, rng):  # type: ignore[no-untyped-def]
    """sum over sa's outcomes, by their counts, of r + gamma v(s') (v the Q-learning
    unit's, 0 where s' terminates): the expected update's target (one outcome: the
    sample's, bit for bit; never tried: staying put with reward 0)."""
    n = m.n_outcomes[sa]
    if n == 0:
        return gamma * _v(Q, cache, A, allowed, s, epsilon, rng)
    total = 0.0
    target = 0.0
    for j in range(n):
        v = 0.0
        if not m.terminated[sa, j]:
            v = _v(Q, cache, A, allowed, m.next_state[sa, j], epsilon, rng)
        if n == 1:
            return m.reward[sa, j] + gamma * v
        w = float(m.counts[sa, j])
        target += w * (m.reward[sa, j] + gamma * v)
        total += w
    return target / total


# ------------------------------------------------------- the priority queue
@inline
def _before(m, i, j):  # type: ignore[no-untyped-def]
    """Heap entry i comes out before entry j: higher priority, else queued first."""
    a, b = m.heap[i], m.heap[j]
    pa, pb = m.priority[a], m.priority[b]
    return pa > pb or (pa == pb and m.pushed[a] < m.pushed[b])


@inline
def _swap(m, i, j):  # type: ignore[no-untyped-def]
    a, b = m.heap[i], m.heap[j]
    m.heap[i], m.heap[j] = b, a
    m.heap_pos[b], m.heap_pos[a] = i, j


@inline
def _sift(m, i):  # type: ignore[no-untyped-def]
    """Restore the heap's order around entry i (up, then down)."""
    while i > 0 and _before(m, i, (i - 1) // 2):
        _swap(m, i, (i - 1) // 2)
        i = (i - 1) // 2
    n = m.counters[HEAP_SIZE]
    while True:
        best, left = i, 2 * i + 1
        if left < n and _before(m, left, best):
            best = left
        if left + 1 < n and _before(m, left + 1, best):
            best = left + 1
        if best == i:
            return
        _swap(m, i, best)
        i = best


@inline
def push(m, sa, p):  # type: ignore[no-untyped-def]
    """Queue sa with priority p; one already queued takes the new priority and its
    place in line (the companion code's queue, chapter08/maze.py, does the same)."""
    c = m.counters
    m.priority[sa] = p
    m.pushed[sa] = c[PUSHES]
    c[PUSHES] += 1
    i = m.heap_pos[sa]
    if i < 0:
        i = c[HEAP_SIZE]
        m.heap[i] = sa
        m.heap_pos[sa] = i
        c[HEAP_SIZE] += 1
    _sift(m, i)


@inline
def pop(m):  # type: ignore[no-untyped-def]
    """The first (s, a) in the queue, taken out."""
    c = m.counters
    sa = m.heap[0]
    c[HEAP_SIZE] -= 1
    last = c[HEAP_SIZE]
    if last > 0:
        _swap(m, 0, last)
    m.heap_pos[sa] = -1
    if last > 0:
        _sift(m, 0)
    return sa


# ------------------------------------------------------------------ planning
@inline
def _sweep(m, p, Q, cache, A, allowed, alpha, epsilon, rng):  # type: ignore[no-untyped-def]
    """Prioritized sweeping's planning: up to n updates, the queue's first each time,
    its predecessors queued by their own error. Draws nothing."""
    done = 0
    while done < p.planning_steps and m.counters[HEAP_SIZE] > 0:
        sa = pop(m)
        s, a = sa // A, sa % A
        target = _expected_target(m, sa, s, Q, cache, A, allowed, p.gamma, epsilon, rng)
        move_toward(Q, cache, U(A), allowed, U(s), U(a), 0, False, alpha, target)
        e = m.pred_head[s]
        while e >= 0:
            sb = m.pred_sa[e]
            target = _expected_target(m, sb, sb // A, Q, cache, A, allowed, p.gamma, epsilon, rng)
            error = abs(target - Q[0, sb])
            if error > p.theta:
                push(m, sb, error)
            e = m.pred_next[e]
        done += 1
    m.counters[UPDATES] += done


# Inlined: as a call of its own from the engine's loop, Dyna-Q ran 3 to 5% slower.
@inline
def _replay(m, p, Q, cache, A, allowed, alpha, epsilon, rng):  # type: ignore[no-untyped-def]
    """Dyna-Q's (and Dyna-Q+'s) planning: n updates from uniformly drawn seen states
    and their listed actions, two draws each (three where the outcome is drawn);
    returns the stream's (hi, lo)."""
    hi, lo, inc_hi, inc_lo = rng
    plus = p.planner == Planner.DYNA_Q_PLUS
    now = m.counters[NOW]
    for _ in range(p.planning_steps):
        hi, lo = advance(hi, lo, inc_hi, inc_lo)
        s = m.seen[int(as_double(hi, lo) * m.counters[N_SEEN])]
        hi, lo = advance(hi, lo, inc_hi, inc_lo)
        a = m.actions[s, int(as_double(hi, lo) * m.n_listed[s])]
        sa = s * A + a
        u = 0.0
        if m.n_outcomes[sa] > 1:
            hi, lo = advance(hi, lo, inc_hi, inc_lo)
            u = as_double(hi, lo)
        s_next, r, terminated = _modelled(m, sa, s, u)
        if plus:
            r += p.kappa * math.sqrt(now - m.last_tried[sa])
        hi, lo = learn(
            Rule.Q_LEARNING, Q, cache, U(A), allowed, U(s), U(a), r, U(s_next), U(0),
            terminated, p.gamma, alpha, epsilon, (hi, lo, inc_hi, inc_lo),
        )  # fmt: skip
    m.counters[UPDATES] += p.planning_steps
    return hi, lo


@inline
def dyna_update(m, p, Q, cache, A, allowed, s, a, r, s_next, terminated, alpha, epsilon, rng):  # type: ignore[no-untyped-def]
    """Everything a Dyna agent does after the real step (s, a, r, s'): the model's
    record, the direct update (not prioritized sweeping's), the planning. Returns
    (status, hi, lo): ``observe``'s status (where not RECORDED nothing was done) and
    the agent stream's state."""
    hi, lo = rng[0], rng[1]
    plus = p.planner == Planner.DYNA_Q_PLUS
    status = observe(m, A, allowed, s, a, r, s_next, terminated, plus, p.last_only)
    if status != RECORDED:
        return status, hi, lo
    if p.planner == Planner.PRIORITIZED_SWEEPING:
        v = 0.0
        if not terminated:
            v = _v(Q, cache, A, allowed, s_next, epsilon, rng)
        error = abs(r + p.gamma * v - Q[0, s * A + a])
        if error > p.theta:
            push(m, s * A + a, error)
        _sweep(m, p, Q, cache, A, allowed, alpha, epsilon, rng)
        return status, hi, lo
    hi, lo = learn(
        Rule.Q_LEARNING, Q, cache, U(A), allowed, U(s), U(a), r, U(s_next), U(0), terminated,
        p.gamma, alpha, epsilon, rng,
    )  # fmt: skip
    m.counters[UPDATES] += 1
    hi, lo = _replay(m, p, Q, cache, A, allowed, alpha, epsilon, (hi, lo, rng[2], rng[3]))
    return status, hi, lo


# ---------------------------------------------------------------- the learner
class DynaLearner(NamedTuple):
    """A Dyna learner's arrays as the engine takes them (its ``L``)."""

    rates: DynaRates
    params: DynaParams
    model: LearnedModel
    Q: Any  # (1, S*A)
    cache: Any
    allowed: Any


@inline
def _prepare(L, A):  # type: ignore[no-untyped-def]
    refresh_all(L.Q, A, L.allowed, False, L.cache)


@inline
def _start(L, s):  # type: ignore[no-untyped-def]
    L.model.starts[s] += 1


@inline
def _act(L, A, s, epsilon, below, rng):  # type: ignore[no-untyped-def]
    return choose(L.Q, s, A, L.allowed, False, below, rng, L.cache)


@inline
def _step(L, A, t, s, a, r, s_next, terminated, ended, alpha, epsilon, below, rng):  # type: ignore[no-untyped-def]
    status, hi, lo = dyna_update(
        L.model, L.params, L.Q, L.cache, np.int64(A), L.allowed, np.int64(s), np.int64(a), r,
        np.int64(s_next), terminated, alpha, epsilon, rng,
    )  # fmt: skip
    if status != RECORDED:
        raise ValueError("the learned model's arrays are full")
    return U(0), hi, lo


# The engine's learner: the real step is the TD learner's (the same choice, the same
# draws from both streams), everything after it ``dyna_update``: with no planning
# steps Dyna-Q is Q-learning bit for bit. Its world switches on the model's clock
# (NOW): the caller gives the steps left until the change.
DYNA = LearnerUnits(_prepare, _start, _act, _step, picks_in_step=False, budgeted=True)


@jit
def dyna_step(m, p, Q, cache, A, allowed, s, a, r, s_next, terminated, alpha, epsilon, agent_st):  # type: ignore[no-untyped-def]
    """``dyna_update`` of one real step for the plain-Python loop, the agent stream's
    state read from and written back to its array; returns observe's status."""
    rng = (agent_st[0], agent_st[1], agent_st[2], agent_st[3])
    status, agent_st[0], agent_st[1] = dyna_update(
        m, p, Q, cache, np.int64(A), allowed, np.int64(s), np.int64(a), r, np.int64(s_next),
        terminated, alpha, epsilon, rng,
    )  # fmt: skip
    return status
