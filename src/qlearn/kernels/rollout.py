"""Run a fixed policy on the MDP and record every episode (evaluation's fast path)."""

from __future__ import annotations

from qlearn.kernels.td import _jit, _random_allowed, _sample, _sample_cdf


@_jit
def _rollout(  # type: ignore[no-untyped-def]
    prob,
    next_state,
    reward,
    terminated,
    allowed,
    initial_cdf,
    max_steps,
    policy,
    epsilon,
    penalty_threshold,
    success_reward,
    env_rng,
    agent_rng,
    returns,
    lengths,
    penalties,
    outcome,
):
    """Play ``len(returns)`` episodes: ``policy[s]``, or with probability epsilon a
    uniformly random allowed action. ``outcome[i]``: 0 truncated, 1 terminated,
    2 terminated on a success (reward >= success_reward). ``max_steps`` <= 0: no limit.
    """
    for i in range(returns.shape[0]):
        s = _sample_cdf(initial_cdf, env_rng.random())
        G = 0.0
        n_pen = 0
        t = 0
        result = 0
        while True:
            a = policy[s]
            if epsilon > 0.0 and agent_rng.random() < epsilon:
                a = _random_allowed(allowed[s], agent_rng.random())
            k = _sample(prob[s, a], env_rng.random())
            r = reward[s, a, k]
            G += r
            if r <= penalty_threshold:
                n_pen += 1
            t += 1
            if terminated[s, a, k]:
                result = 2 if r >= success_reward else 1
                break
            s = next_state[s, a, k]
            if max_steps > 0 and t >= max_steps:
                break
        returns[i] = G
        lengths[i] = t
        penalties[i] = n_pen
        outcome[i] = result
