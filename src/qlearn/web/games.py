"""Tic-tac-toe against the agent, one game at a time, its score kept across games."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from qlearn.agents.tabular import TabularAgent
from qlearn.apps.tictactoe import agent_move, game, load_model, q_values, sides_of, winner
from qlearn.apps.tictactoe.game import EMPTY, O, X, other, to_move
from qlearn.errors import UserError

SHIPPED_MODEL = "shipped"


class Models:
    """The agents a page may play: the shipped pair, and the .npz files of the folder
    given at ``qlearn serve --models DIR`` (by name; no path a client sends is read)."""

    def __init__(self, folder: Path | None = None) -> None:
        self.folder = folder

    def names(self) -> list[str]:
        found = sorted(p.name for p in self.folder.glob("*.npz")) if self.folder else []
        return [SHIPPED_MODEL, *found]

    def agent(self, name: str, side: int) -> TabularAgent:
        """The agent that plays ``side`` (X or O) under ``name``."""
        if name == SHIPPED_MODEL:
            return _shipped("x" if side == X else "o")
        if name not in self.names():
            raise UserError(f"unknown model {name!r}; valid: {', '.join(self.names())}")
        assert self.folder is not None
        agent = _load(str(self.folder / name))
        mark = "xo"[side - 1]
        if mark not in sides_of(agent):
            raise UserError(f"model {name} does not play {mark.upper()}")
        return agent


@lru_cache(maxsize=2)
def _shipped(side: str) -> TabularAgent:
    return load_model(side=side)


@lru_cache(maxsize=32)
def _load(path: str) -> TabularAgent:
    return load_model(path)


@dataclass
class Game:
    """One board against the agent; ``score`` carries over to the next game."""

    human: int  # X or O
    agent: TabularAgent
    model: str
    seed: int
    board: list[int] = field(default_factory=lambda: [EMPTY] * 9)
    score: dict[str, int] = field(default_factory=lambda: {"wins": 0, "losses": 0, "draws": 0})
    last_q: list[float | None] | None = None  # the agent's Q of each cell, at its last move
    games: int = 0

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng([self.seed, self.games])
        self._agent_turn()

    def status(self) -> str:
        """your-turn, win, loss or draw (for the person)."""
        w = winner(self.board)
        if w != EMPTY:
            return "win" if w == self.human else "loss"
        if EMPTY not in self.board:
            return "draw"
        return "your-turn"

    def move(self, cell: int) -> None:
        if self.status() != "your-turn":
            raise UserError(f"the game is over ({self.status()}): start a new game")
        if not 0 <= cell <= 8:
            raise UserError(f"cell {cell} is out of range 0..8")
        if self.board[cell] != EMPTY:
            raise UserError(f"cell {cell} is taken; free: {self.free()}")
        self.board[cell] = self.human
        self._agent_turn()

    def free(self) -> list[int]:
        return [i for i, v in enumerate(self.board) if v == EMPTY]

    def _agent_turn(self) -> None:
        if self.status() == "your-turn" and to_move(self.board) == other(self.human):
            board = tuple(self.board)
            q = q_values(self.agent, board)
            self.last_q = [None if np.isnan(v) else float(v) for v in q]
            self.board[agent_move(self.agent, board, self.rng)] = other(self.human)
        if self.status() != "your-turn":
            self._count()

    def _count(self) -> None:
        key = {"win": "wins", "loss": "losses", "draw": "draws"}[self.status()]
        self.score[key] += 1

    def new_game(self, side: int | None = None) -> None:
        if side is not None and side != self.human:
            raise UserError("a new game keeps its side; start another game to switch")
        self.games += 1
        self.board = [EMPTY] * 9
        self.last_q = None
        self.rng = np.random.default_rng([self.seed, self.games])
        self._agent_turn()


def new_game(models: Models, side: str, model: str, seed: int) -> Game:
    """A game in which the person plays ``side`` ("x" or "o") against ``model``."""
    if side not in ("x", "o"):
        raise UserError(f"side must be 'x' or 'o', got {side!r}")
    human = X if side == "x" else O
    game()  # the solved game, built once per process
    return Game(human, models.agent(model, other(human)), model, seed)
