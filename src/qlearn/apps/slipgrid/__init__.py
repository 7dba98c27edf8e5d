"""The seminar's partly random robot: a grid where moves sometimes slip sideways
(``qlearn/SlipGrid-v0``, also known as ``slipgrid``)."""

from qlearn.apps.slipgrid.env import CLASSIC, SlipGridEnv
from qlearn.envs.registry import register
from qlearn.schedules import linear

# Off-policy: a uniformly random behaviour (epsilon 1) learns the greedy optimum.
register(
    "qlearn/SlipGrid-v0",
    "qlearn.apps.slipgrid.env:SlipGridEnv",
    max_episode_steps=100,
    hyperparameters={"alpha": linear(0.5, 0.01, episodes=80_000), "gamma": 0.95, "epsilon": 1.0},
)

__all__ = ["CLASSIC", "SlipGridEnv"]
