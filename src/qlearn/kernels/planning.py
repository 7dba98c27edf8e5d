"""Bellman backups over the backup form of the model (kernels/model.py, BackupModel).

One sweep computes, for the states s in [lo, hi),

    Q(s, a)  = r(s, a) + gamma sum_k w_k V(s'_k)      (w_k = p_k (1 - terminated_k))
    V'(s)    = max_a Q(s, a)    the optimality backup T (policy[s] gets the first best)
    V'(s)    = Q(s, policy[s])  with ``fixed``: the backup T_pi of one policy

and a state with no allowed action gets 0 (it is never entered). Writing V' into V
itself is Gauss-Seidel (each new value used at once); into another array, Jacobi,
which gives the same numbers however the states are split between threads.
"""

from __future__ import annotations

import numpy as np

from qlearn.kernels.jit import inline, jit
from qlearn.kernels.model import U

# stats, as every sweep leaves them: max (V' - V), min (V' - V), max(1, max |V'|)
UP, DOWN, LARGEST = 0, 1, 2


@inline
def _action_value(model, gamma, V, sa):  # type: ignore[no-untyped-def]
    acc = 0.0
    # K as a constant where the model gives it (BackupModel.unroll): the loop unrolls.
    K = len(model.unroll) if len(model.unroll) > 0 else model.weight.shape[1]
    for k in range(K):
        acc += model.weight[sa, U(k)] * V[model.next_state[sa, U(k)]]
    return model.expected_reward[sa] + gamma * acc


@jit
def sweep(model, gamma, V, V_out, policy, fixed, lo, hi, stats):  # type: ignore[no-untyped-def]
    """One backup of the states lo..hi from V into V_out (which may be V); fills stats."""
    A = U(model.n_actions)
    up, down, largest = -np.inf, np.inf, 1.0
    for x in range(lo, hi):
        s = U(x)
        if fixed:
            best = _action_value(model, gamma, V, s * A + U(policy[s]))
        else:
            best, arg = -np.inf, 0
            for b in range(A):
                q = _action_value(model, gamma, V, s * A + U(b))
                if q > best:
                    best, arg = q, b
            policy[s] = arg
        if best == -np.inf:
            best = 0.0
        change = best - V[s]
        up = max(up, change)
        down = min(down, change)
        largest = max(largest, abs(best))
        V_out[s] = best
    stats[UP], stats[DOWN], stats[LARGEST] = up, down, largest


@inline
def residual(stats, span):  # type: ignore[no-untyped-def]
    """The sweep's sup-norm change max |V' - V|, or its span max - min."""
    if span:
        return stats[UP] - stats[DOWN]
    return max(stats[UP], -stats[DOWN])


@jit
def iterate(  # type: ignore[no-untyped-def]
    model, gamma, V, scratch, policy, fixed, gauss_seidel, tol, span, residuals, stats
):
    """Sweep until a sweep's residual is at most ``tol * max(1, max |V|)`` (never, for
    tol < 0), for at most ``len(residuals)`` sweeps; returns the number of sweeps.

    V holds the start and the result; scratch (S,) is Jacobi's second buffer;
    residuals[i] gets sweep i's residual and stats the last sweep's.
    """
    S = V.shape[0]
    src, dst = V, (V if gauss_seidel else scratch)
    done = 0
    for i in range(residuals.shape[0]):
        sweep(model, gamma, src, dst, policy, fixed, 0, S, stats)
        if not gauss_seidel:
            src, dst = dst, src
        done = i + 1
        residuals[i] = residual(stats, span)
        if residuals[i] <= tol * stats[LARGEST]:
            break
    if not gauss_seidel and done % 2 == 1:  # the result is in scratch
        for x in range(S):
            V[x] = scratch[x]
    return done


@jit
def action_values(model, gamma, V, Q):  # type: ignore[no-untyped-def]
    """Q[sa] for every (s, a) from V (disallowed: -inf)."""
    A = U(model.n_actions)
    for x in range(V.shape[0]):
        for b in range(A):
            sa = U(x) * A + U(b)
            Q[sa] = _action_value(model, gamma, V, sa)


@jit
def policy_rows(model, policy, out):  # type: ignore[no-untyped-def]
    """Gather each state's row of its action ``policy[s]`` into ``out``, a model of one
    action: row s of out is row s * A + policy[s] of model."""
    A = U(model.n_actions)
    for x in range(policy.shape[0]):
        sa = U(x) * A + U(policy[x])
        out.expected_reward[x] = model.expected_reward[sa]
        for k in range(out.weight.shape[1]):
            out.weight[x, k] = model.weight[sa, U(k)]
            out.next_state[x, k] = model.next_state[sa, U(k)]
