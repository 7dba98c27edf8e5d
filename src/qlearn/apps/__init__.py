"""The seminar's worked examples, one package each: factory/ (the robot's routes),
slipgrid/ (the partly random robot), tictactoe/ (the game against a person),
traffic/ (signal control at an intersection), news/ (recommendation),
webconfig/ (a web server's settings).

Each holds its model or environment, its recipes, and its command group, and
declares itself in its ``__init__.py`` (``qlearn.application.declare``): the command
line, the reference and the tests read that registry. Apps import the core, never a
surface. Importing this package imports every package under it, which declares each
app and registers its environments with Gymnasium (``qlearn/SlipGrid-v0``, ...).
"""

import importlib
import pkgutil

# Every package here is an app: a new one is found, not listed.
__all__ = sorted(info.name for info in pkgutil.iter_modules(__path__) if info.ispkg)
for _name in __all__:
    importlib.import_module(f"{__name__}.{_name}")
