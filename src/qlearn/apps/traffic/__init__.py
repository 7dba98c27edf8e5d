"""Traffic signal control at one intersection (``qlearn/Traffic-v0``, also known as
``traffic``): the model, the engineers' baselines, exact long-run metrics; and a
corridor of intersections (``qlearn/TrafficCorridor-v0``), generative, for the DQN."""

import gymnasium as gym

from qlearn.apps.traffic.corridor import CORRIDOR_ID, TrafficCorridorEnv
from qlearn.apps.traffic.env import ENV_ID, TrafficSignalEnv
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
if CORRIDOR_ID not in gym.registry:
    gym.register(
        CORRIDOR_ID,
        entry_point="qlearn.apps.traffic.corridor:TrafficCorridorEnv",
        max_episode_steps=360,
    )

__all__ = [
    "CORRIDOR_ID",
    "ENV_ID",
    "Intersection",
    "TrafficCorridorEnv",
    "TrafficSignalEnv",
    "intersection_mdp",
]
