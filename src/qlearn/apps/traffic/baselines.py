"""The controllers a traffic engineer compares with, as policies on the same model.

Each is one action (keep 0, switch 1) per state of an ``Intersection``, and each
keeps the same minimum and maximum green (``Intersection.allowed``):

- fixed time: both phases last the same, half of a ``cycle`` (60 s);
- Webster (1958): the cycle C0 = (1.5 L + 5) / (1 - Y), L the lost time of a cycle
  and Y the sum of the flow ratios y = arrival rate / saturation flow; each phase's
  green is C0 - L shared in proportion to its y;
- longest queue first: from the minimum green on, switch when the red approach's
  queue is longer than the green one's;
- max pressure (Varaiya 2013): serve the phase whose pressure, saturation flow x
  (queue upstream - queue downstream), is the largest. An isolated intersection's
  exits never back up (downstream 0), and with one saturation flow for both
  phases it picks what longest queue first picks; on the corridor it does not.

Phase lengths are whole decision intervals: a phase of D intervals lasts D x
step_seconds, its switch's lost time included. The corridor's controllers (max
pressure and fixed time at every intersection) act on the live corridor env.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from qlearn.apps.traffic.env import TrafficCorridorEnv
from qlearn.apps.traffic.model import EAST_WEST, KEEP, SWITCH, Intersection


def _by_duration(x: Intersection, durations: tuple[int, int]) -> NDArray[np.int64]:
    """Switch once the green phase has lasted its duration (clamped to min and max)."""
    d = np.clip(np.array(durations), x.min_intervals, x.max_intervals)
    phase, elapsed = x.states[:, 2], x.states[:, 3]
    return np.where(elapsed >= d[phase], SWITCH, KEEP).astype(np.int64)


def intervals(x: Intersection, seconds: float) -> int:
    """A phase of ``seconds`` in whole decision intervals (nearest, at least 1)."""
    return max(1, int(round(seconds / x.step_seconds)))


def fixed_time(x: Intersection, cycle: float = 60.0) -> NDArray[np.int64]:
    """Equal splits of a fixed cycle: each phase lasts cycle / 2.

    Examples
    --------
    >>> x = Intersection(queue_cap=3)
    >>> int(fixed_time(x)[x.state(0, 0, 0, 6)]), int(fixed_time(x)[x.state(0, 0, 0, 5)])
    (1, 0)
    """
    d = intervals(x, cycle / 2)
    return _by_duration(x, (d, d))


def webster_cycle(x: Intersection) -> tuple[float, tuple[float, float]]:
    """Webster's optimum cycle C0 and the two phases' effective greens, in seconds.
    Where the flow ratios add to 1 or more (no cycle serves the demand) the cycle
    is the longest the maximum greens allow.

    Examples
    --------
    >>> c, greens = webster_cycle(Intersection(arrival_rates=(0.15, 0.15)))
    >>> round(c, 1), [round(g, 2) for g in greens]
    (42.5, [17.25, 17.25])
    """
    s = x.saturation_flow / 3600.0
    y = np.array(x.arrival_rates) / s
    Y = float(y.sum())
    L = 2 * x.lost_time
    cycle = (1.5 * L + 5.0) / (1.0 - Y) if Y < 1.0 else np.inf
    cycle = min(cycle, 2 * x.max_green)
    green = cycle - L
    return float(cycle), (float(green * y[0] / Y), float(green * y[1] / Y))


def webster(x: Intersection) -> NDArray[np.int64]:
    """Webster's cycle, each phase green for its share plus its switch's lost time.

    Examples
    --------
    >>> x = Intersection(arrival_rates=(0.2, 0.1), queue_cap=3)   # greens 23 s, 11.5 s
    >>> p = webster(x)
    >>> int(p[x.state(0, 0, 0, 4)]), int(p[x.state(0, 0, 0, 5)]), int(p[x.state(0, 0, 1, 3)])
    (0, 1, 1)
    """
    _, greens = webster_cycle(x)
    return _by_duration(
        x, (intervals(x, greens[0] + x.lost_time), intervals(x, greens[1] + x.lost_time))
    )


def _serve_the_larger(x: Intersection, weight: NDArray[np.float64]) -> NDArray[np.int64]:
    """From the minimum green on, switch when the red phase's weight exceeds the green's."""
    phase, elapsed = x.states[:, 2], x.states[:, 3]
    green, red = weight[np.arange(len(phase)), phase], weight[np.arange(len(phase)), 1 - phase]
    switch = (elapsed >= x.max_intervals) | ((elapsed >= x.min_intervals) & (red > green))
    return np.where(switch, SWITCH, KEEP).astype(np.int64)


def longest_queue(x: Intersection) -> NDArray[np.int64]:
    """Longest queue first, with the minimum and maximum green.

    Examples
    --------
    >>> x = Intersection(queue_cap=5)
    >>> p = longest_queue(x)
    >>> int(p[x.state(1, 4, 0, 3)]), int(p[x.state(4, 1, 0, 3)]), int(p[x.state(1, 4, 0, 1)])
    (1, 0, 0)
    """
    return _serve_the_larger(x, x.states[:, :2].astype(np.float64))


def max_pressure(x: Intersection) -> NDArray[np.int64]:
    """Max pressure: saturation flow x (queue - downstream queue), downstream empty.

    Examples
    --------
    >>> x = Intersection(queue_cap=5)
    >>> bool((max_pressure(x) == longest_queue(x)).all())   # isolated, one flow
    True
    """
    s = x.saturation_flow / 3600.0
    downstream = np.zeros_like(x.states[:, :2], dtype=np.float64)
    return _serve_the_larger(x, s * (x.states[:, :2] - downstream))


BASELINES = {
    "fixed_time": fixed_time,
    "webster": webster,
    "longest_queue": longest_queue,
    "max_pressure": max_pressure,
}


# ------------------------------------------------------- the corridor's controllers
def max_pressure_action(env: TrafficCorridorEnv) -> int:
    """Max pressure (Varaiya 2013) at every intersection: serve the phase of larger
    pressure, saturation flow x (queue - the queue it feeds), the arterial's feeding
    the next intersection's (0 after the last), a cross street's feeding nothing;
    within the minimum and maximum green."""
    keep, may_switch = env.allowed_bits()
    downstream = np.append(env.q_ew[1:], 0)
    pressure_ew, pressure_ns = env.q_ew - downstream, env.q_ns
    green_ew = env.phase == EAST_WEST
    green, red = (
        np.where(green_ew, pressure_ew, pressure_ns),
        np.where(green_ew, pressure_ns, pressure_ew),
    )
    switch = ~keep | (may_switch & (red > green))
    return int((switch.astype(np.int64) << np.arange(env.n)).sum())


def fixed_time_action(env: TrafficCorridorEnv, cycle: float = 60.0) -> int:
    """Equal splits of a fixed cycle at every intersection (switch after cycle / 2)."""
    x = env.signal
    d = min(max(int(round(cycle / 2 / x.step_seconds)), x.min_intervals), x.max_intervals)
    switch = env.elapsed >= d
    return int((switch.astype(np.int64) << np.arange(env.n)).sum())
