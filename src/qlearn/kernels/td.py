"""The temporal-difference episode loop, one for every TD rule.

Private nopython kernels over plain arrays. Randomness comes from explicit
``numpy.random.Generator`` objects: ``env_rng`` samples the MDP exactly as
Gymnasium's ``categorical_sample`` does (one ``random()`` per reset and per
step), ``agent_rng`` drives exploration and tie-breaking. The kernels release
the GIL, so independent runs go in parallel on threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit

RULE_Q = 0
RULE_SARSA = 1
RULE_EXPECTED_SARSA = 2
RULE_DOUBLE_Q = 3

SCHEDULE_CONSTANT = 0
SCHEDULE_LINEAR = 1
SCHEDULE_EXPONENTIAL = 2

# On-disk cache (a second process does not compile), GIL released (threads run
# in parallel), numpy error model (no division checks that would block inlining).
_jit = njit(cache=True, nogil=True, error_model="numpy")


@_jit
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


@_jit
def _sample(p, u):  # type: ignore[no-untyped-def]
    """First index whose cumulative probability exceeds ``u`` (Gymnasium's rule)."""
    c = 0.0
    for k in range(p.shape[0]):
        c += p[k]
        if c > u:
            return k
    return 0


@_jit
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


@_jit
def _max_allowed(q, allowed):  # type: ignore[no-untyped-def]
    best = -np.inf
    for a in range(q.shape[0]):
        if allowed[a] and q[a] > best:
            best = q[a]
    return best


@_jit
def _first_argmax(q, allowed):  # type: ignore[no-untyped-def]
    best = -np.inf
    arg = -1
    for a in range(q.shape[0]):
        if allowed[a] and q[a] > best:
            best = q[a]
            arg = a
    return arg


@_jit
def _random_allowed(allowed, v):  # type: ignore[no-untyped-def]
    """The int(v * n)-th of the n allowed actions: uniform for v ~ U[0, 1)."""
    n = 0
    for a in range(allowed.shape[0]):
        n += allowed[a]
    pick = int(v * n)
    for a in range(allowed.shape[0]):
        if allowed[a]:
            if pick == 0:
                return a
            pick -= 1
    return -1


@_jit
def _epsilon_greedy(q, allowed, epsilon, u, v):  # type: ignore[no-untyped-def]
    """The epsilon-greedy action, a pure function of two uniform draws u and v.

    u < epsilon: a random allowed action picked by v (exploration); otherwise
    the int(v * m)-th of the m allowed actions that tie for the highest q
    (greedy, ties broken uniformly at random).
    """
    if u < epsilon:  # written out, not a call to _random_allowed: this keeps it inlined
        n = 0
        for a in range(allowed.shape[0]):
            n += allowed[a]
        pick = int(v * n)
        for a in range(allowed.shape[0]):
            if allowed[a]:
                if pick == 0:
                    return a
                pick -= 1
    best = -np.inf
    arg = -1
    ties = 0
    for a in range(q.shape[0]):
        if allowed[a]:
            if q[a] > best:
                best = q[a]
                arg = a
                ties = 1
            elif q[a] == best:
                ties += 1
    if ties == 1:
        return arg
    pick = int(v * ties)
    for a in range(q.shape[0]):
        if allowed[a] and q[a] == best:
            if pick == 0:
                return a
            pick -= 1
    return -1


@_jit
def _expected_value(q, allowed, epsilon):  # type: ignore[no-untyped-def]
    """E[Q(s', A')] under epsilon-greedy on q: eps spread over the allowed actions,
    1 - eps over the greedy ones (which all hold the same value)."""
    best = -np.inf
    n = 0
    total = 0.0
    for a in range(q.shape[0]):
        if allowed[a]:
            n += 1
            total += q[a]
            if q[a] > best:
                best = q[a]
    return epsilon * (total / n) + (1.0 - epsilon) * best


@_jit
def _sum_tables(Q, s, out):  # type: ignore[no-untyped-def]
    for a in range(Q.shape[2]):
        out[a] = Q[0, s, a] + Q[1, s, a]
    return out


@_jit
def _train(  # type: ignore[no-untyped-def]
    prob,
    next_state,
    reward,
    terminated,
    allowed,
    initial_cdf,
    max_steps,
    rule,
    Q,
    alpha_schedule,
    epsilon_schedule,
    gamma,
    first_episode,
    penalty_threshold,
    env_rng,
    agent_rng,
    returns,
    lengths,
    penalties,
):
    """Run ``len(returns)`` episodes of TD learning on the MDP, updating Q in place.

    Q has shape (1, S, A), or (2, S, A) for Double Q-learning. ``max_steps`` <= 0
    means no truncation. Schedules are (kind, start, end, param) arrays evaluated
    at the global episode index ``first_episode + i``. Returns the total steps.

    The update, with the target the rule decides (no bootstrap on termination,
    bootstrap on truncation):
        Q-learning      r + gamma max_a' Q(s', a')
        SARSA           r + gamma Q(s', a'), a' the next action taken
        Expected SARSA  r + gamma sum_a' pi(a'|s') Q(s', a')
        Double Q        r + gamma Q_B(s', argmax_a' Q_A(s', a')), A a coin flip
        Q(s, a) <- Q(s, a) + alpha [target - Q(s, a)]
    Agent draws per step: two for the epsilon-greedy choice, one more for
    Double Q's coin; the environment draws one per reset and one per step.
    """
    double = rule == RULE_DOUBLE_Q
    buf = np.empty(Q.shape[2])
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
        s = _sample_cdf(initial_cdf, env_rng.random())
        q_s = _sum_tables(Q, s, buf) if double else Q[0, s]
        a = _epsilon_greedy(q_s, allowed[s], epsilon, agent_rng.random(), agent_rng.random())
        G = 0.0
        n_penalties = 0
        t = 0
        while True:
            k = _sample(prob[s, a], env_rng.random())
            s_next = next_state[s, a, k]
            r = reward[s, a, k]
            term = terminated[s, a, k]
            t += 1
            trunc = max_steps > 0 and t >= max_steps
            a_next = -1
            if rule == RULE_SARSA and not term:  # SARSA picks A' before the update
                a_next = _epsilon_greedy(
                    Q[0, s_next], allowed[s_next], epsilon, agent_rng.random(), agent_rng.random()
                )
            table = 0
            if double:
                table = 0 if agent_rng.random() < 0.5 else 1
            target = r
            if not term:
                if rule == RULE_Q:
                    target += gamma * _max_allowed(Q[0, s_next], allowed[s_next])
                elif rule == RULE_SARSA:
                    target += gamma * Q[0, s_next, a_next]
                elif rule == RULE_EXPECTED_SARSA:
                    target += gamma * _expected_value(Q[0, s_next], allowed[s_next], epsilon)
                else:
                    a_star = _first_argmax(Q[table, s_next], allowed[s_next])
                    target += gamma * Q[1 - table, s_next, a_star]
            Q[table, s, a] += alpha * (target - Q[table, s, a])
            G += r
            if r <= penalty_threshold:
                n_penalties += 1
            if term or trunc:
                break
            s = s_next
            if rule == RULE_SARSA:
                a = a_next
            else:
                q_s = _sum_tables(Q, s, buf) if double else Q[0, s]
                a = _epsilon_greedy(
                    q_s, allowed[s], epsilon, agent_rng.random(), agent_rng.random()
                )
        returns[i] = G
        lengths[i] = t
        penalties[i] = n_penalties
        total += t
    return total
