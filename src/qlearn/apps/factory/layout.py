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
"""The seminar's nine locations, L1 to L9."""
CORRIDORS: tuple[tuple[str, str], ...] = (
    ("L1", "L2"), ("L2", "L3"), ("L2", "L5"), ("L3", "L6"),
    ("L4", "L7"), ("L5", "L8"), ("L7", "L8"), ("L8", "L9"),
)  # fmt: skip
"""The corridors between them; the seminar's printed matrix lacks L2-L5, its route uses it."""


def reward_matrix(
    locations: Sequence[str] = LOCATIONS,
    corridors: Sequence[tuple[str, str]] = CORRIDORS,
) -> NDArray[np.float64]:
    """The seminar's reward matrix: 1 where a corridor joins two locations, both ways.

    Parameters
    ----------
    locations : sequence of str
    corridors : sequence of (str, str)
        The pairs of locations a corridor joins.

    Returns
    -------
    ndarray, shape (n, n)

    Raises
    ------
    UserError
        A corridor of an unknown location, or from one to itself.

    Examples
    --------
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


# The most locations a layout may have: the route-finding model holds a row of
# every location for every location (n * n actions).
MAX_LOCATIONS = 5_000


def _names(value: object, p: Path, what: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(x, str) and _clean(x) for x in value):
        raise UserError(f"layout {p}: {what} must be a list of location names (strings)")
    return tuple(_clean(x) for x in value)


def _matrix(value: object, p: Path, n: int | None = None) -> NDArray[np.float64]:
    """A square matrix of finite, non-negative rewards, or a UserError saying what is wrong."""
    try:
        R = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        R = np.zeros(0)
    if R.ndim != 2 or R.shape[0] != R.shape[1] or R.shape[0] == 0:
        raise UserError(f"layout {p}: rewards must be a square matrix of numbers")
    if n is not None and R.shape[0] != n:
        raise UserError(f"layout {p}: {n} locations need a {n}x{n} reward matrix")
    bad = np.argwhere(~np.isfinite(R) | (R < 0))
    if len(bad):
        i, j = bad[0]
        raise UserError(
            f"layout {p}: the reward from location {i + 1} to {j + 1} is {R[i, j]}; "
            "rewards are finite and >= 0 (0: no corridor)"
        )
    return R


def _checked_size(n: int, p: Path) -> None:
    if n > MAX_LOCATIONS:
        raise UserError(f"layout {p} has {n:,} locations; qlearn routes at most {MAX_LOCATIONS:,}")


def load_layout(path: str | Path) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    """Read a layout: JSON ``{"locations": [...], "corridors": [[a, b], ...]}`` or
    ``{"locations": [...], "rewards": [[...], ...]}``; CSV of corridors (``a,b`` per
    line) or a header row of location names followed by a square reward matrix.

    Returns the location names and the reward matrix. Anything else is a UserError
    that says what a layout file holds.

    Parameters
    ----------
    path : str or Path
        A .json or .csv layout file.

    Returns
    -------
    tuple
        (location names, reward matrix).

    Raises
    ------
    UserError
        A file that is no layout (saying what one holds).

    Examples
    --------
    >>> import os, tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "f.csv")
    >>> _ = open(p, "w").write("A,B\\nB,C\\n")
    >>> names, R = load_layout(p)
    >>> names, int(R[0, 1])
    (('A', 'B', 'C'), 1)
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark is not part of a name
    except OSError as e:
        raise UserError(f"cannot read layout {p}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise UserError(f"layout {p} is not UTF-8 text") from None
    if p.suffix.lower() == ".json":
        return _json_layout(text, p)
    return _csv_layout(text, p)


def _json_layout(text: str, p: Path) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as e:
        raise UserError(f"layout {p} is not valid JSON: {e}") from None
    if not isinstance(data, dict) or not ({"rewards", "corridors"} & set(data)):
        raise UserError(f"layout {p}: expected an object with 'corridors' or 'rewards'")
    given = data.get("locations")
    locations = None if given is None else _names(given, p, "'locations'")
    if "rewards" in data:
        R = _matrix(data["rewards"], p, None if locations is None else len(locations))
        _checked_size(len(R), p)
        if locations is None:
            return tuple(f"L{i + 1}" for i in range(len(R))), R
        index_of(locations)  # no repeats
        return locations, R
    corridors = data["corridors"]
    if not isinstance(corridors, list) or not all(
        isinstance(c, list) and len(c) == 2 for c in corridors
    ):
        raise UserError(f"layout {p}: 'corridors' must be a list of pairs of location names")
    pairs = [_names(c, p, "each corridor") for c in corridors]
    locs = locations if locations is not None else tuple(sorted({x for c in pairs for x in c}))
    _checked_size(len(locs), p)
    return locs, reward_matrix(locs, [(a, b) for a, b in pairs])


def _clean(cell: str) -> str:
    """A cell without surrounding white space or stray byte-order marks."""
    return cell.strip().strip("\ufeff").strip()


def _is_number(x: str) -> bool:
    try:
        float(x)
    except ValueError:
        return False
    return True


def _csv_layout(text: str, p: Path) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    rows = [[_clean(x) for x in r] for r in csv.reader(text.splitlines())]
    rows = [r for r in rows if any(r)]
    if not rows:
        raise UserError(f"layout {p} is empty")
    header = tuple(x for x in rows[0] if x)
    body = rows[1:]
    n = len(header)
    # A header of names above n rows of n numbers (or n + 1, led by a name) is a matrix,
    # even when n is 2 and every row also looks like a corridor.
    names_over_numbers = (
        n > 0
        and len(body) > 0
        and not all(_is_number(x) for x in header)
        and all(all(_is_number(x) for x in r[-n:]) for r in body)
    )
    if names_over_numbers:
        if len(body) != n or not all(len(r) in (n, n + 1) for r in body):
            raise UserError(
                f"layout {p}: a header of {n} locations needs {n} rows of {n} rewards below it"
            )
        _checked_size(n, p)
        return header, _matrix([[float(x) for x in r[-n:]] for r in body], p)
    if all(len(r) == 2 and all(r) for r in rows):
        locs = tuple(dict.fromkeys(x for r in rows for x in r))
        _checked_size(len(locs), p)
        return locs, reward_matrix(locs, [(a, b) for a, b in rows])
    raise UserError(
        f"layout {p}: expected corridor pairs (a,b per line) or a header row of "
        "locations followed by a square reward matrix"
    )
