"""The seminar's partly random robot: a grid where moves sometimes slip sideways
(``qlearn/SlipGrid-v0``, also known as ``slipgrid``)."""

from qlearn.apps.slipgrid.env import CLASSIC, SlipGridEnv
from qlearn.envs.registry import register

register(
    "qlearn/SlipGrid-v0", "qlearn.apps.slipgrid.env:SlipGridEnv", max_episode_steps=100, gamma=0.95
)

__all__ = ["CLASSIC", "SlipGridEnv"]
