"""Learning the news bandit online, and judging a policy offline from logged data.

Every learner meets the same readers: ``NewsBanditEnv`` draws the segment at reset
and the click at the step from its own generator, one draw each, whatever was
shown, so the same seed gives every learner the same stream (common random numbers).
The env records what it served, and regret is exact: after T readers,

    regret(T) = sum_t ( max_a ctr[g_t, a] - ctr[g_t, a_t] )

the expected clicks lost to the choices made, with no noise from the clicks drawn.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from qlearn.agents.tabular import QLearning
from qlearn.apps.news.model import NewsProblem
from qlearn.errors import UserError, positive_int


class NewsBanditEnv(gym.Env):
    """One reader an episode: show them an article, see whether they click.

    ## Description
    A reader of a segment (drawn with the problem's ``segment_weights``) arrives;
    the agent shows one article; the reader clicks with probability
    ``ctr[segment, article]``. Every (segment, article) served is kept in
    ``served`` for exact regret.

    ## Action Space
    ``Discrete(articles)``.

    ## Observation Space
    ``Discrete(segments)``: the reader's segment.

    ## Rewards
    1 for a click, 0 otherwise.

    ## Episode End
    Terminated after the one step.

    Example:
        >>> env = NewsBanditEnv()
        >>> s, _ = env.reset(seed=0)
        >>> _, r, terminated, *_ = env.step(0)
        >>> terminated, len(env.served)
        (True, 1)
    """

    metadata = {"render_modes": []}

    def __init__(self, problem: NewsProblem | None = None) -> None:
        self.problem = problem or NewsProblem()
        self.observation_space = spaces.Discrete(self.problem.n_segments)
        self.action_space = spaces.Discrete(self.problem.n_articles)
        self._ctr = self.problem.click_rates
        self._cdf = np.cumsum(self.problem.segment_weights)
        self.segment = 0
        self.served: list[tuple[int, int]] = []

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        u = self.np_random.random()
        self.segment = min(int(np.searchsorted(self._cdf, u, side="right")), len(self._cdf) - 1)
        return self.segment, {}

    def step(self, a: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        a = int(a)
        if not 0 <= a < self.problem.n_articles:
            raise UserError(f"article {a} is out of range 0..{self.problem.n_articles - 1}")
        self.served.append((self.segment, a))
        clicked = self.np_random.random() < self._ctr[self.segment, a]
        return self.segment, float(clicked), True, False, {}


def regret_curve(problem: NewsProblem, served: list[tuple[int, int]]) -> NDArray[np.float64]:
    """Cumulative exact regret after each reader of ``served``.

    Example:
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

    Example:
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

    Example:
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

    Example:
        >>> q_learning(NewsProblem(), 3000, seed=0).regret.shape
        (3000,)
    """
    env = NewsBanditEnv(problem)
    agent = QLearning(alpha=alpha, gamma=0.0, epsilon=epsilon)
    agent.fit(env, episodes=positive_int("rounds", rounds), seed=seed, progress=False)
    return BanditRun(regret_curve(problem, env.served), np.asarray(agent.policy(), np.int64))


# ------------------------------------------------------------------ offline
@dataclass(frozen=True)
class Estimate:
    """An offline estimate of a policy's clicks per reader, with a 95% interval."""

    estimate: float
    low: float
    high: float
    used: int  # logged rounds the estimate rests on

    def covers(self, value: float) -> bool:
        return self.low <= value <= self.high

    def to_json(self) -> dict[str, Any]:
        return {"estimate": self.estimate, "low": self.low, "high": self.high, "used": self.used}


@dataclass(frozen=True)
class Log:
    """Rounds logged under the uniformly random policy."""

    segment: NDArray[np.int64]
    article: NDArray[np.int64]
    click: NDArray[np.float64]
    propensity: float  # the probability the logger gave the article it showed


def log_uniform(problem: NewsProblem, rounds: int, *, seed: int = 0) -> Log:
    """``rounds`` readers shown a uniformly random article each (the logging policy).

    Example:
        >>> log = log_uniform(NewsProblem(), 1000, seed=0)
        >>> len(log.click), log.propensity
        (1000, 0.16666666666666666)
    """
    rounds = positive_int("rounds", rounds)
    rng = np.random.default_rng([seed, 2])
    M = problem.n_articles
    g = np.minimum(
        np.searchsorted(np.cumsum(problem.segment_weights), rng.random(rounds), side="right"),
        problem.n_segments - 1,
    )
    a = rng.integers(M, size=rounds)
    click = (rng.random(rounds) < problem.click_rates[g, a]).astype(np.float64)
    return Log(g.astype(np.int64), a.astype(np.int64), click, 1.0 / M)


Z95 = 1.959963984540054  # the standard normal's 97.5% point


def replay(log: Log, policy: Any) -> Estimate:
    """The replay estimator (Li et al. 2011): the click rate on the rounds where the
    logger happened to show what ``policy`` shows; a Wilson score interval."""
    match = log.article == np.asarray(policy)[log.segment]
    n = int(match.sum())
    if n == 0:
        raise UserError("no logged round matches the policy: log more rounds")
    p = float(log.click[match].mean())
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / (1 + Z95**2 / n)
    return Estimate(p, centre - half, centre + half, n)


def ips(log: Log, policy: Any) -> Estimate:
    """Inverse propensity scoring: the mean of click x [shown = policy's] / propensity
    over every logged round; a normal interval from its sample deviation."""
    match = log.article == np.asarray(policy)[log.segment]
    x = log.click * match / log.propensity
    n = len(x)
    mean, sd = float(x.mean()), float(x.std(ddof=1))
    half = Z95 * sd / math.sqrt(n)
    return Estimate(mean, mean - half, mean + half, n)
