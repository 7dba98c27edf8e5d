"""A tic-tac-toe agent checked against minimax: every position, every tied move,
then games against the random and the perfect opponent, and the exact odds."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.tabular import TabularAgent
from qlearn.apps.tictactoe.game import game, outcome_probabilities, render
from qlearn.apps.tictactoe.model import parse_side, tictactoe_mdp
from qlearn.apps.tictactoe.opponents import move_table
from qlearn.apps.tictactoe.training import parse_side_name, sides_of
from qlearn.errors import UserError
from qlearn.evaluate import evaluate


def greedy_moves(agent: TabularAgent, side: str, *, ties: str = "split") -> NDArray[np.float64]:
    """The agent's greedy play for ``side`` as a move table (positions, 9).

    ``ties="split"`` spreads each position's probability evenly over the moves
    that tie for the highest Q (as random tie-breaking plays them);
    ``ties="first"`` puts it on the first of them (as ``agent.policy()`` plays).

    Parameters
    ----------
    agent : TabularAgent
    side : str
    ties : {"split", "first"}
        Ties shared evenly, or the first best move.

    Returns
    -------
    ndarray, shape (positions, 9)
        The probability of each move in each position.

    Examples
    --------
    >>> from qlearn.apps.tictactoe import load_model
    >>> greedy_moves(load_model(side="x"), "x").shape
    (5478, 9)
    """
    g = game()
    mark = parse_side(side)
    legal = (g.child >= 0) & (g.mover[:, None] == mark) & ~g.over[:, None]
    if ties == "first":
        table = np.zeros(legal.shape)
        rows = np.flatnonzero(legal.any(axis=1))
        table[rows, agent.policy()[rows]] = 1.0
        return table
    if ties != "split":
        raise UserError(f"unknown ties {ties!r}; valid: split, first")
    masked = np.where(legal, agent.q, -np.inf)
    best = legal & (masked == masked.max(axis=1, keepdims=True))
    n = best.sum(axis=1, keepdims=True)
    return np.divide(best, n, out=np.zeros(best.shape), where=n > 0)


@dataclass(frozen=True)
class Flaw:
    """A position where one of the agent's greedy moves gives away minimax value."""

    board: str
    move: int
    value: int
    value_after: int


@dataclass(frozen=True)
class SideReport:
    """The verification of one side."""

    side: str
    positions: int
    flaws: list[Flaw]
    games: dict[str, dict[str, int]]
    exact: dict[str, dict[str, float]]

    def to_dict(self) -> dict[str, Any]:
        return {
            "side": self.side,
            "positions": self.positions,
            "flaws": len(self.flaws),
            "flaw_examples": [f.__dict__ for f in self.flaws[:5]],
            "games": self.games,
            "exact": self.exact,
        }


def _flaws(agent: TabularAgent, side: str) -> tuple[int, list[Flaw]]:
    g = game()
    mark = parse_side(side)
    moves = greedy_moves(agent, side)
    positions = np.flatnonzero((g.mover == mark) & ~g.over)
    flaws = []
    for s in positions:
        for c in np.flatnonzero(moves[s] > 0):
            if g.move_value[s, c] < g.value[s]:
                flaws.append(
                    Flaw(render(g.boards[s]), int(c), int(g.value[s]), int(g.move_value[s, c]))
                )
    return len(positions), flaws


def _results(returns: NDArray[np.float64]) -> dict[str, int]:
    return {
        "wins": int((returns > 0).sum()),
        "draws": int((returns == 0).sum()),
        "losses": int((returns < 0).sum()),
    }


def verify(
    agent: TabularAgent,
    *,
    games: int = 10_000,
    perfect_games: int = 1_000,
    seed: int = 0,
    sides: list[str] | None = None,
) -> list[SideReport]:
    """Check a tic-tac-toe agent against minimax, for each side it plays.

    Walks every reachable position where the agent is to move and lists each
    greedy move (every tie counts) that lowers the minimax value; then plays
    ``games`` games against the random opponent and ``perfect_games`` against the
    perfect one (the agent plays ``policy()``: the first of tied moves), and gives
    the exact win, draw and loss probabilities against the random opponent of
    that policy and of the perfect player (random among its best moves).

    Parameters
    ----------
    agent : TabularAgent
    games : int
        Games against the random opponent, per side.
    perfect_games : int
        Games against the perfect one, per side.
    seed : int
    sides : list of str, optional
        The sides to check (default: those it plays).

    Returns
    -------
    list of SideReport
        Per side: flaws against minimax, results, exact probabilities.

    Examples
    --------
    >>> from qlearn.apps.tictactoe.training import load_model
    >>> report = verify(load_model(side="x"), games=200, perfect_games=50)
    >>> len(report[0].flaws), report[0].games["random"]["losses"]
    (0, 0)
    """
    out = []
    perfect, random_moves = move_table(0.0), move_table(1.0)
    for side in sides or sides_of(agent):
        side = parse_side_name(side)
        n_positions, flaws = _flaws(agent, side)
        played = {}
        for name, n in (("random", games), ("perfect", perfect_games)):
            mdp = tictactoe_mdp(side, name)
            report = evaluate(agent, mdp, episodes=n, seed=seed, certify=False)
            assert report.returns is not None
            played[name] = _results(report.returns)
        mine = greedy_moves(agent, side, ties="first")
        exact = {}
        for who, moves in (("agent", mine), ("perfect", perfect)):
            x_moves, o_moves = (moves, random_moves) if side == "x" else (random_moves, moves)
            x_win, draw, o_win = outcome_probabilities(x_moves, o_moves)
            win, loss = (x_win, o_win) if side == "x" else (o_win, x_win)
            exact[who] = {"win": win, "draw": draw, "loss": loss}
        out.append(SideReport(side, n_positions, flaws, played, exact))
    return out
