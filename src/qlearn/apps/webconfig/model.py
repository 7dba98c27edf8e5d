"""A web server's settings under a changing workload, as a finite MDP.

Two settings, a few levels each: the worker limit c (how many requests are served
at once) and the keep-alive timeout (how long an idle connection is kept open).
The workload (requests per second) moves between levels as a Markov chain. Each
period the controller raises, lowers or keeps each setting (9 actions; one past the
last level is not allowed); then the period's workload comes and is served by the
new settings.

Response time is M/M/c queueing (Erlang C). A request's service rate mu falls with
the connection setup it pays, which keep-alive saves:

    reuse(k)   = 1 - exp(-k / think_time)         share of requests on an open connection
    1 / mu     = service_time + setup_time (1 - reuse(k))
    rho        = lambda / (c mu) < 1:
    T          = C(c, lambda / mu) / (c mu - lambda) + 1 / mu     (C: Erlang's C formula)
    rho >= 1:  T = timeout (the queue grows without bound; requests time out)

Memory: each worker holds ``worker_mb`` and each open connection ``connection_mb``;
open connections are lambda x k (Little's law). Past ``memory_limit_mb`` each MB
costs ``memory_penalty``. The reward of a period is sla - T - penalty x excess,
in seconds: positive where the service level is met.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError, is_integer
from qlearn.mdp import FiniteMDP

MOVES = (-1, 0, 1)  # lower, keep, raise
ACTIONS = tuple(
    f"workers {'-+'[w > 0] if w else '='}, keep-alive {'-+'[k > 0] if k else '='}"
    for w in MOVES
    for k in MOVES
)


def erlang_c(c: int, a: float) -> float:
    """The probability that a request waits in an M/M/c queue with offered load
    a = lambda / mu < c (Erlang's C formula), summed stably.

    Parameters
    ----------
    c : int
        Servers.
    a : float
        The offered load, arrival rate over service rate.

    Returns
    -------
    float
        The chance a request waits (1 where the queue is unstable).

    Examples
    --------
    >>> round(erlang_c(1, 0.5), 12)       # M/M/1: the utilisation
    0.5
    >>> round(erlang_c(2, 1.0), 6)        # 1/3
    0.333333
    """
    if not 0 <= a < c:
        raise UserError(f"Erlang C needs 0 <= load < servers, got load {a} with {c} servers")
    term, total = 1.0, 1.0  # a^n / n!, summed for n < c
    for n in range(1, c):
        term *= a / n
        total += term
    top = term * a / c / (1.0 - a / c)  # a^c / c! / (1 - rho)
    return top / (total + top)


@dataclass(frozen=True)
class WebConfigProblem:
    """The server, its settings' levels and its workload.

    Attributes
    ----------
    workers, keep_alive : tuple
        The settings' levels: worker limits, keep-alive timeouts (seconds).
    load_levels : tuple of float
        Requests per second.
    load_transitions : tuple of tuple of float
        The load's Markov chain, period to period.
    service_time, setup_time, think_time : float
        Seconds of work a request needs, a new connection costs, between a client's requests.
    sla, timeout : float
        The response-time target, and an overloaded server's response time.
    worker_mb, connection_mb, memory_limit_mb, memory_penalty : float
        Memory a worker and an open connection take, the limit, the reward per MB past it.

    Examples
    --------
    >>> p = WebConfigProblem()
    >>> p.n_states, len(ACTIONS)
    (48, 9)
    """

    workers: tuple[int, ...] = (2, 4, 8, 16)
    keep_alive: tuple[float, ...] = (1.0, 5.0, 15.0)  # seconds
    load_levels: tuple[float, ...] = (20.0, 60.0, 120.0, 200.0)  # requests per second
    load_transitions: tuple[tuple[float, ...], ...] = (
        (0.80, 0.20, 0.00, 0.00),
        (0.15, 0.70, 0.15, 0.00),
        (0.00, 0.15, 0.70, 0.15),
        (0.00, 0.00, 0.30, 0.70),
    )
    service_time: float = 0.04  # seconds of work a request needs
    setup_time: float = 0.02  # seconds a new connection costs
    think_time: float = 5.0  # seconds between a client's requests
    sla: float = 0.2  # seconds: the service-level target for the response time
    timeout: float = 5.0  # seconds: the response time of an overloaded server
    worker_mb: float = 60.0
    connection_mb: float = 0.5
    memory_limit_mb: float = 900.0
    memory_penalty: float = 0.001  # reward per MB past the limit

    def __post_init__(self) -> None:
        for name in ("workers", "keep_alive", "load_levels"):
            levels = getattr(self, name)
            if len(levels) < 1 or any(not (isinstance(v, (int, float)) and v > 0) for v in levels):
                raise UserError(f"{name} must be positive numbers, got {levels!r}")
            if list(levels) != sorted(set(levels)):
                raise UserError(f"{name} must be increasing, got {levels!r}")
        if any(not is_integer(c) for c in self.workers):
            raise UserError(f"workers must be whole numbers, got {self.workers!r}")
        L = len(self.load_levels)
        P = np.asarray(self.load_transitions, dtype=np.float64)
        if P.shape != (L, L) or (P < 0).any() or not np.allclose(P.sum(axis=1), 1.0):
            raise UserError(f"load_transitions must be a {L} x {L} table of rows adding to 1")
        for name in ("service_time", "think_time", "sla", "timeout", "memory_limit_mb"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
                raise UserError(f"{name} must be a positive number, got {v!r}")
        for name in ("setup_time", "worker_mb", "connection_mb", "memory_penalty"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v >= 0 and math.isfinite(v)):
                raise UserError(f"{name} must be a number >= 0, got {v!r}")

    # ------------------------------------------------------------ the states
    @property
    def n_settings(self) -> int:
        return len(self.workers) * len(self.keep_alive)

    @property
    def n_states(self) -> int:
        return len(self.load_levels) * self.n_settings

    def state(self, load: int, worker: int, keep: int) -> int:
        """The index of (load level, worker level, keep-alive level).

        Parameters
        ----------
        load, worker, keep : int
            Level indices.

        Returns
        -------
        int

        Examples
        --------
        >>> p = WebConfigProblem()
        >>> p.setting(p.state(2, 1, 0))
        (2, 1, 0)
        """
        return (load * len(self.workers) + worker) * len(self.keep_alive) + keep

    def setting(self, s: int) -> tuple[int, int, int]:
        """(load level, worker level, keep-alive level) of state s.

        Parameters
        ----------
        s : int
            A state.

        Returns
        -------
        tuple of int
            (load, worker, keep) level indices.

        Examples
        --------
        >>> p = WebConfigProblem()
        >>> p.setting(0)
        (0, 0, 0)
        """
        load, rest = divmod(s, self.n_settings)
        worker, keep = divmod(rest, len(self.keep_alive))
        return load, worker, keep

    # ------------------------------------------------------------ the server
    def response_time(self, workers: int, keep_alive: float, load: float) -> float:
        """Mean response time (s) of the M/M/c model, or the timeout if overloaded.

        Parameters
        ----------
        workers : int
        keep_alive : float
            Seconds.
        load : float
            Requests per second.

        Returns
        -------
        float
            Seconds.

        Examples
        --------
        >>> p = WebConfigProblem()
        >>> 0 < p.response_time(8, 5.0, 120.0) < p.timeout
        True
        """
        reuse = 1.0 - math.exp(-keep_alive / self.think_time)
        mu = 1.0 / (self.service_time + self.setup_time * (1.0 - reuse))
        if load >= workers * mu:
            return self.timeout
        wait = erlang_c(workers, load / mu) / (workers * mu - load)
        return min(wait + 1.0 / mu, self.timeout)

    def memory_mb(self, workers: int, keep_alive: float, load: float) -> float:
        """Memory in use: the workers' and the open connections' (lambda x k of them).

        Parameters
        ----------
        workers : int
        keep_alive, load : float

        Returns
        -------
        float

        Examples
        --------
        >>> p = WebConfigProblem()
        >>> p.memory_mb(2, 1.0, 20.0) > 0
        True
        """
        return workers * self.worker_mb + load * keep_alive * self.connection_mb

    def reward(self, worker: int, keep: int, load: int) -> float:
        """The period's reward with these settings' levels under this load level.

        Parameters
        ----------
        worker, keep, load : int
            Level indices.

        Returns
        -------
        float

        Examples
        --------
        >>> p = WebConfigProblem()
        >>> p.reward(2, 1, 1) > p.reward(0, 0, 3)
        True
        """
        c, k, lam = self.workers[worker], self.keep_alive[keep], self.load_levels[load]
        excess = max(0.0, self.memory_mb(c, k, lam) - self.memory_limit_mb)
        return self.sla - self.response_time(c, k, lam) - self.memory_penalty * excess

    @cached_property
    def rewards(self) -> NDArray[np.float64]:
        """(loads, workers, keep-alives): every setting's reward under every load."""
        return np.array(
            [
                [
                    [self.reward(w, k, load) for k in range(len(self.keep_alive))]
                    for w in range(len(self.workers))
                ]
                for load in range(len(self.load_levels))
            ]
        )

    def mdp(self) -> FiniteMDP:
        """The FiniteMDP: outcome k is the next period's load level.

        Returns
        -------
        FiniteMDP

        Examples
        --------
        >>> p = WebConfigProblem()
        >>> p.mdp().n_actions
        9
        """
        W, Kp, L = len(self.workers), len(self.keep_alive), len(self.load_levels)
        P = np.asarray(self.load_transitions, dtype=np.float64)
        S, A = self.n_states, len(ACTIONS)
        prob = np.zeros((S, A, L))
        nxt = np.zeros((S, A, L), np.int64)
        rew = np.zeros((S, A, L))
        allowed = np.zeros((S, A), bool)
        for s in range(S):
            load, w, k = self.setting(s)
            for a, (dw, dk) in enumerate((dw, dk) for dw in MOVES for dk in MOVES):
                w2, k2 = w + dw, k + dk
                if not (0 <= w2 < W and 0 <= k2 < Kp):
                    prob[s, a, 0], nxt[s, a, 0] = 1.0, s  # not allowed; kept well-formed
                    continue
                allowed[s, a] = True
                prob[s, a] = P[load]
                nxt[s, a] = [self.state(l2, w2, k2) for l2 in range(L)]
                rew[s, a] = self.rewards[:, w2, k2]
        names = tuple(
            f"load {self.load_levels[load]:g}/s, {self.workers[w]} workers, "
            f"keep-alive {self.keep_alive[k]:g} s"
            for load, w, k in (self.setting(s) for s in range(S))
        )
        return FiniteMDP(
            prob,
            nxt,
            rew,
            np.zeros((S, A, L), bool),
            allowed,
            np.full(S, 1.0 / S),
            max_steps=200,
            state_names=names,
            action_names=ACTIONS,
        )


def webconfig_mdp(**settings: Any) -> FiniteMDP:
    """The web server (``WebConfigProblem``'s settings as keywords) as a FiniteMDP.

    Parameters
    ----------
    **settings
        WebConfigProblem's fields.

    Returns
    -------
    FiniteMDP

    Raises
    ------
    UserError
        A bad setting.

    Examples
    --------
    >>> webconfig_mdp(workers=(2, 4)).n_states
    24
    """
    try:
        return WebConfigProblem(**settings).mdp()
    except TypeError as e:
        raise UserError(f"webconfig_mdp: {e}") from None
