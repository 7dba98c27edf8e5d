"""The web server's controllers, scored by long-run reward per period: the optimum,
Q-learning online, the best static setting and hill climbing.

The optimum, the static settings and every policy Q-learning holds on the way are
scored exactly (``qlearn.longrun``, from a uniformly random start). Hill climbing
keeps a memory of rewards, so it is not a policy of the model's states: it is
simulated, and its score is the mean of a long run with a 95% interval.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.tabular import QLearning
from qlearn.apps.webconfig.model import MOVES, WebConfigProblem
from qlearn.errors import positive_int
from qlearn.longrun import long_run_average
from qlearn.planning import value_iteration
from qlearn.schedules import linear

GAMMA = 0.9  # the discount the optimum and Q-learning plan with (10 periods ahead)
CHUNK = 5  # episodes of 200 decisions between two exact scorings of Q-learning
CHUNKS = 200  # 200,000 decisions in all
WITHIN = 0.05  # "reached": within 5% of the optimum's long-run reward
HILL_PERIODS = 200_000


@dataclass(frozen=True)
class Controller:
    """A controller's long-run reward per period, and its policy where it has one."""

    value: float
    policy: NDArray[np.int64] | None = field(default=None, repr=False)
    low: float | None = None  # a 95% interval, for a simulated controller
    high: float | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "value": self.value,
            "policy": None if self.policy is None else self.policy.tolist(),
        }
        if self.low is not None:
            out["low"], out["high"] = self.low, self.high
        return out


@dataclass(frozen=True)
class WebConfigReport:
    problem: WebConfigProblem
    controllers: dict[str, Controller]  # optimal, q_learning, best_static, hill_climbing
    static_setting: tuple[int, float]  # workers, keep-alive of the best static setting
    curve: NDArray[np.float64] = field(repr=False)  # (chunks, 2): decisions, exact value
    decisions_to_reach: int | None  # decisions until it is first within 5% of the optimum
    decisions_to_stay: int | None  # decisions from which it stays within 5% to the end
    seed: int

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {n: c.to_json() for n, c in self.controllers.items()}
        out["best_static"]["setting"] = {
            "workers": self.static_setting[0],
            "keep_alive": self.static_setting[1],
        }
        out["q_learning"]["decisions_to_within_5_percent"] = self.decisions_to_reach
        out["q_learning"]["decisions_to_stay_within_5_percent"] = self.decisions_to_stay
        out["q_learning"]["decisions"] = int(self.curve[-1, 0])
        out["gamma"], out["seed"] = GAMMA, self.seed
        return out


def static_values(p: WebConfigProblem) -> NDArray[np.float64]:
    """(workers, keep-alives): each setting's long-run reward if it is never changed
    (the load's own stationary mix of rewards)."""
    P = np.asarray(p.load_transitions)
    w, v = np.linalg.eig(P.T)
    load = np.real(v[:, np.argmin(np.abs(w - 1.0))])
    load = load / load.sum()
    return np.tensordot(load, p.rewards, axes=1)


def hill_climbing(
    p: WebConfigProblem, periods: int = HILL_PERIODS, *, probe_every: int = 10, seed: int = 0
) -> tuple[float, float, float]:
    """Online hill climbing: every ``probe_every`` periods it tries a random neighbouring
    setting (one setting one level up or down) for one period, and keeps it unless that
    period's reward fell below the last one of the setting it came from (so it walks
    across plateaus, such as every overloaded setting's timeout).
    Returns the mean reward per period over ``periods`` and a 95% interval (batch
    means of 100 batches)."""
    periods = positive_int("periods", periods)
    probe_every = positive_int("probe_every", probe_every)
    rng = np.random.default_rng([seed, 3])
    P = np.cumsum(np.asarray(p.load_transitions), axis=1)
    W, K = len(p.workers), len(p.keep_alive)
    load, w, k = 0, 0, 0
    rewards = np.empty(periods)
    last = -np.inf  # the current setting's last reward
    trying: tuple[int, int] | None = None  # the setting we came from, while on trial
    for t in range(periods):
        load = min(int(np.searchsorted(P[load], rng.random(), side="right")), len(P) - 1)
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
    batches = rewards[: periods - periods % 100].reshape(100, -1).mean(axis=1)
    mean = float(rewards.mean())
    half = 1.96 * float(batches.std(ddof=1)) / 10.0
    return mean, mean - half, mean + half


def webconfig_report(
    problem: WebConfigProblem | None = None,
    *,
    chunks: int = CHUNKS,
    seed: int = 0,
    hill_periods: int = HILL_PERIODS,
) -> WebConfigReport:
    """Every web-configuration figure in one run.

    Example:
        >>> r = webconfig_report(chunks=5, hill_periods=2_000)
        >>> r.controllers["optimal"].value >= r.controllers["best_static"].value
        True
    """
    p = problem or WebConfigProblem()
    mdp = p.mdp()
    optimal = value_iteration(mdp, GAMMA).policy
    best = long_run_average(mdp, optimal)
    statics = static_values(p)
    w, k = np.unravel_index(int(np.argmax(statics)), statics.shape)
    agent = QLearning(alpha=linear(0.3, 0.01, episodes=CHUNK * chunks), gamma=GAMMA, epsilon=0.1)
    curve = np.zeros((positive_int("chunks", chunks), 2))
    reached: int | None = None
    decisions = 0
    for i in range(chunks):
        result = agent.fit(
            mdp,
            episodes=CHUNK,
            seed=seed + i,
            warm_start=i > 0,
            first_episode=i * CHUNK,
            progress=False,
        )
        decisions += result.steps
        value = long_run_average(mdp, agent.policy())
        curve[i] = decisions, value
        if reached is None and value >= best - WITHIN * abs(best):
            reached = decisions
    close = curve[:, 1] >= best - WITHIN * abs(best)
    stay: int | None = None
    if close[-1]:  # within at the end: from the scoring after the last one that was not
        misses = np.flatnonzero(~close)
        stay = int(curve[misses[-1] + 1 if len(misses) else 0, 0])
    hill, low, high = hill_climbing(p, hill_periods, seed=seed)
    controllers = {
        "optimal": Controller(best, np.asarray(optimal, np.int64)),
        "q_learning": Controller(float(curve[-1, 1]), np.asarray(agent.policy(), np.int64)),
        "best_static": Controller(float(statics[w, k])),
        "hill_climbing": Controller(hill, None, low, high),
    }
    return WebConfigReport(
        p, controllers, (p.workers[w], p.keep_alive[k]), curve, reached, stay, seed
    )
