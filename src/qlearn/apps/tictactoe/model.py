"""Tic-tac-toe as a FiniteMDP: one side against a fixed opponent (the opponent's reply
inside the transition), or self-play (each move by whoever is to move)."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.tictactoe.game import EMPTY, O, X, game, other
from qlearn.apps.tictactoe.opponents import move_table, parse_opponent
from qlearn.errors import UserError
from qlearn.mdp import FiniteMDP

ENV_ID = "qlearn/TicTacToe-v0"
WIN_REWARD, DRAW_REWARD, LOSS_REWARD = 1.0, 0.0, -1.0
ILLEGAL_REWARD = -1.0  # marking a taken cell forfeits the game, as in PettingZoo
SIDES = {"x": X, "o": O}
CELL_NAMES = tuple(f"r{c // 3}c{c % 3}" for c in range(9))


@lru_cache(maxsize=1)
def _position_names() -> tuple[str, ...]:
    """Every position's board as nine characters, row by row ("X...O....")."""
    return tuple("".join("." if v == EMPTY else "XO"[v - 1] for v in b) for b in game().boards)


def parse_side(side: str | int) -> int:
    """X or O from "x", "o" (any case) or the mark itself."""
    if side in (X, O):
        return int(side)
    if isinstance(side, str) and side.lower() in SIDES:
        return SIDES[side.lower()]
    raise UserError(f"unknown side {side!r}; valid: x, o")


@lru_cache(maxsize=16)
def _tables(side: int, random_share: float) -> dict[str, NDArray[Any]]:
    """The model of playing ``side`` against the opponent: arrays of shape (N, 9, K)."""
    g = game()
    n, opp = g.n_positions, other(side)
    replies = move_table(random_share, g)
    allowed = (g.child >= 0) & (g.mover[:, None] == side) & ~g.over[:, None]
    after = g.child[allowed]  # the positions the agent's moves lead to
    K = max(1, int((replies[after] > 0).sum(axis=1).max()))  # the most replies anywhere
    prob = np.zeros((n, 9, K))
    next_state = np.repeat(np.arange(n)[:, None, None], 9, axis=1).repeat(K, axis=2)
    reward = np.zeros((n, 9, K))
    terminated = np.ones((n, 9, K), bool)
    prob[:, :, 0] = 1.0  # by default: a forfeit (taken cell) or a dead row
    reward[:, :, 0] = ILLEGAL_REWARD
    for s, a in np.argwhere(allowed):
        s1 = g.child[s, a]
        if g.over[s1]:  # the agent's move ends the game
            reward[s, a, 0] = WIN_REWARD if g.winner[s1] == side else DRAW_REWARD
            next_state[s, a, 0] = s1
            continue
        cells = np.flatnonzero(replies[s1] > 0)
        s2 = g.child[s1, cells]
        k = len(cells)
        prob[s, a, :k] = replies[s1, cells]
        next_state[s, a, :k] = s2
        terminated[s, a, :k] = g.over[s2]
        reward[s, a, :k] = np.where(g.winner[s2] == opp, LOSS_REWARD, DRAW_REWARD)
        next_state[s, a, k:] = s2[0]
    if side == X:
        initial = np.zeros(n)
        initial[0] = 1.0
    else:  # the opponent opens
        initial = np.zeros(n)
        for c in np.flatnonzero(replies[0] > 0):
            initial[g.child[0, c]] += replies[0, c]
    tables = {"prob": prob, "next_state": next_state, "reward": reward}
    tables.update(terminated=terminated, allowed=allowed, initial=initial)
    for t in tables.values():
        t.setflags(write=False)
    return tables


def tictactoe_mdp(
    side: str | int = "x", opponent: str | float = "random", *, starts: str = "empty"
) -> FiniteMDP:
    """Tic-tac-toe for one side against a fixed opponent, as a FiniteMDP.

    States are the 5,478 positions of ``game()``; the agent acts where it is to
    move, on the empty cells (the action mask). The opponent's reply is part of
    the transition. Rewards: +1 win, -1 loss, 0 draw. ``starts="all"`` begins
    episodes uniformly in every position where the agent is to move (exploring
    starts), so learning reaches positions a good opponent never allows.

    Parameters
    ----------
    side : {"x", "o"} or int
        The agent's side.
    opponent : str or float
        "random", "perfect" or "mixed:P".
    starts : {"empty", "all"}
        Episodes from the empty board, or from every position where the agent moves.

    Returns
    -------
    FiniteMDP

    Raises
    ------
    UserError
        An unknown side, opponent or starts.

    Examples
    --------
    >>> mdp = tictactoe_mdp("o", "perfect")
    >>> mdp.n_states, mdp.n_actions, int(mdp.allowed.any(axis=1).sum())
    (5478, 9, 2097)
    """
    mark, share = parse_side(side), parse_opponent(opponent)
    t = _tables(mark, share)
    initial = t["initial"]
    if starts == "all":
        live = t["allowed"].any(axis=1)
        initial = live / live.sum()
    elif starts != "empty":
        raise UserError(f"unknown starts {starts!r}; valid: empty, all")
    return FiniteMDP(
        prob=t["prob"],
        next_state=t["next_state"],
        reward=t["reward"],
        terminated=t["terminated"],
        allowed=t["allowed"],
        initial=initial,
        max_steps=None,
        state_names=_position_names(),
        action_names=CELL_NAMES,
        env_id=ENV_ID,
        env_kwargs={"side": "xo"[mark - 1], "opponent": opponent},
    )


def selfplay_mdp(*, starts: str = "empty") -> FiniteMDP:
    """Tic-tac-toe with the agent on both sides: each step is one move by whoever
    is to move, and the reward (+1 for a winning move) is the mover's.

    Learn it with ``zero_sum=True`` (negamax: the next position's value counts
    against the mover); the table then plays X and O. ``starts="all"`` begins
    episodes uniformly in every unfinished position.

    Parameters
    ----------
    starts : {"empty", "all"}
        As ``tictactoe_mdp``'s.

    Returns
    -------
    FiniteMDP

    Raises
    ------
    UserError
        An unknown starts.

    Examples
    --------
    >>> mdp = selfplay_mdp()
    >>> mdp.n_outcomes, int(mdp.allowed.sum())  # one outcome per move; 16,167 moves
    (1, 16167)
    """
    g = game()
    n = g.n_positions
    allowed = (g.child >= 0) & ~g.over[:, None]
    nxt = np.where(allowed, g.child, np.arange(n)[:, None])
    won = g.winner[nxt] != EMPTY
    live = ~g.over
    if starts == "all":
        initial = live / live.sum()
    elif starts == "empty":
        initial = np.zeros(n)
        initial[0] = 1.0
    else:
        raise UserError(f"unknown starts {starts!r}; valid: empty, all")
    return FiniteMDP(
        prob=np.ones((n, 9, 1)),
        next_state=nxt[:, :, None],
        reward=np.where(allowed & won, WIN_REWARD, DRAW_REWARD)[:, :, None],
        terminated=(g.over[nxt] | ~allowed)[:, :, None],
        allowed=allowed,
        initial=initial,
        max_steps=None,
        state_names=_position_names(),
        action_names=CELL_NAMES,
        env_id=None,
    )
