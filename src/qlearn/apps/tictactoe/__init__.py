"""Tic-tac-toe, the seminar's game against a person: the solved game, opponents, a
Gymnasium env and its FiniteMDP, PettingZoo, the shipped agents and their recipe,
verification against minimax, and play at the terminal.

game.py the 5,478 positions and their minimax values; opponents.py move tables;
model.py ``tictactoe_mdp`` and ``selfplay_mdp``; env.py ``qlearn/TicTacToe-v0``;
pettingzoo_env.py PettingZoo's ``tictactoe_v3``; training.py the recipe and the
shipped models; verify.py the check against minimax; moves.py the agent's moves;
play.py the terminal game; cli.py ``qlearn tictactoe`` and ``qlearn play tictactoe``.
"""

from qlearn.application import Application, declare
from qlearn.apps.tictactoe.env import ENV_ID, TicTacToeEnv
from qlearn.apps.tictactoe.game import Game, game, render, winner
from qlearn.apps.tictactoe.model import selfplay_mdp, tictactoe_mdp
from qlearn.apps.tictactoe.moves import agent_move, play_pettingzoo, q_values
from qlearn.apps.tictactoe.training import (
    SHIPPED,
    TicTacToeTraining,
    load_model,
    sides_of,
    train_tictactoe,
)
from qlearn.apps.tictactoe.verify import greedy_moves, verify
from qlearn.envs.registry import register

register(
    ENV_ID,
    "qlearn.apps.tictactoe.env:TicTacToeEnv",
    hyperparameters={"alpha": 0.5, "gamma": 0.9, "epsilon": 0.2},
)

declare(
    Application(
        "tictactoe",
        "Tic-tac-toe",
        commands=("qlearn.apps.tictactoe.cli:group", "qlearn.apps.tictactoe.cli:play_group"),
        extras={
            "game": "the game tree: its 5,478 positions",
            "opponents": "the fixed opponents (random, perfect, mixed)",
            "moves": "an agent's move, its Q-values, a PettingZoo game",
            "play": "the game against a person at the terminal",
            "training": "the shipped agents, remade",
            "verify": "an agent checked against minimax",
            "pettingzoo_env": "the game as a PettingZoo env (the pettingzoo extra)",
        },
        documented_apart=("game.game", "verify.verify"),
    )
)

__all__ = [
    "SHIPPED",
    "Game",
    "TicTacToeEnv",
    "TicTacToeTraining",
    "agent_move",
    "game",
    "greedy_moves",
    "load_model",
    "play_pettingzoo",
    "q_values",
    "render",
    "selfplay_mdp",
    "sides_of",
    "tictactoe_mdp",
    "train_tictactoe",
    "verify",
    "winner",
]
