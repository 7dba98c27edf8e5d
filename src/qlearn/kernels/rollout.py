"""Run a fixed policy on the MDP and record every episode (evaluation's fast path)."""

from __future__ import annotations

from qlearn.kernels.jit import jit
from qlearn.kernels.pcg import _random
from qlearn.kernels.td import _U, _random_allowed, _sample, _sample_cdf


@jit
def _rollout(  # type: ignore[no-untyped-def]
    prob,
    next_state,
    reward,
    terminated,
    allowed,
    n_actions,
    initial_cdf,
    max_steps,
    policy,
    epsilon,
    penalty_threshold,
    success_reward,
    env_st,
    agent_st,
    returns,
    lengths,
    penalties,
    outcome,
):
    """Play ``len(returns)`` episodes: ``policy[s]``, or with probability epsilon a
    uniformly random allowed action. ``outcome[i]``: 0 truncated, 1 terminated,
    2 terminated on a success (reward >= success_reward). ``max_steps`` <= 0: no limit.
    Model arrays flat as ``kernels.td.flat_model`` gives them; ``env_st`` and
    ``agent_st`` are PCG64 states (``kernels.pcg``).
    """
    A = _U(n_actions)
    for i in range(returns.shape[0]):
        s = _U(_sample_cdf(initial_cdf, _random(env_st)))
        G = 0.0
        n_pen = 0
        t = 0
        result = 0
        while True:
            a = _U(policy[s])
            if epsilon > 0.0 and _random(agent_st) < epsilon:
                a = _random_allowed(allowed, s * A, A, _random(agent_st))
            sa = s * A + a
            k = _sample(prob, sa, _random(env_st))
            r = reward[sa, k]
            G += r
            if r <= penalty_threshold:
                n_pen += 1
            t += 1
            if terminated[sa, k]:
                result = 2 if r >= success_reward else 1
                break
            s = _U(next_state[sa, k])
            if max_steps > 0 and t >= max_steps:
                break
        returns[i] = G
        lengths[i] = t
        penalties[i] = n_pen
        outcome[i] = result
