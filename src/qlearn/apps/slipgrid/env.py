"""The seminar's partly random robot: a grid where moves sometimes slip sideways."""

from __future__ import annotations

import numpy as np

from qlearn.apps.slipgrid.model import CLASSIC, parse_layout, slipgrid_mdp
from qlearn.envs.modelenv import ModelEnv
from qlearn.envs.toytext import grid_frame


class SlipGridEnv(ModelEnv):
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

    action_help = " (0 left, 1 down, 2 right, 3 up)"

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
        self.model = slipgrid_mdp(
            layout,
            success_prob=success_prob,
            step_reward=step_reward,
            goal_reward=goal_reward,
            pit_reward=pit_reward,
        )
        super().__init__(render_mode, self.model.n_states, 4)
        self.desc = parse_layout(layout)
        self.nrow, self.ncol = self.desc.shape
        self.initial_state_distrib = self.model.initial
        self.s = int(np.argmax(self.initial_state_distrib))

    def frame(self) -> str:
        """The grid with the robot as ``R``.

        Returns
        -------
        str

        Examples
        --------
        >>> env = SlipGridEnv(render_mode="ansi")
        >>> _ = env.reset(seed=0)
        >>> env.frame().splitlines()             # the robot R on S, bottom left
        ['...G', '.#.P', 'R...']
        """
        return grid_frame("ansi", self.desc, self.s, "R") or ""
