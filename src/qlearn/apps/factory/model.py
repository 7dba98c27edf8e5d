"""The seminar's factory robot as an MDP: states are locations, action ``j`` means
"move to location j".

A move is playable only along a corridor (reward 1) or, at the end location,
staying put (reward 999, which is what makes the end location attractive).
Episodes are one move long from a uniformly random location: with epsilon = 1
that is exactly the seminar's training scheme (each iteration a random state and
a random playable action), and bootstrapping on truncation carries value back
along the corridors.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.factory.layout import LOCATIONS, index_of, lookup, reward_matrix
from qlearn.errors import UserError, affordable
from qlearn.mdp import FiniteMDP

GOAL_REWARD = 999.0


def factory_mdp(
    end: str,
    rewards: NDArray[np.float64] | None = None,
    locations: Sequence[str] = LOCATIONS,
    *,
    goal_reward: float = GOAL_REWARD,
) -> FiniteMDP:
    """The route-finding MDP towards ``end``: move along positive-reward entries.

    Parameters
    ----------
    end : str
        The goal location.
    rewards : ndarray, shape (n, n), optional
        The reward matrix (default: the seminar's, ``reward_matrix()``).
    locations : sequence of str
        The locations' names.
    goal_reward : float
        What reaching ``end`` pays.

    Returns
    -------
    FiniteMDP

    Raises
    ------
    UserError
        An unknown location or a bad matrix.

    Examples
    --------
    >>> mdp = factory_mdp("L9")
    >>> [mdp.action_name(a) for a in range(9) if mdp.allowed[1, a]]
    ['L1', 'L3', 'L5']
    """
    R = reward_matrix() if rewards is None else np.asarray(rewards, dtype=np.float64)
    n = len(locations)
    if R.shape != (n, n):
        raise UserError(f"the reward matrix must be {n}x{n} for {n} locations, got {R.shape}")
    if not np.isfinite(R).all():
        raise UserError("the reward matrix holds NaN or inf: rewards are finite numbers")
    affordable(40.0 * n * n, f"the route model of {n:,} locations")
    goal = lookup(index_of(locations), end)
    R = R.copy()
    R[goal, goal] = goal_reward
    allowed = R > 0  # the seminar's "playable actions"
    # Action j leads to location j, for sure: one outcome per (s, a).
    next_state = np.broadcast_to(np.arange(n)[None, :, None], (n, n, 1))
    return FiniteMDP(
        prob=np.ones((n, n, 1)),
        next_state=next_state,
        reward=np.where(allowed, R, 0.0)[:, :, None],
        terminated=np.zeros((n, n, 1), bool),
        allowed=allowed,
        initial=np.full(n, 1.0 / n),
        max_steps=1,
        state_names=tuple(locations),
        action_names=tuple(locations),
    )


def check_reachable(
    start: str, end: str, rewards: NDArray[np.float64], locations: Sequence[str]
) -> None:
    """Raise a ValueError unless ``end`` can be reached from ``start``."""
    index = index_of(locations)
    s, g = lookup(index, start), lookup(index, end)
    seen, todo = {s}, deque([s])
    while todo:
        i = todo.popleft()
        for j in np.flatnonzero(rewards[i] > 0):
            if int(j) not in seen:
                seen.add(int(j))
                todo.append(int(j))
    if g not in seen:
        raise UserError(f"{end} cannot be reached from {start}: no corridors lead there")


def greedy_route(
    q: NDArray[np.float64], start: str, end: str, locations: Sequence[str]
) -> list[str]:
    """Follow the highest Q from ``start`` until ``end``; a loop is an error, not a hang.

    Parameters
    ----------
    q : ndarray, shape (n, n)
        Q(from, to).
    start, end : str
        Locations.
    locations : sequence of str

    Returns
    -------
    list of str
        The locations visited, start to end.

    Raises
    ------
    UserError
        A route that loops.

    Examples
    --------
    >>> import numpy as np
    >>> q = np.zeros((3, 3)); q[0, 1] = 2; q[1, 2] = 3
    >>> greedy_route(q, "A", "C", ["A", "B", "C"])
    ['A', 'B', 'C']
    """
    index = index_of(locations)
    s, g = lookup(index, start), lookup(index, end)
    route, seen = [locations[s]], {s}
    while s != g:
        s = int(np.argmax(q[s]))
        route.append(locations[s])
        if s in seen:
            raise UserError(
                f"the learned table loops ({' -> '.join(route)}) instead of reaching {end}; "
                "train for more iterations"
            )
        seen.add(s)
    return route
