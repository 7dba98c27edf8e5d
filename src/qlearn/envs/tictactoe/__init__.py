"""Tic-tac-toe: the solved game, opponents, a Gymnasium env, the FiniteMDP, PettingZoo."""

from qlearn.envs.tictactoe.env import TicTacToeEnv, tictactoe_mdp
from qlearn.envs.tictactoe.game import Game, game, render, winner

__all__ = ["Game", "TicTacToeEnv", "game", "render", "tictactoe_mdp", "winner"]
