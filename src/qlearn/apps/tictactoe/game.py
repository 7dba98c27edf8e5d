"""Tic-tac-toe as tables: every position reachable from the empty board, the moves
between them, and the exact minimax value of each (memoised once per process).

Cells are numbered 0..8 row by row (cell = 3 * row + col); a board holds 0 for an
empty cell, 1 for X and 2 for O. X moves first.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError

EMPTY, X, O = 0, 1, 2  # noqa: E741 (O is the mark's name)
MARKS = {EMPTY: ".", X: "X", O: "O"}
LINES = ((0, 1, 2), (3, 4, 5), (6, 7, 8), (0, 3, 6), (1, 4, 7), (2, 5, 8), (0, 4, 8), (2, 4, 6))
WIN, DRAW, LOSS = 1, 0, -1


Board = Sequence[int] | NDArray[np.int8]


def winner(board: Board) -> int:
    """X or O if that side has three in a line, else EMPTY.

    Parameters
    ----------
    board : tuple of int

    Returns
    -------
    int

    Examples
    --------
    >>> winner((1, 1, 1, 2, 2, 0, 0, 0, 0))
    1
    """
    for a, b, c in LINES:
        if board[a] != EMPTY and board[a] == board[b] == board[c]:
            return int(board[a])
    return EMPTY


def to_move(board: Board) -> int:
    """Whose turn it is: X when both have as many marks, else O."""
    n_x = sum(1 for v in board if v == X)
    n_o = sum(1 for v in board if v == O)
    return X if n_x == n_o else O


def other(side: int) -> int:
    """The opponent of X or O."""
    return O if side == X else X


def render(board: Board) -> str:
    """The board as three rows of X, O and dots.

    Parameters
    ----------
    board : tuple of int
        Nine cells, 0 empty, 1 X, 2 O.

    Returns
    -------
    str

    Examples
    --------
    >>> print(render((1, 0, 0, 0, 2, 0, 0, 0, 0)))
    X . .
    . O .
    . . .
    """
    return "\n".join(" ".join(MARKS[int(board[3 * r + c])] for c in range(3)) for r in range(3))


@dataclass(frozen=True)
class Game:
    """All positions reachable from the empty board, in order of the number of marks.

    ``boards[s]`` is position s; ``child[s, c]`` the position after the player to
    move marks cell c (-1 where c is taken or the game is over); ``mover[s]`` is X
    or O; ``winner[s]`` X, O or EMPTY; ``over[s]`` whether the game has ended.
    ``value[s]`` is the minimax value for the player to move (WIN, DRAW, LOSS;
    for a finished game, from the view of the player who would move next) and
    ``move_value[s, c]`` the value to the mover of marking c (-2 where illegal).

    Attributes
    ----------
    boards : ndarray of int8, shape (positions, 9)
    child : ndarray of int64, shape (positions, 9)
    mover, winner : ndarray of int8
    over : ndarray of bool
    value : ndarray of int8
    move_value : ndarray of int8, shape (positions, 9)
    index : dict
        A board's position.

    Examples
    --------
    >>> g = game()
    >>> g.n_positions, int(g.child[0, 4]) > 0
    (5478, True)
    """

    boards: NDArray[np.int8]
    child: NDArray[np.int64]
    mover: NDArray[np.int8]
    winner: NDArray[np.int8]
    over: NDArray[np.bool_]
    value: NDArray[np.int8]
    move_value: NDArray[np.int8]
    index: dict[tuple[int, ...], int]

    @property
    def n_positions(self) -> int:
        return len(self.boards)

    def position(self, board: Board) -> int:
        """The index of a board; a ValueError if it cannot arise from the empty board.

        Parameters
        ----------
        board : tuple of int
            Nine cells.

        Returns
        -------
        int

        Raises
        ------
        UserError
            A board no game reaches.

        Examples
        --------
        >>> game().position((0,) * 9)
        0
        """
        key = tuple(int(v) for v in board)
        if len(key) != 9 or any(v not in (EMPTY, X, O) for v in key):
            raise UserError(f"a board is 9 cells of 0 (empty), 1 (X) or 2 (O), got {key}")
        try:
            return self.index[key]
        except KeyError:
            raise UserError(
                f"the board {key} cannot arise in a game from the empty board"
            ) from None


@lru_cache(maxsize=1)
def game() -> Game:
    """The solved game (built once per process, in about a tenth of a second).

    Returns
    -------
    Game

    Examples
    --------
    >>> g = game()
    >>> g.n_positions, int(g.value[0])  # 5,478 positions; a draw with best play
    (5478, 0)
    """
    boards: list[tuple[int, ...]] = [(EMPTY,) * 9]
    index = {boards[0]: 0}
    children: list[list[int]] = []
    s = 0
    while s < len(boards):  # breadth first: children have one mark more
        b = boards[s]
        row = [-1] * 9
        if winner(b) == EMPTY and EMPTY in b:
            mark = to_move(b)
            for c in range(9):
                if b[c] == EMPTY:
                    nb = b[:c] + (mark,) + b[c + 1 :]
                    if nb not in index:
                        index[nb] = len(boards)
                        boards.append(nb)
                    row[c] = index[nb]
        children.append(row)
        s += 1
    arr = np.array(boards, dtype=np.int8)
    child = np.array(children, dtype=np.int64)
    n = len(boards)
    mover = np.array([to_move(b) for b in boards], dtype=np.int8)
    won = np.array([winner(b) for b in boards], dtype=np.int8)
    over = (won != EMPTY) | (arr != EMPTY).all(axis=1)
    value = np.zeros(n, dtype=np.int8)
    move_value = np.full((n, 9), -2, dtype=np.int8)
    for s in range(n - 1, -1, -1):  # children first
        if over[s]:
            value[s] = LOSS if won[s] != EMPTY else DRAW  # the last mover won, or a draw
            continue
        legal = child[s] >= 0
        move_value[s, legal] = -value[child[s, legal]]
        value[s] = move_value[s].max()
    for a in (arr, child, mover, won, over, value, move_value):
        a.setflags(write=False)
    return Game(arr, child, mover, won, over, value, move_value, index)


def outcome_probabilities(
    x_moves: NDArray[np.float64], o_moves: NDArray[np.float64], g: Game | None = None
) -> tuple[float, float, float]:
    """Exact (P(X wins), P(draw), P(O wins)) of a game between two move tables.

    Each table is (positions, 9): the probability of each cell where that side is
    to move. Solved by pushing probability forward through the positions, not
    sampled.

    Examples
    --------
    >>> from qlearn.apps.tictactoe.opponents import move_table
    >>> perfect = move_table(0.0)
    >>> [round(p, 12) for p in outcome_probabilities(perfect, perfect)]  # always a draw
    [0.0, 1.0, 0.0]
    """
    g = g or game()
    reach = np.zeros(g.n_positions)
    reach[0] = 1.0
    x_win = draw = o_win = 0.0
    for s in range(g.n_positions):  # children come after their parents
        p = reach[s]
        if p == 0.0:
            continue
        if g.over[s]:
            w = g.winner[s]
            if w == X:
                x_win += p
            elif w == O:
                o_win += p
            else:
                draw += p
            continue
        moves = x_moves[s] if g.mover[s] == X else o_moves[s]
        legal = g.child[s] >= 0
        reach[g.child[s, legal]] += p * moves[legal]
    return float(x_win), float(draw), float(o_win)
