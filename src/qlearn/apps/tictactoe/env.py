"""Tic-tac-toe against a fixed opponent as a Gymnasium env, its model ``tictactoe_mdp``'s
arrays."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from qlearn.apps.tictactoe.game import game, render
from qlearn.apps.tictactoe.model import ENV_ID, parse_side, tictactoe_mdp
from qlearn.envs.modelenv import ModelEnv
from qlearn.mdp import FiniteMDP

__all__ = ["ENV_ID", "TicTacToeEnv"]


@lru_cache(maxsize=16)
def _model(side: int, opponent: str | float) -> FiniteMDP:
    """The env's model, built once per side and opponent (a FiniteMDP is read-only, so
    envs share it; building it takes about 15 ms)."""
    return tictactoe_mdp(side, opponent)


class TicTacToeEnv(ModelEnv):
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
    action_help = " (a cell)"

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        side: str = "x",
        opponent: str | float = "random",
    ) -> None:
        self.side = parse_side(side)
        self.opponent = opponent
        self.model = _model(self.side, opponent)
        super().__init__(render_mode, game().n_positions, 9)
        self.initial_state_distrib = self.model.initial
        self.action_mask_table = self.model.allowed

    def extra_info(self) -> dict[str, Any]:
        """The nine cells of the board (0 empty, 1 X, 2 O).

        Returns
        -------
        dict

        Examples
        --------
        >>> env = TicTacToeEnv()
        >>> _ = env.reset(seed=0)
        >>> env.extra_info()
        {'board': (0, 0, 0, 0, 0, 0, 0, 0, 0)}
        """
        return {"board": tuple(int(v) for v in game().boards[self.s])}

    def frame(self) -> str:
        """The board as text.

        Returns
        -------
        str

        Examples
        --------
        >>> env = TicTacToeEnv()
        >>> _ = env.reset(seed=0)
        >>> print(env.frame())
        . . .
        . . .
        . . .
        """
        return render(game().boards[self.s])
