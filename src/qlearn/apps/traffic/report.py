"""Every controller on one intersection, scored exactly: the baselines, the optimum of
value iteration and what Q-learning learns without the model.

The scores are long-run averages under each policy's stationary distribution
(``qlearn.longrun``), not sampled: the delay per vehicle is the vehicle-seconds of
waiting per admitted vehicle, the mean queue the vehicles queued (both approaches)
at a decision, and the vehicles turned away are per hour.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from qlearn.agents import dqn  # its DQN loads torch (the dqn extra) when first used
from qlearn.agents.tabular import QLearning
from qlearn.apps.traffic.baselines import (
    BASELINES,
    fixed_time_action,
    max_pressure_action,
    webster_cycle,
)
from qlearn.apps.traffic.env import ENV_ID, TrafficCorridorEnv
from qlearn.apps.traffic.model import Intersection
from qlearn.errors import positive_int
from qlearn.longrun import long_run_average, stationary_distribution
from qlearn.mdp import FiniteMDP
from qlearn.planning import value_iteration
from qlearn.schedules import linear
from qlearn.scores import Scored, mean_interval

GAMMA = 0.95  # the discount the optimum and Q-learning are posed with: 20 decisions, 100 s
EPISODES = 5_000  # of an hour each: 3.6 million decisions, under a second in the kernel
CONTROLLERS = ("fixed_time", "webster", "longest_queue", "max_pressure", "optimal", "q_learning")


@dataclass(frozen=True)
class Score(Scored):
    """One controller's exact long-run figures: the delay per vehicle (``value``,
    seconds of waiting per vehicle admitted), the vehicles queued on both approaches
    at a decision, and the vehicles an hour that found their queue full."""

    mean_queue: float = 0.0
    turned_away: float = 0.0

    value_name: ClassVar[str] = "delay_per_vehicle"

    @property
    def delay_per_vehicle(self) -> float:
        return self.value


def score(x: Intersection, mdp: FiniteMDP, policy: NDArray[np.int64]) -> Score:
    """The exact long-run figures of ``policy`` on the intersection ``x`` (whose model
    is ``mdp``).

    Examples
    --------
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
        np.asarray(policy, dtype=np.int64),
        mean_queue=average("queue"),
        turned_away=average("turned_away") * per_hour,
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

    Examples
    --------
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


# ------------------------------------------------------------ the corridor, sampled
@dataclass(frozen=True)
class CorridorScore(Scored):
    """A controller's delay per vehicle (``value``) over seeded episodes, with a 95%
    interval, the vehicles an hour turned away, and the episodes it rests on."""

    turned_away: float = 0.0
    episodes: int = 0

    value_name: ClassVar[str] = "delay_per_vehicle"
    has_policy: ClassVar[bool] = False  # a controller of the live env, not of states

    @property
    def delay_per_vehicle(self) -> float:
        return self.value


def score_corridor(
    act: Any, *, n: int = 2, episodes: int = 20, steps: int = 360, seed: int = 1000, **kw: Any
) -> CorridorScore:
    """Run ``act(env, obs, info) -> action`` for ``episodes`` seeded episodes of ``steps``
    decisions; the delay per vehicle (waiting per admitted vehicle) of each episode,
    their mean and a 95% interval over episodes."""
    episodes, steps = positive_int("episodes", episodes), positive_int("steps", steps)
    env = TrafficCorridorEnv(n, **kw)
    delays, turned = [], 0
    for e in range(episodes):
        obs, info = env.reset(seed=seed + e)
        for _ in range(steps):
            obs, _, _, _, info = env.step(act(env, obs, info))
        delays.append(env.waited / max(env.admitted, 1))
        turned += env.turned_away
    d = mean_interval(delays)
    hours = episodes * steps * env.signal.step_seconds / 3600.0
    return CorridorScore(
        d.value, low=d.low, high=d.high, turned_away=turned / hours, episodes=episodes
    )


DQN_STEPS = 50_000


@dataclass(frozen=True)
class CorridorReport:
    """The corridor's controllers scored on the same unseen episodes."""

    scores: dict[str, CorridorScore]  # dqn, max_pressure, fixed_time
    intersections: int
    steps: int  # the DQN's training steps
    seed: int

    def to_json(self) -> dict[str, Any]:
        return {
            **{k: v.to_json() for k, v in self.scores.items()},
            "intersections": self.intersections,
            "steps": self.steps,
            "seed": self.seed,
        }


def compare_corridor(
    n: int = 2, *, steps: int = DQN_STEPS, seed: int = 0, episodes: int = 20
) -> CorridorReport:
    """Train the DQN on the corridor (rewards scaled by 0.01, gamma 0.95) and score it,
    max pressure and fixed time on the same seeded episodes (from seed 1000 on, which
    training never saw).

    Examples
    --------
    >>> r = compare_corridor(steps=500, episodes=2)
    >>> sorted(r.to_json())
    ['dqn', 'fixed_time', 'intersections', 'max_pressure', 'seed', 'steps']
    """
    env = gym.wrappers.TimeLimit(TrafficCorridorEnv(n, reward_scale=0.01), 360)
    agent = dqn.DQN(gamma=0.95)
    agent.fit(env, steps=positive_int("steps", steps), seed=seed, progress=False)

    def greedy(e: TrafficCorridorEnv, obs: Any, info: dict[str, Any]) -> int:
        return int(agent.act(obs, info["action_mask"]))

    scores = {
        "dqn": score_corridor(greedy, n=n, episodes=episodes),
        "max_pressure": score_corridor(
            lambda e, o, i: max_pressure_action(e), n=n, episodes=episodes
        ),
        "fixed_time": score_corridor(lambda e, o, i: fixed_time_action(e), n=n, episodes=episodes),
    }
    return CorridorReport(scores, n, steps, seed)
