"""The news application's figures: the bandit learners by exact regret, Q-learning on
sessions against the greedy bandit, and offline estimates against the exact value."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.tabular import QLearning
from qlearn.apps.news import baselines, offline
from qlearn.apps.news.model import NewsProblem
from qlearn.apps.news.offline import Estimate
from qlearn.planning import evaluate_policy, value_iteration
from qlearn.schedules import linear
from qlearn.scores import Scored

SESSION_GAMMA = 0.9
SESSION_EPISODES = 1_000_000  # sessions Q-learning learns from (0.15 s in the kernel)
ROUNDS = 20_000  # readers each bandit learner meets
LOG_ROUNDS = 5_000  # logged uniform-random rounds an offline estimate rests on
REPETITIONS = 100  # seeded logs for the intervals' coverage


@dataclass(frozen=True)
class Entry(Scored):
    """A policy and its exact value (clicks per reader, or discounted clicks per
    session); bandit learners also carry their regret curve (its end in JSON)."""

    regret: NDArray[np.float64] | None = field(default=None, repr=False)

    def figures(self) -> dict[str, Any]:
        return {} if self.regret is None else {"regret": float(self.regret[-1])}


@dataclass(frozen=True)
class NewsReport:
    sessions: dict[str, Entry]  # optimal, q_learning, greedy_bandit
    bandit: dict[str, Entry]  # optimal, epsilon_greedy, ucb1, q_learning
    ips: Estimate
    replay: Estimate
    offline_value: float  # the exact value the estimates estimate
    coverage: dict[str, int]  # intervals that held it, of REPETITIONS logs
    seed: int

    def q_learning_over_greedy(self) -> float:
        """Percent more discounted clicks per session than the greedy bandit's policy."""
        s = self.sessions
        return 100.0 * (s["q_learning"].value / s["greedy_bandit"].value - 1.0)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {name: e.to_json() for name, e in self.sessions.items()}
        out["gamma"] = SESSION_GAMMA
        out["q_learning_over_greedy_bandit_percent"] = self.q_learning_over_greedy()
        out["bandit"] = {name: e.to_json() for name, e in self.bandit.items()}
        out["offline"] = {"exact": self.offline_value, "policy": "bandit optimum"}
        out["ips"], out["replay"] = self.ips.to_json(), self.replay.to_json()
        out["coverage"] = {**self.coverage, "repetitions": REPETITIONS}
        out["seed"] = self.seed
        return out


def coverage(
    problem: NewsProblem, policy: Any, *, repetitions: int = REPETITIONS, rounds: int = LOG_ROUNDS
) -> dict[str, int]:
    """How many of ``repetitions`` seeded logs give IPS and replay intervals that
    contain the policy's exact value."""
    value = problem.bandit_value(policy)
    held = {"ips": 0, "replay": 0}
    for seed in range(repetitions):
        log = offline.log_uniform(problem, rounds, seed=seed)
        held["ips"] += offline.ips(log, policy).covers(value)
        held["replay"] += offline.replay(log, policy).covers(value)
    return held


def news_report(
    problem: NewsProblem | None = None,
    *,
    rounds: int = ROUNDS,
    session_episodes: int = SESSION_EPISODES,
    seed: int = 0,
    repetitions: int = REPETITIONS,
) -> NewsReport:
    """Every news figure in one run.

    Examples
    --------
    >>> r = news_report(rounds=500, session_episodes=20_000, repetitions=5)
    >>> r.sessions["optimal"].value >= r.sessions["greedy_bandit"].value
    True
    """
    p = problem or NewsProblem()
    mdp = p.session_mdp()
    plan = value_iteration(mdp, SESSION_GAMMA)
    agent = QLearning(
        alpha=linear(0.2, 0.001, episodes=session_episodes), gamma=SESSION_GAMMA, epsilon=0.2
    )
    agent.fit(mdp, episodes=session_episodes, seed=seed, progress=False)

    def session(policy: NDArray[np.int64]) -> Entry:
        return Entry(evaluate_policy(mdp, policy, gamma=SESSION_GAMMA).expected_return, policy)

    sessions = {
        "optimal": session(plan.policy),
        "q_learning": session(np.asarray(agent.policy(), np.int64)),
        "greedy_bandit": session(p.greedy_session_policy()),
    }
    best = p.best_articles()
    runs = {
        "epsilon_greedy": baselines.epsilon_greedy(p, rounds, seed=seed),
        "ucb1": baselines.ucb1(p, rounds, seed=seed),
        "q_learning": baselines.q_learning(p, rounds, seed=seed),
    }
    bandits = {"optimal": Entry(p.bandit_value(best), best)}
    for name, run in runs.items():
        bandits[name] = Entry(p.bandit_value(run.policy), run.policy, regret=run.regret)
    log = offline.log_uniform(p, LOG_ROUNDS, seed=seed)
    return NewsReport(
        sessions,
        bandits,
        offline.ips(log, best),
        offline.replay(log, best),
        p.bandit_value(best),
        coverage(p, best, repetitions=repetitions),
        seed,
    )
