"""The Deep Q-Network (PyTorch, the ``dqn`` extra); torch is imported nowhere else.

network.py the Q-network, replay.py the buffer, learner.py the training step,
agent.py the DQN with fit/act/evaluate/save/load, training.py the steps of its fit,
checkpoint.py and logger.py what a long run needs. ``config.py`` and ``logger.py``
need no torch, so the CLI can read the hyperparameters' help without loading it:
``DQN`` and ``DQNResult`` load on first use, here and nowhere else.
"""

from __future__ import annotations

from typing import Any

from qlearn.agents.dqn.config import DQNConfig

__all__ = ["DQN", "DQNConfig", "DQNResult"]


def __getattr__(name: str) -> Any:
    if name in ("DQN", "DQNResult"):
        try:
            from qlearn.agents.dqn import agent  # the torch gate
        except ImportError as e:
            raise ImportError(f"DQN needs PyTorch: pip install 'qlearn[dqn]' ({e})") from None
        return getattr(agent, name)
    raise AttributeError(f"module 'qlearn.agents.dqn' has no attribute {name!r}")
