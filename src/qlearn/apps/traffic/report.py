"""Every controller on one intersection, scored exactly: the baselines, the optimum of
value iteration and what Q-learning learns without the model.

The scores are long-run averages under each policy's stationary distribution
(``qlearn.longrun``), not sampled: the delay per vehicle is the vehicle-seconds of
waiting per admitted vehicle, the mean queue the vehicles queued (both approaches)
at a decision, and the vehicles turned away are per hour.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.tabular import QLearning
from qlearn.apps.traffic.baselines import BASELINES, webster_cycle
from qlearn.apps.traffic.env import ENV_ID
from qlearn.apps.traffic.model import Intersection
from qlearn.longrun import long_run_average, stationary_distribution
from qlearn.mdp import FiniteMDP
from qlearn.planning import value_iteration
from qlearn.schedules import linear

GAMMA = 0.95  # the discount the optimum and Q-learning are posed with: 20 decisions, 100 s
EPISODES = 5_000  # of an hour each: 3.6 million decisions, under a second in the kernel
CONTROLLERS = ("fixed_time", "webster", "longest_queue", "max_pressure", "optimal", "q_learning")


@dataclass(frozen=True)
class Score:
    """One controller's exact long-run figures."""

    delay_per_vehicle: float  # seconds of waiting per vehicle admitted
    mean_queue: float  # vehicles queued on both approaches at a decision
    turned_away: float  # vehicles an hour that found their queue full
    policy: NDArray[np.int64] = field(repr=False)

    def to_json(self) -> dict[str, Any]:
        return {
            "delay_per_vehicle": self.delay_per_vehicle,
            "mean_queue": self.mean_queue,
            "turned_away": self.turned_away,
            "policy": self.policy.tolist(),
        }


def score(x: Intersection, mdp: FiniteMDP, policy: NDArray[np.int64]) -> Score:
    """The exact long-run figures of ``policy`` on the intersection ``x`` (whose model
    is ``mdp``).

    Example:
        >>> from qlearn.apps.traffic.baselines import fixed_time
        >>> x = Intersection(queue_cap=6)
        >>> s = score(x, x.mdp(), fixed_time(x))
        >>> 0 < s.delay_per_vehicle < 60, s.turned_away >= 0
        (True, True)
    """
    q = x.quantities
    mu = stationary_distribution(mdp, policy)

    def average(name: str) -> float:
        return long_run_average(mdp, policy, q[name], distribution=mu)

    per_hour = 3600.0 / x.step_seconds
    return Score(
        average("waiting") / average("admitted"),
        average("queue"),
        average("turned_away") * per_hour,
        np.asarray(policy, dtype=np.int64),
    )


@dataclass(frozen=True)
class TrafficReport:
    """The scores of every controller, and how the optimum compares."""

    intersection: Intersection
    scores: dict[str, Score]
    webster_cycle: float  # seconds
    q_learning_steps: int
    seed: int

    def improvement(self, over: str, of: str = "optimal") -> float:
        """How much less delay per vehicle ``of`` has than ``over``, in percent."""
        base = self.scores[over].delay_per_vehicle
        return 100.0 * (base - self.scores[of].delay_per_vehicle) / base

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "arrival_rates": list(self.intersection.arrival_rates),
            "states": self.intersection.n_states,
            "gamma": GAMMA,
            "seed": self.seed,
            "webster_cycle_seconds": self.webster_cycle,
            "q_learning_steps": self.q_learning_steps,
        }
        out.update({name: s.to_json() for name, s in self.scores.items()})
        out["improvement_percent"] = {
            "optimal_over_fixed_time": self.improvement("fixed_time"),
            "optimal_over_webster": self.improvement("webster"),
            "q_learning_over_fixed_time": self.improvement("fixed_time", "q_learning"),
            "q_learning_over_webster": self.improvement("webster", "q_learning"),
        }
        return out


def compare_controllers(
    intersection: Intersection | None = None,
    *,
    episodes: int = EPISODES,
    seed: int = 0,
    progress: bool | None = None,
) -> TrafficReport:
    """Score the four baselines, value iteration's optimum and Q-learning's greedy
    policy (trained on ``episodes`` hours from random states, without the model).

    Example:
        >>> r = compare_controllers(Intersection(queue_cap=6), episodes=300)
        >>> r.improvement("fixed_time") > 0
        True
    """
    x = intersection or Intersection()
    mdp = x.mdp(env_id=ENV_ID)
    policies = {name: make(x) for name, make in BASELINES.items()}
    policies["optimal"] = value_iteration(mdp, GAMMA, progress=progress).policy
    agent = QLearning(alpha=linear(0.5, 0.01, episodes=episodes), gamma=GAMMA, epsilon=0.2)
    result = agent.fit(mdp, episodes=episodes, seed=seed, progress=progress)
    policies["q_learning"] = agent.policy()
    scores = {name: score(x, mdp, policies[name]) for name in CONTROLLERS}
    return TrafficReport(x, scores, webster_cycle(x)[0], result.steps, seed)
