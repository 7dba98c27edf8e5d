"""TD learning as the model grows: the kernel on four separate arrays (the layout before
the packed table) against the FiniteMDP's own table of outcome records, side by side.

Each size is a random MDP of 4 actions and 2 outcomes per action, 1% of outcomes
terminal and a 1,000-step limit (the shape issue 14 measured), learned with epsilon
0.1 for ``episodes`` episodes from the same seed on both layouts. With
``outcomes=1`` the rewards are float32 draws, so the packed side reads the 8-byte
step table instead (a big deterministic map's case):

- ``separate``: prob, next_state, reward and terminated as four contiguous arrays and
  no prefetching: the kernel as it ran before the packed table;
- ``packed``: ``fit`` itself, on the model's table (on Taxi, whose actions have one
  outcome each, its 8-byte step table: ``kernels.model.step_table``), with the
  prefetch hints where the model is big enough (``kernels/prefetch.py``).

Their Q-tables must be equal bit for bit (a ``RuntimeError`` otherwise). Each side is
timed as the fastest of ``repeats`` runs, alternating, since this machine's speed
drifts by a third between moments. Memory: the model's bytes in each layout, and the
peak that tracemalloc saw while building the model and fitting it. And the floor: a
walk through the same table that draws an action and an outcome, follows s' and reads
and writes s''s Q row, each step waiting on the last (no learning): what no learner
on this layout can beat on this machine; ``kernel_to_floor`` is the kernel's ns per
step over it. Not where every action has one outcome (Taxi, ``outcomes=1``): there
the fit reads its 8-byte step table, the walk the outcomes.
"""

from __future__ import annotations

import dataclasses
import time
import tracemalloc
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np

from qlearn.agents.tabular import ALGORITHMS
from qlearn.envs.adapters import from_gymnasium
from qlearn.envs.generated import random_mdp
from qlearn.errors import UserError
from qlearn.kernels.model import OUTCOME_FIELDS, step_table
from qlearn.kernels.pcg import pcg_state
from qlearn.kernels.rollout import floor_walk
from qlearn.mdp import FiniteMDP
from qlearn.progress import TrialBar
from qlearn.seeding import streams

RULES = ("q", "sarsa", "double-q")
ACTIONS, OUTCOMES, TERMINAL_PROBABILITY, MAX_STEPS = 4, 2, 0.01, 1_000


def scale_mdp(n_states: int, *, outcomes: int = OUTCOMES, seed: int = 0) -> FiniteMDP:
    """The benchmark's random MDP of ``n_states`` states (float32 rewards where each
    action has one outcome).

    Examples
    --------
    >>> mdp = scale_mdp(1000)
    >>> mdp.prob.shape, mdp.max_steps
    ((1000, 4, 2), 1000)
    >>> len(step_table(scale_mdp(1000, outcomes=1).flat))  # one record per (s, a)
    4000
    """
    mdp = random_mdp(
        n_states,
        ACTIONS,
        outcomes,
        seed=seed,
        terminal_probability=TERMINAL_PROBABILITY,
        float32_rewards=outcomes == 1,
    )
    return dataclasses.replace(mdp, max_steps=MAX_STEPS)


def _separate(mdp: FiniteMDP) -> Any:
    """The model's kernel rows as four contiguous arrays (copies)."""
    f = mdp.flat
    return f._replace(
        prob=np.ascontiguousarray(f.prob),
        next_state=np.ascontiguousarray(f.next_state),
        reward=np.ascontiguousarray(f.reward),
        terminated=np.ascontiguousarray(f.terminated),
    )


def _fit(
    mdp: FiniteMDP, rule: str, episodes: int, seed: int, layout: Any
) -> tuple[Any, np.ndarray]:
    agent = ALGORITHMS[rule](epsilon=0.1)
    if layout is None:
        result = agent.fit(mdp, episodes=episodes, seed=seed, progress=False)
    else:
        agent.setup_tables(mdp.n_states, mdp.n_actions, mdp.allowed, False)
        result = agent.learn_model(mdp, episodes, streams(seed), False, layout=(layout, False))
    assert agent.tables is not None
    return result, agent.tables


def compare(
    mdp: FiniteMDP, rule: str, *, episodes: int, seed: int, repeats: int, name: str
) -> dict[str, Any]:
    """One row: ns per step on each layout, the ratio, and what the packed side reads
    (its step table, or the outcomes) with that table's bytes.

    Examples
    --------
    >>> row = compare(scale_mdp(500), "q", episodes=50, seed=0, repeats=1, name="500")
    >>> row["steps"] > 0 and row["identical"]
    True
    """
    separate = _separate(mdp)
    records = step_table(mdp.flat)
    best = {"separate": np.inf, "packed": np.inf}
    tables: dict[str, np.ndarray] = {}
    steps = 0
    for _ in range(repeats):
        for side, layout in (("separate", separate), ("packed", None)):
            result, tables[side] = _fit(mdp, rule, episodes, seed, layout)
            steps = result.steps
            best[side] = min(best[side], result.seconds / result.steps * 1e9)
    if not np.array_equal(tables["separate"], tables["packed"]):
        raise RuntimeError(f"{name}, {rule}: the two layouts learned different tables")
    return {
        "case": name,
        "rule": rule,
        "states": mdp.n_states,
        "steps": steps,
        "separate_ns_per_step": best["separate"],
        "packed_ns_per_step": best["packed"],
        "speedup": best["separate"] / best["packed"],
        "identical": True,
        "packed_reads": "step table" if len(records) else "outcomes",
        "step_table_mb": records.nbytes / 2**20,  # the fit's scratch, beside the cache
    }


def floor_ns_per_step(mdp: FiniteMDP, *, steps: int, seed: int, repeats: int) -> float:
    """The memory's floor: ns per step of a walk through the packed table that draws an
    action and an outcome, follows s' and reads and writes s''s Q row, learning
    nothing (``kernels.rollout.floor_walk``), the fastest of its runs.

    Examples
    --------
    >>> floor_ns_per_step(scale_mdp(500), steps=1000, seed=0, repeats=1) > 0
    True
    """
    q = np.zeros(mdp.n_states * mdp.n_actions)
    floor_walk(mdp.flat, q, 1, pcg_state(streams(seed).env_rng))  # compiled, loaded
    best = np.inf
    for _ in range(repeats):
        st = pcg_state(streams(seed).env_rng)
        t0 = time.perf_counter()
        floor_walk(mdp.flat, q, steps, st)
        best = min(best, (time.perf_counter() - t0) / steps * 1e9)
    return float(best)


def _measured_build(build: Callable[[], FiniteMDP]) -> tuple[FiniteMDP, dict[str, float]]:
    tracemalloc.start()
    try:
        mdp = build()
        separate = sum(getattr(mdp, n).nbytes for n in OUTCOME_FIELDS)
        return mdp, {
            "model_mb_separate": separate / 2**20,
            "model_mb_packed": mdp.outcomes.nbytes / 2**20,
            "peak_build_mb": tracemalloc.get_traced_memory()[1] / 2**20,
        }
    finally:
        tracemalloc.stop()


def _peak_fit_mb(mdp: FiniteMDP, rule: str, seed: int) -> float:
    """The peak traced memory of a short fit, beyond the model (the Q-table, the cache)."""
    tracemalloc.start()
    try:
        ALGORITHMS[rule](epsilon=0.1).fit(mdp, episodes=10, seed=seed, progress=False)
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def run_scale_benchmark(
    *,
    sizes: Sequence[int] = (500, 10_000, 100_000, 1_000_000),
    rules: Sequence[str] = RULES,
    outcomes: int = OUTCOMES,
    episodes: int = 20_000,
    repeats: int = 3,
    taxi: bool = True,
    seed: int = 0,
    progress: bool | None = None,
    report: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Every (size, rule) row, plus Taxi under Q-learning; ``report`` sees each row.

    Examples
    --------
    >>> rows = run_scale_benchmark(sizes=[300], rules=["q"], episodes=20, repeats=1,
    ...                            taxi=False, progress=False)
    >>> [(r["case"], r["rule"], r["identical"]) for r in rows]
    [('300', 'q', True)]
    """
    unknown = [r for r in rules if r not in ALGORITHMS]
    if unknown:
        raise UserError(f"unknown rule {unknown[0]!r}; valid: {', '.join(ALGORITHMS)}")
    cases: list[tuple[str, Callable[[], FiniteMDP], Sequence[str]]] = [
        (str(n), partial(scale_mdp, n, outcomes=outcomes, seed=seed), rules) for n in sizes
    ]
    if taxi:
        cases.insert(0, ("taxi", lambda: from_gymnasium("taxi"), ["q"]))
    ALGORITHMS["q"]().fit(scale_mdp(50), episodes=2, seed=0)  # kernels loaded before timing
    rows = []
    with TrialBar(sum(len(r) for _, _, r in cases), progress, "bench scale") as bar:
        for name, build, case_rules in cases:
            mdp, memory = _measured_build(build)
            floor = None  # one outcome an action: the fit reads the step table instead
            if mdp.prob.shape[2] > 1:
                floor = floor_ns_per_step(mdp, steps=2_000_000, seed=seed, repeats=repeats)
            for rule in case_rules:
                row = compare(mdp, rule, episodes=episodes, seed=seed, repeats=repeats, name=name)
                row |= memory | {"peak_fit_mb": _peak_fit_mb(mdp, rule, seed)}
                row["floor_ns_per_step"] = floor
                row["kernel_to_floor"] = (
                    None if floor is None else row["packed_ns_per_step"] / floor
                )
                rows.append(row)
                if report is not None:
                    report(row)
                bar.advance(1)
            del mdp
    return rows
