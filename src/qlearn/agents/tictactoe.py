"""Tic-tac-toe agents: trained through the core kernels, checked against minimax,
and shipped with qlearn as model files.

A model holds one Q-table over the 5,478 positions. One trained against an
opponent plays the side it was trained for; a self-play model plays both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.tabular import QLearning, TabularAgent, TrainResult
from qlearn.envs.tictactoe.env import ENV_ID, parse_side, selfplay_mdp, tictactoe_mdp
from qlearn.envs.tictactoe.game import X, game, outcome_probabilities, render
from qlearn.envs.tictactoe.opponents import move_table

MODELS = Path(__file__).resolve().parent.parent / "models" / "tictactoe"
SHIPPED = {"x": MODELS / "x.npz", "o": MODELS / "o.npz"}


@dataclass(frozen=True)
class TicTacToeTraining:
    """How the shipped tic-tac-toe agents are trained (Q-learning in the kernel)."""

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

    Example:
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
    result = agent.fit(mdp, episodes=c.episodes, seed=c.seed, progress=progress)
    agent.env_id = ENV_ID
    agent.env_kwargs = (
        {"opponent": "self"} if c.opponent == "self" else {"side": side, "opponent": c.opponent}
    )
    return agent, result


def sides_of(agent: TabularAgent) -> list[str]:
    """The sides a tic-tac-toe model plays: its own, or both for self-play."""
    if agent.tables is None or agent.tables.shape[1] != game().n_positions:
        raise ValueError("not a tic-tac-toe model: its table does not cover the 5,478 positions")
    side = agent.env_kwargs.get("side")
    return [str(side)] if side in ("x", "o") else ["x", "o"]


def load_model(path: str | Path | None = None, side: str = "x") -> TabularAgent:
    """A saved tic-tac-toe agent; without a path, the shipped model for ``side``."""
    agent = TabularAgent.load(path if path is not None else SHIPPED[parse_side_name(side)])
    sides_of(agent)
    return agent


def parse_side_name(side: str) -> str:
    """ "x" or "o" from any spelling parse_side accepts."""
    return "xo"[parse_side(side) - 1]


def greedy_moves(agent: TabularAgent, side: str, *, ties: str = "split") -> NDArray[np.float64]:
    """The agent's greedy play for ``side`` as a move table (positions, 9).

    ``ties="split"`` spreads each position's probability evenly over the moves
    that tie for the highest Q (as random tie-breaking plays them);
    ``ties="first"`` puts it on the first of them (as ``agent.policy()`` plays).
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
        raise ValueError(f"unknown ties {ties!r}; valid: split, first")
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
                flaws.append(Flaw(render(g.boards[s]), int(c), int(g.value[s]),
                                  int(g.move_value[s, c])))  # fmt: skip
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

    Example:
        >>> report = verify(load_model(side="x"), games=200, perfect_games=50)
        >>> len(report[0].flaws), report[0].games["random"]["losses"]
        (0, 0)
    """
    from qlearn.evaluate import evaluate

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


def agent_move(agent: TabularAgent, board: tuple[int, ...], rng: np.random.Generator) -> int:
    """The agent's greedy cell on ``board``, ties broken at random with ``rng``."""
    g = game()
    s = g.position(board)
    if g.over[s]:
        raise ValueError("the game is over: no move to make")
    legal = g.child[s] >= 0
    q = np.where(legal, agent.q[s], -np.inf)
    best = np.flatnonzero(q == q.max())
    return int(best[int(rng.random() * len(best))])


def q_values(agent: TabularAgent, board: tuple[int, ...]) -> NDArray[np.float64]:
    """The agent's Q-values of the nine cells on ``board`` (NaN where taken)."""
    g = game()
    s = g.position(board)
    return np.where(g.child[s] >= 0, agent.q[s], np.nan)


def play_pettingzoo(
    x: TabularAgent | None, o: TabularAgent | None, *, games: int = 100, seed: int = 0
) -> dict[str, int]:
    """Play ``games`` games of PettingZoo's ``tictactoe_v3``: X is player_1, O
    player_2; ``None`` plays uniformly random legal moves. Returns the counts of
    X wins, draws and O wins.

    Example:
        >>> play_pettingzoo(load_model(side="x"), None, games=20)["o_wins"]
        0
    """
    from qlearn.envs.tictactoe.pettingzoo_env import (
        CELL_TO_PZ,
        PLAYER_MARK,
        board_of,
        make_pettingzoo,
    )
    from qlearn.seeding import streams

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
                legal = np.flatnonzero(obs["action_mask"])
                action = int(legal[int(rng.random() * len(legal))])
            else:
                action = CELL_TO_PZ[agent_move(agent, board_of(obs, player), rng)]
            env.step(action)
        key = "x_wins" if r1 > 0 else "o_wins" if r1 < 0 else "draws"
        counts[key] += 1
    env.close()
    return counts


__all__ = [
    "SHIPPED", "TicTacToeTraining", "agent_move", "greedy_moves", "load_model", "play_pettingzoo",
    "q_values", "sides_of", "train_tictactoe", "verify",
]  # fmt: skip
