"""The seminar's worked examples, one package each: factory/ (the robot's routes),
slipgrid/ (the partly random robot), tictactoe/ (the game against a person),
traffic/ (signal control at an intersection), news/ (recommendation),
webconfig/ (a web server's settings).

Each holds its model or environment, its recipes, and its command group, which
``qlearn.cli`` registers. Apps import the core, never a surface. Importing this
package registers their environments with Gymnasium (``qlearn/SlipGrid-v0``, ...).
"""

from qlearn.apps import factory, news, slipgrid, tictactoe, traffic, webconfig

__all__ = ["factory", "news", "slipgrid", "tictactoe", "traffic", "webconfig"]
