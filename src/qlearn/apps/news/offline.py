"""Judging a news policy offline, from readers logged under the uniformly random
policy: the replay estimator and inverse propensity scoring, each with a 95%
interval."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.news.model import NewsProblem
from qlearn.errors import UserError, positive_int
from qlearn.scores import Scored, categorical, mean_interval, wilson_interval


@dataclass(frozen=True)
class Estimate(Scored):
    """An offline estimate of a policy's clicks per reader (``value``), with a 95%
    interval, and the logged rounds it rests on."""

    used: int = 0

    value_name: ClassVar[str] = "estimate"
    has_policy: ClassVar[bool] = False


@dataclass(frozen=True)
class Log:
    """Rounds logged under the uniformly random policy."""

    segment: NDArray[np.int64]
    article: NDArray[np.int64]
    click: NDArray[np.float64]
    propensity: float  # the probability the logger gave the article it showed


def log_uniform(problem: NewsProblem, rounds: int, *, seed: int = 0) -> Log:
    """``rounds`` readers shown a uniformly random article each (the logging policy).

    Examples
    --------
    >>> log = log_uniform(NewsProblem(), 1000, seed=0)
    >>> len(log.click), log.propensity
    (1000, 0.16666666666666666)
    """
    rounds = positive_int("rounds", rounds)
    rng = np.random.default_rng([seed, 2])
    M = problem.n_articles
    g = categorical(np.cumsum(problem.segment_weights), rng.random(rounds))
    a = rng.integers(M, size=rounds)
    click = (rng.random(rounds) < problem.click_rates[g, a]).astype(np.float64)
    return Log(g.astype(np.int64), a.astype(np.int64), click, 1.0 / M)


def replay(log: Log, policy: Any) -> Estimate:
    """The replay estimator (Li et al. 2011): the click rate on the rounds where the
    logger happened to show what ``policy`` shows; a Wilson score interval."""
    match = log.article == np.asarray(policy)[log.segment]
    n = int(match.sum())
    if n == 0:
        raise UserError("no logged round matches the policy: log more rounds")
    clicks = float(log.click[match].sum())
    low, high = wilson_interval(clicks, n)
    return Estimate(clicks / n, low=low, high=high, used=n)


def ips(log: Log, policy: Any) -> Estimate:
    """Inverse propensity scoring: the mean of click x [shown = policy's] / propensity
    over every logged round; a normal interval from its sample deviation."""
    match = log.article == np.asarray(policy)[log.segment]
    x = log.click * match / log.propensity
    s = mean_interval(x)
    return Estimate(s.value, low=s.low, high=s.high, used=len(x))
