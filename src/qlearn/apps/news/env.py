"""The news bandit as a Gymnasium environment: one reader an episode.

Every learner meets the same readers: the env draws the segment at reset and the
click at the step from its own generator, one draw each, whatever was shown, so
the same seed gives every learner the same stream (common random numbers). It
records what it served, for exact regret (``baselines.regret_curve``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from qlearn.apps.news.model import NewsProblem
from qlearn.errors import discrete_action
from qlearn.scores import categorical

ENV_ID = "qlearn/NewsBandit-v0"
"""The bandit env's Gymnasium id (also known as ``news``)."""


class NewsBanditEnv(gym.Env):
    """One reader an episode: show them an article, see whether they click.

    ## Description
    A reader of a segment (drawn with the problem's ``segment_weights``) arrives;
    the agent shows one article; the reader clicks with probability
    ``ctr[segment, article]``. Every (segment, article) served is kept in
    ``served`` for exact regret.

    ## Action Space
    ``Discrete(articles)``.

    ## Observation Space
    ``Discrete(segments)``: the reader's segment.

    ## Rewards
    1 for a click, 0 otherwise.

    ## Episode End
    Terminated after the one step.

    Made with ``gymnasium.make("qlearn/NewsBandit-v0")`` (or by name, ``news``), the
    problem is ``NewsProblem()``'s.

    Parameters
    ----------
    problem : NewsProblem, optional
        The click rates and segments (default: ``NewsProblem()``).

    Examples
    --------
    >>> env = NewsBanditEnv()
    >>> s, _ = env.reset(seed=0)
    >>> _, r, terminated, *_ = env.step(0)
    >>> terminated, len(env.served)
    (True, 1)
    """

    metadata = {"render_modes": []}

    def __init__(self, problem: NewsProblem | None = None) -> None:
        self.problem = problem or NewsProblem()
        self.observation_space = spaces.Discrete(self.problem.n_segments)
        self.action_space = spaces.Discrete(self.problem.n_articles)
        self._ctr = self.problem.click_rates
        self._cdf = np.cumsum(self.problem.segment_weights)
        self.segment = 0
        self.served: list[tuple[int, int]] = []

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
        >>> env = NewsBanditEnv()
        >>> obs, info = env.reset(seed=0)
        """
        super().reset(seed=seed)
        u = self.np_random.random()
        self.segment = categorical(self._cdf, u)
        return self.segment, {}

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
        >>> env = NewsBanditEnv()
        >>> _ = env.reset(seed=0)
        >>> len(env.step(0))
        5
        """
        a = discrete_action(a, self.problem.n_articles, " (an article)")
        self.served.append((self.segment, a))
        clicked = self.np_random.random() < self._ctr[self.segment, a]
        return self.segment, float(clicked), True, False, {}
