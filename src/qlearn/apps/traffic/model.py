"""One signalised intersection as a finite MDP: two phases, a decision every few seconds.

The state is (queue north-south, queue east-west, the green phase, how many decision
intervals that phase has lasted). Every interval of ``step_seconds`` the controller
keeps the green or switches it; a switch costs ``lost_time`` seconds of yellow and
all-red, in which no one leaves, and the new phase is green for the rest of the
interval. In one interval, on each approach:

    departures  d = min(q, c)      c = green seconds x saturation flow, rounded up or
                                   down at random so that its mean is exact
    arrivals    n ~ Poisson(rate x step_seconds), the tail past ``max_arrivals``
                                   (chosen so that it holds under 1e-4) counted as it
    q'          = min(q - d + n, queue_cap);  turned away = what the cap cuts off
    waiting     = step_seconds x (q + (q - d + n)) / 2 vehicle-seconds (the queue's
                                   trapezoid over the interval)

reward = -(waiting on both approaches) - ``turned_away_penalty`` x (turned away).
Every outcome of an (s, a) is one draw of (rounding, arrivals north-south, arrivals
east-west): K = 2 (max_arrivals + 1)^2. The arrays are built at once with NumPy, and
``quantities`` keeps per outcome what the exact metrics average (waiting, vehicles
admitted, vehicles turned away).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError, is_integer, is_real
from qlearn.mdp import FiniteMDP

KEEP, SWITCH = 0, 1
NORTH_SOUTH, EAST_WEST = 0, 1
PHASES = ("north-south", "east-west")
TAIL = 1e-4  # arrivals past the count whose tail is below this are counted as it


def _positive(name: str, value: Any) -> float:
    if not is_real(value) or not value > 0:
        raise UserError(f"{name} must be a positive number, got {value!r}")
    if not math.isfinite(value):
        raise UserError(f"{name} must be finite, got {value!r}")
    return float(value)


def poisson_counts(mean: float, tail: float = TAIL) -> NDArray[np.float64]:
    """P(N = n) for n = 0..m of a Poisson count, with P(N >= m) put on m, where m is
    the first count whose tail P(N > m) is below ``tail``.

    Examples
    --------
    >>> p = poisson_counts(0.75)
    >>> len(p), round(float(p.sum()), 12)
    (7, 1.0)
    """
    pmf = [math.exp(-mean)]
    while 1.0 - sum(pmf) >= tail:
        pmf.append(pmf[-1] * mean / len(pmf))
    p = np.array(pmf)
    p[-1] += max(0.0, 1.0 - p.sum())
    return p


MIN_ARRIVAL_RATE = 0.001  # vehicles per second on an approach: 3.6 an hour


@dataclass(frozen=True)
class Intersection:
    """The intersection's settings; ``mdp`` and ``quantities`` are built from them.

    Attributes
    ----------
    arrival_rates : tuple of float
        Vehicles per second, north-south and east-west.
    saturation_flow : float
        Vehicles per hour of green, per lane.
    step_seconds : float
        A decision every this many seconds.
    lost_time : float
        Seconds of yellow and all-red a switch costs.
    min_green, max_green : float
        A phase's shortest and longest length, in seconds.
    queue_cap : int
        Vehicles an approach holds; more are turned away.
    turned_away_penalty : float
        Vehicle-seconds charged for each vehicle turned away.

    Examples
    --------
    >>> x = Intersection(arrival_rates=(0.15, 0.15), queue_cap=5)
    >>> x.n_states, x.max_intervals, x.min_intervals
    (864, 12, 2)
    """

    arrival_rates: tuple[float, float] = (0.15, 0.15)  # vehicles per second, NS and EW
    saturation_flow: float = 1800.0  # vehicles per hour of green, per lane
    step_seconds: float = 5.0  # one decision every this many seconds
    lost_time: float = 4.0  # yellow and all-red of a switch, in seconds
    min_green: float = 10.0  # a phase lasts at least this long (its switch included)
    max_green: float = 60.0  # and at most this long
    queue_cap: int = 20  # vehicles an approach holds; more are turned away
    turned_away_penalty: float = 120.0  # vehicle-seconds charged for each turned away

    def __post_init__(self) -> None:
        rates = tuple(self.arrival_rates)
        if len(rates) != 2:
            raise UserError(f"arrival_rates needs two rates (north-south, east-west), got {rates}")
        for r in rates:
            _positive("an arrival rate", r)
            if r < MIN_ARRIVAL_RATE:  # no vehicle would come: no delay per vehicle to score
                raise UserError(
                    f"an arrival rate must be at least {MIN_ARRIVAL_RATE} vehicles/s "
                    f"({MIN_ARRIVAL_RATE * 3600:g} an hour), got {r!r}"
                )
        object.__setattr__(self, "arrival_rates", tuple(float(r) for r in rates))
        for name in ("saturation_flow", "step_seconds", "min_green", "max_green"):
            _positive(name, getattr(self, name))
        if not 0 <= self.lost_time < self.step_seconds:
            raise UserError(
                f"lost_time must be in [0, step_seconds = {self.step_seconds}), "
                f"got {self.lost_time!r}"
            )
        if self.turned_away_penalty < 0:
            raise UserError(f"turned_away_penalty must be >= 0, got {self.turned_away_penalty!r}")
        if not is_integer(self.queue_cap):
            raise UserError(f"queue_cap must be a whole number, got {self.queue_cap!r}")
        if not 1 <= self.queue_cap <= 200:
            raise UserError(f"queue_cap must be in 1..200, got {self.queue_cap}")
        if not self.min_intervals <= self.max_intervals:
            raise UserError(
                f"min_green ({self.min_green} s) must not exceed max_green ({self.max_green} s)"
            )

    # ------------------------------------------------------------ the state space
    @property
    def min_intervals(self) -> int:
        """Intervals a phase lasts before it may be switched."""
        return max(1, math.ceil(self.min_green / self.step_seconds - 1e-9))

    @property
    def max_intervals(self) -> int:
        """Intervals after which the phase must be switched."""
        return max(1, math.floor(self.max_green / self.step_seconds + 1e-9))

    @property
    def n_states(self) -> int:
        n = self.queue_cap + 1
        return n * n * 2 * self.max_intervals

    def state(self, q_ns: int, q_ew: int, phase: int, elapsed: int) -> int:
        """The index of a state; ``elapsed`` counts the phase's intervals, 1..max.

        Parameters
        ----------
        q_ns, q_ew : int
            The queues.
        phase : int
            The green approach.
        elapsed : int
            The phase's intervals so far.

        Returns
        -------
        int

        Examples
        --------
        >>> x = Intersection(queue_cap=5)
        >>> x.state(0, 0, 0, 1) in range(x.n_states)
        True
        """
        n = self.queue_cap + 1
        return ((q_ns * n + q_ew) * 2 + phase) * self.max_intervals + (elapsed - 1)

    @cached_property
    def states(self) -> NDArray[np.int64]:
        """(S, 4): each state's (q_ns, q_ew, phase, elapsed)."""
        n, E = self.queue_cap + 1, self.max_intervals
        q_ns, q_ew, phase, e = np.meshgrid(
            np.arange(n), np.arange(n), np.arange(2), np.arange(1, E + 1), indexing="ij"
        )
        return np.stack([q_ns.ravel(), q_ew.ravel(), phase.ravel(), e.ravel()], axis=1)

    @cached_property
    def allowed(self) -> NDArray[np.bool_]:
        """(S, 2): keep while the phase is under its maximum, switch from its minimum."""
        e = self.states[:, 3]
        return np.stack([e < self.max_intervals, e >= self.min_intervals], axis=1)

    # ------------------------------------------------------------ the dynamics
    @cached_property
    def _arrays(self) -> dict[str, NDArray[Any]]:
        s_rate = self.saturation_flow / 3600.0
        counts = [poisson_counts(r * self.step_seconds) for r in self.arrival_rates]
        m = max(len(c) for c in counts)
        counts = [np.pad(c, (0, m - len(c))) for c in counts]
        X = self.states
        S = len(X)
        q = X[:, :2].astype(np.float64)[:, None, :]  # (S, 1, 2)
        phase, e = X[:, 2][:, None], X[:, 3][:, None]  # (S, 1)
        # (S, 2): keep, switch, as the controller carries them out: an action the
        # minimum or maximum green forbids becomes the other one (the mask still
        # forbids it; the env's step does the same)
        a = np.where(self.allowed, np.arange(2)[None, :], 1 - np.arange(2)[None, :])
        new_phase = np.where(a == SWITCH, 1 - phase, phase)  # (S, 2)
        new_e = np.where(a == SWITCH, 1, np.minimum(e + 1, self.max_intervals))
        green_seconds = np.where(a == SWITCH, self.step_seconds - self.lost_time, self.step_seconds)
        capacity = green_seconds * s_rate  # (1, 2)
        low = np.floor(capacity)
        up_prob = capacity - low
        # outcome axes: (S, A, rounding r, n_ns, n_ew)
        cap_r = np.stack([low, low + 1.0], axis=-1)[..., None, None]  # (S, 2, 2, 1, 1)
        p_r = np.stack([1.0 - up_prob, up_prob], axis=-1)[..., None, None]
        n_ns = np.arange(m, dtype=np.float64)[None, None, None, :, None]
        n_ew = np.arange(m, dtype=np.float64)[None, None, None, None, :]
        served_ns = (new_phase == NORTH_SOUTH)[:, :, None, None, None]
        q_ns = q[:, :, 0][:, :, None, None, None]
        q_ew = q[:, :, 1][:, :, None, None, None]
        d_ns = np.where(served_ns, np.minimum(q_ns, cap_r), 0.0)
        d_ew = np.where(served_ns, 0.0, np.minimum(q_ew, cap_r))
        left_ns, left_ew = q_ns - d_ns + n_ns, q_ew - d_ew + n_ew
        cap = float(self.queue_cap)
        turned = np.maximum(left_ns - cap, 0.0) + np.maximum(left_ew - cap, 0.0)
        waiting = self.step_seconds * (q_ns + q_ew + left_ns + left_ew) / 2.0
        nq_ns = np.minimum(left_ns, cap).astype(np.int64)
        nq_ew = np.minimum(left_ew, cap).astype(np.int64)
        n, E = self.queue_cap + 1, self.max_intervals
        nxt = ((nq_ns * n + nq_ew) * 2 + new_phase[:, :, None, None, None]) * E + (
            new_e[:, :, None, None, None] - 1
        )
        prob = p_r * counts[0][None, None, None, :, None] * counts[1][None, None, None, None, :]
        shape = (S, 2, 2 * m * m)

        def flat(x: NDArray[Any], dtype: Any) -> NDArray[Any]:
            return np.ascontiguousarray(np.broadcast_to(x, (S, 2, 2, m, m)).reshape(shape), dtype)

        admitted = n_ns + n_ew - turned
        return {
            "prob": flat(prob, np.float64),
            "next_state": flat(nxt, np.int64),
            "reward": flat(-waiting - self.turned_away_penalty * turned, np.float64),
            "waiting": flat(waiting, np.float64),
            "admitted": flat(admitted, np.float64),
            "turned_away": flat(turned, np.float64),
            "queue": flat(q_ns + q_ew, np.float64),
        }

    @property
    def quantities(self) -> dict[str, NDArray[np.float64]]:
        """Per outcome (S, A, K): ``waiting`` (vehicle-seconds), ``admitted`` and
        ``turned_away`` (vehicles), ``queue`` (vehicles at the decision)."""
        return {k: self._arrays[k] for k in ("waiting", "admitted", "turned_away", "queue")}

    def mdp(self, *, max_steps: int | None = 720, env_id: str | None = None) -> FiniteMDP:
        """The FiniteMDP; episodes start at a random state (a moment of ongoing traffic)
        and are cut after ``max_steps`` decisions (720: an hour of 5 s decisions).

        Parameters
        ----------
        max_steps : int or None, default 720
            Truncation (an hour of 5 s decisions).
        env_id : str, optional

        Returns
        -------
        FiniteMDP

        Examples
        --------
        >>> x = Intersection(queue_cap=5)
        >>> x.mdp().n_states == x.n_states
        True
        """
        arr = self._arrays
        S = self.n_states
        names = tuple(
            f"NS {q1}, EW {q2}, {PHASES[p]} green for {e * self.step_seconds:g} s"
            for q1, q2, p, e in self.states
        )
        return FiniteMDP(
            arr["prob"],
            arr["next_state"],
            arr["reward"],
            np.zeros(arr["prob"].shape, bool),
            self.allowed,
            np.full(S, 1.0 / S),
            max_steps=max_steps,
            state_names=names,
            action_names=("keep", "switch"),
            env_id=env_id,
            env_kwargs=self.kwargs(),
        )

    def kwargs(self) -> dict[str, Any]:
        """The settings as the env's keyword arguments.

        Returns
        -------
        dict

        Examples
        --------
        >>> x = Intersection(queue_cap=5)
        >>> x.kwargs()["queue_cap"]
        5
        """
        return {
            "arrival_rates": list(self.arrival_rates),
            "saturation_flow": self.saturation_flow,
            "step_seconds": self.step_seconds,
            "lost_time": self.lost_time,
            "min_green": self.min_green,
            "max_green": self.max_green,
            "queue_cap": self.queue_cap,
            "turned_away_penalty": self.turned_away_penalty,
        }


def intersection_mdp(
    arrival_rates: tuple[float, float] = (0.15, 0.15), **settings: Any
) -> FiniteMDP:
    """The intersection (``Intersection``'s settings as keywords) as a FiniteMDP.

    Parameters
    ----------
    arrival_rates : tuple of float
        Vehicles per second on the two approaches.
    **settings
        Intersection's other fields.

    Returns
    -------
    FiniteMDP

    Raises
    ------
    UserError
        A bad setting.

    Examples
    --------
    >>> mdp = intersection_mdp((0.1, 0.2), queue_cap=4)
    >>> mdp.n_states, mdp.n_actions, mdp.action_names
    (600, 2, ('keep', 'switch'))
    """
    try:
        return Intersection(tuple(arrival_rates), **settings).mdp()  # type: ignore[arg-type]
    except TypeError as e:
        raise UserError(f"intersection_mdp: {e}") from None
