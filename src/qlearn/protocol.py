"""The agent contract: what every qlearn agent does, tabular or deep.

``evaluate()`` and every surface dispatch on these protocols, never on hasattr.
Both are ``runtime_checkable`` over methods only, so ``isinstance`` asks no
property to compute anything.
"""

from __future__ import annotations

import os
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import NDArray

A = TypeVar("A", bound="Agent")


class AgentConfig(Protocol):
    """The hyperparameters every agent has."""

    @property
    def gamma(self) -> float: ...


@runtime_checkable
class Agent(Protocol):
    """An agent: learns with ``fit``, acts greedily with ``act``, is scored by
    ``evaluate`` and kept by ``save`` and ``load``.

    Examples
    --------
    >>> import qlearn
    >>> isinstance(qlearn.QLearning(), Agent), isinstance("random", Agent)
    (True, False)
    """

    env_id: str | None  # the Gymnasium id it was trained on, if any
    env_kwargs: dict[str, Any]

    @property
    def algorithm(self) -> str:
        """Its name in files and reports ("q", "dqn", ...)."""
        ...

    @property
    def config(self) -> AgentConfig:
        """Its hyperparameters (a frozen dataclass)."""
        ...

    def fit(self, env: Any, *args: Any, **kwargs: Any) -> Any:
        """Learn on ``env``; the budget (episodes or steps) is the agent's own keyword.

        Parameters
        ----------
        env : FiniteMDP, gymnasium.Env or str
        *args, **kwargs
            The agent's budget (``episodes=`` or ``steps=``), ``seed=`` and its own options.

        Returns
        -------
        RunResult
            What the fit did (TrainResult, DQNResult).
        """
        ...

    def act(self, obs: Any, action_mask: Any | None = None) -> int:
        """The greedy action for ``obs`` (among ``action_mask``'s, where given).

        Parameters
        ----------
        obs : Any
            An observation.
        action_mask : array_like of bool, optional

        Returns
        -------
        int
        """
        ...

    def evaluate(self, env: Any, *, episodes: int = 100, seed: int | None = 0) -> Any:
        """``qlearn.evaluate`` of the greedy policy: an EvalReport.

        Parameters
        ----------
        env : FiniteMDP, gymnasium.Env or str
        episodes : int, default 100
        seed : int or None, default 0

        Returns
        -------
        EvalReport
        """
        ...

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the agent to ``path`` (atomic, no pickle).

        Parameters
        ----------
        path : str or PathLike
        """
        ...

    @classmethod
    def load(cls: type[A], path: str | os.PathLike[str]) -> A:
        """Read an agent written by ``save``.

        Parameters
        ----------
        path : str or PathLike

        Returns
        -------
        Agent
            The agent the file holds.
        """
        ...


@runtime_checkable
class TableAgent(Agent, Protocol):
    """An agent whose greedy policy covers every state of a finite model: the
    tabular agents, and DQN on a Discrete observation space. It also has ``q``,
    the (S, A) table of action values.

    Examples
    --------
    >>> import qlearn
    >>> isinstance(qlearn.QLearning(), TableAgent)
    True
    """

    def policy(self) -> NDArray[np.int64]:
        """The greedy action in every state.

        Returns
        -------
        ndarray of int64, shape (S,)
        """
        ...
