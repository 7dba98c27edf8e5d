"""Environment names: aliases, old versions, qlearn's own, and recommended discounts."""

import gymnasium as gym
import numpy as np
import pytest

from qlearn import UserError
from qlearn.envs import make, recommended_gamma, resolve


def test_taxi_aliases_resolve_to_installed_taxi():
    latest = resolve("taxi")
    assert latest.startswith("Taxi-v")
    assert resolve("Taxi-v3") == latest
    assert resolve("TAXI") == latest


@pytest.mark.parametrize(
    "name,env_id",
    [
        ("slipgrid", "qlearn/SlipGrid-v0"),
        ("SlipGrid", "qlearn/SlipGrid-v0"),
        ("tictactoe", "qlearn/TicTacToe-v0"),
        ("frozenlake", "FrozenLake-v1"),
    ],
)
def test_own_environments_have_short_names(name, env_id):
    assert resolve(name) == env_id
    assert env_id in gym.registry


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(UserError, match="unknown environment 'Nope-v0'; valid: .*slipgrid.*taxi"):
        resolve("Nope-v0")


def test_unknown_keyword_is_a_user_error():
    with pytest.raises(UserError, match="Taxi"):
        make("taxi", colour="red")


@pytest.mark.parametrize(
    "env_id,gamma",
    [
        ("Taxi-v3", 0.6),
        ("qlearn/SlipGrid-v0", 0.95),
        ("qlearn/TicTacToe-v0", 0.9),
        ("CartPole-v1", None),
        (None, None),
    ],
)
def test_recommended_discounts(env_id, gamma):
    assert recommended_gamma(env_id) == gamma


# Long episodes cut short: a thousand of each still reach every kind of state these
# envs have (the gymnasium contract is about each step, not about long episodes).
_STEPS = {
    "qlearn/Traffic-v0": 30,
    "qlearn/TrafficCorridor-v0": 30,
    "qlearn/DynaMaze-v0": 200,  # (a random walk takes hundreds of steps to the goal)
    "qlearn/BlockingMaze-v0": 200,
    "qlearn/ShortcutMaze-v0": 200,
}


@pytest.mark.parametrize("env_id", sorted(k for k in gym.registry if k.startswith("qlearn/")))
def test_every_env_takes_every_action_of_its_space(env_id):
    # Gymnasium's contract: any element of action_space is a valid argument to step()
    # (random exploration sends actions a mask forbids).
    kwargs = {"max_episode_steps": _STEPS[env_id]} if env_id in _STEPS else {}
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(0)
    steps = 0
    for episode in range(1_000):
        obs, _ = env.reset(seed=episode)
        assert env.observation_space.contains(obs)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            assert env.observation_space.contains(obs), (env_id, obs)
            assert np.isfinite(reward), (env_id, reward)
            done = terminated or truncated
            steps += 1
    assert steps >= 1_000
