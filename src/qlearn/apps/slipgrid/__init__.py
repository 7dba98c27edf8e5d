"""The seminar's partly random robot: a grid where moves sometimes slip sideways
(``qlearn/SlipGrid-v0``, also known as ``slipgrid``)."""

from typing import Any

from qlearn.application import Application, declare
from qlearn.apps.slipgrid.env import SlipGridEnv
from qlearn.apps.slipgrid.model import CLASSIC, slipgrid_mdp
from qlearn.envs.grids import LEFT_DOWN_RIGHT_UP, Grid, register_grid
from qlearn.envs.registry import register
from qlearn.schedules import linear

# Off-policy: a uniformly random behaviour (epsilon 1) learns the greedy optimum.
register(
    "qlearn/SlipGrid-v0",
    "qlearn.apps.slipgrid.env:SlipGridEnv",
    max_episode_steps=100,
    hyperparameters={"alpha": linear(0.5, 0.01, episodes=80_000), "gamma": 0.95, "epsilon": 1.0},
)


def _grid(kwargs: dict[str, Any]) -> Grid:
    return Grid(tuple(str(r) for r in kwargs.get("layout", CLASSIC)), LEFT_DOWN_RIGHT_UP)


register_grid("qlearn/SlipGrid-v0", _grid)

declare(Application("slipgrid", "The partly random robot"))

__all__ = ["CLASSIC", "SlipGridEnv", "slipgrid_mdp"]
