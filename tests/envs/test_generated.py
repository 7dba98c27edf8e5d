"""Models built from arrays: FrozenLake equal to Gymnasium's P table, random MDPs."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.toy_text.frozen_lake import generate_random_map

import qlearn
from qlearn.envs.adapters import _table
from qlearn.envs.generated import frozen_lake, random_mdp

FIELDS = ("prob", "next_state", "reward", "terminated", "allowed", "initial")


def from_p_table(**kwargs):
    """The model the slow way: gymnasium.make, then its P dict read cell by cell."""
    env = gym.make("FrozenLake-v1", **kwargs)
    return _table(env, "FrozenLake-v1", kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"is_slippery": False},
        {"map_name": "8x8"},
        {"desc": generate_random_map(12, seed=3), "success_rate": 0.6},
        {"desc": generate_random_map(9, seed=4), "reward_schedule": (5, -2, -0.5)},
        {"desc": ["SFFH", "FHFG"], "is_slippery": False, "max_episode_steps": 7},
    ],
)
def test_frozen_lake_from_its_map_is_gymnasiums_p_table(kwargs):
    fast, slow = qlearn.from_gymnasium("FrozenLake-v1", **kwargs), from_p_table(**kwargs)
    for name in FIELDS:
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    assert fast.max_steps == slow.max_steps and fast.env_id == "FrozenLake-v1"


def test_frozen_lake_8x8_id_and_aliases_take_the_fast_path():
    fast = qlearn.from_gymnasium("frozenlake8x8")
    slow = _table(gym.make("FrozenLake8x8-v1"), "FrozenLake8x8-v1", {})
    assert fast.n_states == 64 and np.array_equal(fast.next_state, slow.next_state)
    assert fast.max_steps == 200


def test_a_500_by_500_frozen_lake_builds_and_solves():
    mdp = qlearn.from_gymnasium("FrozenLake-v1", desc=generate_random_map(500, seed=0))
    assert mdp.prob.shape == (250_000, 4, 3)
    plan = qlearn.modified_policy_iteration(mdp, 0.99, tol=1e-8)
    goal = 250_000 - 1
    # The episode has ended at the goal: V* is 0 there, and V within the bound of it
    # (modified policy iteration returns the middle of MacQueen's bounds, everywhere).
    assert abs(plan.V[goal]) <= plan.bound <= 1e-8
    assert 0.0 < plan.V[0] < 1.0


def test_frozen_lake_refuses_bad_maps():
    with pytest.raises(qlearn.UserError, match=r"map cell \(0, 1\) is 'X'; valid: S, F, H, G"):
        frozen_lake(["SX", "FG"])
    with pytest.raises(qlearn.UserError, match="needs a start cell S"):
        frozen_lake(["FF", "FG"])
    with pytest.raises(qlearn.UserError, match="success_rate must be in"):
        frozen_lake(["SG"], success_rate=2.0)


def test_random_mdp_is_seeded_and_valid():
    a, b = random_mdp(500, 3, 2, seed=5), random_mdp(500, 3, 2, seed=5)
    assert np.array_equal(a.prob, b.prob) and np.array_equal(a.next_state, b.next_state)
    assert not np.array_equal(a.reward, random_mdp(500, 3, 2, seed=6).reward)
    ends = random_mdp(2000, 2, 2, seed=0, terminal_probability=0.25)
    assert 0.2 < ends.terminated.mean() < 0.3
    f32 = random_mdp(500, 3, 1, seed=5, float32_rewards=True)
    assert (
        f32.reward.dtype == np.float64
        and f32.reward.astype(np.float32).astype(float).tolist() == f32.reward.tolist()
    )
    assert 0 <= f32.reward.min() and f32.reward.max() < 1 and len(np.unique(f32.reward)) > 1000
    with pytest.raises(qlearn.UserError, match="n_states must be a positive integer"):
        random_mdp(0, 2, 2, seed=0)
