"""Environments: the registry of names (and the hyperparameters recommended for each), and the
Gymnasium adapters (P -> FiniteMDP). qlearn's own environments live with their
applications under ``qlearn.apps`` and register here by name; the book's mazes
(``mazes.py``, chapter 8) live here and register on import."""

from qlearn.envs import mazes  # noqa: F401  (registers qlearn/DynaMaze-v0, ...)
from qlearn.envs.adapters import as_problem, from_gymnasium, spaces_of
from qlearn.envs.registry import make, recommended, recommended_gamma, register, resolve

__all__ = [
    "as_problem",
    "from_gymnasium",
    "make",
    "recommended",
    "recommended_gamma",
    "register",
    "resolve",
    "spaces_of",
]
