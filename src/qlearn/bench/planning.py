"""Exact planning, side by side in one process: qlearn's value iteration and modified
policy iteration against QuantEcon's DiscreteDP (the ``bench`` extra) on random MDPs
and a big FrozenLake, with the same stopping rule and the same start.

Both stop at the same absolute guarantee: QuantEcon's epsilon is set to what qlearn's
relative ``tol`` comes to on the problem (2 tol max(1, max |V|)), so both solve to
within tol max(1, max |V|) of V* (sup norm) and should agree to about that.

Each solve is timed as the fastest of its runs: it runs again while that stays within
about a second, five times at most (once, where a solve takes longer), since this
machine's speed drifts by a third between moments and the fastest run is the one
least disturbed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np
from gymnasium.envs.toy_text.frozen_lake import generate_random_map
from scipy import sparse

from qlearn.envs.adapters import from_gymnasium
from qlearn.envs.generated import random_mdp
from qlearn.errors import UserError, affordable
from qlearn.mdp import FiniteMDP
from qlearn.planning import load_kernels, modified_policy_iteration, value_iteration

# (states, actions, outcomes) of the random MDPs, by size: the shapes issue 10 measured.
SHAPES = {1_000: (10, 5), 10_000: (10, 5), 100_000: (4, 3), 1_000_000: (4, 3)}


def _timed(run: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = run()
    return out, time.perf_counter() - t0


def _fastest(run: Callable[[], Any], *, budget: float = 1.0, most: int = 5) -> tuple[Any, float]:
    """The result and the fastest time of up to ``most`` runs within ``budget`` seconds."""
    out, best = _timed(run)
    spent, runs = best, 1
    while runs < most and spent + best <= budget:
        _, seconds = _timed(run)
        best, spent, runs = min(best, seconds), spent + seconds, runs + 1
    return out, best


def quantecon_model(mdp: FiniteMDP, gamma: float) -> Any:
    """The same problem as QuantEcon's DiscreteDP in its state-action-pair form, with
    one absorbing state of value 0 added where the FiniteMDP has terminating outcomes.

    Examples
    --------
    >>> from qlearn.envs.generated import random_mdp
    >>> ddp = quantecon_model(random_mdp(50, 2, 2, seed=0), 0.9)
    >>> ddp.num_states, ddp.num_sa_pairs
    (50, 100)
    """
    try:
        from quantecon.markov import DiscreteDP
    except ImportError:
        raise UserError(
            "the planning benchmark needs QuantEcon: pip install 'qlearn[bench]'"
        ) from None

    S, A, K = mdp.prob.shape
    b = mdp.backup
    sa = np.flatnonzero(mdp.allowed.ravel())
    ends = bool(mdp.terminated.any())
    n = S + 1 if ends else S
    weight, cols = b.weight[sa], b.next_state[sa].astype(np.int64)
    if ends:  # what terminates goes to the absorbing state S
        cols = np.concatenate([cols, np.full((len(sa), 1), S)], axis=1)
        weight = np.concatenate([weight, 1.0 - weight.sum(axis=1, keepdims=True)], axis=1)
    rows = np.repeat(np.arange(len(sa)), weight.shape[1])
    R, s_index, a_index = b.expected_reward[sa], sa // A, sa % A
    if ends:
        R, s_index, a_index = np.append(R, 0.0), np.append(s_index, S), np.append(a_index, 0)
        rows = np.append(rows, len(sa))
        cols, weight = np.append(cols.ravel(), S), np.append(weight.ravel(), 1.0)
    Q = sparse.csr_matrix((np.ravel(weight), (rows, np.ravel(cols))), shape=(len(R), n))
    Q.sum_duplicates()
    return DiscreteDP(R, Q, gamma, s_index, a_index)


def compare(mdp: FiniteMDP, gamma: float, *, tol: float, name: str) -> dict[str, Any]:
    """Solve ``mdp`` by both libraries' value iteration and modified policy iteration."""
    load_kernels(mdp.n_outcomes)  # qlearn's kernels are compiled for each K up to 8
    _, build = _timed(lambda: mdp.backup)
    vi, vi_s = _fastest(lambda: value_iteration(mdp, gamma, tol=tol, progress=False))
    mpi, mpi_s = _fastest(lambda: modified_policy_iteration(mdp, gamma, tol=tol, progress=False))
    ddp, qe_build = _timed(lambda: quantecon_model(mdp, gamma))
    epsilon = 2 * tol * max(1.0, float(np.abs(vi.V).max()))
    S = mdp.n_states
    # QuantEcon's value iteration starts from max_a R(s, a), qlearn's from 0: the same
    # start for both, so that both make the same sweeps.
    zeros = np.zeros(ddp.num_states)
    qvi, qvi_s = _fastest(
        lambda: ddp.value_iteration(v_init=zeros, epsilon=epsilon, max_iter=10**6)
    )
    qmpi, qmpi_s = _fastest(
        lambda: ddp.modified_policy_iteration(v_init=zeros, epsilon=epsilon, max_iter=10**6)
    )
    scale = max(1.0, float(np.abs(qvi.v[:S]).max()))
    return {
        "case": name,
        "states": S,
        "actions": mdp.n_actions,
        "outcomes": mdp.n_outcomes,
        "gamma": gamma,
        "qlearn_setup_seconds": build,
        "quantecon_setup_seconds": qe_build,
        "qlearn_vi": {"seconds": vi_s, "sweeps": vi.iterations, "per_sweep": vi_s / vi.iterations},
        "quantecon_vi": {
            "seconds": qvi_s,
            "sweeps": int(qvi.num_iter),
            "per_sweep": qvi_s / qvi.num_iter,
        },
        "qlearn_mpi": {"seconds": mpi_s, "iterations": mpi.iterations},
        "quantecon_mpi": {"seconds": qmpi_s, "iterations": int(qmpi.num_iter)},
        "vi_per_sweep_ratio": (qvi_s / qvi.num_iter) / (vi_s / vi.iterations),
        "mpi_ratio": qmpi_s / mpi_s,
        "max_relative_difference": max(
            float(np.abs(vi.V - qvi.v[:S]).max()) / scale,
            float(np.abs(mpi.V - qmpi.v[:S]).max()) / scale,
        ),
    }


def run_planning_benchmark(
    *,
    sizes: Sequence[int] = (1_000, 10_000, 100_000, 1_000_000),
    frozen_lake_size: int | None = 500,
    gamma: float = 0.95,
    frozen_lake_gamma: float = 0.99,
    tol: float = 1e-10,
    seed: int = 0,
    report: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Every case, one after another in this process; ``report`` sees each as it ends.

    Examples
    --------
    >>> rows = run_planning_benchmark(sizes=[200], frozen_lake_size=8)
    >>> [r["max_relative_difference"] < 1e-8 for r in rows]
    [True, True]
    """
    cases: list[tuple[str, Callable[[], FiniteMDP], float]] = []
    outcomes = [0]  # of each case's model, for the memory check
    for S in sizes:
        A, K = SHAPES.get(S, (4, 3))
        cases.append((f"random {S:,} x {A} x {K}", partial(random_mdp, S, A, K, seed=seed), gamma))
        outcomes.append(S * A * K)
    if frozen_lake_size:
        n = frozen_lake_size

        def lake() -> FiniteMDP:
            return from_gymnasium("FrozenLake-v1", desc=generate_random_map(n, seed=seed))

        cases.append((f"FrozenLake {n} x {n}", lake, frozen_lake_gamma))
        outcomes.append(n * n * 4 * 3)
    # The model (25 bytes an outcome), its backup form (12) and QuantEcon's copy (12).
    affordable(60 * max(outcomes), "the planning benchmark")
    compare(random_mdp(50, 2, 2, seed=0), gamma, tol=tol, name="warm-up")  # load both's kernels
    rows = []
    for name, build, g in cases:
        row = compare(build(), g, tol=tol, name=name)
        rows.append(row)
        if report is not None:
            report(row)
    return rows
