"""Every kernel against a plain NumPy reference of the same update on the same seed."""

import dataclasses
import warnings

import gymnasium as gym
import numpy as np
import pytest
from numba import njit

import qlearn
from qlearn import FiniteMDP, fit_many
from qlearn.agents.tabular import ALGORITHMS
from qlearn.apps.factory import factory_mdp
from qlearn.envs.generated import random_mdp
from qlearn.kernels.greedy import choose, greedy_cache, refresh
from qlearn.kernels.model import TERMINATES, U, step_table
from qlearn.kernels.pcg import below53, pcg_state
from qlearn.kernels.prefetch import worth_prefetching
from qlearn.kernels.rollout import walk
from qlearn.seeding import streams
from reference import choose as reference_choose
from reference import sample
from reference import train as reference_train

RULES = ["q", "sarsa", "expected-sarsa", "double-q"]


def _mdps():
    yield "taxi", qlearn.from_gymnasium("taxi"), 300
    yield "frozenlake-slippery", qlearn.from_gymnasium("FrozenLake-v1"), 300
    yield "slipgrid", qlearn.from_gymnasium("slipgrid"), 200
    # Masked actions and truncation after every step (the factory robot's scheme).
    yield "factory", factory_mdp("L9"), 500
    # Big enough (2.4 MB of outcomes) that the kernel prefetches each s''s rows.
    yield "random-12k", BIG, 40
    # One outcome an action: rewards in [0, 1) that float32 cannot hold read the
    # outcomes, rewards drawn as float32 the 8-byte step table. Both are
    # past the prefetch threshold, so with taxi and the rest every layout is here.
    yield "deterministic-float64", DETERMINISTIC, 40
    yield "deterministic-float32", DETERMINISTIC_FLOAT32, 40


BIG = dataclasses.replace(
    random_mdp(12_000, 4, 2, seed=1, terminal_probability=0.05), max_steps=300
)
DETERMINISTIC = dataclasses.replace(
    random_mdp(33_000, 4, 1, seed=2, terminal_probability=0.02), max_steps=300
)
DETERMINISTIC_FLOAT32 = dataclasses.replace(
    random_mdp(33_000, 4, 1, seed=2, terminal_probability=0.02, float32_rewards=True),
    max_steps=300,
)


def test_the_step_table_serves_exactly_the_models_it_can_hold():
    assert len(step_table(DETERMINISTIC.flat)) == 0  # float64 rewards
    assert len(step_table(BIG.flat)) == 0  # two outcomes an action
    f = DETERMINISTIC_FLOAT32.flat
    table = step_table(f)
    assert table.nbytes == 8 * f.reward.size  # a third of the 25-byte outcomes
    assert worth_prefetching(table.nbytes) and worth_prefetching(DETERMINISTIC.outcomes.nbytes)
    assert not worth_prefetching(step_table(qlearn.from_gymnasium("taxi").flat).nbytes)
    assert np.array_equal(table["next_state"] & ~TERMINATES, f.next_state)
    assert np.array_equal(table["next_state"] >= TERMINATES, f.terminated)
    assert np.array_equal(table["reward"].astype(np.float64), f.reward)
    assert f.terminated.any() and not f.terminated.all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # past float32's range: no table, and no warning
        assert len(step_table(f._replace(reward=f.reward * 1e300))) == 0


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


def test_more_actions_than_the_narrow_cache_counts():
    """70,000 actions: more than a 16-bit count holds, so the kernel keeps the wide
    record; still the reference's numbers."""
    A = 70_000
    prob = np.ones((2, A, 1))
    next_state = np.ones((2, A, 1), np.int64)
    reward = (np.arange(2 * A, dtype=np.float64).reshape(2, A, 1) % 7) - 3.0
    mdp = FiniteMDP(
        prob, next_state, reward, next_state == 1, np.ones((2, A), bool), np.array([1.0, 0.0])
    )
    assert greedy_cache(2, A).dtype.itemsize == 32 and greedy_cache(2, 4).dtype.itemsize == 16
    agent = qlearn.QLearning(alpha=0.5, gamma=0.9, epsilon=0.3)
    agent.fit(mdp, episodes=60, seed=2)
    rs = streams(2)
    Q, _, _ = reference_train(mdp, "q", 60, 0.5, 0.9, 0.3, rs.env_rng, rs.agent_rng)
    assert np.array_equal(agent.tables, Q) and np.count_nonzero(Q) > 0


def test_the_floor_walk_follows_the_rows_and_restarts_where_they_end():
    """A cycle 0 -> 1 -> 2 -> 0 (one action): n steps from 0 end in n mod 3; with
    1 -> 2 terminating instead, the walk restarts at the start, 0: n mod 2."""
    nxt = np.array([1, 2, 0]).reshape(3, 1, 1)
    for ends, period in ((np.zeros((3, 1, 1), bool), 3), (nxt == 2, 2)):
        mdp = FiniteMDP(
            np.ones((3, 1, 1)),
            nxt,
            np.zeros((3, 1, 1)),
            ends,
            np.ones((3, 1), bool),
            np.array([1.0, 0.0, 0.0]),
        )
        for n in (0, 1, 2, 3, 7, 1000):
            assert walk(mdp.flat, n, pcg_state(np.random.default_rng(0))) == n % period


def test_the_big_model_is_prefetched_and_taxi_is_not():
    assert worth_prefetching(BIG.outcomes.nbytes)
    assert not worth_prefetching(qlearn.from_gymnasium("taxi").outcomes.nbytes)


class NoTable(gym.Wrapper):
    """Hides P, so fit() must use the live env."""

    @property
    def unwrapped(self):
        return self


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("env_id,episodes", [("Taxi-v4", 200), ("FrozenLake-v1", 2000)])
def test_python_loop_on_live_env_equals_kernel(rule, env_id, episodes):
    """An env without P trains in Python; on an env where both apply, same numbers."""
    env_id = qlearn.envs.resolve(env_id)
    fast = ALGORITHMS[rule](alpha=0.3, gamma=0.9, epsilon=0.3)
    fast.fit(env_id, episodes=episodes, seed=11)
    slow = ALGORITHMS[rule](alpha=0.3, gamma=0.9, epsilon=0.3)
    live = NoTable(gym.make(env_id))
    assert not isinstance(qlearn.as_problem(live), FiniteMDP)
    result = slow.fit(live, episodes=episodes, seed=11)
    assert np.array_equal(fast.tables, slow.tables), env_id
    assert result.episodes == episodes and np.count_nonzero(slow.tables) > 0  # it learned


@pytest.mark.parametrize("rule", RULES)
def test_a_moving_wall_in_the_kernel_is_the_live_maze(rule):
    """The blocking maze's wall moves after 1,000 steps: the kernel switches models at
    that step of its run (Layout.switch), the live env moves its wall; same numbers.
    The env's clock goes on by the steps trained."""
    fast = ALGORITHMS[rule](alpha=0.5, gamma=0.95, epsilon=0.2)
    env = gym.make("qlearn/BlockingMaze-v0")
    a = fast.fit(env, episodes=150, seed=3)
    assert env.unwrapped.steps_taken == a.steps > 1_000 and env.unwrapped.changed
    slow = ALGORITHMS[rule](alpha=0.5, gamma=0.95, epsilon=0.2)
    b = slow.fit(NoTable(gym.make("qlearn/BlockingMaze-v0")), episodes=150, seed=3)
    assert np.array_equal(fast.tables, slow.tables) and a.steps == b.steps
    assert fast.evaluate(env, episodes=3).optimality.optimal_mean_steps == 16.0  # new walls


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
            u, v = rs.agent_rng.random(), rs.agent_rng.random()
            a = reference_choose(Q[s], taxi.allowed[s], ep, u, v)
            k = sample(taxi.prob[s, a], rs.env_rng.random())
            s2, r, done = taxi.next_state[s, a, k], taxi.reward[s, a, k], taxi.terminated[s, a, k]
            Q[s, a] += al * ((r if done else r + 0.9 * Q[s2].max()) - Q[s, a])
            s = s2
            if done:
                break
    assert np.array_equal(agent.q, Q)


@njit
def _choose_in_state_0(Q, allowed, epsilon, st, cache):
    refresh(Q, U(0), U(4), allowed, False, cache)
    rng = (st[0], st[1], st[2], st[3])
    a, st[0], st[1] = choose(Q, U(0), U(4), allowed, False, below53(epsilon), rng, cache)
    return a


@pytest.mark.parametrize("epsilon", [0.0, 1.0])
def test_choice_is_uniform_over_ties_and_allowed_actions(epsilon):
    """With a table of zeros every allowed action must be chosen about equally often,
    greedy (ties) or exploring; the disallowed one never."""
    Q = np.zeros((1, 4))
    allowed = np.array([True, False, True, True])
    st = pcg_state(np.random.default_rng(0))
    cache = greedy_cache(1)
    counts = np.zeros(4)
    for _ in range(6000):
        counts[_choose_in_state_0(Q, allowed, epsilon, st, cache)] += 1
    assert counts[1] == 0
    assert np.all(np.abs(counts[[0, 2, 3]] / 6000 - 1 / 3) < 0.03)


def test_greedy_choice_takes_the_single_best():
    Q = np.array([[0.0, 5.0, 1.0, 4.0]])
    st = pcg_state(np.random.default_rng(1))
    cache = greedy_cache(1)
    picks = {_choose_in_state_0(Q, np.ones(4, bool), 0.0, st, cache) for _ in range(100)}
    assert picks == {1}
    assert cache[0]["best"] == 5.0 and cache[0]["ties"] == 1 and cache[0]["n_allowed"] == 4
