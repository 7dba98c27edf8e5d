"""Every kernel against a plain NumPy reference of the same update on the same seed."""

import numpy as np
import pytest

import qlearn
from qlearn import FiniteMDP, fit_many
from qlearn.agents.tabular import ALGORITHMS
from qlearn.seeding import streams
from reference import train as reference_train

RULES = ["q", "sarsa", "expected-sarsa", "double-q"]


def _mdps():
    yield "taxi", FiniteMDP.from_gymnasium("taxi"), 300
    yield "frozenlake-slippery", FiniteMDP.from_gymnasium("FrozenLake-v1"), 300
    yield "slipgrid", FiniteMDP.from_gymnasium("slipgrid"), 200
    # Masked actions and truncation after every step (the factory robot's scheme).
    from qlearn.envs.factory import factory_mdp

    yield "factory", factory_mdp("L9"), 500


MDPS = list(_mdps())


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("name,mdp,episodes", MDPS, ids=[m[0] for m in MDPS])
def test_kernel_matches_numpy_reference(rule, name, mdp, episodes):
    eps = 1.0 if name == "factory" else 0.2
    agent = ALGORITHMS[rule](alpha=0.5, gamma=0.9, epsilon=eps)
    result = agent.fit(mdp, episodes=episodes, seed=3)
    rs = streams(3)
    Q, returns, lengths = reference_train(
        mdp, rule, episodes, 0.5, 0.9, eps, rs.env_rng, rs.agent_rng
    )
    assert np.array_equal(agent.tables, Q)  # bit for bit
    assert np.array_equal(result.returns, returns)
    assert np.array_equal(result.lengths, lengths)
    assert result.steps == lengths.sum()


@pytest.mark.parametrize("rule", RULES)
def test_python_loop_on_live_env_equals_kernel(rule):
    """An env without P trains in Python; on an env where both apply, same numbers."""
    import gymnasium as gym

    class NoTable(gym.Wrapper):  # hides P, so fit() must use the live env
        @property
        def unwrapped(self):
            return self

    for env_id in ("Taxi-v4", "FrozenLake-v1"):
        env_id = qlearn.envs.registry.resolve(env_id)
        fast = ALGORITHMS[rule](alpha=0.3, gamma=0.9, epsilon=0.3)
        fast.fit(env_id, episodes=200, seed=11)
        slow = ALGORITHMS[rule](alpha=0.3, gamma=0.9, epsilon=0.3)
        live = NoTable(gym.make(env_id))
        assert not isinstance(qlearn.mdp.as_problem(live), FiniteMDP)
        result = slow.fit(live, episodes=200, seed=11)
        assert np.array_equal(fast.tables, slow.tables), env_id
        assert result.episodes == 200


def test_same_seed_same_table_bit_for_bit(taxi):
    a, b = qlearn.QLearning(), qlearn.QLearning()
    a.fit(taxi, episodes=20_000, seed=5)
    b.fit(taxi, episodes=20_000, seed=5)
    assert np.array_equal(a.q, b.q)
    c = qlearn.QLearning()
    c.fit(taxi, episodes=20_000, seed=6)
    assert not np.array_equal(a.q, c.q)


def test_chunking_and_progress_do_not_change_results(taxi):
    a, b = qlearn.QLearning(), qlearn.QLearning()
    a.fit(taxi, episodes=5_000, seed=1, progress=False)
    b.fit(taxi, episodes=5_000, seed=1, progress=True)  # many chunks, with a bar
    assert np.array_equal(a.q, b.q)


def test_fit_many_equals_runs_one_at_a_time(taxi):
    configs = [dict(alpha=0.1), dict(alpha=0.5), dict(alpha=0.1, epsilon=0.3), dict()]
    seeds = [0, 1, 2, 3]
    many = [qlearn.QLearning(**c) for c in configs]
    results = fit_many(many, taxi, episodes=3_000, seeds=seeds, workers=2)
    for agent, c, s, r in zip(many, configs, seeds, results, strict=True):
        alone = qlearn.QLearning(**c)
        r_alone = alone.fit(taxi, episodes=3_000, seed=s)
        assert np.array_equal(agent.q, alone.q)
        assert np.array_equal(r.lengths, r_alone.lengths)


def test_schedules_in_kernel_match_python(taxi):
    """A linear epsilon and an exponential alpha: the kernel uses Schedule.at's values."""
    from reference import choose, sample

    alpha = qlearn.exponential(1.0, 0.05, decay=0.99)
    epsilon = qlearn.linear(1.0, 0.0, episodes=50)
    agent = qlearn.QLearning(alpha=alpha, gamma=0.9, epsilon=epsilon)
    agent.fit(taxi, episodes=80, seed=2)
    rs = streams(2)
    Q = np.zeros((taxi.n_states, taxi.n_actions))
    for i in range(80):
        al, ep = alpha.at(i), epsilon.at(i)
        s = sample(taxi.initial, rs.env_rng.random())
        for _ in range(taxi.max_steps):
            a = choose(Q[s], taxi.allowed[s], ep, rs.agent_rng.random(), rs.agent_rng.random())
            k = sample(taxi.prob[s, a], rs.env_rng.random())
            s2, r, done = taxi.next_state[s, a, k], taxi.reward[s, a, k], taxi.terminated[s, a, k]
            Q[s, a] += al * ((r if done else r + 0.9 * Q[s2].max()) - Q[s, a])
            s = s2
            if done:
                break
    assert np.array_equal(agent.q, Q)


def test_tie_breaking_is_uniform():
    """With a table of zeros every allowed action must be chosen about equally often."""
    from qlearn.kernels.pcg import pcg_state
    from qlearn.kernels.td import _epsilon_greedy

    Q = np.zeros((1, 4))
    allowed = np.array([True, False, True, True])
    st = pcg_state(np.random.default_rng(0))
    counts = np.zeros(4)
    for _ in range(6000):
        counts[_epsilon_greedy(Q, 0, 4, allowed, 0.0, st)] += 1
    assert counts[1] == 0
    assert np.all(np.abs(counts[[0, 2, 3]] / 6000 - 1 / 3) < 0.03)
