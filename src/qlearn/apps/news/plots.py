"""The bandit learners' regret curves over seeds, with 95% bands."""

from __future__ import annotations

import os

import numpy as np

from qlearn.apps.news import baselines
from qlearn.apps.news.model import NewsProblem
from qlearn.plots import band, figure, save_figure

LEARNERS = {
    "epsilon-greedy (0.1)": baselines.epsilon_greedy,
    "UCB1": baselines.ucb1,
    "Q-learning (gamma 0, alpha 0.05, epsilon 0.1)": baselines.q_learning,
}


def regret_figure(
    path: str | os.PathLike[str],
    problem: NewsProblem | None = None,
    *,
    rounds: int = 20_000,
    seeds: range = range(5),
) -> dict[str, np.ndarray]:
    """Each learner's exact regret against readers served, the mean over ``seeds`` with
    a 95% band, as a PNG; returns the curves (seeds x rounds) per learner."""
    p = problem or NewsProblem()
    curves = {
        name: np.stack([learn(p, rounds, seed=s).regret for s in seeds])
        for name, learn in LEARNERS.items()
    }
    fig, ax = figure(figsize=(8, 4.8), dpi=100)
    x = np.arange(1, rounds + 1)
    for name, c in curves.items():
        band(ax, x, c, label=name)
    ax.set_xlabel("readers served")
    ax.set_ylabel("regret (expected clicks lost)")
    ax.set_title(f"news bandit: exact regret, mean of {len(seeds)} seeds, 95% band")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    save_figure(fig, path)
    return curves
