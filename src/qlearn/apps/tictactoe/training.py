"""The recipe of the shipped tic-tac-toe agents: Q-learning in the core kernels,
against the perfect opponent from every position (or by self-play), and the
model files that ship with qlearn.

A model holds one Q-table over the 5,478 positions. One trained against an
opponent plays the side it was trained for; a self-play model plays both.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from qlearn.agents.config import TrainResult
from qlearn.agents.tabular import QLearning, TabularAgent
from qlearn.apps.tictactoe.game import game
from qlearn.apps.tictactoe.model import ENV_ID, parse_side, selfplay_mdp, tictactoe_mdp
from qlearn.errors import UserError

MODELS = Path(__file__).resolve().parent / "models"
SHIPPED = {"x": MODELS / "x.npz", "o": MODELS / "o.npz"}
"""The shipped agents' files, by side (``TicTacToeTraining()``'s recipe)."""


@dataclass(frozen=True)
class TicTacToeTraining:
    """How the shipped tic-tac-toe agents are trained (Q-learning in the kernel).

    Attributes
    ----------
    opponent : str, default "perfect"
        Who the agent learns against: perfect, random, mixed:P, or self.
    episodes : int, default 200_000
    alpha, gamma, epsilon : float
        Q-learning's.
    starts : str, default "all"
        Games begin in every position (exploring starts), or on the empty board.
    seed : int, default 0

    Examples
    --------
    >>> TicTacToeTraining().episodes
    200000
    """

    opponent: str = field(
        default="perfect",
        metadata={"help": "who the agent learns against: perfect, random, mixed:P, or self"},
    )
    episodes: int = field(default=200_000, metadata={"help": "games to learn from"})
    alpha: float = field(default=0.5, metadata={"help": "step size alpha, in (0, 1]"})
    gamma: float = field(
        default=0.9, metadata={"help": "discount gamma, in [0, 1]; below 1 prefers quick wins"}
    )
    epsilon: float = field(default=0.2, metadata={"help": "exploration rate epsilon"})
    starts: str = field(
        default="all",
        metadata={"help": "all: games begin in every position (exploring starts); empty"},
    )
    seed: int = field(default=0, metadata={"help": "seed of every random stream"})


def train_tictactoe(
    side: str, config: TicTacToeTraining | None = None, *, progress: bool | None = None
) -> tuple[QLearning, TrainResult]:
    """Train a Q-learning agent for ``side`` ("x" or "o"; ignored in self-play).

    Against a fixed opponent the game is a FiniteMDP (the opponent's reply is part
    of the transition); in self-play one table learns both sides with the
    negamax target r - gamma max_a' Q(s', a').

    Parameters
    ----------
    side : str
        "x" or "o" (ignored in self-play).
    config : TicTacToeTraining, optional
        The recipe (default: the shipped models').
    progress : bool or None

    Returns
    -------
    tuple
        (the agent, its TrainResult).

    Examples
    --------
    >>> agent, result = train_tictactoe("x", TicTacToeTraining(episodes=50_000))
    >>> sides_of(agent), result.episodes
    (['x'], 50000)
    """
    c = config or TicTacToeTraining()
    if c.opponent == "self":
        mdp = selfplay_mdp(starts=c.starts)
        agent = QLearning(alpha=c.alpha, gamma=c.gamma, epsilon=c.epsilon, zero_sum=True)
    else:
        mdp = tictactoe_mdp(side, c.opponent, starts=c.starts)
        agent = QLearning(alpha=c.alpha, gamma=c.gamma, epsilon=c.epsilon)
    if c.opponent == "self":  # the model says where it comes from; the agent reads it
        mdp = dataclasses.replace(mdp, env_id=ENV_ID, env_kwargs={"opponent": "self"})
    result = agent.fit(mdp, episodes=c.episodes, seed=c.seed, progress=progress)
    return agent, result


def sides_of(agent: TabularAgent) -> list[str]:
    """The sides a tic-tac-toe model plays: its own, or both for self-play.

    Parameters
    ----------
    agent : TabularAgent

    Returns
    -------
    list of str

    Raises
    ------
    UserError
        An agent whose table is not over the game's positions.

    Examples
    --------
    >>> sides_of(load_model(side="x"))
    ['x']
    """
    if agent.tables is None or agent.tables.shape[1] != game().n_positions:
        raise UserError("not a tic-tac-toe model: its table does not cover the 5,478 positions")
    side = agent.env_kwargs.get("side")
    return [str(side)] if side in ("x", "o") else ["x", "o"]


def load_model(path: str | Path | None = None, side: str = "x") -> TabularAgent:
    """A saved tic-tac-toe agent; without a path, the shipped model for ``side``.

    Parameters
    ----------
    path : str or Path, optional
        A saved model (default: the shipped one).
    side : str
        Which shipped model, without a path.

    Returns
    -------
    TabularAgent

    Raises
    ------
    UserError
        A file that is no tic-tac-toe model.

    Examples
    --------
    >>> sides_of(load_model(side="o"))
    ['o']
    """
    agent = TabularAgent.load(path if path is not None else SHIPPED[parse_side_name(side)])
    sides_of(agent)
    return agent


def parse_side_name(side: str) -> str:
    """ "x" or "o" from any spelling parse_side accepts."""
    return "xo"[parse_side(side) - 1]
