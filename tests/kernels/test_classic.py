"""Mountain Car's and CartPole's kernels against Gymnasium's envs: 10,000 steps each,
the same observations, rewards and endings, bit for bit, with resets drawn from the
same stream (the env's ``np_random`` for the same seed)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from qlearn.kernels.classic import (
    CAR_TIME_LIMIT,
    POLE_TIME_LIMIT,
    cartpole_reset,
    cartpole_step,
    mountain_car_reset,
    mountain_car_step,
)
from qlearn.kernels.pcg import pcg_state
from qlearn.seeding import streams

STEPS = 10_000


def _actions(seed: int, n: int, k: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, k, n)


def test_mountain_car_is_gymnasium_s_step_for_step():
    """Random pushes mixed with pushing along the velocity (so episodes also end at the
    goal, not only at the 200-step limit)."""
    rs = streams(7)
    env = gym.make("MountainCar-v0")
    obs, _ = env.reset(seed=rs.env_seed)
    st = pcg_state(rs.env_rng)
    x, v = mountain_car_reset(st)
    coin, random_action = np.random.default_rng(1).random(STEPS), _actions(2, STEPS, 3)
    t, goals, cuts = 0, 0, 0
    for i in range(STEPS):
        assert np.array_equal(obs, np.array([x, v], dtype=np.float32)), i
        a = int(random_action[i]) if coin[i] < 0.3 else (2 if v >= 0 else 0)
        obs, r, terminated, truncated, _ = env.step(a)
        x, v, r_k, done = mountain_car_step(x, v, a)
        t += 1
        assert (r, terminated, truncated) == (r_k, done, t >= CAR_TIME_LIMIT), i  # (both at once)
        if terminated or truncated:
            goals, cuts = goals + terminated, cuts + (truncated and not terminated)
            obs, _ = env.reset()
            x, v = mountain_car_reset(st)
            t = 0
    assert goals > 20 and cuts > 0  # both endings met, many times


def test_cartpole_is_gymnasium_s_step_for_step():
    rs = streams(3)
    env = gym.make("CartPole-v1")
    obs, _ = env.reset(seed=rs.env_seed)
    st = pcg_state(rs.env_rng)
    state = np.empty(4)
    cartpole_reset(st, state)
    actions = _actions(4, STEPS, 2)
    t, falls = 0, 0
    for i in range(STEPS):
        assert np.array_equal(obs, state.astype(np.float32)), i
        obs, r, terminated, truncated, _ = env.step(int(actions[i]))
        r_k, done = cartpole_step(state, int(actions[i]))
        t += 1
        assert (r, terminated, truncated) == (r_k, done, t >= POLE_TIME_LIMIT), i
        if terminated or truncated:
            falls += terminated
            obs, _ = env.reset()
            cartpole_reset(st, state)
            t = 0
    assert falls > 100
