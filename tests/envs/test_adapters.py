"""Gymnasium to FiniteMDP: the P table read exactly, and the refusals."""

import gymnasium as gym
import numpy as np
import pytest

import qlearn
from qlearn import FiniteMDP, UserError


@pytest.mark.parametrize(
    "env_id,kwargs,shape,max_steps",
    [
        ("Taxi-v4", {}, (500, 6, 1), 200),
        ("Taxi-v4", {"is_rainy": True}, (500, 6, 3), 200),
        ("FrozenLake-v1", {}, (16, 4, 3), 100),
        ("FrozenLake-v1", {"is_slippery": False}, (16, 4, 1), 100),
        ("FrozenLake-v1", {"map_name": "8x8"}, (64, 4, 3), 100),
        ("FrozenLake8x8-v1", {"is_slippery": False}, (64, 4, 1), 200),
        ("CliffWalking-v1", {}, (48, 4, 1), None),
    ],
)
def test_from_gymnasium_reads_the_table(env_id, kwargs, shape, max_steps):
    import gymnasium as gym

    mdp = qlearn.from_gymnasium(env_id, **kwargs)
    assert mdp.prob.shape == shape
    assert mdp.max_steps == max_steps
    env = gym.make(env_id, **kwargs)
    u = env.unwrapped
    np.testing.assert_array_equal(mdp.initial, u.initial_state_distrib)
    for s in range(0, mdp.n_states, 7):
        for a in range(mdp.n_actions):
            for k, (p, s2, r, t) in enumerate(u.P[s][a]):
                assert (mdp.prob[s, a, k], mdp.next_state[s, a, k]) == (p, s2)
                assert (mdp.reward[s, a, k], mdp.terminated[s, a, k]) == (r, t)
    assert mdp.env_id == env_id and mdp.env_kwargs == kwargs


def test_fickle_taxi_is_refused():
    with pytest.raises(UserError, match="fickle_passenger=True is refused: .*outside the P table"):
        qlearn.from_gymnasium("taxi", fickle_passenger=True)


def test_env_without_table_is_refused():
    with pytest.raises(UserError, match="no P table"):
        qlearn.from_gymnasium("CartPole-v1")


def test_as_problem_gives_the_env_itself_when_there_is_no_table():
    assert isinstance(qlearn.as_problem("taxi"), FiniteMDP)
    env = qlearn.as_problem("CartPole-v1")
    assert isinstance(env, gym.Env) and not isinstance(env, FiniteMDP)
    with pytest.raises(UserError, match="expected a FiniteMDP, a Gymnasium env or an environment"):
        qlearn.as_problem(42)


def test_action_mask_table_becomes_the_mask():
    from qlearn.apps.tictactoe import TicTacToeEnv

    env = TicTacToeEnv(side="x")
    mdp = qlearn.from_gymnasium(env)
    assert np.array_equal(mdp.allowed, env.action_mask_table)
    assert not mdp.allowed.all()
