"""The temporal-difference episode loop, one for every TD rule.

Private nopython kernels over plain arrays. The model arrays come flat: row
``sa = s * A + a`` of ``prob``, ``next_state``, ``reward`` and ``terminated``
(shape (S*A, K)) is what FiniteMDP holds at [s, a]; ``allowed`` has shape (S*A,)
and Q has shape (tables, S*A). Indices are unsigned, so numba emits no
negative-index fix-up on each access (see ``flat_model``).

Randomness comes from two explicit PCG64 streams, passed as state arrays
(``kernels.pcg``): ``env_st`` samples the MDP exactly as Gymnasium's
``categorical_sample`` does (one ``random()`` per reset and per step),
``agent_st`` drives exploration and tie-breaking. The kernels release the GIL,
so independent runs go in parallel on threads.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from qlearn.kernels.jit import inline, jit
from qlearn.kernels.pcg import _output, _random, _step

RULE_Q = 0
RULE_SARSA = 1
RULE_EXPECTED_SARSA = 2
RULE_DOUBLE_Q = 3

SCHEDULE_CONSTANT = 0
SCHEDULE_LINEAR = 1
SCHEDULE_EXPONENTIAL = 2

_U = np.uint64  # index type: unsigned, so no wrap-around code on each access


@jit
def _schedule(kind, start, end, param, i):  # type: ignore[no-untyped-def]
    """The value of a schedule at episode ``i``."""
    if kind == SCHEDULE_LINEAR:  # param: episodes to go from start to end
        if i >= param:
            return end
        return start + (end - start) * (i / param)
    if kind == SCHEDULE_EXPONENTIAL:  # param: factor per episode, clipped at end
        v = start * param ** float(i)  # pow(), as Python computes it
        if start >= end:
            return max(v, end)
        return min(v, end)
    return start


def flat_model(mdp: Any) -> tuple[Any, Any, Any, Any, Any]:
    """The FiniteMDP's arrays as the kernels take them: views with one row per (s, a).

    Example:
        >>> from qlearn import FiniteMDP
        >>> prob, next_state, reward, terminated, allowed = flat_model(
        ...     FiniteMDP.from_gymnasium("taxi")
        ... )
        >>> prob.shape, allowed.shape
        ((3000, 1), (3000,))
    """
    SA = mdp.n_states * mdp.n_actions
    return (
        np.ascontiguousarray(mdp.prob).reshape(SA, -1),
        np.ascontiguousarray(mdp.next_state).reshape(SA, -1),
        np.ascontiguousarray(mdp.reward).reshape(SA, -1),
        np.ascontiguousarray(mdp.terminated).reshape(SA, -1),
        np.ascontiguousarray(mdp.allowed).reshape(SA),
    )


@inline
def _sample(prob, sa, u):  # type: ignore[no-untyped-def]
    """First k whose cumulative prob[sa, :k+1] exceeds ``u`` (Gymnasium's rule)."""
    c = 0.0
    for k in range(prob.shape[1]):
        c += prob[sa, _U(k)]
        if c > u:
            return _U(k)
    return _U(0)


@jit
def _sample_cdf(cdf, u):  # type: ignore[no-untyped-def]
    """``_sample`` on a precomputed ``np.cumsum(p)``: binary search, same answer."""
    if not u < cdf[-1]:
        return 0
    lo = 0
    hi = cdf.shape[0] - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if cdf[mid] > u:
            hi = mid
        else:
            lo = mid + 1
    return lo


@inline
def _value(Q, i, double):  # type: ignore[no-untyped-def]
    """The value the agent acts on: Q[0, i], or Q_A + Q_B for Double Q (same argmax
    as their mean)."""
    if double:
        return Q[0, i] + Q[1, i]
    return Q[0, i]


@inline
def _scan(Q, base, A, allowed, double):  # type: ignore[no-untyped-def]
    """One pass over the allowed actions of the state whose row starts at ``base``:
    (best value, how many tie for it, the first of them, how many are allowed)."""
    best = -np.inf
    ties = 0
    first = _U(0)
    n_allowed = 0
    for b in range(A):
        i = base + _U(b)
        if allowed[i]:
            n_allowed += 1
            q = _value(Q, i, double)
            if q > best:
                best = q
                first = _U(b)
                ties = 1
            elif q == best:
                ties += 1
    return best, ties, first, n_allowed


@inline
def _nth_allowed(allowed, base, A, n):  # type: ignore[no-untyped-def]
    """The n-th (from 0) allowed action of the state whose row starts at ``base``."""
    for b in range(A):
        if allowed[base + _U(b)]:
            if n == 0:
                return _U(b)
            n -= 1
    return _U(0)


@inline
def _nth_best(Q, base, A, allowed, double, best, n):  # type: ignore[no-untyped-def]
    """The n-th (from 0) allowed action whose value equals ``best``."""
    for b in range(A):
        i = base + _U(b)
        if allowed[i] and _value(Q, i, double) == best:
            if n == 0:
                return _U(b)
            n -= 1
    return _U(0)


@inline
def _choose(Q, base, A, allowed, double, epsilon, u, st, scan):  # type: ignore[no-untyped-def]
    """Epsilon-greedy on a ``_scan`` of the state, given the first draw ``u``; the
    second draw is already stepped in ``st`` and turned into a number only if used.

    u < epsilon: the int(v * n)-th of the n allowed actions (exploration);
    otherwise the int(v * m)-th of the m allowed actions that tie for the best
    value (greedy, ties broken uniformly at random).
    """
    best, ties, first, n_allowed = scan
    if u < epsilon:
        return _nth_allowed(allowed, base, A, int(_output(st) * n_allowed))
    if ties == 1:
        return first
    return _nth_best(Q, base, A, allowed, double, best, int(_output(st) * ties))


@jit
def _epsilon_greedy(Q, s, A, allowed, epsilon, st):  # type: ignore[no-untyped-def]
    """The epsilon-greedy action in state s of A actions, taking two draws from ``st``.

    Q has shape (tables, S*A) and allowed (S*A,), as in the kernels.
    """
    base = _U(s) * _U(A)
    double = Q.shape[0] == 2
    u = _random(st)
    _step(st)
    scan = _scan(Q, base, _U(A), allowed, double)
    return _choose(Q, base, _U(A), allowed, double, epsilon, u, st, scan)


@inline
def _random_allowed(allowed, base, A, v):  # type: ignore[no-untyped-def]
    """The int(v * n)-th of the n allowed actions: uniform for v ~ U[0, 1)."""
    n = 0
    for b in range(A):
        n += allowed[base + _U(b)]
    return _nth_allowed(allowed, base, A, int(v * n))


@inline
def _first_argmax(Q, t, base, A, allowed):  # type: ignore[no-untyped-def]
    """The first allowed action with the highest Q[t, base + a]."""
    best = -np.inf
    arg = _U(0)
    for b in range(A):
        i = base + _U(b)
        if allowed[i] and Q[t, i] > best:
            best = Q[t, i]
            arg = _U(b)
    return arg


@inline
def _allowed_sum(Q, base, A, allowed):  # type: ignore[no-untyped-def]
    """The sum of Q[0, base + a] over the allowed a, in order."""
    total = 0.0
    for b in range(A):
        i = base + _U(b)
        if allowed[i]:
            total += Q[0, i]
    return total


@inline
def _refresh(Q, s, A, allowed, double, best, counts):  # type: ignore[no-untyped-def]
    """Scan state s into the cache: best[s]; counts[s] = (ties, first, n_allowed)."""
    b, ties, first, n_allowed = _scan(Q, s * A, A, allowed, double)
    best[s] = b
    counts[s, 0] = ties
    counts[s, 1] = first
    counts[s, 2] = n_allowed


@inline
def _cached(best, counts, s):  # type: ignore[no-untyped-def]
    """The cached ``_scan`` of state s."""
    return best[s], counts[s, 0], _U(counts[s, 1]), counts[s, 2]


@inline
def _recache(Q, s, a, old, new, A, allowed, double, best, counts):  # type: ignore[no-untyped-def]
    """Keep state s's cache true after its action a's value went from old to new:
    an O(1) change, except when one of the best actions lost value (then a rescan)."""
    b = best[s]
    if new > b:
        best[s] = new
        counts[s, 0] = 1
        counts[s, 1] = a
    elif new == b:
        if old != b:  # a joins the tie
            counts[s, 0] += 1
            if a < _U(counts[s, 1]):
                counts[s, 1] = a
    elif old == b:
        _refresh(Q, s, A, allowed, double, best, counts)


def _make_train(rule: int):  # type: ignore[no-untyped-def]
    """The episode loop compiled for one TD rule: ``rule`` is a constant inside, so
    each of the four kernels keeps only its own branches."""
    double = rule == RULE_DOUBLE_Q

    @jit
    def train(  # type: ignore[no-untyped-def]
        prob,
        next_state,
        reward,
        terminated,
        allowed,
        n_actions,
        initial_cdf,
        max_steps,
        Q,
        alpha_schedule,
        epsilon_schedule,
        gamma,
        first_episode,
        penalty_threshold,
        env_st,
        agent_st,
        returns,
        lengths,
        penalties,
        best,
        counts,
    ):
        """Run ``len(returns)`` episodes of TD learning on the MDP, updating Q in place.

        Model arrays flat as ``flat_model`` gives them; Q has shape (1, S*A), or
        (2, S*A) for Double Q-learning. ``max_steps`` <= 0 means no truncation.
        Schedules are (kind, start, end, param) arrays evaluated at the global
        episode index ``first_episode + i``. Returns the total steps.

        The update, with the target the rule decides (no bootstrap on
        termination, bootstrap on truncation):
            Q-learning      r + gamma max_a' Q(s', a')
            SARSA           r + gamma Q(s', a'), a' the next action taken
            Expected SARSA  r + gamma sum_a' pi(a'|s') Q(s', a')
            Double Q        r + gamma Q_B(s', argmax_a' Q_A(s', a')), A a coin flip
            Q(s, a) <- Q(s, a) + alpha [target - Q(s, a)]
        Agent draws per step: two for the epsilon-greedy choice (the second is
        turned into a number only when it is used), one more for Double Q's
        coin; the environment draws one per reset and one per step (a
        deterministic step only advances the stream).

        ``best`` (S,) and ``counts`` (S, 3) are scratch space for a cache of every
        state's scan (the best value the agent acts on, its ties, the first of
        them, the allowed actions), kept true through each update, so a step
        reads s' in O(1) instead of scanning it: the same numbers, faster.
        """
        A = _U(n_actions)
        for x in range(best.shape[0]):
            _refresh(Q, _U(x), A, allowed, double, best, counts)
        total = 0
        for i in range(returns.shape[0]):
            e = first_episode + i
            alpha = _schedule(
                int(alpha_schedule[0]), alpha_schedule[1], alpha_schedule[2], alpha_schedule[3], e
            )
            epsilon = _schedule(
                int(epsilon_schedule[0]),
                epsilon_schedule[1],
                epsilon_schedule[2],
                epsilon_schedule[3],
                e,
            )
            s = _U(_sample_cdf(initial_cdf, _random(env_st)))
            base = s * A
            u = _random(agent_st)
            _step(agent_st)
            a = _choose(Q, base, A, allowed, double, epsilon, u, agent_st, _cached(best, counts, s))
            G = 0.0
            n_penalties = 0
            t = 0
            while True:
                sa = base + a
                if prob[sa, 0] == 1.0:  # deterministic: the draw cannot matter, only advance
                    _step(env_st)
                    k = _U(0)
                else:
                    k = _sample(prob, sa, _random(env_st))
                s_next = _U(next_state[sa, k])
                r = reward[sa, k]
                term = terminated[sa, k]
                t += 1
                trunc = max_steps > 0 and t >= max_steps
                base_next = s_next * A
                scan = _cached(best, counts, s_next)
                a_next = _U(0)
                if rule == RULE_SARSA and not term:  # SARSA picks A' before the update
                    u = _random(agent_st)
                    _step(agent_st)
                    a_next = _choose(Q, base_next, A, allowed, double, epsilon, u, agent_st, scan)
                table = 0
                if double:
                    table = 0 if _random(agent_st) < 0.5 else 1
                target = r
                if not term:
                    if rule == RULE_Q:
                        target += gamma * scan[0]
                    elif rule == RULE_SARSA:
                        target += gamma * Q[0, base_next + a_next]
                    elif rule == RULE_EXPECTED_SARSA:  # eps spread evenly, 1 - eps on the best
                        mean = _allowed_sum(Q, base_next, A, allowed) / scan[3]
                        target += gamma * (epsilon * mean + (1.0 - epsilon) * scan[0])
                    else:
                        a_star = _first_argmax(Q, table, base_next, A, allowed)
                        target += gamma * Q[1 - table, base_next + a_star]
                old = _value(Q, sa, double)
                Q[table, sa] += alpha * (target - Q[table, sa])
                _recache(Q, s, a, old, _value(Q, sa, double), A, allowed, double, best, counts)
                G += r
                if r <= penalty_threshold:
                    n_penalties += 1
                if term or trunc:
                    break
                if rule == RULE_SARSA:
                    a = a_next
                else:  # the cache already holds the update, also when s' = s
                    u = _random(agent_st)
                    _step(agent_st)
                    scan = _cached(best, counts, s_next)
                    a = _choose(Q, base_next, A, allowed, double, epsilon, u, agent_st, scan)
                s = s_next
                base = base_next
            returns[i] = G
            lengths[i] = t
            penalties[i] = n_penalties
            total += t
        return total

    return train


# One kernel per rule, indexed by RULE_*; each is compiled on first use and cached.
_TRAIN = tuple(
    _make_train(rule) for rule in (RULE_Q, RULE_SARSA, RULE_EXPECTED_SARSA, RULE_DOUBLE_Q)
)
