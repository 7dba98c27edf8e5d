"""Environment names: aliases, old versions, qlearn's own, and recommended discounts."""

import gymnasium as gym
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
