"""Tic-tac-toe against a trained agent at the terminal, as in the seminar's demo.

A user surface: it reads answers, draws the board and keeps the score; the
moves come from ``qlearn.agents.tictactoe``. Nothing typed can crash it: a bad
answer is explained and the question asked again; end of input or Ctrl-C says
goodbye and exits cleanly.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from qlearn.apps.tictactoe.game import EMPTY, MARKS, O, X, winner
from qlearn.apps.tictactoe.moves import agent_move, q_values

Ask = Callable[[str], str]
Say = Callable[[str], None]


class _Quit(Exception):
    """The person left: end of input or Ctrl-C."""


def draw(board: tuple[int, ...] | list[int]) -> str:
    """The board with row and column numbers.

    Examples
    --------
    >>> print(draw((1, 0, 0, 0, 2, 0, 0, 0, 0)))
         0   1   2
     0   X |   |
        ---+---+---
     1     | O |
        ---+---+---
     2     |   |
    """
    rows = ["     0   1   2"]
    for r in range(3):
        cells = [MARKS[int(board[3 * r + c])].replace(".", " ") for c in range(3)]
        rows.append((f" {r}   " + " | ".join(cells)).rstrip())
        if r < 2:
            rows.append("    ---+---+---")
    return "\n".join(rows)


def draw_q(q: Any) -> str:
    """The agent's Q-values on the board (``taken`` where a cell is not free)."""
    rows = [
        "The agent's Q-values here (its view, higher is better):",
        "          0        1        2",
    ]
    for r in range(3):
        cells = ["  taken" if np.isnan(q[3 * r + c]) else f"{q[3 * r + c]:+7.3f}" for c in range(3)]
        rows.append(f" {r}   " + "  ".join(cells))
    return "\n".join(rows)


def _ask(ask: Ask, prompt: str) -> str:
    try:
        return ask(prompt)
    except (EOFError, KeyboardInterrupt):
        raise _Quit from None


def _number(text: str, what: str, say: Say) -> int | None:
    text = text.strip()
    if not text:
        say(f"Please type a {what}.")
        return None
    try:
        return int(text)
    except ValueError:
        say(f"{text!r} is not a number: type a {what}.")
        return None


def _ask_number(
    ask: Ask, say: Say, prompt: str, what: str, lo: int, hi: int, refusal: Callable[[int], str]
) -> int:
    """Ask until the answer is a number in lo..hi; explain each bad answer."""
    while True:
        n = _number(_ask(ask, prompt), what, say)
        if n is None:
            continue
        if lo <= n <= hi:
            return n
        say(refusal(n))


def ask_cell(board: list[int], ask: Ask, say: Say, *, cells: bool = False) -> int:
    """The person's move: a row and a column 0-2 (or, at the row question, a cell
    number 3-9; with ``cells`` one question for a cell 1-9, row by row)."""
    while True:
        if cells:
            cell = (
                _ask_number(
                    ask,
                    say,
                    "Input your cell (1-9): ",
                    "cell 1-9",
                    1,
                    9,
                    lambda n: f"There is no cell {n}: cells are 1-9, row by row from the top left.",
                )
                - 1
            )
        else:
            n = _ask_number(
                ask,
                say,
                "Input your action row: ",
                "row 0-2 (or a cell 3-9)",
                0,
                9,
                lambda n: f"There is no row {n}: rows are 0, 1 and 2 (or type a cell 3-9).",
            )
            if n >= 3:
                cell = n - 1
            else:
                c = _ask_number(
                    ask,
                    say,
                    "Input your action col: ",
                    "column 0-2",
                    0,
                    2,
                    lambda c: f"There is no column {c}: columns are 0-2.",
                )
                cell = 3 * n + c
        if board[cell] != EMPTY:
            say(f"Row {cell // 3}, col {cell % 3} is taken: choose an empty cell.")
            continue
        return cell


def _ask_side(ask: Ask, say: Say) -> int:
    while True:
        text = _ask(ask, "Play X (you move first) or O (the agent moves first)? [x/o]: ")
        text = text.strip().lower()
        if text in ("x", "o"):
            return X if text == "x" else O
        say(f"{text!r} is not a side: type x or o.")


def _ask_again(ask: Ask, say: Say) -> bool:
    while True:
        text = _ask(ask, "Play again? [y/n]: ").strip().lower()
        if text in ("y", "yes", "n", "no"):
            return text.startswith("y")
        say(f"{text!r}: type y or n.")


def play(
    agents: dict[int, Any],
    *,
    side: int | None = None,
    show_q: bool = False,
    cells: bool = False,
    rng: np.random.Generator,
    ask: Ask = input,
    say: Say = print,
) -> dict[str, int]:
    """Play games until the person stops; returns the score.

    ``agents`` maps the agent's side (X or O) to its model; ``side`` fixes the
    person's side (else they are asked before each game).
    """
    score = {"you": 0, "agent": 0, "draws": 0}
    say("Tic-tac-toe against qlearn's agent. Rows and columns are numbered 0-2.")
    try:
        while True:
            human = side if side is not None else _ask_side(ask, say)
            me = O if human == X else X
            agent = agents[me]
            board = [EMPTY] * 9
            mover = X
            say(draw(board))
            while winner(board) == EMPTY and EMPTY in board:
                if mover == human:
                    cell = ask_cell(board, ask, say, cells=cells)
                else:
                    if show_q:
                        say(draw_q(q_values(agent, tuple(board))))
                    cell = agent_move(agent, tuple(board), rng)
                    say(f"The agent plays row {cell // 3}, col {cell % 3}.")
                board[cell] = mover
                say(draw(board))
                mover = O if mover == X else X
            w = winner(board)
            if w == human:
                score["you"] += 1
                say("You win!")
            elif w == me:
                score["agent"] += 1
                say("The agent wins.")
            else:
                score["draws"] += 1
                say("A draw.")
            say(f"Score: you {score['you']}, agent {score['agent']}, draws {score['draws']}")
            if not _ask_again(ask, say):
                say("Goodbye.")
                return score
    except _Quit:
        say("\nGoodbye.")
        return score
