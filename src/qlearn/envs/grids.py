"""Which environments are grids, and how: their shape, each action's move, and what
each cell is. The pictures of a policy (arrows on a map) read this; FrozenLake and
CliffWalking are known here, and qlearn's own grids register theirs."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from gymnasium.envs.toy_text.frozen_lake import MAPS

from qlearn.envs.registry import family

# Cells an agent never acts in: goal, hole, pit, cliff, wall.
NOT_ACTED = frozenset("GHPC#")

LEFT_DOWN_RIGHT_UP = ((0, -1), (1, 0), (0, 1), (-1, 0))  # FrozenLake's order
UP_RIGHT_DOWN_LEFT = ((-1, 0), (0, 1), (1, 0), (0, -1))  # CliffWalking's


@dataclass(frozen=True)
class Grid:
    """A grid world's layout: state s is cell divmod(s, ncol); action a moves by
    ``moves[a]`` (rows down, columns right); ``cells`` holds a letter per cell
    (S start, G goal, H hole, P pit, C cliff, # wall, . floor)."""

    cells: tuple[str, ...]  # one string per row
    moves: tuple[tuple[int, int], ...]

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.cells), len(self.cells[0])

    def letter(self, s: int) -> str:
        r, c = divmod(s, self.shape[1])
        return self.cells[r][c]

    def acted(self, s: int) -> bool:
        """Whether the agent acts in state s (not a goal, hole, pit, cliff or wall)."""
        return self.letter(s) not in NOT_ACTED


def _frozen_lake(kwargs: dict[str, Any]) -> Grid | None:
    desc = kwargs.get("desc")
    if desc is None:
        desc = MAPS.get(kwargs.get("map_name", "4x4"))
    if desc is None:
        return None
    rows = tuple("".join(c.decode() if isinstance(c, bytes) else str(c) for c in r) for r in desc)
    return Grid(rows, LEFT_DOWN_RIGHT_UP)


def _frozen_lake_8x8(kwargs: dict[str, Any]) -> Grid | None:
    return _frozen_lake({"map_name": "8x8", **kwargs})


def _cliff_walking(kwargs: dict[str, Any]) -> Grid:
    return Grid(("." * 12,) * 3 + ("S" + "C" * 10 + "G",), UP_RIGHT_DOWN_LEFT)


_GRIDS: dict[str, Callable[[dict[str, Any]], Grid | None]] = {
    "FrozenLake": _frozen_lake,
    "FrozenLake8x8": _frozen_lake_8x8,
    "CliffWalking": _cliff_walking,
}


def register_grid(env_id: str, grid: Callable[[dict[str, Any]], Grid | None]) -> None:
    """Tell the pictures that ``env_id``'s family is a grid: ``grid(env_kwargs)`` gives
    its layout."""
    _GRIDS[family(env_id)] = grid


def grid_of(env_id: str | None, env_kwargs: dict[str, Any] | None = None) -> Grid | None:
    """The layout of a grid environment, or None where it is not a grid qlearn knows.

    Examples
    --------
    >>> grid_of("FrozenLake-v1").shape, grid_of("FrozenLake-v1").letter(5)
    ((4, 4), 'H')
    >>> grid_of("Taxi-v3") is None
    True
    """
    if env_id is None:
        return None
    make = _GRIDS.get(family(env_id))
    return None if make is None else make(dict(env_kwargs or {}))
