"""n-step returns (Sutton and Barto, 2nd edition, chapter 7): n-step SARSA (section
7.2) and the n-step tree backup (section 7.5), learners of the episode engine
(``kernels.engine``) on a model.

Both keep the last n + 1 states, actions and rewards in rings and update
Q(S_tau, A_tau) at tau = t + 1 - n toward an n-step target G, with the one-step
rules' own units for the values they bootstrap from (``kernels.rules``)::

    n-step SARSA   G = sum_{i=tau+1}^{min(tau+n, T)} gamma^(i-tau-1) R_i
                       + gamma^n Q(S_tau+n, A_tau+n)            (where tau + n < T)
    tree backup    G = R_T                                      (where t + 1 = T)
                       or R_t+1 + gamma sum_a pi(a|S_t+1) Q(S_t+1, a),
                   then for k = min(t, T-1) down to tau+1:
                   G = R_k + gamma sum_{a != A_k} pi(a|S_k) Q(S_k, a)
                           + gamma pi(A_k|S_k) G

pi, the tree backup's target policy, is greedy (its sum is Q-learning's max) or
epsilon-greedy with its own epsilon (Expected SARSA's sum), ties sharing the
greedy mass evenly. A time limit bootstraps as a one-step rule does: the last
target adds the value of the state the limit stopped in. With n = 1 each is its
one-step rule, draw for draw and bit for bit: SARSA, and Q-learning or Expected
SARSA.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from qlearn.kernels.codes import NO_LIMIT, Multistep, Rule
from qlearn.kernels.engine import LearnerUnits
from qlearn.kernels.greedy import choose, refresh_all
from qlearn.kernels.jit import inline
from qlearn.kernels.model import U
from qlearn.kernels.rules import bootstrap, move_toward
from qlearn.kernels.schedule import ScheduleArgs


class NStepParams(NamedTuple):
    """The hyperparameters as the kernel takes them."""

    alpha: ScheduleArgs
    epsilon: ScheduleArgs
    gamma: float
    n: int
    target_epsilon: float  # the tree backup's pi's epsilon; -1: the behaviour's
    penalty_threshold: float


class Rings(NamedTuple):
    """The last n + 1 steps: S_t, A_t and R_t at index t mod (n + 1)."""

    states: NDArray[np.uint64]
    actions: NDArray[np.uint64]
    rewards: NDArray[np.float64]


def rings(n: int) -> Rings:
    """Rings for n-step returns.

    Examples
    --------
    >>> rings(3).rewards.shape
    (4,)
    """
    return Rings(np.zeros(n + 1, np.uint64), np.zeros(n + 1, np.uint64), np.zeros(n + 1))


@inline
def target_probability(Q, cache, s, a, A, epsilon):  # type: ignore[no-untyped-def]
    """pi(a|s) of the epsilon-greedy target: epsilon spread over the allowed actions,
    the rest shared by those tied for the best."""
    c = cache[s]
    p = epsilon / c.n_allowed
    if Q[0, s * A + a] == c.best:
        p += (1.0 - epsilon) / c.ties
    return p


@inline
def tree_value(rule, Q, cache, s, A, allowed, epsilon):  # type: ignore[no-untyped-def]
    """sum_a pi(a|s) Q(s, a): the one-step rule's own unit (Q-learning's max for a
    greedy pi, Expected SARSA's sum for an epsilon-greedy one; neither draws)."""
    none = (U(0), U(0), U(0), U(0))
    v, _, _ = bootstrap(rule, Q, 0, s * A, A, allowed, cache[s], U(0), epsilon, none)
    return v


@inline
def update_at(  # type: ignore[no-untyped-def]
    tree, rule, params, Q, cache, A, allowed, ring, tau, t, T, terminated, alpha, target_eps
):
    """Q(S_tau, A_tau) moved toward its n-step target, the steps up to min(t + 1, T) in
    the rings (T: the step the episode ended at, else NO_LIMIT)."""
    gamma, n = params.gamma, params.n
    m = n + 1
    if tree:
        last = min(t + 1, T)
        G = ring.rewards[last % m]
        if not (last == T and terminated):
            G += gamma * tree_value(rule, Q, cache, ring.states[last % m], A, allowed, target_eps)
        for j in range(min(t, T - 1), tau, -1):
            s_k, a_k = ring.states[j % m], ring.actions[j % m]
            p = target_probability(Q, cache, s_k, a_k, A, target_eps)
            v = tree_value(rule, Q, cache, s_k, A, allowed, target_eps)
            G = ring.rewards[j % m] + gamma * (v - p * Q[0, s_k * A + a_k]) + gamma * p * G
    else:
        G = 0.0
        factor = 1.0
        for j in range(tau + 1, min(tau + n, T) + 1):
            G += factor * ring.rewards[j % m]
            factor *= gamma
        if tau + n < T or not terminated:  # (a time limit bootstraps)
            j = min(tau + n, T) % m
            G += factor * Q[0, ring.states[j] * A + ring.actions[j]]
    s_tau, a_tau = ring.states[tau % m], ring.actions[tau % m]
    move_toward(Q, cache, A, allowed, s_tau, a_tau, 0, False, alpha, G)


@inline
def nstep_step(  # type: ignore[no-untyped-def]
    tree,
    rule,
    params,
    Q,
    cache,
    A,
    allowed,
    ring,
    t,
    s_next,
    r,
    terminated,
    ended,
    alpha,
    target_eps,
    below,
    rng,
):
    """Everything after real step t (S_t, A_t -> R_t+1, S_t+1; ``ended``: terminated or
    cut by a limit): the rings filled, SARSA's A_t+1 chosen before the updates, the
    update at tau = t + 1 - n (and, where the episode ended, every one left), the tree
    backup's A_t+1 after them. Returns (A_t+1, hi, lo)."""
    hi, lo, inc_hi, inc_lo = rng
    m = params.n + 1
    ring.states[(t + 1) % m], ring.rewards[(t + 1) % m] = s_next, r
    T = t + 1 if ended else NO_LIMIT
    a = U(0)
    if not tree and not terminated:  # SARSA's A_t+1, before the update
        a, hi, lo = choose(Q, s_next, A, allowed, False, below, (hi, lo, inc_hi, inc_lo), cache)
        ring.actions[(t + 1) % m] = a
    last = T - 1 if ended else t + 1 - params.n  # the last tau this step updates
    for tau in range(max(0, t + 1 - params.n), last + 1):
        step_t = tau + params.n - 1  # the step at which the loop would make this update
        update_at(tree, rule, params, Q, cache, A, allowed, ring, tau, step_t, T, terminated,
                  alpha, target_eps)  # fmt: skip
    if tree and not ended:  # the tree backup's A_t+1, after the update
        a, hi, lo = choose(Q, s_next, A, allowed, False, below, (hi, lo, inc_hi, inc_lo), cache)
        ring.actions[(t + 1) % m] = a
    return a, hi, lo


class NStepLearner(NamedTuple):
    """An n-step learner's arrays as the engine takes them (its ``L``)."""

    params: NStepParams
    Q: Any  # (1, S*A)
    cache: Any
    allowed: Any
    ring: Rings


@functools.cache
def nstep_learner(method: Multistep, rule: Rule) -> LearnerUnits:
    """The engine's learner for n-step SARSA (rule SARSA) or the tree backup (its
    target's rule: Q_LEARNING, greedy, or EXPECTED_SARSA). Its draws are the one-step
    learner's: SARSA picks A_t+1 before the update, the tree backup after it.

    Examples
    --------
    >>> nstep_learner(Multistep.TREE_BACKUP, Rule.Q_LEARNING).picks_in_step
    True
    """
    tree = method == Multistep.TREE_BACKUP

    @inline
    def prepare(L, A):  # type: ignore[no-untyped-def]
        refresh_all(L.Q, A, L.allowed, False, L.cache)

    @inline
    def start(L, s):  # type: ignore[no-untyped-def]
        L.ring.states[0] = s

    @inline
    def act(L, A, s, epsilon, below, rng):  # type: ignore[no-untyped-def]
        a, hi, lo = choose(L.Q, s, A, L.allowed, False, below, rng, L.cache)
        L.ring.actions[0] = a  # (called at an episode's first step only)
        return a, hi, lo

    @inline
    def step(L, A, t, s, a, r, s_next, terminated, ended, alpha, epsilon, below, rng):  # type: ignore[no-untyped-def]
        p = L.params
        target_eps = p.target_epsilon if p.target_epsilon >= 0.0 else epsilon
        return nstep_step(
            tree, rule, p, L.Q, L.cache, A, L.allowed, L.ring, t, s_next, r, terminated, ended,
            alpha, target_eps, below, rng,
        )  # fmt: skip

    return LearnerUnits(prepare, start, act, step, True)
