"""Tic-tac-toe, the seminar's game against a person: the solved game, opponents, a
Gymnasium env and its FiniteMDP, PettingZoo, the shipped agents and their recipe,
verification against minimax, and play at the terminal.

game.py the 5,478 positions and their minimax values; opponents.py move tables;
model.py ``tictactoe_mdp`` and ``selfplay_mdp``; env.py ``qlearn/TicTacToe-v0``;
pettingzoo_env.py PettingZoo's ``tictactoe_v3``; training.py the recipe and the
shipped models; verify.py the check against minimax; moves.py the agent's moves;
play.py the terminal game; cli.py ``qlearn tictactoe`` and ``qlearn play tictactoe``.
"""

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
