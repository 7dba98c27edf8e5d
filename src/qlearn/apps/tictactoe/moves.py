"""The agent's moves on a board: its greedy cell (ties broken at random), its
Q-values, and whole games on PettingZoo's tictactoe_v3."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.tabular import TabularAgent
from qlearn.apps.tictactoe.game import X, game
from qlearn.apps.tictactoe.pettingzoo_env import CELL_TO_PZ, PLAYER_MARK, board_of, make_pettingzoo
from qlearn.errors import UserError
from qlearn.seeding import streams, uniform_pick


def agent_move(agent: TabularAgent, board: tuple[int, ...], rng: np.random.Generator) -> int:
    """The agent's greedy cell on ``board``, ties broken at random with ``rng``.

    Parameters
    ----------
    agent : TabularAgent
    board : tuple of int
        Nine cells, 0 empty, 1 X, 2 O.
    rng : numpy.random.Generator

    Returns
    -------
    int
        The cell.

    Raises
    ------
    UserError
        A finished or impossible board.

    Examples
    --------
    >>> import numpy as np
    >>> from qlearn.apps.tictactoe import load_model
    >>> agent_move(load_model(side="x"), (0,) * 9, np.random.default_rng(0)) in range(9)
    True
    """
    g = game()
    s = g.position(board)
    if g.over[s]:
        raise UserError("the game is over: no move to make")
    legal = g.child[s] >= 0
    q = np.where(legal, agent.q[s], -np.inf)
    return uniform_pick(np.flatnonzero(q == q.max()), rng.random())


def q_values(agent: TabularAgent, board: tuple[int, ...]) -> NDArray[np.float64]:
    """The agent's Q-values of the nine cells on ``board`` (NaN where taken).

    Parameters
    ----------
    agent : TabularAgent
    board : tuple of int

    Returns
    -------
    ndarray, shape (9,)

    Examples
    --------
    >>> from qlearn.apps.tictactoe import load_model
    >>> q_values(load_model(side="o"), (1, 0, 0, 0, 0, 0, 0, 0, 0)).shape
    (9,)
    """
    g = game()
    s = g.position(board)
    return np.where(g.child[s] >= 0, agent.q[s], np.nan)


def play_pettingzoo(
    x: TabularAgent | None, o: TabularAgent | None, *, games: int = 100, seed: int = 0
) -> dict[str, int]:
    """Play ``games`` games of PettingZoo's ``tictactoe_v3``: X is player_1, O
    player_2; ``None`` plays uniformly random legal moves. Returns the counts of
    X wins, draws and O wins.

    Parameters
    ----------
    x, o : TabularAgent or None
        The players (None: a uniformly random one).
    games : int
    seed : int

    Returns
    -------
    dict
        Wins of each side and draws.

    Examples
    --------
    >>> from qlearn.apps.tictactoe.training import load_model
    >>> play_pettingzoo(load_model(side="x"), None, games=20)["o_wins"]
    0
    """
    rng = streams(seed).agent_rng
    env = make_pettingzoo()
    counts = {"x_wins": 0, "draws": 0, "o_wins": 0}
    for i in range(games):
        env.reset(seed=seed + i)
        r1 = 0.0
        for player in env.agent_iter():
            obs, reward, terminated, truncated, _ = env.last()
            if terminated or truncated:
                if player == "player_1":
                    r1 = float(reward)
                env.step(None)
                continue
            agent = x if PLAYER_MARK[player] == X else o
            if agent is None:
                action = uniform_pick(np.flatnonzero(obs["action_mask"]), rng.random())
            else:
                action = CELL_TO_PZ[agent_move(agent, board_of(obs, player), rng)]
            env.step(action)
        key = "x_wins" if r1 > 0 else "o_wins" if r1 < 0 else "draws"
        counts[key] += 1
    env.close()
    return counts
