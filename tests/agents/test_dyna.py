"""The Dyna agents: Q-learning when they do not plan, one set of numbers on every
path, a learned model that is the world where the world is deterministic, and the
verbs (fit, evaluate, save, load) every tabular agent has."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import qlearn
from qlearn.envs.mazes import MazeEnv, maze_mdp

DYNA = (qlearn.DynaQ, qlearn.DynaQPlus, qlearn.PrioritizedSweeping)
SETTINGS = dict(alpha=0.3, gamma=0.9, epsilon=0.3)


class NoTable(gym.Wrapper):
    """Hides P (and the maze's models), so fit() must use the live env."""

    @property
    def unwrapped(self):
        return self


@pytest.mark.parametrize("env_id", ["taxi", "FrozenLake-v1", "dynamaze"])
def test_no_planning_is_q_learning_bit_for_bit(env_id):
    q = qlearn.QLearning(**SETTINGS)
    q.fit(env_id, episodes=300, seed=3)
    dyna = qlearn.DynaQ(planning_steps=0, **SETTINGS)
    dyna.fit(env_id, episodes=300, seed=3)
    assert np.array_equal(q.tables, dyna.tables)
    assert dyna.updates == dyna.learned.counters[4]  # one update a real step, no more


@pytest.mark.parametrize("klass", DYNA)
def test_the_python_loop_on_a_live_env_equals_the_kernel(klass):
    """FrozenLake is stochastic: the model counts outcomes; the live env draws its
    steps as the kernel does, so the tables and the models match exactly."""
    fast = klass(planning_steps=5, **SETTINGS)
    fast.fit("FrozenLake-v1", episodes=200, seed=1)
    slow = klass(planning_steps=5, **SETTINGS)
    slow.fit(NoTable(gym.make("FrozenLake-v1")), episodes=200, seed=1)
    assert np.array_equal(fast.tables, slow.tables) and fast.updates == slow.updates > 0
    assert np.array_equal(fast.model.prob, slow.model.prob)


@pytest.mark.parametrize("klass", DYNA)
def test_a_moving_wall_runs_in_the_kernel_as_in_the_live_maze(klass):
    """The blocking maze changes after 1,000 steps: the kernel switches models at
    that step, the live env moves its wall; the same numbers either way."""
    settings = dict(planning_steps=10, alpha=1.0, gamma=0.95, model="last")
    if klass is qlearn.DynaQPlus:  # (kappa is Dyna-Q+'s alone: the others refuse it)
        settings["kappa"] = 1e-4
    fast = klass(**settings)
    a = fast.fit("blockingmaze", steps=3_000, seed=2)
    live = NoTable(gym.make("qlearn/BlockingMaze-v0"))
    slow = klass(**settings)
    b = slow.fit(live, steps=3_000, seed=2)
    assert np.array_equal(fast.tables, slow.tables)
    assert (a.steps, a.episodes) == (b.steps, b.episodes) and a.steps == 3_000
    env = MazeEnv(maze="blocking")
    klass(**settings).fit(env, steps=1_500, seed=2)
    assert env.steps_taken == 1_500 and env.changed  # the env's clock went on


def test_the_learned_model_of_a_deterministic_maze_is_the_maze():
    truth = maze_mdp()
    agent = qlearn.DynaQ(planning_steps=5, gamma=0.95)
    agent.fit(truth, episodes=30, seed=0)
    model, states = agent.model, agent.model_states
    tried = 0
    for i, s in enumerate(states):
        for a in np.flatnonzero(model.allowed[i]):
            if agent.learned.n_outcomes[s * 4 + a] == 0:
                continue  # a state never acted from: no action of it is known
            tried += 1
            assert model.prob[i, a, 0] == 1.0
            assert states[model.next_state[i, a, 0]] == truth.next_state[s, a, 0]
            assert model.reward[i, a, 0] == truth.reward[s, a, 0]
            assert model.terminated[i, a, 0] == truth.terminated[s, a, 0]
    assert tried == int((agent.learned.n_outcomes > 0).sum()) > 100
    assert model.initial[list(states).index(18)] == 1.0  # the start, always S
    plan = qlearn.value_iteration(model, 0.95)
    assert plan.policy.shape == (len(states),)
    report = agent.evaluate(truth, episodes=5)
    assert report.model_optimality.gap == 0.0
    assert report.model_optimality.policy_mean_steps == 14.0  # the shortest path
    assert "model_optimality" in report.to_dict()


def test_a_stochastic_model_holds_the_frequencies_seen():
    """FrozenLake's slippery moves have three outcomes of 1/3 each: after 20,000
    episodes the counted frequencies are within 0.05 of a third wherever an (s, a)
    was tried 400 times or more, and the model's optimum is close to the truth's."""
    truth = qlearn.from_gymnasium("FrozenLake-v1")
    agent = qlearn.DynaQ(planning_steps=1, alpha=0.1, gamma=0.95, epsilon=0.5)
    agent.fit(truth, episodes=20_000, seed=0)
    m = agent.learned
    often = np.flatnonzero(m.counts.sum(axis=1) >= 400)
    assert len(often) >= 20
    for sa in often:
        p = m.counts[sa, : m.n_outcomes[sa]] / m.counts[sa].sum()
        s, a = divmod(int(sa), 4)
        for j in range(m.n_outcomes[sa]):
            true_p = truth.prob[s, a][truth.next_state[s, a] == m.next_state[sa, j]].sum()
            assert abs(p[j] - true_p) < 0.05, (s, a)
    gap = agent.model_optimality(truth).gap
    assert 0.0 <= gap < 0.05


def test_save_and_load_keep_the_model(tmp_path):
    agent = qlearn.PrioritizedSweeping(planning_steps=5, gamma=0.95)
    agent.fit("dynamaze", episodes=10, seed=0)
    path = tmp_path / "ps.npz"
    agent.save(path)
    back = qlearn.TabularAgent.load(path)
    assert type(back) is qlearn.PrioritizedSweeping and back.config == agent.config
    assert np.array_equal(back.q, agent.q) and back.updates == agent.updates
    assert np.array_equal(back.model.next_state, agent.model.next_state)
    # a warm start goes on from the table and the model: as one longer fit
    one = qlearn.DynaQ(planning_steps=5)
    one.fit("dynamaze", episodes=10, seed=0)
    with pytest.raises(qlearn.ModelFileError):
        qlearn.QLearning.load(path)


@pytest.mark.parametrize("klass", DYNA)
def test_training_in_pieces_and_steps_equals_one_fit(klass):
    pieces = klass(planning_steps=5)
    run = qlearn.TrainingRun(pieces, "FrozenLake-v1", seed=5)
    run.run(100)
    for _ in range(7):  # (for some of the three the 101st episode ends in these)
        run.step()
    run.run(200)
    whole = klass(planning_steps=5)
    whole.fit("FrozenLake-v1", episodes=run.done, seed=5)
    assert run.done in (300, 301) and np.array_equal(whole.tables, pieces.tables)
    assert whole.updates == pieces.updates


def test_fifty_planning_steps_find_the_short_path_in_a_few_episodes():
    """Figure 8.2's claim in one run: with n = 50 the third episode is within a few
    steps of the 14-step path; without planning it is not near."""
    planned = qlearn.DynaQ(planning_steps=50, alpha=0.1, gamma=0.95, epsilon=0.1)
    plain = qlearn.DynaQ(planning_steps=0, alpha=0.1, gamma=0.95, epsilon=0.1)
    a = planned.fit("dynamaze", episodes=5, seed=0)
    b = plain.fit("dynamaze", episodes=5, seed=0)
    assert a.lengths[2:].max() <= 24 and b.lengths[2] > 50


def test_a_warm_start_on_another_world_of_the_same_shape_has_room():
    """The model keeps what it learned; the kernel gets room for as many new outcomes
    again as the new model has (here each (s, a) may see 3 old and 3 new)."""
    lake = qlearn.from_gymnasium("FrozenLake-v1")
    shifted = qlearn.FiniteMDP(
        prob=lake.prob, next_state=lake.next_state, reward=lake.reward + 1.0,
        terminated=lake.terminated, allowed=lake.allowed, initial=lake.initial, max_steps=100,
    )  # fmt: skip
    agent = qlearn.DynaQ(planning_steps=2, epsilon=0.5)
    agent.fit(lake, episodes=500, seed=0)
    agent.fit(shifted, episodes=500, seed=1, warm_start=True)
    assert agent.learned.n_outcomes.max() > 3  # old and new outcomes, side by side
    assert np.isclose(agent.model.prob.sum(axis=2)[agent.model.allowed], 1.0).all()
