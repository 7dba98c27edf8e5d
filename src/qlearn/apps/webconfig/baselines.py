"""The web server's baselines: every static setting, scored exactly under the load's
own stationary mix, and online hill climbing, simulated."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.webconfig.model import MOVES, WebConfigProblem
from qlearn.errors import positive_int
from qlearn.longrun import chain_distribution
from qlearn.scores import Scored, categorical, mean_interval

HILL_PERIODS = 200_000


def static_values(p: WebConfigProblem) -> NDArray[np.float64]:
    """(workers, keep-alives): each setting's long-run reward if it is never changed
    (the load's own stationary mix of rewards).

    Examples
    --------
    >>> static_values(WebConfigProblem()).shape
    (4, 3)
    """
    load = chain_distribution(p.load_transitions)
    return np.tensordot(load, p.rewards, axes=1)


def hill_climbing(
    p: WebConfigProblem, periods: int = HILL_PERIODS, *, probe_every: int = 10, seed: int = 0
) -> Scored:
    """Online hill climbing: every ``probe_every`` periods it tries a random neighbouring
    setting (one setting one level up or down) for one period, and keeps it unless that
    period's reward fell below the last one of the setting it came from (so it walks
    across plateaus, such as every overloaded setting's timeout).
    Scored: the mean reward per period over ``periods`` and a 95% interval (batch
    means of 100 batches); it keeps a memory of rewards, so it is no policy.

    Examples
    --------
    >>> h = hill_climbing(WebConfigProblem(), 2_000, seed=0)
    >>> h.low <= h.value <= h.high, h.policy is None
    (True, True)
    """
    periods = positive_int("periods", periods)
    probe_every = positive_int("probe_every", probe_every)
    rng = np.random.default_rng([seed, 3])
    cdf = np.cumsum(np.asarray(p.load_transitions), axis=1)
    W, K = len(p.workers), len(p.keep_alive)
    load, w, k = 0, 0, 0
    rewards = np.empty(periods)
    last = -np.inf  # the current setting's last reward
    trying: tuple[int, int] | None = None  # the setting we came from, while on trial
    for t in range(periods):
        load = categorical(cdf[load], rng.random())
        r = float(p.rewards[load, w, k])
        rewards[t] = r
        if trying is not None:  # the trial's period: keep the neighbour unless worse
            if r < last:
                w, k = trying
            else:
                last = r
            trying = None
            continue
        last = r
        if (t + 1) % probe_every == 0:
            moves = [(w + d, k) for d in MOVES if d and 0 <= w + d < W]
            moves += [(w, k + d) for d in MOVES if d and 0 <= k + d < K]
            trying = (w, k)
            w, k = moves[int(rng.integers(len(moves)))]
    return mean_interval(rewards, batches=100)
