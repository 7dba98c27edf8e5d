"""Schedules for alpha and epsilon: constant, linear, exponential decay, per episode."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from qlearn.errors import UserError, is_real
from qlearn.kernels.codes import ScheduleKind
from qlearn.kernels.schedule import ScheduleArgs, value_at

KINDS = tuple(k.name.lower() for k in ScheduleKind)


@dataclass(frozen=True)
class Schedule:
    """A value that changes with the episode index ``i``.

    - constant: ``start``
    - linear: from ``start`` to ``end`` over ``param`` episodes, then ``end``
    - exponential: ``start * param**i``, never past ``end``

    Attributes
    ----------
    kind : {"constant", "linear", "exponential"}
        How the value moves.
    start, end : float
        The first value, and the last (linear) or the floor (exponential).
    param : float
        Episodes (linear) or the decay per episode (exponential).

    Examples
    --------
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
            raise UserError(f"schedule kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if self.kind == "linear" and not self.param > 0:
            raise UserError(f"a linear schedule needs episodes > 0, got {self.param}")
        if self.kind == "exponential" and not 0 < self.param <= 1:
            raise UserError(f"an exponential schedule needs decay in (0, 1], got {self.param}")

    @property
    def args(self) -> ScheduleArgs:
        """The schedule as the kernels take it."""
        kind = int(ScheduleKind[self.kind.upper()])
        return ScheduleArgs(kind, float(self.start), float(self.end), float(self.param))

    def at(self, i: int) -> float:
        """The value at episode ``i``: the kernels' own function, so always the same.

        Parameters
        ----------
        i : int
            The episode, from 0.

        Returns
        -------
        float
            The value there.

        Examples
        --------
        >>> linear(1.0, 0.0, episodes=4).at(1)
        0.75
        """
        return float(value_at(self.args, i))

    def bounds(self) -> tuple[float, float]:
        """The lowest and the highest value it takes.

        Returns
        -------
        tuple of float
            (lowest, highest) value.

        Examples
        --------
        >>> linear(1.0, 0.1, episodes=10).bounds()
        (0.1, 1.0)
        """
        return (min(self.start, self.end), max(self.start, self.end))

    def to_json(self) -> dict[str, Any]:
        """The schedule as JSON (what a saved agent holds).

        Returns
        -------
        dict
            The four fields.

        Examples
        --------
        >>> constant(0.5).to_json()['kind']
        'constant'
        """
        return {"kind": self.kind, "start": self.start, "end": self.end, "param": self.param}

    def spec(self) -> str:
        """The schedule as ``parse`` reads it.

        Returns
        -------
        str
            ``kind:start:end:param`` (``constant:V``).

        Examples
        --------
        >>> linear(1.0, 0.05, episodes=50_000).spec()
        'linear:1:0.05:50000'
        """
        if self.kind == "constant":
            return f"constant:{self.start:g}"
        return f"{self.kind}:{self.start:g}:{self.end:g}:{self.param:g}"

    @classmethod
    def parse(cls, text: str) -> Schedule:
        """A number or ``kind:start:end:param``, as a command line gives it.

        Parameters
        ----------
        text : str
            A number, ``constant:V``, ``linear:START:END:EPISODES`` or
            ``exponential:START:END:DECAY``.

        Returns
        -------
        Schedule

        Raises
        ------
        UserError
            Anything else.

        Examples
        --------
        >>> Schedule.parse("linear:1.0:0.05:50000")
        Schedule(kind='linear', start=1.0, end=0.05, param=50000.0)
        >>> Schedule.parse("0.1").at(99)
        0.1
        """
        parts = text.strip().split(":")
        try:
            if len(parts) == 1:
                return constant(float(parts[0]))
            numbers = [float(x) for x in parts[1:]]
        except ValueError:
            numbers = []
        if parts[0] == "constant" and len(numbers) == 1:
            return constant(numbers[0])
        if parts[0] in ("linear", "exponential") and len(numbers) == 3:
            return cls(parts[0], *numbers)
        raise UserError(
            f"{text!r} is not a schedule; valid: a number, constant:V, linear:START:END:EPISODES "
            "or exponential:START:END:DECAY"
        )


def constant(value: float) -> Schedule:
    """The same value every episode.

    Parameters
    ----------
    value : float

    Returns
    -------
    Schedule

    Examples
    --------
    >>> constant(0.1).at(1000)
    0.1
    """
    return Schedule("constant", float(value), float(value))


def linear(start: float, end: float, *, episodes: int) -> Schedule:
    """From ``start`` to ``end`` in a straight line over ``episodes`` episodes.

    Parameters
    ----------
    start, end : float
        The first and the last value.
    episodes : int
        Episodes from start to end.

    Returns
    -------
    Schedule

    Examples
    --------
    >>> linear(0.5, 0.1, episodes=2).at(1)
    0.3
    """
    return Schedule("linear", float(start), float(end), float(episodes))


def exponential(start: float, end: float, *, decay: float) -> Schedule:
    """``start * decay**episode``, clipped at ``end``.

    Parameters
    ----------
    start, end : float
        The first value and the floor.
    decay : float
        The factor per episode, in (0, 1].

    Returns
    -------
    Schedule

    Examples
    --------
    >>> exponential(1.0, 0.05, decay=0.5).at(3)
    0.125
    """
    return Schedule("exponential", float(start), float(end), float(decay))


def as_schedule(value: float | str | Schedule | dict[str, Any]) -> Schedule:
    """A number, a Schedule, its text (``Schedule.parse``) or its JSON dict, as a Schedule.

    Examples
    --------
    >>> as_schedule("linear:1:0.1:100").at(50)
    0.55
    """
    if isinstance(value, Schedule):
        return value
    if isinstance(value, dict):
        try:
            return Schedule(**value)
        except TypeError:
            raise UserError(f"{value!r} is not a schedule; keys: kind, start, end, param") from None
    if isinstance(value, str):
        return Schedule.parse(value)
    if not is_real(value):
        raise UserError(f"{value!r} is not a number or a schedule")
    return constant(float(value))
