"""qlearn: Q-learning at native speed, checked against the exact optimum.

Example:
    >>> import qlearn
    >>> agent = qlearn.QLearning(alpha=0.1, gamma=0.6, epsilon=0.1)
    >>> result = agent.fit("taxi", episodes=20_000, seed=0)
    >>> report = qlearn.evaluate(agent, "taxi", episodes=100, seed=1)
    >>> report.mean_penalties
    0.0
"""

from __future__ import annotations

__version__ = "0.1.0"

from qlearn.agents.tabular import (
    DoubleQLearning,
    ExpectedSarsa,
    QLearning,
    Sarsa,
    TabularAgent,
    TabularConfig,
    TrainResult,
    fit_many,
)
from qlearn.evaluate import EvalReport, Optimality, evaluate, optimality
from qlearn.io import ModelFileError
from qlearn.mdp import FiniteMDP
from qlearn.planning import (
    PlanResult,
    PolicyValue,
    evaluate_policy,
    policy_iteration,
    value_iteration,
)
from qlearn.schedules import Schedule, constant, exponential, linear

__all__ = [
    "DQN",
    "DQNConfig",
    "DoubleQLearning",
    "EvalReport",
    "ExpectedSarsa",
    "FiniteMDP",
    "ModelFileError",
    "Optimality",
    "PlanResult",
    "PolicyValue",
    "QLearning",
    "Sarsa",
    "Schedule",
    "TabularAgent",
    "TabularConfig",
    "TrainResult",
    "__version__",
    "constant",
    "evaluate",
    "evaluate_policy",
    "exponential",
    "fit_many",
    "linear",
    "optimality",
    "policy_iteration",
    "value_iteration",
]


def __getattr__(name: str) -> object:
    """``qlearn.DQN`` and ``qlearn.DQNConfig`` load torch only when first used."""
    if name in ("DQN", "DQNConfig"):
        from qlearn.agents import dqn

        return getattr(dqn, name)
    raise AttributeError(f"module 'qlearn' has no attribute {name!r}")
