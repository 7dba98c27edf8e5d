"""The seminar's partly random robot: a grid where moves sometimes slip sideways."""

from __future__ import annotations

from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from qlearn.apps.slipgrid.model import CLASSIC, parse_layout, slipgrid_mdp
from qlearn.envs.toytext import PTable, check_render_mode, grid_frame, p_table, sample_outcome
from qlearn.errors import discrete_action
from qlearn.mdp import FiniteMDP
from qlearn.scores import categorical


class SlipGridEnv(gym.Env):
    """A robot on a grid whose moves are partly random, partly under its control.

    ## Description
    The robot starts on ``S`` and wants the goal ``G`` without falling into the
    pit ``P``; ``#`` is a wall. The intended move succeeds with probability
    ``success_prob`` (0.8) and otherwise slips to each side with half of the rest
    (0.1 each). Bumping into a wall or the edge leaves the robot where it is. The
    default layout is the classic 4x3 grid of Russell and Norvig.

    ## Action Space
    ``Discrete(4)``: 0 left, 1 down, 2 right, 3 up (FrozenLake's order).

    ## Observation Space
    ``Discrete(rows * cols)``: the cell ``row * cols + col``.

    ## Rewards
    ``goal_reward`` (+1) on reaching G, ``pit_reward`` (-1) on falling into P,
    ``step_reward`` (-0.04) for every other move.

    ## Episode End
    Terminated on G or P; truncated after ``max_episode_steps`` (100 when made
    with ``gymnasium.make("qlearn/SlipGrid-v0")``).

    The model is ``slipgrid_mdp``'s arrays (``finite_mdp()``, what
    ``qlearn.from_gymnasium`` reads), and ``P[s][a]`` shows them as Gymnasium's
    ``(probability, next_state, reward, terminated)`` lists.

    Parameters
    ----------
    render_mode : {"ansi", None}, optional
        Text frames, or none.
    layout, success_prob, step_reward, goal_reward, pit_reward
        As ``slipgrid_mdp``'s.

    Examples
    --------
    >>> env = SlipGridEnv()
    >>> s, info = env.reset(seed=0)
    >>> s, int(env.observation_space.n)
    (8, 12)
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        layout: tuple[str, ...] | list[str] = CLASSIC,
        success_prob: float = 0.8,
        step_reward: float = -0.04,
        goal_reward: float = 1.0,
        pit_reward: float = -1.0,
    ) -> None:
        self.render_mode = check_render_mode(render_mode, self.metadata)
        self.model = slipgrid_mdp(
            layout,
            success_prob=success_prob,
            step_reward=step_reward,
            goal_reward=goal_reward,
            pit_reward=pit_reward,
        )
        self.desc = parse_layout(layout)
        self.nrow, self.ncol = self.desc.shape
        self.observation_space = spaces.Discrete(self.model.n_states)
        self.action_space = spaces.Discrete(4)
        self.initial_state_distrib = self.model.initial
        self.s = int(np.argmax(self.initial_state_distrib))
        self.lastaction: int | None = None

    def finite_mdp(self) -> FiniteMDP:
        """The model as arrays (what ``qlearn.from_gymnasium`` reads).

        Returns
        -------
        FiniteMDP

        Examples
        --------
        >>> env = SlipGridEnv(render_mode="ansi")
        >>> bool(env.finite_mdp().n_states == env.observation_space.n)
        True
        """
        return self.model

    @cached_property
    def P(self) -> PTable:  # noqa: N802  (Gymnasium's name)
        """The toy-text table of the same model (``envs.toytext.p_table``)."""
        return p_table(self.model)

    def step(self, a: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """One step (Gymnasium's step).

        Parameters
        ----------
        a : int
            The action: an element of the action space.

        Returns
        -------
        tuple
            (int observation, reward, terminated, truncated, info).

        Examples
        --------
        >>> env = SlipGridEnv(render_mode="ansi")
        >>> _ = env.reset(seed=0)
        >>> len(env.step(0))
        5
        """
        m, s = self.model, self.s
        a = discrete_action(a, m.n_actions, " (0 left, 1 down, 2 right, 3 up)")
        k = sample_outcome(m, s, a, self.np_random)
        self.s, self.lastaction = int(m.next_state[s, a, k]), a
        reward, terminated = float(m.reward[s, a, k]), bool(m.terminated[s, a, k])
        return self.s, reward, terminated, False, {"prob": float(m.prob[s, a, k])}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        """Start an episode (Gymnasium's reset).

        Parameters
        ----------
        seed : int, optional
            Seeds the env's generator.
        options : dict, optional
            Unused.

        Returns
        -------
        tuple
            (int observation, info).

        Examples
        --------
        >>> env = SlipGridEnv(render_mode="ansi")
        >>> obs, info = env.reset(seed=0)
        """
        super().reset(seed=seed)
        self.s = int(categorical(np.cumsum(self.initial_state_distrib), self.np_random.random()))
        self.lastaction = None
        return int(self.s), {"prob": 1.0}

    def render(self) -> str | None:
        """The state as text, with render_mode "ansi" (else None).

        Returns
        -------
        str or None

        Examples
        --------
        >>> env = SlipGridEnv(render_mode="ansi")
        >>> _ = env.reset(seed=0)
        >>> isinstance(env.render(), (str, type(None)))
        True
        """
        return grid_frame(self.render_mode, self.desc, self.s, "R")
