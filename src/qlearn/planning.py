"""Planning with a model: value iteration, policy iteration, exact policy evaluation.

The Bellman optimality backup, on the FiniteMDP's outcomes:

    Q(s, a) = sum_k p_k [ r_k + gamma (1 - terminated_k) V(s'_k) ]
    V(s)    = max_{a allowed} Q(s, a)

Disallowed actions get Q = -inf.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import sparse
from scipy.sparse import linalg as sparse_linalg

from qlearn.errors import UserError, positive_int, unit_interval
from qlearn.kernels.planning import value_iteration as _value_iteration
from qlearn.mdp import FiniteMDP


@dataclass(frozen=True)
class PlanResult:
    """What planning found: optimal values, action values and a greedy policy."""

    V: NDArray[np.float64]
    Q: NDArray[np.float64]
    policy: NDArray[np.int64]
    iterations: int  # sweeps (value iteration) or improvements (policy iteration)
    gamma: float
    # The largest change in V of every sweep, and the sup-norm distance to V* it
    # guarantees (value iteration; nan where gamma = 1 gives no such bound).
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


def _continuation(mdp: FiniteMDP, gamma: float) -> NDArray[np.float64]:
    """gamma * p * (1 - terminated): the weight of V(s') in each outcome."""
    return gamma * mdp.prob * ~mdp.terminated


def q_from_v(mdp: FiniteMDP, V: NDArray[np.float64], gamma: float) -> NDArray[np.float64]:
    """One Bellman backup: Q(s, a) from V (disallowed actions: -inf).

    Example:
        >>> import numpy as np
        >>> P = np.zeros((2, 2, 2)); P[:, 0, 0] = 1; P[:, 1, 1] = 1
        >>> mdp = FiniteMDP.from_arrays(P, [[0, 1], [2, 3]], allowed=[[1, 1], [1, 0]])
        >>> q_from_v(mdp, np.array([10.0, 20.0]), 0.5).tolist()
        [[5.0, 11.0], [7.0, -inf]]
    """
    expected_r = (mdp.prob * mdp.reward).sum(axis=2)
    Q = expected_r + (_continuation(mdp, gamma) * V[mdp.next_state]).sum(axis=2)
    return np.where(mdp.allowed, Q, -np.inf)


def _max_allowed(Q: NDArray[np.float64]) -> NDArray[np.float64]:
    V = Q.max(axis=1)
    return np.where(np.isfinite(V), V, 0.0)  # states with no action are never entered


def value_iteration(
    mdp: FiniteMDP,
    gamma: float,
    *,
    tol: float = 1e-10,
    max_iterations: int = 1_000_000,
    gauss_seidel: bool = False,
) -> PlanResult:
    """Iterate V <- max_a [R + gamma P V] until V is within ``tol`` (relative to
    max |V|) of the fixed point V*, in a native kernel.

    A sweep that changes V by at most delta leaves it within delta * gamma / (1 - gamma)
    of V* (sup norm): the result reports that ``bound``, the ``residuals`` of every
    sweep, and the number of sweeps. ``gauss_seidel`` uses each new value at once
    (fewer sweeps, as a rule). gamma = 1 is allowed on episodic problems where the
    optimal policy terminates; if values do not settle within ``max_iterations``
    a UserError says so.

    Example:
        >>> import numpy as np
        >>> P = np.ones((1, 1, 1))                       # one state, one action: stay
        >>> plan = value_iteration(FiniteMDP.from_arrays(P, [[1.0]]), 0.75)
        >>> round(float(plan.V[0]), 6), plan.bound < 1e-9   # 1 / (1 - 0.75)
        (4.0, True)
    """
    gamma = unit_interval("gamma", gamma)
    max_iterations = positive_int("max_iterations", max_iterations)
    # Stop when the bound delta * gamma / (1 - gamma), relative to |V|, is below tol.
    scale = (1.0 - gamma) / gamma if 0.0 < gamma < 1.0 else 1.0
    V = np.zeros(mdp.n_states)
    scratch, Q = np.empty_like(V), np.empty(mdp.n_states * mdp.n_actions)
    chunks: list[NDArray[np.float64]] = []
    sweeps, chunk = 0, 256
    while sweeps < max_iterations:  # in chunks of sweeps: memory for residuals as they come
        residuals = np.zeros(min(chunk, max_iterations - sweeps))
        done = _value_iteration(
            mdp.flat, gamma, V, scratch, Q, tol * scale, len(residuals), gauss_seidel, residuals
        )
        chunks.append(residuals[:done])
        sweeps += done
        if done < len(residuals) or residuals[-1] <= tol * scale * max(1.0, np.abs(V).max()):
            break
        chunk *= 2
    else:
        raise UserError(
            f"value iteration did not converge in {max_iterations} iterations with "
            f"gamma={gamma}; with gamma = 1 every optimal policy must end the episode"
        )
    history = np.concatenate(chunks)
    delta = float(history[-1])
    Q_table = q_from_v(mdp, V, gamma)
    bound = delta * gamma / (1.0 - gamma) if gamma < 1.0 else float("nan")
    return PlanResult(
        V,
        Q_table,
        greedy_policy(Q_table),
        sweeps,
        gamma,
        residuals=history,
        bound=bound,
    )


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
    it can (so that gamma = 1 is well posed on episodic problems).

    Example:
        >>> import qlearn
        >>> mdp = qlearn.from_gymnasium("FrozenLake-v1")
        >>> bool((policy_iteration(mdp, 0.9).policy == value_iteration(mdp, 0.9).policy).all())
        True
    """
    gamma = unit_interval("gamma", gamma)
    pi = _proper_policy(mdp) if policy is None else _check_policy(mdp, policy)
    for it in range(1, max_iterations + 1):
        V = _solve_values(mdp, pi, gamma)
        Q = q_from_v(mdp, V, gamma)
        best = Q.max(axis=1, keepdims=True)
        # Keep the current action when it is still among the best: no cycling on ties.
        keep = Q[np.arange(mdp.n_states), pi] >= best[:, 0] - 1e-12 * np.maximum(1, abs(best[:, 0]))
        new = np.where(keep, pi, greedy_policy(Q))
        if (new == pi).all():
            return PlanResult(_max_allowed(Q), Q, pi, it, gamma)
        pi = new
    raise UserError(f"policy iteration did not settle in {max_iterations} iterations")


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


def _solve_values(mdp: FiniteMDP, pi: NDArray[np.int64], gamma: float) -> NDArray[np.float64]:
    """V^pi as the solution of (I - gamma P_pi) V = r_pi: a sparse LU solve, since each
    row has at most K entries (least squares where the system is singular)."""
    r, w, nxt = _policy_outcomes(mdp, pi, gamma)
    S = mdp.n_states
    rows = np.repeat(np.arange(S), nxt.shape[1])
    M = sparse.identity(S, format="csr") - sparse.csr_matrix(
        (w.ravel(), (rows, nxt.ravel())), shape=(S, S)
    )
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
