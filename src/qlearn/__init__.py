"""qlearn: Q-learning at native speed, checked against the exact optimum.

Examples
--------
>>> import qlearn
>>> agent = qlearn.QLearning(alpha=0.1, gamma=0.6, epsilon=0.1)
>>> result = agent.fit("taxi", episodes=20_000, seed=0)
>>> report = qlearn.evaluate(agent, "taxi", episodes=100, seed=1)
>>> report.mean_penalties
0.0
"""

from __future__ import annotations

from typing import Any

from qlearn import apps as _apps  # noqa: F401  (registers qlearn's own environments)
from qlearn._version import __version__
from qlearn.agents import dqn as _dqn
from qlearn.agents.config import TabularConfig, TrainResult
from qlearn.agents.dyna import DynaAgent, DynaConfig, DynaQ, DynaQPlus, PrioritizedSweeping
from qlearn.agents.linear import LinearAgent, LinearConfig, LinearQ, LinearSarsa
from qlearn.agents.many import fit_many
from qlearn.agents.multistep import (
    MultistepAgent,
    MultistepConfig,
    NStepSarsa,
    SarsaLambda,
    TreeBackup,
    WatkinsQLambda,
)
from qlearn.agents.tabular import (
    DoubleQLearning,
    ExpectedSarsa,
    QLearning,
    Sarsa,
    TabularAgent,
    TrainingRun,
)
from qlearn.envs.adapters import as_problem, from_gymnasium
from qlearn.errors import ModelFileError, UserError
from qlearn.evaluate import EvalReport, Optimality, evaluate, evaluate_live, optimality
from qlearn.longrun import chain_distribution, long_run_average, stationary_distribution
from qlearn.mdp import FiniteMDP, outcome_table
from qlearn.planning import (
    PlanResult,
    PolicyValue,
    evaluate_policy,
    modified_policy_iteration,
    policy_iteration,
    solve,
    value_iteration,
)
from qlearn.protocol import Agent, TableAgent
from qlearn.schedules import Schedule, constant, exponential, linear
from qlearn.scores import Scored, mean_interval, wilson_interval
from qlearn.tiles import TileCoder

__all__ = [
    "DQN",
    "Agent",
    "DQNConfig",
    "DoubleQLearning",
    "DynaAgent",
    "DynaConfig",
    "DynaQ",
    "DynaQPlus",
    "EvalReport",
    "ExpectedSarsa",
    "FiniteMDP",
    "LinearAgent",
    "LinearConfig",
    "LinearQ",
    "LinearSarsa",
    "ModelFileError",
    "MultistepAgent",
    "MultistepConfig",
    "NStepSarsa",
    "Optimality",
    "PlanResult",
    "PolicyValue",
    "PrioritizedSweeping",
    "QLearning",
    "Sarsa",
    "SarsaLambda",
    "Schedule",
    "Scored",
    "TableAgent",
    "TileCoder",
    "TabularAgent",
    "TabularConfig",
    "TrainResult",
    "TrainingRun",
    "TreeBackup",
    "UserError",
    "WatkinsQLambda",
    "__version__",
    "as_problem",
    "chain_distribution",
    "constant",
    "evaluate",
    "evaluate_live",
    "evaluate_policy",
    "exponential",
    "fit_many",
    "from_gymnasium",
    "linear",
    "long_run_average",
    "mean_interval",
    "modified_policy_iteration",
    "optimality",
    "outcome_table",
    "policy_iteration",
    "solve",
    "stationary_distribution",
    "value_iteration",
    "wilson_interval",
]


def __getattr__(name: str) -> Any:
    """``qlearn.DQN`` and ``qlearn.DQNConfig`` load torch only when first used."""
    if name in ("DQN", "DQNConfig"):
        return getattr(_dqn, name)
    raise AttributeError(f"module 'qlearn' has no attribute {name!r}")
