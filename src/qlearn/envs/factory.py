"""The seminar's factory robot: routes between nine locations L1..L9.

States are locations; action ``j`` means "move to location j", playable only
along a corridor (reward 1) or, at the end location, staying put (reward 999,
which is what makes the end location attractive). Episodes are one move long
from a uniformly random location: with epsilon = 1 that is exactly the
seminar's training scheme (each iteration a random state and a random playable
action), and bootstrapping on truncation carries value back along the corridors.

The seminar's printed reward matrix lacks the L2 -> L5 entry that its own text
("L2 can move to L5, L1 and L3") and its printed route L1 -> L2 -> L5 -> L8 -> L9
use; the corridors below include it.
"""

from __future__ import annotations

import csv
import json
from collections import deque
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from qlearn.mdp import FiniteMDP

LOCATIONS: tuple[str, ...] = tuple(f"L{i}" for i in range(1, 10))
CORRIDORS: tuple[tuple[str, str], ...] = (
    ("L1", "L2"), ("L2", "L3"), ("L2", "L5"), ("L3", "L6"),
    ("L4", "L7"), ("L5", "L8"), ("L7", "L8"), ("L8", "L9"),
)  # fmt: skip
GOAL_REWARD = 999.0


def reward_matrix(
    locations: Sequence[str] = LOCATIONS,
    corridors: Sequence[tuple[str, str]] = CORRIDORS,
) -> NDArray[np.float64]:
    """The seminar's reward matrix: 1 where a corridor joins two locations, both ways.

    Example:
        >>> R = reward_matrix()
        >>> int(R[1, 4]), int(R[4, 1]), int(R[0, 8])
        (1, 1, 0)
    """
    index = _index(locations)
    R = np.zeros((len(locations), len(locations)))
    for a, b in corridors:
        i, j = _lookup(index, a), _lookup(index, b)
        if i == j:
            raise ValueError(f"corridor {a}-{b} joins a location to itself")
        R[i, j] = R[j, i] = 1.0
    return R


def _index(locations: Sequence[str]) -> dict[str, int]:
    if len(set(locations)) != len(locations):
        raise ValueError(f"locations repeat: {list(locations)}")
    if not locations:
        raise ValueError("a layout needs at least one location")
    return {name: i for i, name in enumerate(locations)}


def _lookup(index: dict[str, int], name: str) -> int:
    if name not in index:
        raise ValueError(f"unknown location {name!r}; valid: {', '.join(index)}")
    return index[name]


def factory_mdp(
    end: str,
    rewards: NDArray[np.float64] | None = None,
    locations: Sequence[str] = LOCATIONS,
    *,
    goal_reward: float = GOAL_REWARD,
) -> FiniteMDP:
    """The route-finding MDP towards ``end``: move along positive-reward entries.

    Example:
        >>> mdp = factory_mdp("L9")
        >>> [mdp.action_name(a) for a in range(9) if mdp.allowed[1, a]]
        ['L1', 'L3', 'L5']
    """
    R = reward_matrix() if rewards is None else np.asarray(rewards, dtype=np.float64)
    n = len(locations)
    if R.shape != (n, n):
        raise ValueError(f"the reward matrix must be {n}x{n} for {n} locations, got {R.shape}")
    goal = _lookup(_index(locations), end)
    R = R.copy()
    R[goal, goal] = goal_reward
    allowed = R > 0  # the seminar's "playable actions"
    P = np.zeros((n, n, n))
    P[:, np.arange(n), np.arange(n)] = 1.0  # action j leads to location j
    P[~allowed] = 0.0
    return FiniteMDP.from_arrays(
        P, R, allowed=allowed, initial=np.full(n, 1.0 / n), max_steps=1,
        state_names=locations, action_names=locations,
    )  # fmt: skip


def check_reachable(
    start: str, end: str, rewards: NDArray[np.float64], locations: Sequence[str]
) -> None:
    """Raise a ValueError unless ``end`` can be reached from ``start``."""
    index = _index(locations)
    s, g = _lookup(index, start), _lookup(index, end)
    seen, todo = {s}, deque([s])
    while todo:
        i = todo.popleft()
        for j in np.flatnonzero(rewards[i] > 0):
            if int(j) not in seen:
                seen.add(int(j))
                todo.append(int(j))
    if g not in seen:
        raise ValueError(f"{end} cannot be reached from {start}: no corridors lead there")


def greedy_route(
    q: NDArray[np.float64], start: str, end: str, locations: Sequence[str]
) -> list[str]:
    """Follow the highest Q from ``start`` until ``end``; a loop is an error, not a hang.

    Example:
        >>> import numpy as np
        >>> q = np.zeros((3, 3)); q[0, 1] = 2; q[1, 2] = 3
        >>> greedy_route(q, "A", "C", ["A", "B", "C"])
        ['A', 'B', 'C']
    """
    index = _index(locations)
    s, g = _lookup(index, start), _lookup(index, end)
    route, seen = [locations[s]], {s}
    while s != g:
        s = int(np.argmax(q[s]))
        route.append(locations[s])
        if s in seen:
            raise ValueError(
                f"the learned table loops ({' -> '.join(route)}) instead of reaching {end}; "
                "train for more iterations"
            )
        seen.add(s)
    return route


def load_layout(path: str | Path) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    """Read a layout: JSON ``{"locations": [...], "corridors": [[a, b], ...]}`` or
    ``{"locations": [...], "rewards": [[...], ...]}``; CSV of corridors (``a,b`` per
    line) or a reward matrix with a header row of location names.

    Returns the location names and the reward matrix.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ValueError(f"cannot read layout {p}: {e.strerror}") from None
    if p.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"layout {p} is not valid JSON: {e}") from None
        if not isinstance(data, dict):
            raise ValueError(f"layout {p}: expected an object with 'corridors' or 'rewards'")
        if "rewards" in data:
            R = np.asarray(data["rewards"], dtype=np.float64)
            locs = tuple(data.get("locations") or (f"L{i + 1}" for i in range(len(R))))
            return locs, R
        if "corridors" in data:
            pairs = [tuple(c) for c in data["corridors"]]
            if any(len(c) != 2 for c in pairs):
                raise ValueError(f"layout {p}: each corridor is a pair of locations")
            locs = tuple(data.get("locations") or sorted({x for c in pairs for x in c}))
            return locs, reward_matrix(locs, pairs)
        raise ValueError(f"layout {p}: expected a 'corridors' or a 'rewards' key")
    rows = [r for r in csv.reader(text.splitlines()) if r and any(x.strip() for x in r)]
    rows = [[x.strip() for x in r] for r in rows]
    if rows and all(len(r) == 2 for r in rows):
        locs = tuple(dict.fromkeys(x for r in rows for x in r))
        return locs, reward_matrix(locs, [(a, b) for a, b in rows])
    header = tuple(x for x in rows[0] if x) if rows else ()
    n = len(header)
    if n and len(rows) == n + 1 and all(len(r) in (n, n + 1) for r in rows[1:]):
        try:
            R = np.array([[float(x) for x in r[-n:]] for r in rows[1:]])
        except ValueError as e:
            raise ValueError(f"layout {p}: {e}") from None
        return header, R
    raise ValueError(
        f"layout {p}: expected corridor pairs (a,b per line) or a header row of "
        "locations followed by a square reward matrix"
    )
