"""Bellman backups over the flat model: the sweeps of value iteration.

One sweep computes, for every state s,

    Q(s, a) = sum_k p_k [ r_k + gamma (1 - terminated_k) V(s'_k) ]   (a allowed)
    V(s)    = max_a Q(s, a)   (0 where no action is allowed: never entered)

Jacobi reads the previous sweep's V throughout; Gauss-Seidel reads each state's
new value as soon as it is computed, which usually needs fewer sweeps.
"""

from __future__ import annotations

import numpy as np

from qlearn.kernels.jit import inline, jit
from qlearn.kernels.model import U


@inline
def _backup(model, gamma, V, Q, s, A):  # type: ignore[no-untyped-def]
    """Q(s, .) into Q's rows of s (disallowed: -inf); returns max_a Q(s, a)."""
    best = -np.inf
    for b in range(A):
        sa = s * A + U(b)
        if not model.allowed[sa]:
            Q[sa] = -np.inf
            continue
        q = 0.0
        for k in range(model.prob.shape[1]):
            p = model.prob[sa, U(k)]
            if p != 0.0:
                v = 0.0 if model.terminated[sa, U(k)] else V[model.next_state[sa, U(k)]]
                q += p * (model.reward[sa, U(k)] + gamma * v)
        Q[sa] = q
        if q > best:
            best = q
    return best if best > -np.inf else 0.0


@jit
def value_iteration(  # type: ignore[no-untyped-def]
    model, gamma, V, V_next, Q, relative_tol, max_sweeps, gauss_seidel, residuals
):
    """Sweep until the largest change in V is at most ``relative_tol * max(1, max |V|)``
    (or for ``max_sweeps``).

    ``V`` (S,) is the start and holds the result; ``V_next`` (S,) is scratch space for
    Jacobi sweeps; ``Q`` (S*A,) gets the last sweep's action values; ``residuals[i]``
    the largest change in sweep i. Returns the number of sweeps.
    """
    A = U(model.n_actions)
    S = V.shape[0]
    for i in range(max_sweeps):
        delta = 0.0
        largest = 1.0
        for x in range(S):
            s = U(x)
            v = _backup(model, gamma, V, Q, s, A)
            change = abs(v - V[s])
            if change > delta:
                delta = change
            if abs(v) > largest:
                largest = abs(v)
            if gauss_seidel:
                V[s] = v
            else:
                V_next[s] = v
        if not gauss_seidel:
            for x in range(S):
                V[x] = V_next[x]
        residuals[i] = delta
        if delta <= relative_tol * largest:
            return i + 1
    return max_sweeps
