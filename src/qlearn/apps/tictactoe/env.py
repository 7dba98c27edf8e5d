"""Tic-tac-toe against a fixed opponent as a Gymnasium env, its model ``tictactoe_mdp``'s
arrays."""

from __future__ import annotations

from functools import cached_property, lru_cache
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from qlearn.apps.tictactoe.game import game, render
from qlearn.apps.tictactoe.model import ENV_ID, parse_side, tictactoe_mdp
from qlearn.envs.toytext import PTable, check_render_mode, p_table, sample_outcome
from qlearn.errors import discrete_action
from qlearn.mdp import FiniteMDP
from qlearn.scores import categorical

__all__ = ["ENV_ID", "TicTacToeEnv"]


@lru_cache(maxsize=16)
def _model(side: int, opponent: str | float) -> FiniteMDP:
    """The env's model, built once per side and opponent (a FiniteMDP is read-only, so
    envs share it; building it takes about 15 ms)."""
    return tictactoe_mdp(side, opponent)


class TicTacToeEnv(gym.Env):
    """Tic-tac-toe against a fixed opponent, one side played by the agent.

    ## Description
    The agent plays ``side`` (X moves first) against ``opponent``: ``"random"``
    (a uniformly random legal move), ``"perfect"`` (minimax, random among equally
    good moves) or ``"mixed:P"`` (random with probability P, else perfect). The
    opponent's reply happens inside ``step``; when the agent plays O, the
    opponent's opening happens inside ``reset``.

    ## Action Space
    ``Discrete(9)``: the cell to mark, ``3 * row + col``. ``info["action_mask"]``
    marks the empty cells.

    ## Observation Space
    ``Discrete(5478)``: the index of the position in ``game().boards``;
    ``info["board"]`` holds the nine cells (0 empty, 1 X, 2 O).

    ## Rewards
    +1 for a win, -1 for a loss, 0 for a draw and every other move. Marking a
    taken cell forfeits the game: -1.

    ## Episode End
    Terminated when the game ends (a line of three, a full board, a forfeit).

    The model is ``tictactoe_mdp``'s arrays (``finite_mdp()``, what
    ``qlearn.from_gymnasium`` reads), shown toy-text style in ``P[s][a]``; the legal
    moves are also in ``action_mask_table``.

    Parameters
    ----------
    render_mode : {"ansi", "human", None}, optional
    side : {"x", "o"}
        The agent's side.
    opponent : str or float
        "random", "perfect" or "mixed:P".

    Examples
    --------
    >>> env = TicTacToeEnv(side="o", opponent="perfect")
    >>> s, info = env.reset(seed=0)
    >>> int(info["action_mask"].sum())  # X has opened: eight cells left
    8
    """

    metadata = {"render_modes": ["ansi", "human"], "render_fps": 2}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        side: str = "x",
        opponent: str | float = "random",
    ) -> None:
        self.render_mode = check_render_mode(render_mode, self.metadata)
        self.side = parse_side(side)
        self.opponent = opponent
        self.model = _model(self.side, opponent)
        self.observation_space = spaces.Discrete(game().n_positions)
        self.action_space = spaces.Discrete(9)
        self.initial_state_distrib = self.model.initial
        self.action_mask_table = self.model.allowed
        self.s = 0

    def finite_mdp(self) -> FiniteMDP:
        """The model as arrays (``tictactoe_mdp``; what ``qlearn.from_gymnasium`` reads).

        Returns
        -------
        FiniteMDP

        Examples
        --------
        >>> env = TicTacToeEnv(render_mode="ansi")
        >>> bool(env.finite_mdp().n_states == env.observation_space.n)
        True
        """
        return self.model

    @cached_property
    def P(self) -> PTable:  # noqa: N802  (Gymnasium's name)
        """``P[s][a]``: (probability, next state, reward, terminated) outcomes of the
        same model (``envs.toytext.p_table``)."""
        return p_table(self.model)

    def _info(self) -> dict[str, Any]:
        return {
            "action_mask": self.action_mask_table[self.s].astype(np.int8),
            "board": tuple(int(v) for v in game().boards[self.s]),
        }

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
        >>> env = TicTacToeEnv(render_mode="ansi")
        >>> obs, info = env.reset(seed=0)
        """
        super().reset(seed=seed)
        self.s = int(categorical(np.cumsum(self.initial_state_distrib), self.np_random.random()))
        if self.render_mode == "human":
            self.render()
        return self.s, self._info()

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """One step (Gymnasium's step).

        Parameters
        ----------
        action : int
            An element of the action space.

        Returns
        -------
        tuple
            (int observation, reward, terminated, truncated, info).

        Examples
        --------
        >>> env = TicTacToeEnv(render_mode="ansi")
        >>> _ = env.reset(seed=0)
        >>> len(env.step(0))
        5
        """
        a = discrete_action(action, 9, " (a cell)")
        m = self.model
        k = sample_outcome(m, self.s, a, self.np_random)
        r = float(m.reward[self.s, a, k])
        terminated = bool(m.terminated[self.s, a, k])
        self.s = int(m.next_state[self.s, a, k])
        if self.render_mode == "human":
            self.render()
        return self.s, r, terminated, False, self._info()

    def render(self) -> str | None:
        """The state as text, with render_mode "ansi" (else None).

        Returns
        -------
        str or None

        Examples
        --------
        >>> env = TicTacToeEnv(render_mode="ansi")
        >>> _ = env.reset(seed=0)
        >>> isinstance(env.render(), (str, type(None)))
        True
        """
        text = render(game().boards[self.s])
        if self.render_mode == "ansi":
            return text
        if self.render_mode == "human":
            print(text + "\n")
        return None
