"""Planning with a model: value iteration, policy iteration, modified policy
iteration, exact policy evaluation.

The Bellman optimality backup, on the FiniteMDP's outcomes:

    Q(s, a) = sum_k p_k [ r_k + gamma (1 - terminated_k) V(s'_k) ]
    V(s)    = max_{a allowed} Q(s, a)

Disallowed actions get Q = -inf. The sweeps run in kernels/planning.py over the
model's backup form (``FiniteMDP.backup``); on big models a Jacobi sweep is split
over the cores, which gives the same numbers as one core.
"""

from __future__ import annotations

import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import sparse
from scipy.sparse import linalg as sparse_linalg

from qlearn.errors import UserError, is_real, positive_int, unit_interval
from qlearn.kernels import planning as kernel
from qlearn.kernels.model import BackupModel
from qlearn.mdp import FiniteMDP, steps_to, transition_matrix
from qlearn.progress import ConvergenceBar

Method = Literal["vi", "pi", "mpi"]
METHODS: tuple[str, ...] = ("vi", "pi", "mpi")
# Outcomes (S * A * K) from which one sweep (a millisecond or more) is worth
# splitting across threads; below it the whole loop runs in one kernel call.
PARALLEL_FROM = 1 << 20
# States up to which a policy's values are solved by LU; above, by BiCGSTAB, since
# LU fills in without bound on models without structure (10 s at 10,000 random states).
LU_UP_TO = 5_000


@dataclass(frozen=True)
class PlanResult:
    """What planning found: optimal values, action values and a greedy policy.

    Attributes
    ----------
    V : ndarray, shape (S,)
        State values.
    Q : ndarray, shape (S, A)
        Action values (-inf where not allowed).
    policy : ndarray of int64, shape (S,)
        A greedy policy.
    iterations : int
        Sweeps (value iteration) or improvements.
    gamma : float
    residuals : ndarray
        One residual an iteration.
    bound : float
        The sup-norm distance to V* the result guarantees (nan where none is known).

    Examples
    --------
    >>> import qlearn
    >>> plan = value_iteration(qlearn.from_gymnasium("taxi"), 0.6)
    >>> plan.V.shape, plan.bound < 1e-8
    ((500,), True)
    """

    V: NDArray[np.float64]
    Q: NDArray[np.float64]
    policy: NDArray[np.int64]
    iterations: int  # sweeps (value iteration) or improvements (the other two methods)
    gamma: float
    # The residual of every iteration (value iteration: the largest change of a sweep;
    # modified policy iteration: its span, or the change at gamma = 1; policy
    # iteration: the Bellman residual max |T V - V| of each policy's values), and the
    # sup-norm distance to V* the result guarantees (nan where gamma = 1 gives none).
    residuals: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), repr=False)
    bound: float = float("nan")

    def optimal_actions(self, tol: float = 1e-9) -> NDArray[np.bool_]:
        """(S, A) mask of the actions within ``tol`` (relative) of the best: ties count.

        Parameters
        ----------
        tol : float, default 1e-9
            Relative tolerance.

        Returns
        -------
        ndarray of bool, shape (S, A)

        Examples
        --------
        >>> import qlearn
        >>> plan = value_iteration(qlearn.from_gymnasium("taxi"), 0.6)
        >>> bool(plan.optimal_actions()[np.arange(500), plan.policy].all())
        True
        """
        best = self.V[:, None]
        return self.Q >= best - tol * np.maximum(1.0, np.abs(best))


@dataclass(frozen=True)
class PolicyValue:
    """Exact value of a deterministic policy, solved, not sampled.

    Attributes
    ----------
    expected_return, expected_length : float
        From the start distribution.
    V, lengths : ndarray, shape (S,)
        Per state.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("taxi")
    >>> pv = evaluate_policy(mdp, value_iteration(mdp, 0.6).policy)
    >>> round(pv.expected_length, 2)
    13.07
    """

    expected_return: float
    expected_length: float
    V: NDArray[np.float64]
    lengths: NDArray[np.float64]


def q_from_v(mdp: FiniteMDP, V: NDArray[np.float64], gamma: float) -> NDArray[np.float64]:
    """One Bellman backup: Q(s, a) from V (disallowed actions: -inf).

    Parameters
    ----------
    mdp : FiniteMDP
        The model.
    V : ndarray, shape (S,)
        State values.
    gamma : float
        The discount, in [0, 1].

    Returns
    -------
    ndarray, shape (S, A)
        Q; -inf where an action is not allowed.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.zeros((2, 2, 2)); P[:, 0, 0] = 1; P[:, 1, 1] = 1
    >>> mdp = FiniteMDP.from_arrays(P, [[0, 1], [2, 3]], allowed=[[1, 1], [1, 0]])
    >>> q_from_v(mdp, np.array([10.0, 20.0]), 0.5).tolist()
    [[5.0, 11.0], [7.0, -inf]]
    """
    Q = np.empty(mdp.n_states * mdp.n_actions)
    kernel.action_values(mdp.backup, gamma, np.ascontiguousarray(V, np.float64), Q)
    return Q.reshape(mdp.n_states, mdp.n_actions)


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class _Sweeps:
    """Sweeps of one model: a whole loop in one kernel call, or, on a big model, one
    Jacobi sweep at a time split over threads (each a block of states). ``label``
    names the progress bar of ``until``; None: no bar (the caller keeps its own)."""

    def __init__(
        self,
        model: BackupModel,
        gamma: float,
        workers: int | None,
        label: str | None,
        progress: bool | None,
    ) -> None:
        self.model, self.gamma, self.label, self.progress = model, gamma, label, progress
        A, K = model.n_actions, model.weight.shape[1]
        S = len(model.expected_reward) // A
        # A sweep of one policy reads one action's outcomes a state: threads pay later.
        self.fixed_in_parallel = S * K >= PARALLEL_FROM
        if workers is None:
            workers = min(_cores(), 8) if S * A * K >= PARALLEL_FROM else 1
        self.workers = min(positive_int("workers", workers), S)
        self.blocks = np.linspace(0, S, self.workers + 1).astype(np.int64)
        self.stats = np.zeros((self.workers, 3))
        self.pool = ThreadPoolExecutor(self.workers) if self.workers > 1 else None

    def __enter__(self) -> _Sweeps:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.pool is not None:
            self.pool.shutdown()

    def _threaded(self, fixed: bool, gauss_seidel: bool = False) -> bool:
        """Whether this sweep is split over the threads (Jacobi, and big enough)."""
        return self.pool is not None and not gauss_seidel and (self.fixed_in_parallel or not fixed)

    def once(
        self,
        V: NDArray[np.float64],
        V_out: NDArray[np.float64],
        policy: NDArray[np.int64],
        fixed: bool,
    ) -> NDArray[np.float64]:
        """One sweep from V into V_out; returns (max change, min change, max(1, |V_out|))."""
        if not self._threaded(fixed):
            kernel.sweep(self.model, self.gamma, V, V_out, policy, fixed, 0, len(V), self.stats[0])
            return self.stats[0]
        pool = self.pool
        assert pool is not None  # threaded
        jobs = [
            pool.submit(
                kernel.sweep,
                self.model,
                self.gamma,
                V,
                V_out,
                policy,
                fixed,
                self.blocks[i],
                self.blocks[i + 1],
                self.stats[i],
            )
            for i in range(self.workers)
        ]
        for job in jobs:
            job.result()
        s = self.stats
        return np.array([s[:, 0].max(), s[:, 1].min(), s[:, 2].max()])

    def until(
        self,
        V: NDArray[np.float64],
        scratch: NDArray[np.float64],
        policy: NDArray[np.int64],
        *,
        fixed: bool,
        gauss_seidel: bool,
        tol: float,
        span: bool,
        max_sweeps: int,
    ) -> tuple[NDArray[np.float64], bool]:
        """Sweep V in place until a sweep's residual is at most ``tol * max(1, |V|)``
        (tol < 0: exactly max_sweeps); returns every sweep's residual and whether it
        stopped by the rule."""
        history: list[NDArray[np.float64]] = []
        done, chunk, stats = 0, 8, np.zeros(3)
        label = self.label or ""
        with ConvergenceBar(label, enabled=self.progress if self.label else False) as bar:
            while done < max_sweeps:
                residuals = np.zeros(min(chunk, max_sweeps - done))
                if not self._threaded(fixed, gauss_seidel):
                    n = kernel.iterate(
                        self.model,
                        self.gamma,
                        V,
                        scratch,
                        policy,
                        fixed,
                        gauss_seidel,
                        tol,
                        span,
                        residuals,
                        stats,
                    )
                else:
                    n = self._parallel(V, scratch, policy, fixed, tol, span, residuals, stats)
                history.append(residuals[:n])
                done += n
                if residuals[n - 1] <= tol * stats[kernel.LARGEST]:
                    return np.concatenate(history), True
                bar.update(done, float(residuals[n - 1]), tol * stats[kernel.LARGEST])
                chunk = min(chunk * 2, 4096)
        return np.concatenate(history), tol < 0

    def _parallel(
        self,
        V: NDArray[np.float64],
        scratch: NDArray[np.float64],
        policy: NDArray[np.int64],
        fixed: bool,
        tol: float,
        span: bool,
        residuals: NDArray[np.float64],
        stats: NDArray[np.float64],
    ) -> int:
        src, dst, n = V, scratch, 0
        for i in range(len(residuals)):
            stats[:] = self.once(src, dst, policy, fixed)
            src, dst, n = dst, src, i + 1
            residuals[i] = kernel.residual(stats, span)
            if residuals[i] <= tol * stats[kernel.LARGEST]:
                break
        if src is not V:
            V[:] = src
        return n


def _check_tol(tol: float) -> float:
    if not is_real(tol) or not 0 < tol < 1:
        raise UserError(f"tol must be a number in (0, 1), got {tol!r}")
    return float(tol)


def _not_converged(method: str, iterations: int, gamma: float) -> UserError:
    return UserError(
        f"{method} did not converge in {iterations} iterations with gamma={gamma}; "
        "with gamma = 1 every optimal policy must end the episode"
    )


def _stop_scale(gamma: float) -> float:
    """Sweeps stop at a change of tol * this (relative to |V|): the bound
    delta * gamma / (1 - gamma) on the distance to V* is then tol."""
    return (1.0 - gamma) / gamma if 0.0 < gamma < 1.0 else 1.0


def _result(
    mdp: FiniteMDP,
    V: NDArray[np.float64],
    gamma: float,
    iterations: int,
    residuals: NDArray[np.float64],
    bound: float,
) -> PlanResult:
    Q = q_from_v(mdp, V, gamma)
    return PlanResult(V, Q, greedy_policy(Q), iterations, gamma, residuals=residuals, bound=bound)


def value_iteration(
    mdp: FiniteMDP,
    gamma: float,
    *,
    tol: float = 1e-10,
    max_iterations: int = 1_000_000,
    gauss_seidel: bool = False,
    workers: int | None = None,
    progress: bool | None = None,
) -> PlanResult:
    """Iterate V <- max_a [R + gamma P V] until V is within ``tol`` (relative to
    max |V|) of the fixed point V*, in a native kernel.

    A sweep that changes V by at most delta leaves it within delta * gamma / (1 - gamma)
    of V* (sup norm): the result reports that ``bound``, the ``residuals`` of every
    sweep, and the number of sweeps. ``gauss_seidel`` uses each new value at once
    (fewer sweeps, as a rule, on one core); Jacobi sweeps of a big model run on
    ``workers`` threads (default: every core when the model has a million outcomes
    or more), with the same result as one. gamma = 1 is allowed on episodic problems
    where the optimal policy terminates; if values do not settle within
    ``max_iterations`` a UserError says so. A progress bar shows on solves past ~2 s
    (``progress=None``), always (True) or never (False).

    Parameters
    ----------
    mdp : FiniteMDP
        The model.
    gamma : float
        The discount, in [0, 1].
    tol : float, default 1e-10
        Stop when V is within ``tol`` (relative to max |V|) of V*.
    max_iterations : int, default 1_000_000
        Sweeps at most.
    gauss_seidel : bool, default False
        Use each new value at once (one core).
    workers : int or None
        Threads for the Jacobi sweeps of a big model (None: every core past a million
        outcomes).
    progress : bool or None
        A progress bar: None past about 2 s, True always, False never.

    Returns
    -------
    PlanResult
        V*, Q*, a greedy policy, the iterations, their residuals and the ``bound``.

    Raises
    ------
    UserError
        A bad gamma, tol or max_iterations, or values that do not settle in time.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.ones((1, 1, 1))                       # one state, one action: stay
    >>> plan = value_iteration(FiniteMDP.from_arrays(P, [[1.0]]), 0.75)
    >>> round(float(plan.V[0]), 6), plan.bound < 1e-9   # 1 / (1 - 0.75)
    (4.0, True)
    """
    gamma, tol = unit_interval("gamma", gamma), _check_tol(tol)
    max_iterations = positive_int("max_iterations", max_iterations)
    V, scratch = np.zeros(mdp.n_states), np.empty(mdp.n_states)
    policy = np.zeros(mdp.n_states, np.int64)
    sweeps = _Sweeps(mdp.backup, gamma, 1 if gauss_seidel else workers, "value iteration", progress)
    with sweeps as run:
        residuals, converged = run.until(
            V,
            scratch,
            policy,
            fixed=False,
            gauss_seidel=gauss_seidel,
            tol=tol * _stop_scale(gamma),
            span=False,
            max_sweeps=max_iterations,
        )
    if not converged:
        raise _not_converged("value iteration", max_iterations, gamma)
    bound = float(residuals[-1]) * gamma / (1.0 - gamma) if gamma < 1.0 else float("nan")
    return _result(mdp, V, gamma, len(residuals), residuals, bound)


def modified_policy_iteration(
    mdp: FiniteMDP,
    gamma: float,
    *,
    tol: float = 1e-10,
    evaluation_sweeps: int = 10,
    max_iterations: int = 100_000,
    workers: int | None = None,
    progress: bool | None = None,
) -> PlanResult:
    """Improve greedily, then evaluate the greedy policy only partly (``evaluation_sweeps``
    sweeps of its own backup), until the improvement step settles (Puterman, 6.5).

    Stops when the span of T V - V bounds the distance to V* (sup norm) by ``tol``
    relative to max |V|, and returns the middle of the bounds of MacQueen
    (Puterman, 6.6): V* lies within ``bound`` of the returned V. With gamma = 1 the
    rule is value iteration's (the change of an improvement sweep), and no bound is
    known. Where episodes can end, the ended episode counts as one more state of value
    0 in the bounds. ``residuals`` has one entry per improvement; ``workers`` and ``progress``
    are value_iteration's. (Gauss-Seidel evaluation is no option here: measured, it
    needs several times the improvements, since the bounds assume Jacobi sweeps.)

    Parameters
    ----------
    mdp : FiniteMDP
        The model.
    gamma : float
        The discount, in [0, 1].
    tol : float, default 1e-10
        Stop when MacQueen's bounds put V* within ``tol`` (relative to max |V|).
    evaluation_sweeps : int, default 10
        Sweeps of each greedy policy's own backup.
    max_iterations : int, default 100_000
        Improvements at most.
    workers, progress
        As ``value_iteration``'s.

    Returns
    -------
    PlanResult
        V*, Q*, a greedy policy, the iterations, their residuals and the ``bound``.

    Raises
    ------
    UserError
        Bad arguments, or no convergence within ``max_iterations``.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("FrozenLake-v1")
    >>> mpi, vi = modified_policy_iteration(mdp, 0.9), value_iteration(mdp, 0.9)
    >>> bool(abs(mpi.V - vi.V).max() < 1e-8), mpi.iterations < vi.iterations
    (True, True)
    """
    gamma, tol = unit_interval("gamma", gamma), _check_tol(tol)
    max_iterations = positive_int("max_iterations", max_iterations)
    evaluation_sweeps = positive_int("evaluation_sweeps", evaluation_sweeps)
    V, u = np.zeros(mdp.n_states), np.empty(mdp.n_states)
    policy = np.zeros(mdp.n_states, np.int64)
    b = mdp.backup
    ends = _episodes_can_end(b)
    history = np.zeros(max_iterations)
    own = _one_action_model(b)  # each policy's own rows, gathered once per improvement
    first = np.zeros(len(V), np.int64)  # the one action of the gathered model
    with (
        _Sweeps(b, gamma, workers, None, progress) as run,
        _Sweeps(own, gamma, workers, None, progress) as evaluate,
        ConvergenceBar("modified policy iteration", enabled=progress) as bar,
    ):
        for it in range(max_iterations):
            stats = run.once(V, u, policy, False).copy()  # u = T V, policy greedy on V
            history[it], done = _macqueen(stats, ends, gamma, tol)
            if done:
                return _mpi_result(mdp, u, stats, gamma, history[: it + 1])
            kernel.policy_rows(b, policy, own)
            evaluate.until(  # evaluation_sweeps Jacobi sweeps of the policy's own backup
                u, V, first, fixed=True, gauss_seidel=False, tol=-1.0, span=False,
                max_sweeps=evaluation_sweeps,
            )  # fmt: skip
            V, u = u, V
            bar.update(it + 1, float(history[it]), tol * stats[kernel.LARGEST])
    raise _not_converged("modified policy iteration", max_iterations, gamma)


def _episodes_can_end(b: BackupModel) -> bool:
    """Whether some allowed action's outcomes may end the episode. MacQueen's bounds
    shift V by a constant, which holds where every outcome goes on (stochastic rows);
    where episodes can end, they hold with the end as a state. (Rows that miss 1 by
    rounding alone, 1e-16 or so, go on: the error that lets into the bound is that
    deficit times the shift, far below any tolerance.)"""
    live = np.isfinite(b.expected_reward)
    return bool((b.weight.sum(axis=1)[live] < 1.0 - 1e-12).any())


def _one_action_model(b: BackupModel) -> BackupModel:
    """Room for a policy's own rows as a model of one action (``kernel.policy_rows``
    fills it): its evaluation sweeps then read them in order (measured: 2.5x faster a
    sweep at 1e4 x 10 x 5 than picking them out of the whole model), the same numbers."""
    S, K = b.weight.shape[0] // b.n_actions, b.weight.shape[1]
    return BackupModel(
        np.empty(S), np.empty((S, K)), np.empty((S, K), b.next_state.dtype), 1, b.unroll
    )


def _macqueen(
    stats: NDArray[np.float64], ends: bool, gamma: float, tol: float
) -> tuple[float, bool]:
    """An improvement's residual, and whether it stops modified policy iteration: the
    span of T V - V bounds V* where gamma < 1 (an ended episode counts as a state of
    value 0, whose change is 0); at gamma = 1, value iteration's rule."""
    if ends:
        stats[kernel.UP] = max(stats[kernel.UP], 0.0)
        stats[kernel.DOWN] = min(stats[kernel.DOWN], 0.0)
    residual = float(kernel.residual(stats, gamma < 1.0))
    c = gamma / (1.0 - gamma) if gamma < 1.0 else 0.0
    limit = tol * stats[kernel.LARGEST]
    return residual, bool(c * residual / 2 <= limit if gamma < 1.0 else residual <= limit)


def _mpi_result(
    mdp: FiniteMDP,
    u: NDArray[np.float64],
    stats: NDArray[np.float64],
    gamma: float,
    history: NDArray[np.float64],
) -> PlanResult:
    """The middle of MacQueen's bounds (Puterman 6.6) and its distance to them; at
    gamma = 1, T V itself and no bound."""
    if gamma == 1.0:
        return _result(mdp, u, gamma, len(history), history, float("nan"))
    c = gamma / (1.0 - gamma)
    V = u + c * (stats[kernel.UP] + stats[kernel.DOWN]) / 2
    return _result(mdp, V, gamma, len(history), history, c * history[-1] / 2)


def greedy_policy(Q: NDArray[np.float64]) -> NDArray[np.int64]:
    """The first best action in each state (disallowed ones hold -inf).

    Parameters
    ----------
    Q : ndarray, shape (S, A)
        Action values (-inf where not allowed).

    Returns
    -------
    ndarray of int64, shape (S,)
        The first best action in each state.

    Examples
    --------
    >>> import numpy as np
    >>> greedy_policy(np.array([[0.0, 1.0], [2.0, 2.0]])).tolist()
    [1, 0]
    """
    return np.argmax(Q, axis=1).astype(np.int64)


def _proper_policy(mdp: FiniteMDP) -> NDArray[np.int64]:
    """A policy that ends every episode it can: from each state, an allowed action that
    moves closer (with positive probability) to a terminating outcome (the first such;
    the first action that can end the episode where one can)."""
    S = mdp.n_states
    policy = np.argmax(mdp.allowed, axis=1).astype(np.int64)
    live = mdp.allowed[:, :, None] & (mdp.prob > 0)
    ends: NDArray[np.bool_] = np.any(live & mdp.terminated, axis=2)
    can_end = ends.any(axis=1)
    dist = steps_to(can_end, mdp.next_state.reshape(S, -1), live.reshape(S, -1))
    reach = np.where(live, dist[mdp.next_state] + 1, np.inf).min(axis=2)  # by action
    closer = np.isfinite(dist) & ~can_end
    policy[closer] = reach.argmin(axis=1)[closer]
    policy[can_end] = ends.argmax(axis=1)[can_end]
    return policy


def policy_iteration(
    mdp: FiniteMDP,
    gamma: float,
    *,
    policy: ArrayLike | None = None,
    max_iterations: int = 10_000,
) -> PlanResult:
    """Evaluate the policy exactly, improve it greedily, until it no longer changes.

    Starts from ``policy`` or, by default, from a policy that ends every episode
    it can (so that gamma = 1 is well posed on episodic problems). Each policy's
    values solve (I - gamma P_pi) V = r_pi: by sparse LU up to 5,000 states, by
    BiCGSTAB (warm-started from the last policy's values) above. The ``bound`` is
    the final Bellman residual's, max |T V - V| / (1 - gamma) (nan at gamma = 1).

    Parameters
    ----------
    mdp : FiniteMDP
        The model.
    gamma : float
        The discount, in [0, 1].
    policy : array_like of int, optional
        The first policy, one action a state (default: one that ends every episode it can).
    max_iterations : int, default 10_000
        Improvements at most.

    Returns
    -------
    PlanResult
        V*, Q*, a greedy policy, the iterations, their residuals and the ``bound``.

    Raises
    ------
    UserError
        A bad gamma or policy, or a policy that keeps changing.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("FrozenLake-v1")
    >>> bool((policy_iteration(mdp, 0.9).policy == value_iteration(mdp, 0.9).policy).all())
    True
    """
    gamma = unit_interval("gamma", gamma)
    pi = _proper_policy(mdp) if policy is None else _check_policy(mdp, policy)
    V: NDArray[np.float64] | None = None
    rows = np.arange(mdp.n_states)
    residuals: list[float] = []
    for it in range(1, max_iterations + 1):
        V = _solve_values(mdp, pi, gamma, start=V)
        Q = q_from_v(mdp, V, gamma)
        best = Q.max(axis=1)
        residuals.append(float(np.abs(_max_allowed(Q) - V).max()))
        # Keep the current action when it is still among the best: no cycling on ties.
        keep = Q[rows, pi] >= best - 1e-12 * np.maximum(1, abs(best))
        new = np.where(keep, pi, greedy_policy(Q))
        if (new == pi).all():
            V = _max_allowed(Q)
            residual = float(np.abs(_max_allowed(q_from_v(mdp, V, gamma)) - V).max())
            bound = residual / (1.0 - gamma) if gamma < 1.0 else float("nan")
            return PlanResult(V, Q, pi, it, gamma, residuals=np.array(residuals), bound=bound)
        pi = new
    raise UserError(f"policy iteration did not settle in {max_iterations} iterations")


def _max_allowed(Q: NDArray[np.float64]) -> NDArray[np.float64]:
    V = Q.max(axis=1)
    return np.where(np.isfinite(V), V, 0.0)  # states with no action are never entered


def load_kernels(n_outcomes: int = 2) -> None:
    """Solve a tiny model of ``n_outcomes`` outcomes an action by every method once, so
    that a timing that follows measures the solve, not numba loading the compiled
    kernels (milliseconds each; they are compiled for each K up to 8).

    Parameters
    ----------
    n_outcomes : int, default 2
        The outcomes an action of the models to come has.

    Examples
    --------
    >>> load_kernels(3)
    """
    tiny = _tiny_model(positive_int("n_outcomes", n_outcomes))
    for method in METHODS:
        solve(tiny, 0.9, method=method)


def _tiny_model(K: int, S: int = 50, A: int = 2) -> FiniteMDP:
    """A small model of K outcomes an action, some of them ending the episode, made
    from arrays by a fixed rule (the kernels compile for the shapes, not the numbers)."""
    s, a, k = np.meshgrid(np.arange(S), np.arange(A), np.arange(K), indexing="ij")
    return FiniteMDP(
        prob=np.full((S, A, K), 1.0 / K),
        next_state=(7 * s + 3 * a + 11 * k + 1) % S,
        reward=((s + a + k) % 5) * np.float64(0.1),
        terminated=(s + a + k) % 10 == 0,
        allowed=np.ones((S, A), bool),
        initial=np.full(S, 1.0 / S),
    )


def solve(mdp: FiniteMDP, gamma: float, *, method: str = "vi", **options: object) -> PlanResult:
    """The exact optimum by ``method``: "vi" (value_iteration), "pi" (policy_iteration)
    or "mpi" (modified_policy_iteration); ``options`` go to that function.

    Parameters
    ----------
    mdp : FiniteMDP
        The model.
    gamma : float
        The discount, in [0, 1].
    method : {"vi", "pi", "mpi"}, default "vi"
        Value iteration, policy iteration or modified policy iteration.
    **options
        That function's own keywords.

    Returns
    -------
    PlanResult
        V*, Q*, a greedy policy, the iterations, their residuals and the ``bound``.

    Raises
    ------
    UserError
        An unknown method, or what the method refuses.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("taxi")
    >>> plans = [solve(mdp, 0.6, method=m) for m in ("vi", "pi", "mpi")]
    >>> all(bool((p.policy == plans[0].policy).all()) for p in plans)
    True
    """
    solvers = {
        "vi": value_iteration,
        "pi": policy_iteration,
        "mpi": modified_policy_iteration,
    }
    if method not in solvers:
        raise UserError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    return solvers[method](mdp, gamma, **options)  # type: ignore[operator]


def _check_policy(mdp: FiniteMDP, policy: ArrayLike) -> NDArray[np.int64]:
    pi = np.asarray(policy, dtype=np.int64)
    if pi.shape != (mdp.n_states,):
        raise UserError(f"policy must have shape ({mdp.n_states},), got {pi.shape}")
    if ((pi < 0) | (pi >= mdp.n_actions)).any():
        s = int(np.argmax((pi < 0) | (pi >= mdp.n_actions)))
        raise UserError(
            f"policy action {pi[s]} in state {s} is out of range 0..{mdp.n_actions - 1}"
        )
    return pi


def _policy_outcomes(
    mdp: FiniteMDP, pi: NDArray[np.int64], gamma: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """pi's expected reward per state, its outcomes' weights gamma p (1 - terminated),
    and their next states."""
    rows = mdp.rows_of(pi)
    r = (rows.prob * rows.reward).sum(axis=1)
    w = gamma * rows.prob * ~rows.terminated
    return r, w, rows.next_state


def _solve_values(
    mdp: FiniteMDP, pi: NDArray[np.int64], gamma: float, *, start: NDArray[np.float64] | None
) -> NDArray[np.float64]:
    """V^pi as the solution of (I - gamma P_pi) V = r_pi, a sparse system with at most
    K entries a row: LU on small models, BiCGSTAB from ``start`` on big ones, LU again
    if that fails, least squares where the system is singular."""
    S, model = mdp.n_states, mdp.backup
    sa = np.arange(S) * mdp.n_actions + pi
    r = model.expected_reward[sa]
    r = np.where(np.isfinite(r), r, 0.0)  # a state with no action: never entered
    P_pi = transition_matrix(gamma * model.weight[sa], model.next_state[sa])
    M = sparse.identity(S, format="csr") - P_pi
    if S > LU_UP_TO:
        V, info = sparse_linalg.bicgstab(M, r, x0=start, rtol=1e-14, atol=0.0, maxiter=10 * S)
        scale = max(1.0, float(np.abs(V).max())) if info == 0 else np.inf
        if info == 0 and np.abs(M @ V - r).max() <= 1e-12 * scale:
            return np.asarray(V, dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sparse_linalg.MatrixRankWarning)
        V = np.asarray(sparse_linalg.spsolve(M.tocsc(), r), dtype=np.float64)
    if np.isfinite(V).all():
        return V
    return np.asarray(sparse_linalg.lsqr(M, r, atol=1e-14, btol=1e-14)[0], dtype=np.float64)


def _improper(mdp: FiniteMDP, pi: NDArray[np.int64]) -> NDArray[np.bool_]:
    """States from which, under pi, the episode may never end: some path reaches a
    state from which no path reaches a terminating outcome."""
    rows = mdp.rows_of(pi)
    live = rows.prob > 0
    ends = (live & rows.terminated).any(axis=1)
    goes_on = live & ~rows.terminated
    can_end = steps_to(ends, rows.next_state, goes_on) < np.inf
    return steps_to(~can_end, rows.next_state, goes_on) < np.inf


def evaluate_policy(
    mdp: FiniteMDP,
    policy: ArrayLike,
    *,
    gamma: float = 1.0,
    tol: float = 1e-12,
    max_iterations: int = 1_000_000,
) -> PolicyValue:
    """Exact expected return and episode length of a deterministic policy.

    With ``mdp.max_steps`` set, the time limit is honoured exactly (backward
    recursion over the horizon). Without it, the Bellman equations of the
    policy are iterated to ``tol``; where the policy may never end the episode,
    the expected length is infinite (and, with gamma = 1, the return is nan).

    Parameters
    ----------
    mdp : FiniteMDP
        The model.
    policy : array_like of int
        One action a state.
    gamma : float, default 1.0
        The discount of the return.
    tol : float, default 1e-12
        Stop iterating the policy's equations at this relative change.
    max_iterations : int, default 1_000_000
        Iterations at most (without a time limit).

    Returns
    -------
    PolicyValue
        The expected return and length from the start, and per state.

    Raises
    ------
    UserError
        A policy of the wrong shape or range, or no convergence.

    Examples
    --------
    >>> import qlearn
    >>> mdp = qlearn.from_gymnasium("taxi")
    >>> plan = qlearn.value_iteration(mdp, 0.6)
    >>> round(evaluate_policy(mdp, plan.policy).expected_length, 2)
    13.07
    """
    gamma = unit_interval("gamma", gamma)
    pi = _check_policy(mdp, policy)
    r, w, nxt = _policy_outcomes(mdp, pi, gamma)
    w1 = _policy_outcomes(mdp, pi, 1.0)[1]
    V = np.zeros(mdp.n_states)
    L = np.zeros(mdp.n_states)
    if mdp.max_steps is not None:
        for _ in range(mdp.max_steps):
            V, L = r + (w * V[nxt]).sum(axis=1), 1.0 + (w1 * L[nxt]).sum(axis=1)
        return PolicyValue(float(mdp.initial @ V), float(mdp.initial @ L), V, L)
    bad = _improper(mdp, pi)
    w1 = np.where(bad[:, None], 0.0, w1)  # iterate lengths only where they are finite
    if gamma == 1.0:
        w = w1
    for _ in range(max_iterations):
        V_new = r + (w * V[nxt]).sum(axis=1)
        L_new = 1.0 + (w1 * L[nxt]).sum(axis=1)
        done = np.max(np.abs(V_new - V)) <= tol * max(1.0, np.max(np.abs(V_new))) and np.max(
            np.abs(L_new - L)
        ) <= tol * max(1.0, np.max(L_new))
        V, L = V_new, L_new
        if done:
            break
    else:
        raise UserError(f"policy evaluation did not converge in {max_iterations} iterations")
    L[bad] = np.inf
    if gamma == 1.0:
        V[bad] = np.nan
    start = mdp.initial > 0
    return PolicyValue(
        float(mdp.initial[start] @ V[start]), float(mdp.initial[start] @ L[start]), V, L
    )
