"""The TD rules, one unit each, and the one update they share.

A rule is what the target bootstraps from: the value ``v(s')`` of the next state
(Sutton and Barto, 2nd edition, chapter 6)::

    Q-learning      v(s') = max_a' Q(s', a')                            (6.8)
    SARSA           v(s') = Q(s', a'), a' the action taken next         (6.7)
    Expected SARSA  v(s') = sum_a' pi(a'|s') Q(s', a'), pi epsilon-greedy (6.9)
    Double Q        v(s') = Q_B(s', argmax_a' Q_A(s', a')), A a coin flip (6.10)

    target = r + gamma v(s')            (v(s') = 0 when s' terminates)
    Q(s, a) <- Q(s, a) + alpha [target - Q(s, a)]

Every path that learns a Q-table runs these units: the TD kernel (``kernels.td``)
inlines ``learn`` into its episode loop; the plain-Python loop for envs without a
model and ``TrainingRun.step`` call it through the TD learner's units one at a
time (``engine.step_by_step``), compiled,
so a rule is written once.

Each unit is rlax-shaped: it takes the next state's row of action values and only
what it needs besides, ``(q, q_other, allowed, best, n_allowed, a_next, epsilon,
rng) -> (v, hi, lo)``. ``q`` is s''s row of the table being updated (Q_A for Double
Q), ``q_other`` Double Q's other row (Q_B; the others pass ``q``), ``allowed`` s''s
mask row, ``best`` and ``n_allowed`` the highest allowed value of ``q`` and how many
actions are allowed (a table keeps them in its greedy cache, ``kernels.greedy``; a
linear learner scans its A values), ``a_next`` the action taken in s' (SARSA's), and
``rng`` = (hi, lo, inc_hi, inc_lo) the agent's stream, whose state after the unit's
draws comes back. So a Q-table (``bootstrap``, which hands a unit s''s rows), the
linear learner (``kernels.linear``) and, in torch, DQN's target
(``agents.dqn.learner.td_target``, tested equal to these units) compute one v(s').
A new rule is a new unit of that signature, a ``Rule`` code and its ``RuleSpec``
(``kernels.codes.SPECS``: its name, whether it picks a' first, its tables, which is
all the code around the units asks of a rule) and its line in ``row_value``.
"""

from __future__ import annotations

import numpy as np

from qlearn.kernels.codes import Rule
from qlearn.kernels.greedy import action_value, recache
from qlearn.kernels.jit import U, inline
from qlearn.kernels.pcg import advance, as_double


@inline
def q_learning(q, q_other, allowed, best, n_allowed, a_next, epsilon, rng):  # type: ignore[no-untyped-def]
    """Q-learning: v(s') = max_a' Q(s', a'), the row's ``best`` (a table's greedy
    cache keeps it true through every update, so no scan of the row)."""
    return best, rng[0], rng[1]


@inline
def sarsa(q, q_other, allowed, best, n_allowed, a_next, epsilon, rng):  # type: ignore[no-untyped-def]
    """SARSA: v(s') = Q(s', a'), a' the action the behaviour policy takes next."""
    return q[a_next], rng[0], rng[1]


@inline
def allowed_mean(q, allowed, n_allowed):  # type: ignore[no-untyped-def]
    """The mean of q[a] over the allowed a, summed in order."""
    total = 0.0
    for b in range(q.shape[0]):
        if allowed[b]:
            total += q[b]
    return total / n_allowed


@inline
def expected_sarsa(q, q_other, allowed, best, n_allowed, a_next, epsilon, rng):  # type: ignore[no-untyped-def]
    """Expected SARSA: v(s') = sum_a' pi(a'|s') Q(s', a') under epsilon-greedy, which
    spreads epsilon evenly over the allowed actions and puts the rest on a best one."""
    return epsilon * allowed_mean(q, allowed, n_allowed) + (1.0 - epsilon) * best, rng[0], rng[1]


@inline
def random_argmax(q, allowed, rng):  # type: ignore[no-untyped-def]
    """An allowed action with the highest q[a], ties broken uniformly at random: one
    draw from the stream rng, turned into a number only on a tie; returns (action,
    hi, lo)."""
    hi, lo, inc_hi, inc_lo = rng
    best = -np.inf
    ties = 0
    first = U(0)
    for b in range(q.shape[0]):
        if allowed[b]:
            if q[b] > best:
                best = q[b]
                ties = 1
                first = U(b)
            elif q[b] == best:
                ties += 1
    hi, lo = advance(hi, lo, inc_hi, inc_lo)
    if ties == 1:
        return first, hi, lo
    n = int(as_double(hi, lo) * ties)
    for b in range(q.shape[0]):
        if allowed[b] and q[b] == best:
            if n == 0:
                return U(b), hi, lo
            n -= 1
    return first, hi, lo


@inline
def double_q(q, q_other, allowed, best, n_allowed, a_next, epsilon, rng):  # type: ignore[no-untyped-def]
    """Double Q-learning: the updated table's row ``q`` (Q_A, a coin flip's) picks the
    action, the other's ``q_other`` (Q_B) values it: v(s') = Q_B(s', argmax_a' Q_A(s',
    a')), ties broken at random (one draw)."""
    a_star, hi, lo = random_argmax(q, allowed, rng)
    return q_other[a_star], hi, lo


@inline
def row_value(rule, q, q_other, allowed, best, n_allowed, a_next, epsilon, rng):  # type: ignore[no-untyped-def]
    """v(s') by ``rule`` (the registry of units: one line a rule). Where the rule is a
    compile-time constant, as in the episode loop, only its own line is compiled."""
    if rule == Rule.Q_LEARNING:
        return q_learning(q, q_other, allowed, best, n_allowed, a_next, epsilon, rng)
    if rule == Rule.SARSA:
        return sarsa(q, q_other, allowed, best, n_allowed, a_next, epsilon, rng)
    if rule == Rule.EXPECTED_SARSA:
        return expected_sarsa(q, q_other, allowed, best, n_allowed, a_next, epsilon, rng)
    return double_q(q, q_other, allowed, best, n_allowed, a_next, epsilon, rng)


@inline
def bootstrap(rule, Q, table, base, A, allowed, greedy, a_next, epsilon, rng):  # type: ignore[no-untyped-def]
    """A Q-table's v(s'): ``row_value`` of s''s rows (``base`` = s' * A where they
    start in Q (tables, S*A) and in the mask), ``table`` the one being updated
    (Double Q's coin), ``greedy`` s''s record of the greedy cache (its ``best`` and
    ``n_allowed``)."""
    q = Q[table, base : base + A]
    q_other = q
    if rule == Rule.DOUBLE_Q:
        q_other = Q[1 - table, base : base + A]
    return row_value(
        rule, q, q_other, allowed[base : base + A], greedy.best, greedy.n_allowed, a_next,
        epsilon, rng,
    )  # fmt: skip


@inline
def td_update(Q, table, sa, alpha, target):  # type: ignore[no-untyped-def]
    """Q(s, a) <- Q(s, a) + alpha [target - Q(s, a)], in table ``table``."""
    Q[table, sa] += alpha * (target - Q[table, sa])


@inline
def move_toward(Q, cache, A, allowed, s, a, table, double, alpha, target):  # type: ignore[no-untyped-def]
    """``td_update`` of Q(s, a) in table ``table`` toward ``target``, keeping the greedy
    cache true: the last half of every update (``learn``'s, and the planners' in
    ``kernels.dyna``, whose targets come from a learned model)."""
    sa = s * A + a
    old = action_value(Q, sa, double)
    td_update(Q, table, sa, alpha, target)
    recache(Q, s, a, old, action_value(Q, sa, double), A, allowed, double, cache)


@inline
def learn(  # type: ignore[no-untyped-def]
    rule, Q, cache, A, allowed, s, a, r, s_next, a_next, terminated, gamma, alpha, epsilon, rng
):
    """One TD update of Q(s, a) from the transition (s, a, r, s', a'), a' the action
    taken in s' (only SARSA reads it; the caller picks it first, so the draws come in
    one order on every path: a', Double Q's coin, then the rule's own). Keeps the
    greedy cache true. Returns the agent stream's state (hi, lo)."""
    hi, lo, inc_hi, inc_lo = rng
    double = rule == Rule.DOUBLE_Q
    table = 0
    if double:
        hi, lo = advance(hi, lo, inc_hi, inc_lo)
        table = 0 if as_double(hi, lo) < 0.5 else 1
    v_next = 0.0
    if not terminated:
        v_next, hi, lo = bootstrap(
            rule, Q, table, s_next * A, A, allowed, cache[s_next], a_next, epsilon,
            (hi, lo, inc_hi, inc_lo),
        )  # fmt: skip
    move_toward(Q, cache, A, allowed, s, a, table, double, alpha, r + gamma * v_next)
    return hi, lo
