"""The factory robot's report: the route found, trained as the seminar trains it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.config import TrainResult
from qlearn.agents.tabular import QLearning
from qlearn.apps.factory.layout import LOCATIONS, load_layout, reward_matrix
from qlearn.apps.factory.model import check_reachable, factory_mdp, greedy_route


@dataclass(frozen=True)
class RouteResult:
    """The route found, the Q-table it was read from, and the training run.

    Attributes
    ----------
    route : list of str
        The locations visited.
    q : ndarray, shape (n, n)
        The learned Q(from, to), 0 where no move is playable.
    locations : tuple of str
    train : TrainResult
        The training run.
    moves : ndarray of bool, optional
        The playable moves.

    Examples
    --------
    >>> r = optimal_route("L9", "L1")
    >>> r.route[0], r.route[-1]
    ('L9', 'L1')
    """

    route: list[str]
    q: NDArray[np.float64]
    locations: tuple[str, ...]
    train: TrainResult
    moves: NDArray[np.bool_] | None = None  # (from, to): the playable moves, corridors

    def to_json(self) -> dict[str, Any]:
        """The route, the locations and Q, as ``qlearn route --json`` prints them.

        Returns
        -------
        dict

        Examples
        --------
        >>> sorted(optimal_route("L1", "L3").to_json())
        ['locations', 'q', 'route']
        """
        return {"route": self.route, "locations": list(self.locations), "q": self.q.tolist()}


def optimal_route(
    start: str,
    end: str,
    *,
    layout: str | Path | None = None,
    gamma: float = 0.75,
    alpha: float = 0.9,
    iterations: int = 1000,
    seed: int | None = 0,
) -> RouteResult:
    """Learn Q for reaching ``end`` and read the greedy route from ``start``.

    Each iteration is one update from a random location with a random playable
    move, as in the seminar.

    Parameters
    ----------
    start, end : str
        Locations.
    layout : str or Path, optional
        A layout file (default: the seminar's factory).
    gamma, alpha : float
        Q-learning's discount and step size.
    iterations : int
        Updates, each from a random location with a random playable move.
    seed : int or None

    Returns
    -------
    RouteResult

    Raises
    ------
    UserError
        Unknown locations, an unreachable end, or too few iterations to learn a route.

    Examples
    --------
    >>> optimal_route("L1", "L9").route
    ['L1', 'L2', 'L5', 'L8', 'L9']
    """
    if layout is None:
        locations, R = LOCATIONS, reward_matrix()
    else:
        locations, R = load_layout(layout)
    mdp = factory_mdp(end, R, locations)  # checks end is a location
    check_reachable(start, end, R, locations)
    agent = QLearning(alpha=alpha, gamma=gamma, epsilon=1.0)
    train = agent.fit(mdp, episodes=iterations, seed=seed)
    q = np.where(mdp.allowed, agent.q, 0.0)
    route = greedy_route(q, start, end, locations)
    return RouteResult(route, q, tuple(locations), train, np.array(mdp.allowed))
