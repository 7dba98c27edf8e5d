"""Traffic signal control at one intersection (``qlearn/Traffic-v0``, also known as
``traffic``): the model, the engineers' baselines, exact long-run metrics; and a
corridor of intersections (``qlearn/TrafficCorridor-v0``), generative, for the DQN."""

from qlearn.application import Application, declare
from qlearn.apps.traffic.env import CORRIDOR_ID, ENV_ID, TrafficCorridorEnv, TrafficSignalEnv
from qlearn.apps.traffic.model import Intersection, intersection_mdp
from qlearn.envs.registry import register
from qlearn.schedules import linear

register(
    ENV_ID,
    "qlearn.apps.traffic.env:TrafficSignalEnv",
    max_episode_steps=720,
    hyperparameters={
        "alpha": linear(0.5, 0.01, episodes=5_000),
        "gamma": 0.95,
        "epsilon": 0.2,
    },
)

# No tabular hyperparameters: its states are too many for a table.
register(
    CORRIDOR_ID,
    "qlearn.apps.traffic.env:TrafficCorridorEnv",
    max_episode_steps=360,
    hyperparameters={},
)

declare(
    Application(
        "traffic",
        "Traffic signals",
        commands=("qlearn.apps.traffic.cli:traffic", "qlearn.apps.traffic.cli:corridor"),
    )
)

__all__ = [
    "CORRIDOR_ID",
    "ENV_ID",
    "Intersection",
    "TrafficCorridorEnv",
    "TrafficSignalEnv",
    "intersection_mdp",
]
