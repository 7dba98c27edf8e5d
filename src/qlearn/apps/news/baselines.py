"""The bandit learners the news application sets against each other, on the same
readers: sample-average epsilon-greedy, UCB1, and qlearn's Q-learning with gamma 0.
Regret is exact: after T readers,

    regret(T) = sum_t ( max_a ctr[g_t, a] - ctr[g_t, a_t] )

the expected clicks lost to the choices made, with no noise from the clicks drawn.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.tabular import QLearning
from qlearn.apps.news.env import NewsBanditEnv
from qlearn.apps.news.model import NewsProblem
from qlearn.errors import positive_int


def regret_curve(problem: NewsProblem, served: list[tuple[int, int]]) -> NDArray[np.float64]:
    """Cumulative exact regret after each reader of ``served``.

    Examples
    --------
    >>> p = NewsProblem()
    >>> regret_curve(p, [(0, 1), (0, 0)]).round(2).tolist()   # best for 0 is 1
    [0.0, 0.12]
    """
    ctr = problem.click_rates
    g, a = (np.asarray(x, dtype=np.int64) for x in zip(*served, strict=True))
    return np.cumsum(ctr[g].max(axis=1) - ctr[g, a])


@dataclass(frozen=True)
class BanditRun:
    """A learner's record: its regret curve and the article it would show each segment
    at the end (the highest estimate)."""

    regret: NDArray[np.float64]
    policy: NDArray[np.int64]


def _final(clicks: NDArray[np.float64], shown: NDArray[np.float64]) -> NDArray[np.int64]:
    mean = np.divide(clicks, shown, out=np.zeros_like(clicks), where=shown > 0)
    return np.argmax(mean, axis=1).astype(np.int64)


Choose = Callable[[NDArray[np.float64], NDArray[np.float64]], int]


def _serve(problem: NewsProblem, rounds: int, seed: int, choose: Choose) -> BanditRun:
    """Meet ``rounds`` readers of the seeded stream; ``choose(clicks, shown)`` picks
    the article from the reader's segment's counts so far."""
    rounds = positive_int("rounds", rounds)
    env = NewsBanditEnv(problem)
    env.reset(seed=seed)
    G, M = problem.n_segments, problem.n_articles
    clicks, shown = np.zeros((G, M)), np.zeros((G, M))
    for t in range(rounds):
        g = env.segment
        a = choose(clicks[g], shown[g])
        _, r, *_ = env.step(a)
        clicks[g, a] += r
        shown[g, a] += 1
        if t + 1 < rounds:
            env.reset()
    return BanditRun(regret_curve(problem, env.served), _final(clicks, shown))


def epsilon_greedy(
    problem: NewsProblem, rounds: int, *, epsilon: float = 0.1, seed: int = 0
) -> BanditRun:
    """The sample-average epsilon-greedy bandit, one per segment. Ties among the best
    are broken at random.

    Examples
    --------
    >>> run = epsilon_greedy(NewsProblem(), 20_000, seed=0)
    >>> run.regret.shape, run.policy.tolist()
    ((20000,), [1, 3, 5])
    """
    rng = np.random.default_rng([seed, 1])

    def choose(clicks: NDArray[np.float64], shown: NDArray[np.float64]) -> int:
        if rng.random() < epsilon:
            return int(rng.integers(len(shown)))
        mean = np.divide(clicks, shown, out=np.zeros(len(shown)), where=shown > 0)
        return int(rng.choice(np.flatnonzero(mean == mean.max())))

    return _serve(problem, rounds, seed, choose)


def ucb1(problem: NewsProblem, rounds: int, *, seed: int = 0) -> BanditRun:
    """UCB1 (Auer et al. 2002), one per segment: each article once, then the one of
    highest mean + sqrt(2 ln n / n_a).

    Examples
    --------
    >>> ucb1(NewsProblem(), 3000, seed=0).policy.tolist()
    [1, 3, 5]
    """

    def choose(clicks: NDArray[np.float64], shown: NDArray[np.float64]) -> int:
        untried = np.flatnonzero(shown == 0)
        if len(untried):
            return int(untried[0])
        bonus = np.sqrt(2.0 * math.log(shown.sum()) / shown)
        return int(np.argmax(clicks / shown + bonus))

    return _serve(problem, rounds, seed, choose)


def q_learning(
    problem: NewsProblem,
    rounds: int,
    *,
    alpha: float = 0.05,
    epsilon: float = 0.1,
    seed: int = 0,
) -> BanditRun:
    """qlearn's Q-learning with gamma 0 (each reader is one step) on the same readers,
    through the plain-Python loop.

    Examples
    --------
    >>> q_learning(NewsProblem(), 3000, seed=0).regret.shape
    (3000,)
    """
    env = NewsBanditEnv(problem)
    agent = QLearning(alpha=alpha, gamma=0.0, epsilon=epsilon)
    agent.fit(env, episodes=positive_int("rounds", rounds), seed=seed, progress=False)
    return BanditRun(regret_curve(problem, env.served), np.asarray(agent.policy(), np.int64))
