"""The Deep Q-Network (PyTorch, the ``dqn`` extra); torch is imported nowhere else.

network.py the Q-networks (N >= 1 stacked), replay.py the buffers, learner.py the
training step, agent.py the DQN with fit/act/evaluate/save/load, training.py the one
training loop of N >= 1 seeds (fit's N = 1, fit_many's N), selection.py the best
weights each seed keeps, checkpoint.py and logger.py what a long run needs.
``config.py`` and ``logger.py`` need no torch, so the CLI can read the
hyperparameters' help without loading it: ``DQN``, ``DQNResult`` and ``fit_batch``
(batched.py: many seeds at once, on vector.py's envs) load on first use, here and
nowhere else.
"""

from __future__ import annotations

from typing import Any

from qlearn.agents.dqn.config import DQNConfig
from qlearn.agents.registry import declare_learner

# Declared without torch: the class loads when first used.
declare_learner("dqn", "dqn", "qlearn.agents.dqn:DQN", "qlearn.agents.dqn.config:DQNConfig")

__all__ = ["DQN", "DQNConfig", "DQNResult", "evaluate_batch", "fit_batch", "vector_source"]


def __getattr__(name: str) -> Any:
    if name in ("DQN", "DQNResult", "evaluate_batch", "fit_batch", "vector_source"):
        try:
            from qlearn.agents.dqn import agent  # the torch gate
        except ImportError as e:
            raise ImportError(f"DQN needs PyTorch: pip install 'qlearn[dqn]' ({e})") from None
        return getattr(agent, name)
    raise AttributeError(f"module 'qlearn.agents.dqn' has no attribute {name!r}")
