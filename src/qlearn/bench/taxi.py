"""Speed, side by side in one process: the seminar's plain-Python Taxi loop, the
kernel, and many seeds serial versus parallel. Reported as ratios, each side's
fastest of a few runs taken in turn."""

from __future__ import annotations

import os
import random
import time
from typing import Any

import numpy as np

from qlearn.agents.tabular import QLearning, fit_many
from qlearn.envs.adapters import from_gymnasium
from qlearn.envs.registry import make


def seminar_python_loop(
    episodes: int, *, alpha: float = 0.1, gamma: float = 0.6, epsilon: float = 0.1, seed: int = 0
) -> tuple[int, float]:
    """The seminar's Taxi training loop in plain Python on a live Gymnasium env.

    Written as the tutorial writes it (per step: a random draw, ``np.argmax`` of
    the row, ``env.step``, the update, the penalty and step counts), on
    Gymnasium 1.x's API and without its bootstrap-at-termination bug; its
    per-100-episode printing is left out. Like the tutorial it steps the
    unwrapped env, so early episodes are not cut at 200 steps.
    Returns (steps, seconds).

    Examples
    --------
    >>> steps, seconds = seminar_python_loop(10)
    >>> steps > 0
    True
    """
    env = make("taxi")[0].unwrapped  # the tutorial's gym.make(...).env: no time limit
    rng = random.Random(seed)
    env.action_space.seed(seed)
    q_table = np.zeros((env.observation_space.n, env.action_space.n))
    steps = 0
    t0 = time.perf_counter()
    for i in range(episodes):
        state, _ = env.reset(seed=seed if i == 0 else None)
        epochs, penalties = 0, 0
        done = False
        while not done:
            if rng.uniform(0, 1) < epsilon:
                action = env.action_space.sample()  # explore
            else:
                action = int(np.argmax(q_table[state]))  # exploit
            next_state, reward, terminated, truncated, _ = env.step(action)
            old_value = q_table[state, action]
            next_max = 0.0 if terminated else np.max(q_table[next_state])
            q_table[state, action] = (1 - alpha) * old_value + alpha * (reward + gamma * next_max)
            if reward == -10:
                penalties += 1
            state = next_state
            done = terminated or truncated
            epochs += 1
        steps += epochs
    return steps, time.perf_counter() - t0


def run_taxi_benchmark(
    *,
    episodes: int = 100_000,
    python_episodes: int = 2_000,
    seeds: int = 64,
    seed: int = 0,
    repeats: int = 3,
) -> dict[str, Any]:
    """Measure the three things in one process and return them as a dict.

    The Python loop and the kernel are timed ``repeats`` times, one after the other
    in turn, and each side's fastest run is kept (as ``timeit`` does: the slower
    runs are the machine's noise, and a 20 ms kernel run can lose a quarter to one
    interruption); every run's speed-up is in ``speedups``.

    Examples
    --------
    >>> data = run_taxi_benchmark(episodes=1000, python_episodes=5, seeds=2, repeats=2)
    >>> data["speedup"] > 1 and len(data["speedups"]) == 2
    True
    """
    mdp = from_gymnasium("taxi")
    QLearning().fit(mdp, episodes=10, seed=seed)  # load the compiled kernel before timing
    py_runs, kernel_runs = [], []
    for _ in range(repeats):
        py_runs.append(seminar_python_loop(python_episodes, seed=seed))
        kernel_runs.append(QLearning().fit(mdp, episodes=episodes, seed=seed, progress=False))
    py_steps, py_seconds = min(py_runs, key=lambda run: run[1])
    result = min(kernel_runs, key=lambda run: run.seconds)
    py_rate = py_steps / py_seconds
    return {
        "python_loop": {
            "episodes": python_episodes,
            "steps": py_steps,
            "seconds": py_seconds,
            "steps_per_second": py_rate,
        },
        "kernel": {
            "episodes": episodes,
            "steps": result.steps,
            "seconds": result.seconds,
            "steps_per_second": result.steps_per_second,
            "ns_per_step": 1e9 * result.seconds / result.steps,
        },
        "speedup": result.steps_per_second / py_rate,
        "repeats": repeats,
        "speedups": [
            (run.steps / run.seconds) / (steps / seconds)
            for (steps, seconds), run in zip(py_runs, kernel_runs, strict=True)
        ],
        "many_seeds": many_seeds(mdp, episodes=episodes, seeds=seeds, seed=seed),
    }


def many_seeds(mdp: Any, *, episodes: int, seeds: int, seed: int) -> dict[str, Any]:
    """``seeds`` runs one after another, then on every core (``fit_many``).

    Examples
    --------
    >>> d = many_seeds(from_gymnasium("taxi"), episodes=200, seeds=2, seed=0)
    >>> d["runs"], d["parallel_seconds"] > 0
    (2, True)
    """
    workers = os.cpu_count() or 1
    agents = [QLearning() for _ in range(seeds)]
    run_seeds = list(range(seed, seed + seeds))
    t0 = time.perf_counter()
    fit_many(agents, mdp, episodes=episodes, seeds=run_seeds, workers=1)
    serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    fit_many(agents, mdp, episodes=episodes, seeds=run_seeds, workers=workers)
    parallel = time.perf_counter() - t0
    return {
        "runs": seeds,
        "episodes": episodes,
        "workers": workers,
        "serial_seconds": serial,
        "parallel_seconds": parallel,
        "parallel_speedup": serial / parallel,
    }
