"""Long-run averages of a continuing task under a fixed policy, solved exactly.

A controller that runs for ever (a traffic signal, a server's settings) is judged
by what it does on average, not by a discounted return from one start. Under a
deterministic policy pi the states form a Markov chain P_pi; its stationary
distribution mu solves

    mu P_pi = mu,  sum_s mu(s) = 1

and the long-run average of anything that happens at a step (the reward, the
vehicles waiting) is sum_s mu(s) sum_k p_k x_k: the same from every start where
the chain has one closed class, and a mixture of the classes' own where it has
several (weighted by the chance of ending in each from the start).
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import sparse
from scipy.sparse import csgraph
from scipy.sparse import linalg as sparse_linalg

from qlearn.errors import UserError
from qlearn.mdp import FiniteMDP, transition_matrix


def _policy(mdp: FiniteMDP, policy: ArrayLike) -> NDArray[np.int64]:
    pi = np.asarray(policy)
    if pi.shape != (mdp.n_states,) or not np.issubdtype(pi.dtype, np.integer):
        raise UserError(f"policy must be {mdp.n_states} whole numbers (one action a state)")
    pi = pi.astype(np.int64)
    if ((pi < 0) | (pi >= mdp.n_actions)).any():
        s = int(np.argmax((pi < 0) | (pi >= mdp.n_actions)))
        raise UserError(
            f"policy action {pi[s]} in state {s} is out of range 0..{mdp.n_actions - 1}"
        )
    rows = np.arange(mdp.n_states)
    bad = ~mdp.allowed[rows, pi]
    if bad.any():
        s = int(np.argmax(bad))
        raise UserError(
            f"policy takes action {pi[s]} in state {mdp.state_name(s)}, where it is not allowed"
        )
    return pi


def _solve_stationary(P: sparse.csr_matrix) -> NDArray[np.float64] | None:
    """mu of mu P = mu, sum mu = 1, or None where it is not unique.

    mu (I - P + 1 1^T) = 1^T has the one solution where the chain has one closed class
    (mu 1 = 1 turns the rank-one term into the sum): BiCGSTAB on it, without forming
    the dense term; a direct solve where BiCGSTAB stalls (measured: 0.2 s against
    1.5 to 7 s for the direct solve on a 10,000-state traffic model).
    """
    S = P.shape[0]
    PT = P.T.tocsr()

    def matvec(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(v - PT @ v + v.sum())

    op = sparse_linalg.LinearOperator((S, S), matvec=matvec, dtype=np.float64)
    ones = np.ones(S)
    mu, info = sparse_linalg.bicgstab(op, ones, x0=ones / S, rtol=1e-13, atol=0.0, maxiter=20 * S)
    if info != 0 or not _is_stationary(mu, P):
        # The rows of mu (P - I) = 0 add up to 0: the last gives way to sum(mu) = 1.
        M = sparse.vstack([(PT - sparse.identity(S, format="csr"))[: S - 1], np.ones((1, S))])
        ones = np.zeros(S)
        ones[S - 1] = 1.0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sparse_linalg.MatrixRankWarning)
            mu = np.asarray(sparse_linalg.spsolve(M.tocsc(), ones), dtype=np.float64)
    return mu if _is_stationary(mu, P) else None


def _closed_classes(P: sparse.csr_matrix) -> list[NDArray[np.int64]]:
    """The chain's closed communicating classes, each as its states."""
    n, label = csgraph.connected_components(P, directed=True, connection="strong")
    rows, cols = P.nonzero()
    leaves = np.zeros(n, bool)
    leaves[label[rows][label[rows] != label[cols]]] = True
    return [np.flatnonzero(label == c) for c in np.flatnonzero(~leaves)]


def _absorption(
    P: sparse.csr_matrix, classes: list[NDArray[np.int64]], start: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The probability, from ``start``, of ending up in each closed class: the start's
    own mass there plus what the transient states pass on, (I - P_TT)^-1 P_TC."""
    S = P.shape[0]
    owner = np.full(S, -1)
    for j, c in enumerate(classes):
        owner[c] = j
    transient = np.flatnonzero(owner < 0)
    weight = np.array([start[c].sum() for c in classes])
    if len(transient) and start[transient].sum() > 0:
        into = sparse.csr_matrix(
            (np.ones(S - len(transient)), (np.flatnonzero(owner >= 0), owner[owner >= 0])),
            shape=(S, len(classes)),
        )
        B = P[transient][:, transient]
        R = (P[transient] @ into).toarray()
        M = (sparse.identity(len(transient), format="csc") - B).tocsc()
        reach = sparse_linalg.spsolve(M.T, start[transient])  # start_T (I - B)^-1
        weight = weight + np.asarray(reach) @ R
    return weight


def _is_stationary(mu: NDArray[np.float64], P: sparse.csr_matrix) -> bool:
    return bool(
        np.isfinite(mu).all()
        and abs(mu.sum() - 1.0) <= 1e-9
        and mu.min() >= -1e-9
        and np.abs(mu @ P - mu).max() <= 1e-9
    )


def stationary_distribution(
    mdp: FiniteMDP, policy: ArrayLike, *, start: ArrayLike | None = None
) -> NDArray[np.float64]:
    """The long-run share of steps spent in each state under ``policy``, from the
    start distribution ``start`` (default: the MDP's).

    Where the chain has one closed class this is its stationary distribution, the
    same from every start. Where it has several (a policy that never changes a
    setting keeps each setting's states apart), the chain ends in class j with some
    probability w_j from the start, and the long-run shares are sum_j w_j mu_j, mu_j
    the stationary distribution of class j (the limit of the averages of start P^t).
    Refused (UserError) where an episode can end under the policy: long-run averages
    are for continuing tasks.

    Parameters
    ----------
    mdp : FiniteMDP
        A continuing model (no episode may end under the policy).
    policy : array_like of int
        One action a state.
    start : array_like, optional
        The start distribution (default: the model's).

    Returns
    -------
    ndarray, shape (S,)
        The long-run share of steps in each state.

    Raises
    ------
    UserError
        A bad policy or start, or a policy under which episodes end.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[[0.5, 0.5]], [[1.0, 0.0]]])      # 0 -> 0 or 1; 1 -> 0
    >>> mdp = FiniteMDP.from_arrays(P, np.zeros((2, 1)))
    >>> stationary_distribution(mdp, [0, 0]).round(6).tolist()
    [0.666667, 0.333333]
    """
    pi = _policy(mdp, policy)
    S = mdp.n_states
    x0 = mdp.initial if start is None else np.asarray(start, dtype=np.float64)
    if x0.shape != (S,) or not np.isfinite(x0).all() or (x0 < 0).any() or abs(x0.sum() - 1) > 1e-9:
        raise UserError(f"start must be a distribution over the {S} states")
    own = mdp.rows_of(pi)
    if (own.prob * own.terminated).sum() > 0:
        raise UserError(
            "episodes can end under this policy: long-run averages are for continuing tasks"
        )
    return chain_distribution(transition_matrix(own.prob, own.next_state), x0)


def chain_distribution(
    P: ArrayLike | sparse.spmatrix, start: ArrayLike | None = None
) -> NDArray[np.float64]:
    """The long-run share of steps in each state of the Markov chain ``P`` (rows sum
    to 1), from the distribution ``start`` (default: uniform): the stationary
    distribution where the chain has one closed class, else the mixture of the
    classes' own, weighted by the chance of ending in each (``stationary_distribution``
    is this for the chain a policy makes of a model).

    Parameters
    ----------
    P : array_like or scipy.sparse matrix, shape (S, S)
        The chain: rows sum to 1.
    start : array_like, optional
        The start distribution (default: uniform).

    Returns
    -------
    ndarray, shape (S,)
        The long-run share of steps in each state.

    Raises
    ------
    UserError
        A matrix that is not a chain.

    Examples
    --------
    >>> chain_distribution([[0.5, 0.5], [1.0, 0.0]]).round(6).tolist()
    [0.666667, 0.333333]
    """
    P = sparse.csr_matrix(P if sparse.issparse(P) else np.asarray(P, dtype=np.float64))
    P = P.astype(np.float64, copy=False)
    S = P.shape[0]
    x0 = np.full(S, 1.0 / S) if start is None else np.asarray(start, dtype=np.float64)
    if P.shape != (S, S) or np.abs(np.asarray(P.sum(axis=1)).ravel() - 1.0).max() > 1e-9:
        raise UserError(f"a Markov chain needs a square matrix whose rows sum to 1, got {P.shape}")
    classes = _closed_classes(P)
    if len(classes) == 1:
        mu = _solve_stationary(P)
    else:
        mu = np.zeros(S)
        for w, c in zip(_absorption(P, classes, x0), classes, strict=True):
            if w > 0:
                own = _solve_stationary(P[c][:, c])
                mu[c] = w * own if own is not None else np.nan
    if mu is None or not _is_stationary(mu, P):
        raise UserError("the stationary distribution could not be solved to 1e-9")  # a bug
    mu = np.maximum(mu, 0.0)
    return mu / mu.sum()


def long_run_average(
    mdp: FiniteMDP,
    policy: ArrayLike,
    quantity: ArrayLike | None = None,
    *,
    start: ArrayLike | None = None,
    distribution: NDArray[np.float64] | None = None,
) -> float:
    """The long-run average per step of ``quantity`` (an (S, A, K) array, one value per
    outcome; default: the reward) under ``policy``, from ``start`` (as
    stationary_distribution). ``distribution``: the long-run shares, where they are
    known already.

    Parameters
    ----------
    mdp : FiniteMDP
        A continuing model.
    policy : array_like of int
        One action a state.
    quantity : array_like, shape (S, A, K), optional
        One value per outcome (default: the reward).
    start : array_like, optional
        As ``stationary_distribution``'s.
    distribution : ndarray, optional
        The long-run shares, where they are known already.

    Returns
    -------
    float
        The average per step.

    Raises
    ------
    UserError
        A quantity of the wrong shape, or what ``stationary_distribution`` refuses.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[[0.5, 0.5]], [[1.0, 0.0]]])
    >>> mdp = FiniteMDP.from_arrays(P, np.array([[3.0], [0.0]]))
    >>> round(long_run_average(mdp, [0, 0]), 6)      # reward 3 two steps in three
    2.0
    """
    pi = _policy(mdp, policy)
    x = mdp.reward if quantity is None else np.asarray(quantity, dtype=np.float64)
    if x.shape != mdp.prob.shape:
        raise UserError(f"quantity must have shape {mdp.prob.shape}, got {x.shape}")
    mu = stationary_distribution(mdp, pi, start=start) if distribution is None else distribution
    rows = np.arange(mdp.n_states)
    per_state = (mdp.prob[rows, pi] * x[rows, pi]).sum(axis=1)
    return float(mu @ per_state)
