"""Schedules for alpha and epsilon: constant, linear, exponential decay, per episode."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

KINDS = ("constant", "linear", "exponential")


@dataclass(frozen=True)
class Schedule:
    """A value that changes with the episode index ``i``.

    - constant: ``start``
    - linear: from ``start`` to ``end`` over ``param`` episodes, then ``end``
    - exponential: ``start * param**i``, never past ``end``

    Example:
        >>> s = linear(1.0, 0.1, episodes=10)
        >>> [round(s.at(i), 2) for i in (0, 5, 10, 20)]
        [1.0, 0.55, 0.1, 0.1]
    """

    kind: str
    start: float
    end: float
    param: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"schedule kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if self.kind == "linear" and not self.param > 0:
            raise ValueError(f"a linear schedule needs episodes > 0, got {self.param}")
        if self.kind == "exponential" and not 0 < self.param <= 1:
            raise ValueError(f"an exponential schedule needs decay in (0, 1], got {self.param}")

    def at(self, i: int) -> float:
        """The value at episode ``i`` (the kernels compute the same)."""
        if self.kind == "linear":
            return (
                self.end
                if i >= self.param
                else self.start + (self.end - self.start) * (i / self.param)
            )
        if self.kind == "exponential":
            v = self.start * self.param**i
            return max(v, self.end) if self.start >= self.end else min(v, self.end)
        return self.start

    def bounds(self) -> tuple[float, float]:
        return (min(self.start, self.end), max(self.start, self.end))

    def as_array(self) -> NDArray[np.float64]:
        return np.array([KINDS.index(self.kind), self.start, self.end, self.param], np.float64)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def constant(value: float) -> Schedule:
    """The same value every episode.

    Example:
        >>> constant(0.1).at(1000)
        0.1
    """
    return Schedule("constant", float(value), float(value))


def linear(start: float, end: float, *, episodes: int) -> Schedule:
    """From ``start`` to ``end`` in a straight line over ``episodes`` episodes."""
    return Schedule("linear", float(start), float(end), float(episodes))


def exponential(start: float, end: float, *, decay: float) -> Schedule:
    """``start * decay**episode``, clipped at ``end``.

    Example:
        >>> exponential(1.0, 0.05, decay=0.5).at(3)
        0.125
    """
    return Schedule("exponential", float(start), float(end), float(decay))


def as_schedule(value: float | Schedule | dict[str, Any]) -> Schedule:
    """A number, a Schedule, or a Schedule's JSON dict, as a Schedule."""
    if isinstance(value, Schedule):
        return value
    if isinstance(value, dict):
        return Schedule(**value)
    return constant(float(value))
