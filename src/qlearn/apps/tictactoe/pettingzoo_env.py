"""PettingZoo's classic tic-tac-toe (``tictactoe_v3``) seen through qlearn's tables.

PettingZoo numbers its actions down the columns (0 1 2 is the first column) and
hands each player a two-plane observation of its own and the opponent's marks;
qlearn numbers cells along the rows and names positions by their index in
``game()``. The helpers here translate; ``PettingZooSelfPlay`` turns the
two-player AEC env into a one-agent Gymnasium env in which the agent makes every
move, so a zero-sum agent trains on the real PettingZoo game.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from qlearn.apps.tictactoe.game import EMPTY, O, X, game

# PettingZoo action i marks row i % 3, column i // 3; the map is its own inverse.
PZ_TO_CELL = tuple(3 * (i % 3) + i // 3 for i in range(9))
CELL_TO_PZ = PZ_TO_CELL
PLAYER_MARK = {"player_1": X, "player_2": O}


def make_pettingzoo(**kwargs: Any) -> Any:
    """PettingZoo's ``tictactoe_v3`` AEC env, or a clear error without PettingZoo.

    Examples
    --------
    >>> env = make_pettingzoo()
    >>> env.possible_agents
    ['player_1', 'player_2']
    """
    try:
        import pettingzoo
    except ImportError as e:
        raise ImportError(
            f"PettingZoo's tic-tac-toe needs the pettingzoo extra: "
            f"pip install 'qlearn[pettingzoo]' ({e})"
        ) from None
    if hasattr(pettingzoo, "make"):  # the registry of PettingZoo 1.27 and later
        return pettingzoo.make("aec", "classic/tictactoe-v3", **kwargs)
    from pettingzoo.classic import tictactoe_v3

    return tictactoe_v3.env(**kwargs)


def board_of(observation: dict[str, Any], player: str) -> tuple[int, ...]:
    """The board (qlearn's cells) from a PettingZoo observation of ``player``.

    Examples
    --------
    >>> obs = {"observation": np.zeros((3, 3, 2), np.int8)}
    >>> obs["observation"][1, 0, 0] = 1  # square 3: player_1's mark at PettingZoo action 3
    >>> board_of(obs, "player_1")[1]  # row 0, column 1
    1
    """
    planes = np.asarray(observation["observation"])
    mine, theirs = planes[:, :, 0].reshape(9), planes[:, :, 1].reshape(9)
    me = PLAYER_MARK[player]
    opp = O if me == X else X
    board = [EMPTY] * 9
    for i in range(9):
        if mine[i]:
            board[PZ_TO_CELL[i]] = me
        elif theirs[i]:
            board[PZ_TO_CELL[i]] = opp
    return tuple(board)


class PettingZooSelfPlay(gym.Env):
    """PettingZoo's tic-tac-toe with one agent making the moves of both players.

    ## Description
    Each step is one move by whoever is to move in the wrapped ``tictactoe_v3``
    env. Train it with a zero-sum agent (``QLearning(zero_sum=True)``): it gives
    the same Q-table, bit for bit, as the kernel on ``selfplay_mdp()``.

    ## Action Space
    ``Discrete(9)``: qlearn's cell ``3 * row + col``.

    ## Observation Space
    ``Discrete(5478)``: the position index in ``game()``.

    ## Rewards
    The mover's: +1 for the winning move, 0 otherwise, -1 for a move onto a taken
    cell, which ends the game (PettingZoo's reward to the player who moved).

    ## Episode End
    Terminated when PettingZoo ends the game.

    Examples
    --------
    >>> env = PettingZooSelfPlay()
    >>> s, info = env.reset(seed=0)
    >>> s, int(info["action_mask"].sum())
    (0, 9)
    """

    metadata = {"render_modes": []}

    def __init__(self, pz_env: Any | None = None) -> None:
        self.pz = pz_env if pz_env is not None else make_pettingzoo()
        g = game()
        self.observation_space = spaces.Discrete(g.n_positions)
        self.action_space = spaces.Discrete(9)
        self.action_mask_table = (g.child >= 0) & ~g.over[:, None]
        self.s = 0

    def _observe(self) -> int:
        player = self.pz.agent_selection
        obs = self.pz.observe(player)
        self.s = game().position(board_of(obs, player))
        return self.s

    def _info(self) -> dict[str, NDArray[np.int8]]:
        return {"action_mask": self.action_mask_table[self.s].astype(np.int8)}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self.pz.reset(seed=seed)
        return self._observe(), self._info()

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        mover = self.pz.agent_selection
        self.pz.step(CELL_TO_PZ[int(action)])
        r = float(self.pz.rewards[mover])
        terminated = bool(self.pz.terminations[mover])
        truncated = bool(self.pz.truncations[mover])
        if not (terminated or truncated):
            self._observe()
        else:  # the final board, for whoever looks
            g = game()
            board = list(g.boards[self.s])
            if board[int(action)] == EMPTY:  # a move onto a taken cell forfeits, board as it was
                board[int(action)] = g.mover[self.s]
                self.s = g.position(board)
        return self.s, r, terminated, truncated, self._info()
