"""The web server's controllers, scored by long-run reward per period: the optimum,
Q-learning online, the best static setting and hill climbing.

The optimum, the static settings and every policy Q-learning holds on the way are
scored exactly (``qlearn.longrun``, from a uniformly random start); the baselines
(``baselines.py``) are the static settings and hill climbing, which is simulated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.tabular import QLearning
from qlearn.apps.webconfig.baselines import HILL_PERIODS, hill_climbing, static_values
from qlearn.apps.webconfig.model import WebConfigProblem
from qlearn.errors import positive_int
from qlearn.longrun import long_run_average
from qlearn.planning import value_iteration
from qlearn.schedules import linear
from qlearn.scores import Scored

GAMMA = 0.9  # the discount the optimum and Q-learning plan with (10 periods ahead)
CHUNK = 5  # episodes of 200 decisions between two exact scorings of Q-learning
CHUNKS = 200  # 200,000 decisions in all
WITHIN = 0.05  # "reached": within 5% of the optimum's long-run reward


@dataclass(frozen=True)
class WebConfigReport:
    problem: WebConfigProblem
    controllers: dict[str, Scored]  # optimal, q_learning, best_static, hill_climbing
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


def webconfig_report(
    problem: WebConfigProblem | None = None,
    *,
    chunks: int = CHUNKS,
    seed: int = 0,
    hill_periods: int = HILL_PERIODS,
) -> WebConfigReport:
    """Every web-configuration figure in one run.

    Examples
    --------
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
    controllers = {
        "optimal": Scored(best, np.asarray(optimal, np.int64)),
        "q_learning": Scored(float(curve[-1, 1]), np.asarray(agent.policy(), np.int64)),
        "best_static": Scored(float(statics[w, k])),
        "hill_climbing": hill_climbing(p, hill_periods, seed=seed),
    }
    return WebConfigReport(
        p, controllers, (p.workers[w], p.keep_alive[k]), curve, reached, stay, seed
    )
