"""The factory's layout: nine locations L1..L9 and the corridors between them, as the
seminar's reward matrix, or a layout of a user's own read from CSV or JSON.

The seminar's printed reward matrix lacks the L2 -> L5 entry that its own text
("L2 can move to L5, L1 and L3") and its printed route L1 -> L2 -> L5 -> L8 -> L9
use; the corridors below include it.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError

LOCATIONS: tuple[str, ...] = tuple(f"L{i}" for i in range(1, 10))
CORRIDORS: tuple[tuple[str, str], ...] = (
    ("L1", "L2"), ("L2", "L3"), ("L2", "L5"), ("L3", "L6"),
    ("L4", "L7"), ("L5", "L8"), ("L7", "L8"), ("L8", "L9"),
)  # fmt: skip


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
    index = index_of(locations)
    R = np.zeros((len(locations), len(locations)))
    for a, b in corridors:
        i, j = lookup(index, a), lookup(index, b)
        if i == j:
            raise UserError(f"corridor {a}-{b} joins a location to itself")
        R[i, j] = R[j, i] = 1.0
    return R


def index_of(locations: Sequence[str]) -> dict[str, int]:
    if len(set(locations)) != len(locations):
        raise UserError(f"locations repeat: {list(locations)}")
    if not locations:
        raise UserError("a layout needs at least one location")
    return {name: i for i, name in enumerate(locations)}


def lookup(index: dict[str, int], name: str) -> int:
    if name not in index:
        raise UserError(f"unknown location {name!r}; valid: {', '.join(index)}")
    return index[name]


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
        raise UserError(f"cannot read layout {p}: {e.strerror}") from None
    if p.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise UserError(f"layout {p} is not valid JSON: {e}") from None
        if not isinstance(data, dict):
            raise UserError(f"layout {p}: expected an object with 'corridors' or 'rewards'")
        if "rewards" in data:
            R = np.asarray(data["rewards"], dtype=np.float64)
            locs = tuple(data.get("locations") or (f"L{i + 1}" for i in range(len(R))))
            return locs, R
        if "corridors" in data:
            pairs = [tuple(c) for c in data["corridors"]]
            if any(len(c) != 2 for c in pairs):
                raise UserError(f"layout {p}: each corridor is a pair of locations")
            locs = tuple(data.get("locations") or sorted({x for c in pairs for x in c}))
            return locs, reward_matrix(locs, pairs)
        raise UserError(f"layout {p}: expected a 'corridors' or a 'rewards' key")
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
            raise UserError(f"layout {p}: {e}") from None
        return header, R
    raise UserError(
        f"layout {p}: expected corridor pairs (a,b per line) or a header row of "
        "locations followed by a square reward matrix"
    )
