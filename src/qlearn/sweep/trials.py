"""Running a sweep's trials and measuring them (run.py spreads the batches over
processes; each trial ends as its own ``fit`` would); every trial's numbers
depend on its settings and seed alone, so any backend gives the same table."""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from typing import Any

import numpy as np

from qlearn.agents import dqn  # its DQN loads torch (the dqn extra) on first use
from qlearn.agents.tabular import TabularAgent, TrainingRun
from qlearn.envs.adapters import as_problem
from qlearn.evaluate import agreement, evaluate, score_gamma
from qlearn.mdp import FiniteMDP
from qlearn.planning import PlanResult, evaluate_policy, value_iteration
from qlearn.sweep.spec import SweepSpec, Trial

CURVE_POINTS = 100  # a trial's learning curve, as means of this many stretches


@lru_cache(maxsize=8)
def _model(env: str) -> Any:
    return as_problem(env)


@lru_cache(maxsize=64)
def _plan(env: str, gamma: float) -> PlanResult:
    return value_iteration(_model(env), gamma, progress=False)


def curve(returns: Any) -> list[float]:
    """A run's returns as the means of CURVE_POINTS equal stretches (fewer if short)."""
    r = np.asarray(returns, dtype=np.float64)
    parts = np.array_split(r, min(CURVE_POINTS, len(r)))
    return [float(p.mean()) for p in parts]


@lru_cache(maxsize=64)
def _best_return(env: str, gamma: float) -> float:
    mdp = _model(env)
    return evaluate_policy(
        mdp, _plan(env, gamma).policy, gamma=score_gamma(mdp, gamma)
    ).expected_return


def _measure(spec: SweepSpec, trial: Trial, agent: TabularAgent, returns: Any) -> dict[str, Any]:
    """The trial's metrics: a greedy evaluation of eval_episodes episodes, and on a
    model the certificate (``qlearn.optimality``'s numbers, the optimum's own solved
    once per discount)."""
    mdp = _model(spec.env)
    report = evaluate(agent, mdp, episodes=spec.eval_episodes, seed=trial.seed + 1, certify=False)
    gap = agree = None
    if isinstance(mdp, FiniteMDP):
        gamma = float(agent.config.gamma)
        mine = evaluate_policy(mdp, agent.policy(), gamma=score_gamma(mdp, gamma))
        gap = _best_return(spec.env, gamma) - mine.expected_return
        agree = agreement(mdp, agent.policy(), _plan(spec.env, gamma))
    return {
        "eval_mean_return": report.mean_return,
        "eval_mean_steps": report.mean_steps,
        "optimality_gap": gap,
        "policy_agreement": agree,
        "train_mean_return": float(np.mean(returns)),
        "curve": curve(returns),
    }


def _to_agreement(spec: SweepSpec, trial: Trial, agent: TabularAgent) -> tuple[int | None, Any]:
    """Train in pieces of check_every; the episodes when agreement first reached the
    level (None if never), and every return."""
    mdp = _model(spec.env)
    plan = _plan(spec.env, float(agent.config.gamma))
    run = TrainingRun(agent, mdp, seed=trial.seed)
    returns, reached = [], None
    while run.done < spec.budget:
        part = run.run(min(spec.check_every, spec.budget - run.done))
        returns.append(part.returns)
        assert spec.agreement_level is not None
        if reached is None and agreement(mdp, agent.policy(), plan) >= spec.agreement_level:
            reached = run.done
    return reached, np.concatenate(returns)


def warm_up(spec: SweepSpec) -> None:
    """Build the model and load the kernels a tabular trial needs (one short fit and
    evaluation of a throwaway agent), so that processes forked next have them."""
    mdp = _model(spec.env)
    agent = spec.learner.load()(spec.config(spec.trials()[0].settings))
    agent.fit(mdp, episodes=1, seed=0, progress=False)
    evaluate(agent, mdp, episodes=1, seed=0, certify=False)


def run_tabular(
    spec: SweepSpec, trials: Sequence[Trial], workers: int | None = None
) -> list[dict[str, Any]]:
    """Train and measure a batch of trials of a table or linear learner at once
    (threads over the kernels).

    Examples
    --------
    >>> from qlearn.sweep.spec import parse_spec
    >>> spec = parse_spec({"env": "taxi", "algo": "q", "episodes": 2000, "seeds": 2})
    >>> rows = run_tabular(spec, spec.trials())
    >>> len(rows), sorted(rows[0])[:3]
    (2, ['curve', 'episodes_to_agreement', 'eval_mean_return'])
    """
    mdp = _model(spec.env)
    agents = [spec.learner.load()(spec.config(t.settings)) for t in trials]

    def one(i: int) -> dict[str, Any]:  # train and measure on a thread: the kernel frees the GIL
        t, agent = trials[i], agents[i]
        if spec.agreement_level is None:
            result = agent.fit(mdp, episodes=spec.budget, seed=t.seed, progress=False)
            return {**_measure(spec, t, agent, result.returns), "episodes_to_agreement": None}
        reached, returns = _to_agreement(spec, t, agent)
        return {**_measure(spec, t, agent, returns), "episodes_to_agreement": reached}

    n = workers or os.cpu_count() or 1
    if n == 1:
        return [one(i) for i in range(len(trials))]
    with ThreadPoolExecutor(n) as pool:
        return list(pool.map(one, range(len(trials))))


def run_dqn(spec: SweepSpec, trials: Sequence[Trial]) -> list[dict[str, Any]]:
    """Train and measure DQN trials of one setting as one batch (``dqn.fit_batch`` on
    one torch thread, so batches run side by side), each copy of the env reset from
    its trial's own stream: a trial's numbers are its own whatever batch it is in
    (a resumed sweep, another backend).

    Examples
    --------
    >>> from qlearn.sweep.spec import parse_spec
    >>> spec = parse_spec({"env": "CartPole-v1", "algo": "dqn", "steps": 300, "seeds": 2,
    ...                    "fixed": {"hidden": [8]}})
    >>> [len(row["curve"]) > 0 for row in run_dqn(spec, spec.trials())]
    [True, True]
    """
    agents = [dqn.DQN(spec.config(t.settings)) for t in trials]
    env_id, env_kwargs = dqn.vector_source(spec.env)
    results = dqn.fit_batch(
        agents, env_id, env_kwargs, [t.seed for t in trials], steps=spec.budget,
        progress=False, threads=1, vectorization="sync",
    )  # fmt: skip
    rows = []
    for t, agent, result in zip(trials, agents, results, strict=True):
        report = agent.evaluate(spec.env, episodes=spec.eval_episodes, seed=t.seed + 1000)
        opt = report.optimality
        rows.append({
            "eval_mean_return": report.mean_return,
            "eval_mean_steps": report.mean_steps,
            "optimality_gap": None if opt is None else opt.gap,
            "policy_agreement": None if opt is None else opt.agreement,
            "train_mean_return": float(np.mean(result.returns)) if len(result.returns) else None,
            "episodes_to_agreement": None,
            "curve": curve(result.returns) if len(result.returns) else [],
        })  # fmt: skip
    return rows
