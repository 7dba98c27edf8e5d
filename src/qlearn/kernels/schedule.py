"""A schedule's value at an episode, in the kernels and (the same function) in Python."""

from __future__ import annotations

from typing import NamedTuple

from qlearn.kernels.codes import ScheduleKind
from qlearn.kernels.jit import jit


class ScheduleArgs(NamedTuple):
    """A schedule as the kernels take it (``qlearn.Schedule.args`` builds one)."""

    kind: int  # a ScheduleKind
    start: float
    end: float
    param: float  # linear: episodes from start to end; exponential: factor per episode


@jit
def value_at(schedule, i):  # type: ignore[no-untyped-def]
    """The value of ``schedule`` (a ScheduleArgs) at episode ``i``."""
    kind, start, end, param = schedule
    if kind == ScheduleKind.LINEAR:
        if i >= param:
            return end
        return start + (end - start) * (i / param)
    if kind == ScheduleKind.EXPONENTIAL:  # clipped at end
        v = start * param ** float(i)  # pow(), as Python computes it
        if start >= end:
            return max(v, end)
        return min(v, end)
    return start
