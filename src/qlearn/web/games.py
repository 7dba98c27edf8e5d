"""Tic-tac-toe against the agent, one game at a time, its score kept across games."""

from __future__ import annotations

import os
import stat
import tempfile
import threading
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from qlearn.agents.tabular import TabularAgent
from qlearn.apps.tictactoe import agent_move, game, load_model, q_values, sides_of, winner
from qlearn.apps.tictactoe.game import EMPTY, O, X, other, to_move
from qlearn.errors import UserError

SHIPPED_MODEL = "shipped"


MODEL_BYTES_MOST = 16 * 1024 * 1024  # a tic-tac-toe model is about 100 KB


class Models:
    """The agents a page may play: the shipped pair, and the .npz files of the folder
    given at ``qlearn serve --models DIR`` (by name; no path a client sends is read).

    Only regular files directly in the folder count, and only those that load as a
    tic-tac-toe model: no symlink is followed (out of the folder or not), no folder,
    FIFO or other file is opened for what it is not, and a file is read into memory
    and loaded from a private copy, so a request never writes or deletes anything in
    the folder. Messages name the model, never the server's paths."""

    def __init__(self, folder: Path | None = None) -> None:
        self.folder = folder

    def names(self) -> list[str]:
        if self.folder is None:
            return [SHIPPED_MODEL]
        candidates = sorted(
            e.name
            for e in os.scandir(self.folder)
            if e.name.endswith(".npz") and e.is_file(follow_symlinks=False)
        )
        return [SHIPPED_MODEL, *(n for n in candidates if self._loadable(n))]

    def _loadable(self, name: str) -> bool:
        try:
            self._agent(name)
        except UserError:
            return False
        return True

    def _agent(self, name: str) -> TabularAgent:
        assert self.folder is not None
        try:
            fd = os.open(self.folder / name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError:
            raise UserError(f"model {name}: cannot be read") from None
        with os.fdopen(fd, "rb") as f:
            st = os.fstat(f.fileno())
            if not stat.S_ISREG(st.st_mode) or st.st_size > MODEL_BYTES_MOST:
                raise UserError(f"model {name}: not a tic-tac-toe model file")
            key = (name, st.st_ino, st.st_size, st.st_mtime_ns)
            agent = _LOADED.get(key)
            if agent is None:
                agent = _from_bytes(name, f.read(MODEL_BYTES_MOST + 1))
                with _LOADED_LOCK:  # requests run on several threads
                    _LOADED[key] = agent
                    while len(_LOADED) > LOADED_MOST:  # files replaced often: the oldest go
                        _LOADED.pop(next(iter(_LOADED)))
        return agent

    def agent(self, name: str, side: int) -> TabularAgent:
        """The agent that plays ``side`` (X or O) under ``name``."""
        if name == SHIPPED_MODEL:
            return _shipped("x" if side == X else "o")
        if name not in self.names():
            raise UserError(f"unknown model {name!r}; valid: {', '.join(self.names())}")
        agent = self._agent(name)
        mark = "xo"[side - 1]
        if mark not in sides_of(agent):
            raise UserError(f"model {name} does not play {mark.upper()}")
        return agent


LOADED_MOST = 64  # models kept loaded, by name, inode, size and mtime
_LOADED: dict[tuple[str, int, int, int], TabularAgent] = {}
_LOADED_LOCK = threading.Lock()


def _from_bytes(name: str, data: bytes) -> TabularAgent:
    """A model loaded from a private copy of its bytes; errors name only the model."""
    with tempfile.TemporaryDirectory() as folder:
        copy = Path(folder) / "model.npz"
        copy.write_bytes(data)
        try:
            return load_model(copy)
        except UserError as e:
            message = str(e).replace(str(copy), name).replace(folder, "")
            raise UserError(f"model {name}: {message.removeprefix(name + ': ')}") from None


@lru_cache(maxsize=2)
def _shipped(side: str) -> TabularAgent:
    return load_model(side=side)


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
