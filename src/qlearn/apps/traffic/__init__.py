"""Traffic signal control at one intersection (``qlearn/Traffic-v0``, also known as
``traffic``): the model, the engineers' baselines, exact long-run metrics."""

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

__all__ = ["ENV_ID", "Intersection", "TrafficSignalEnv", "intersection_mdp"]
