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

from qlearn.envs.generated import random_mdp
from qlearn.errors import UserError, positive_int, unit_interval
from qlearn.kernels import planning as kernel
from qlearn.kernels.model import BackupModel
from qlearn.mdp import FiniteMDP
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
    """What planning found: optimal values, action values and a greedy policy."""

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
        """(S, A) mask of the actions within ``tol`` (relative) of the best: ties count."""
        best = self.V[:, None]
        return self.Q >= best - tol * np.maximum(1.0, np.abs(best))


@dataclass(frozen=True)
class PolicyValue:
    """Exact value of a deterministic policy, solved, not sampled."""

    expected_return: float
    expected_length: float
    V: NDArray[np.float64]
    lengths: NDArray[np.float64]


def q_from_v(mdp: FiniteMDP, V: NDArray[np.float64], gamma: float) -> NDArray[np.float64]:
    """One Bellman backup: Q(s, a) from V (disallowed actions: -inf).

    Example:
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
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0 < tol < 1:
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

    Example:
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

    Example:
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
    c = gamma / (1.0 - gamma) if gamma < 1.0 else 0.0
    # MacQueen's bounds shift V by a constant, which holds where every outcome goes on
    # (stochastic rows); where episodes can end, they hold with the end as a state.
    b = mdp.backup
    # (Rows that miss 1 by rounding alone, 1e-16 or so, go on: the error that lets into
    # the bound is that deficit times the shift, far below any tolerance.)
    ends = bool((b.weight.sum(axis=1)[np.isfinite(b.expected_reward)] < 1.0 - 1e-12).any())
    history = np.zeros(max_iterations)
    # Each policy's own rows, gathered once per improvement into a model of one action:
    # its evaluation sweeps then read them in order (measured: 2.5x faster a sweep at
    # 1e4 x 10 x 5 than picking them out of the whole model), with the same numbers.
    own = BackupModel(
        np.empty(len(V)),
        np.empty((len(V), b.weight.shape[1])),
        np.empty((len(V), b.weight.shape[1]), b.next_state.dtype),
        1,
        b.unroll,
    )
    first = np.zeros(len(V), np.int64)  # the one action of the gathered model
    with (
        _Sweeps(b, gamma, workers, None, progress) as run,
        _Sweeps(own, gamma, workers, None, progress) as evaluate,
        ConvergenceBar("modified policy iteration", enabled=progress) as bar,
    ):
        for it in range(max_iterations):
            stats = run.once(V, u, policy, False).copy()  # u = T V, policy greedy on V
            if ends:  # an ended episode is a state of value 0, whose change is 0
                stats[kernel.UP] = max(stats[kernel.UP], 0.0)
                stats[kernel.DOWN] = min(stats[kernel.DOWN], 0.0)
            # The span bounds V* where gamma < 1; at gamma = 1, value iteration's rule.
            history[it] = kernel.residual(stats, gamma < 1.0)
            largest = stats[kernel.LARGEST]
            if gamma < 1.0 and c * history[it] / 2 <= tol * largest:
                V = u + c * (stats[kernel.UP] + stats[kernel.DOWN]) / 2
                return _result(mdp, V, gamma, it + 1, history[: it + 1], c * history[it] / 2)
            if gamma == 1.0 and history[it] <= tol * largest:
                return _result(mdp, u, gamma, it + 1, history[: it + 1], float("nan"))
            kernel.policy_rows(b, policy, own)
            evaluate.until(
                u,
                V,
                first,
                fixed=True,
                gauss_seidel=False,
                tol=-1.0,
                span=False,
                max_sweeps=evaluation_sweeps,
            )
            V, u = u, V
            bar.update(it + 1, float(history[it]), tol * largest)
    raise _not_converged("modified policy iteration", max_iterations, gamma)


def greedy_policy(Q: NDArray[np.float64]) -> NDArray[np.int64]:
    """The first best action in each state (disallowed ones hold -inf)."""
    return np.argmax(Q, axis=1).astype(np.int64)


def _proper_policy(mdp: FiniteMDP) -> NDArray[np.int64]:
    """A policy that ends every episode it can: from each state, an allowed action that
    moves closer (with positive probability) to a terminating outcome."""
    S = mdp.n_states
    dist = np.full(S, np.inf)
    policy = np.argmax(mdp.allowed, axis=1).astype(np.int64)
    live = mdp.allowed[:, :, None] & (mdp.prob > 0)
    ends: NDArray[np.bool_] = np.any(live & mdp.terminated, axis=2)
    can_end = ends.any(axis=1)
    dist[can_end], policy[can_end] = 0, ends.argmax(axis=1)[can_end]  # the first such action
    rows = np.arange(S)
    while True:  # steps to the end, one more ring of states a round (Bellman-Ford)
        reach = np.where(live, dist[mdp.next_state] + 1, np.inf).min(axis=2)
        a = reach.argmin(axis=1)
        closer = reach[rows, a] < dist
        if not closer.any():
            return policy
        dist[closer], policy[closer] = reach[rows, a][closer], a[closer]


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

    Example:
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

    Example:
        >>> load_kernels(3)
    """
    tiny = random_mdp(
        50, 2, positive_int("n_outcomes", n_outcomes), seed=0, terminal_probability=0.1
    )
    for method in METHODS:
        solve(tiny, 0.9, method=method)


def solve(mdp: FiniteMDP, gamma: float, *, method: str = "vi", **options: object) -> PlanResult:
    """The exact optimum by ``method``: "vi" (value_iteration), "pi" (policy_iteration)
    or "mpi" (modified_policy_iteration); ``options`` go to that function.

    Example:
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
    rows = np.arange(mdp.n_states)
    p = mdp.prob[rows, pi]
    r = (p * mdp.reward[rows, pi]).sum(axis=1)
    w = gamma * p * ~mdp.terminated[rows, pi]
    return r, w, mdp.next_state[rows, pi]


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
    K = model.weight.shape[1]
    P_pi = sparse.csr_matrix(
        (
            gamma * model.weight[sa].ravel(),
            model.next_state[sa].ravel(),
            np.arange(0, S * K + 1, K),
        ),
        shape=(S, S),
    )
    P_pi.sum_duplicates()  # two outcomes into one state: one entry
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
    """States from which, under pi, the episode may never end."""
    rows = np.arange(mdp.n_states)
    live = mdp.prob[rows, pi] > 0
    ends = (live & mdp.terminated[rows, pi]).any(axis=1)
    nxt = mdp.next_state[rows, pi]
    cont = live & ~mdp.terminated[rows, pi]
    # can_end: some path reaches a terminating outcome (backward fixed point).
    can_end = ends.copy()
    while True:
        grown = can_end | (cont & can_end[nxt]).any(axis=1)
        if (grown == can_end).all():
            break
        can_end = grown
    # improper: some path reaches a state that cannot end.
    bad = ~can_end
    while True:
        grown = bad | (cont & bad[nxt]).any(axis=1)
        if (grown == bad).all():
            return bad
        bad = grown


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

    Example:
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
