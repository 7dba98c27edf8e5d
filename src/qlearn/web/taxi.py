"""Taxi for the page: one episode of a trained agent and one of a random agent, each a
list of frames (the state decoded, the action taken, the reward), steps and penalties
counted."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from qlearn.agents.tabular import QLearning
from qlearn.envs.adapters import from_gymnasium
from qlearn.mdp import FiniteMDP
from qlearn.plots.taxi import ACTIONS, LOCATIONS, decode

PENALTY = -10.0  # Taxi's reward for a pickup or dropoff in the wrong place


@lru_cache(maxsize=1)
def _taxi() -> tuple[FiniteMDP, np.ndarray]:
    mdp = from_gymnasium("taxi")
    agent = QLearning(alpha=0.1, gamma=0.6, epsilon=0.1)  # the seminar's
    agent.fit(mdp, episodes=100_000, seed=0, progress=False)
    return mdp, agent.policy()


def _episode(mdp: FiniteMDP, act: Any, rng: np.random.Generator, start: int) -> dict[str, Any]:
    s, frames, penalties, total = start, [], 0, 0.0
    limit = mdp.max_steps or 200
    for _ in range(limit):
        a = int(act(s))
        k = int(rng.choice(mdp.n_outcomes, p=mdp.prob[s, a]))
        r = float(mdp.reward[s, a, k])
        row, col, passenger, destination = decode(s)
        frames.append({"taxi": [row, col], "passenger": passenger, "destination": destination,
                       "action": ACTIONS[a], "reward": r})  # fmt: skip
        penalties += r <= PENALTY
        total += r
        done = bool(mdp.terminated[s, a, k])
        s = int(mdp.next_state[s, a, k])
        if done:
            break
    row, col, passenger, destination = decode(s)
    frames.append({"taxi": [row, col], "passenger": passenger, "destination": destination,
                   "action": None, "reward": None})  # fmt: skip
    return {"steps": len(frames) - 1, "penalties": penalties, "return": total, "frames": frames}


def episodes(seed: int) -> dict[str, Any]:
    """Both agents from the same start, drawn with ``seed``.

    Examples
    --------
    >>> e = episodes(1)
    >>> e["trained"]["penalties"], e["trained"]["steps"] < 20
    (0, True)
    """
    mdp, policy = _taxi()
    rng = np.random.default_rng(seed)
    start = int(rng.choice(mdp.n_states, p=mdp.initial))
    trained = _episode(mdp, lambda s: policy[s], np.random.default_rng([seed, 1]), start)
    wander = np.random.default_rng([seed, 2])
    random = _episode(
        mdp, lambda s: wander.integers(mdp.n_actions), np.random.default_rng([seed, 3]), start
    )
    return {
        "seed": seed,
        "locations": [list(x) for x in LOCATIONS],
        "trained": trained,
        "random": random,
    }
