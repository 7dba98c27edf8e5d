"""The temporal-difference episode loop, one for every TD rule.

Randomness comes from two explicit PCG64 streams, passed as state arrays
(``kernels.pcg``): ``env_st`` samples the MDP exactly as Gymnasium's
``categorical_sample`` does (one ``random()`` per reset and per step),
``agent_st`` drives exploration and tie-breaking. The kernels release the GIL,
so independent runs go in parallel on threads.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from qlearn.kernels.codes import Ending, Rule
from qlearn.kernels.greedy import action_value, choose, recache, refresh
from qlearn.kernels.jit import inline, jit
from qlearn.kernels.model import U, sample, sample_cdf
from qlearn.kernels.pcg import output, random, step
from qlearn.kernels.prefetch import prefetch
from qlearn.kernels.schedule import ScheduleArgs, value_at


class TDParams(NamedTuple):
    """The hyperparameters as the kernel takes them."""

    alpha: ScheduleArgs
    epsilon: ScheduleArgs
    gamma: float  # -gamma in zero-sum self-play: s' is the opponent's turn
    penalty_threshold: float
    # Ask for s''s model rows as soon as s' is known (kernels/prefetch.py): worth it
    # where the model does not fit in the caches, a few instructions wasted where it does.
    prefetch: bool = False


@inline
def random_argmax(Q, t, base, A, allowed, st):  # type: ignore[no-untyped-def]
    """An allowed action with the highest Q[t, base + a], ties broken uniformly at
    random (Double Q's a*): one draw from ``st``, turned into a number only on a tie."""
    best = -np.inf
    ties = 0
    first = U(0)
    for b in range(A):
        i = base + U(b)
        if allowed[i]:
            q = Q[t, i]
            if q > best:
                best = q
                ties = 1
                first = U(b)
            elif q == best:
                ties += 1
    step(st)
    if ties == 1:
        return first
    n = int(output(st) * ties)
    for b in range(A):
        i = base + U(b)
        if allowed[i] and Q[t, i] == best:
            if n == 0:
                return U(b)
            n -= 1
    return first


@inline
def allowed_mean(Q, base, A, allowed, n_allowed):  # type: ignore[no-untyped-def]
    """The mean of Q[0, base + a] over the allowed a, summed in order."""
    total = 0.0
    for b in range(A):
        i = base + U(b)
        if allowed[i]:
            total += Q[0, i]
    return total / n_allowed


def _make_train(rule: Rule) -> Any:
    """The episode loop compiled for one TD rule: ``rule`` is a constant inside, so
    each of the four kernels keeps only its own branches."""
    double = rule == Rule.DOUBLE_Q

    @jit
    def train(  # type: ignore[no-untyped-def]
        model, params, Q, cache, first_episode, env_st, agent_st, log
    ):
        """Run ``len(log.returns)`` episodes of TD learning on ``model`` (a FlatMDP),
        updating Q in place; returns the total steps.

        Q has shape (1, S*A), or (2, S*A) for Double Q-learning. Schedules are
        evaluated at the global episode index ``first_episode + i``. ``cache``
        (``greedy.greedy_cache``) is scratch space: every state's greedy scan,
        kept true through each update (the same numbers as scanning, faster).

        The update, with the value of s' the rule decides:
            Q-learning      v_next = max_a' Q(s', a')
            SARSA           v_next = Q(s', a'), a' the next action taken
            Expected SARSA  v_next = sum_a' pi(a'|s') Q(s', a') under epsilon-greedy
            Double Q        v_next = Q_B(s', argmax_a' Q_A(s', a')), A a coin flip,
                            ties in the argmax broken at random
            (v_next = 0 when s' terminates; truncation bootstraps)
            target = r + gamma * v_next
            Q(s, a) <- Q(s, a) + alpha [target - Q(s, a)]
        Agent draws per step: two for the epsilon-greedy choice; Double Q draws
        one more for its coin and, unless s' terminates, one for its argmax. The
        environment draws one per reset and one per step (a deterministic step
        only advances its stream).
        """
        A = U(model.n_actions)
        allowed = model.allowed
        gamma = params.gamma
        for x in range(cache.shape[0]):
            refresh(Q, U(x), A, allowed, double, cache)
        total = 0
        for i in range(log.returns.shape[0]):
            e = first_episode + i
            alpha = value_at(params.alpha, e)
            epsilon = value_at(params.epsilon, e)
            s = U(sample_cdf(model.initial_cdf, random(env_st)))
            a = choose(Q, s, A, allowed, double, epsilon, agent_st, cache)
            G = 0.0
            n_penalties = 0
            t = 0
            while True:
                sa = s * A + a
                if model.prob[sa, 0] == 1.0:  # deterministic: the draw cannot matter
                    step(env_st)
                    k = U(0)
                else:
                    k = sample(model.prob, sa, random(env_st))
                s_next = U(model.next_state[sa, k])
                base_next = s_next * A
                if params.prefetch:
                    for b in range(A):  # (s''s Q row too: measured, no gain)
                        prefetch(model.prob, base_next + U(b), U(0))
                r = model.reward[sa, k]
                terminated = model.terminated[sa, k]
                t += 1
                truncated = model.max_steps > 0 and t >= model.max_steps
                a_next = U(0)
                if rule == Rule.SARSA and not terminated:  # SARSA picks a' before the update
                    a_next = choose(Q, s_next, A, allowed, double, epsilon, agent_st, cache)
                table = 0
                if double:
                    table = 0 if random(agent_st) < 0.5 else 1
                v_next = 0.0
                if not terminated:
                    if rule == Rule.Q_LEARNING:
                        v_next = cache[s_next].best
                    elif rule == Rule.SARSA:
                        v_next = Q[0, base_next + a_next]
                    elif rule == Rule.EXPECTED_SARSA:  # epsilon spread evenly, the rest on the best
                        c = cache[s_next]
                        mean = allowed_mean(Q, base_next, A, allowed, c.n_allowed)
                        v_next = epsilon * mean + (1.0 - epsilon) * c.best
                    else:
                        a_star = random_argmax(Q, table, base_next, A, allowed, agent_st)
                        v_next = Q[1 - table, base_next + a_star]
                target = r + gamma * v_next
                old = action_value(Q, sa, double)
                Q[table, sa] += alpha * (target - Q[table, sa])
                recache(Q, s, a, old, action_value(Q, sa, double), A, allowed, double, cache)
                G += r
                if r <= params.penalty_threshold:
                    n_penalties += 1
                if terminated or truncated:
                    break
                if rule == Rule.SARSA:
                    a = a_next
                else:  # the cache already holds the update, also when s' = s
                    a = choose(Q, s_next, A, allowed, double, epsilon, agent_st, cache)
                s = s_next
            log.returns[i] = G
            log.lengths[i] = t
            log.penalties[i] = n_penalties
            log.endings[i] = Ending.TERMINATED if terminated else Ending.TRUNCATED
            total += t
        return total

    return train


# One kernel per rule; each is compiled on first use and cached on disk.
TRAIN = {rule: _make_train(rule) for rule in Rule}
