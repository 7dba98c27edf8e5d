"""Opponents as move tables: for every position, the probability of each cell."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.tictactoe.game import Game, game
from qlearn.errors import UserError, is_real

OPPONENTS = ("random", "perfect", "mixed:P (P = the share of random moves, in [0, 1])")


def parse_opponent(spec: str | float) -> float:
    """The share of random moves an opponent spec stands for.

    ``"random"`` is 1, ``"perfect"`` 0, ``"mixed:0.3"`` (or the number 0.3) plays a
    random move with probability 0.3 and a perfect one otherwise.

    Examples
    --------
    >>> parse_opponent("perfect"), parse_opponent("mixed:0.25")
    (0.0, 0.25)
    """
    if is_real(spec):
        share = float(spec)
    elif spec == "random":
        share = 1.0
    elif spec == "perfect":
        share = 0.0
    elif isinstance(spec, str) and spec.startswith("mixed:"):
        try:
            share = float(spec[len("mixed:") :])
        except ValueError:
            share = -1.0
    else:
        raise UserError(f"unknown opponent {spec!r}; valid: {', '.join(OPPONENTS)}")
    if not 0.0 <= share <= 1.0:
        raise UserError(f"opponent {spec!r}: the share of random moves must be in [0, 1]")
    return share


def move_table(random_share: float, g: Game | None = None) -> NDArray[np.float64]:
    """(positions, 9) probabilities of the opponent's move in every position.

    A perfect move is drawn uniformly among those that keep the minimax value; a
    random one uniformly among the legal cells. Finished positions have no moves.

    Examples
    --------
    >>> t = move_table(0.0)
    >>> t[0].round(3).tolist() == [round(1 / 9, 3)] * 9  # every opening draws
    True
    """
    g = g or game()
    legal = g.child >= 0
    n_legal = legal.sum(axis=1, keepdims=True)
    uniform = np.divide(legal, n_legal, out=np.zeros(legal.shape), where=n_legal > 0)
    best = legal & (g.move_value == g.move_value.max(axis=1, keepdims=True))
    n_best = best.sum(axis=1, keepdims=True)
    perfect = np.divide(best, n_best, out=np.zeros(best.shape), where=n_best > 0)
    return random_share * uniform + (1.0 - random_share) * perfect
