"""The plain-Python training loop, for Gymnasium envs whose dynamics are not in a table.

It applies the kernel's update with the kernel's random draws, step for step,
so on an env where both paths apply it gives the same Q-table bit for bit.
It reads like the book's boxed pseudo-code; the kernel is its fast twin.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from qlearn.schedules import as_schedule

if TYPE_CHECKING:
    from qlearn.agents.tabular import TabularAgent, TrainResult
    from qlearn.seeding import Streams

Q_LEARNING, SARSA, EXPECTED_SARSA, DOUBLE_Q = 0, 1, 2, 3


def spaces_of(env: Any) -> tuple[int, int]:
    """(S, A) of an env with Discrete observation and action spaces."""
    import gymnasium as gym

    obs, act = env.observation_space, env.action_space
    if not isinstance(obs, gym.spaces.Discrete) or not isinstance(act, gym.spaces.Discrete):
        raise ValueError(
            f"a Q-table needs Discrete observation and action spaces, got "
            f"{type(obs).__name__} and {type(act).__name__} (use DQN for these)"
        )
    return int(obs.n), int(act.n)


def epsilon_greedy(
    q: NDArray[np.float64], allowed: NDArray[np.bool_], epsilon: float, u: float, v: float
) -> int:
    """As the kernel: u < epsilon explores (v picks the action), else greedy with
    ties broken by v."""
    if u < epsilon:
        candidates = np.flatnonzero(allowed)
    else:
        best = np.max(q[allowed])
        candidates = np.flatnonzero(allowed & (q == best))
    return int(candidates[int(v * len(candidates))])


def td_target(
    rule: int,
    Q: NDArray[np.float64],
    table: int,
    r: float,
    s_next: int,
    terminated: bool,
    a_next: int,
    gamma: float,
    epsilon: float,
    allowed: NDArray[np.bool_],
) -> float:
    """The TD target of each rule; no bootstrap on termination."""
    if terminated:
        return r
    q_next = Q[table, s_next]
    mask = allowed[s_next]
    if rule == Q_LEARNING:
        return r + gamma * float(np.max(q_next[mask]))
    if rule == SARSA:
        return r + gamma * float(Q[0, s_next, a_next])
    if rule == EXPECTED_SARSA:
        n, total = 0, 0.0
        for a in np.flatnonzero(mask):  # the kernel's summation order
            n += 1
            total += q_next[a]
        return r + gamma * (epsilon * (total / n) + (1.0 - epsilon) * float(np.max(q_next[mask])))
    a_star = int(np.flatnonzero(mask)[np.argmax(q_next[mask])])
    return r + gamma * float(Q[1 - table, s_next, a_star])


def fit_env(
    agent: TabularAgent, env: Any, episodes: int, rs: Streams, progress: bool | None
) -> TrainResult:
    """Train ``agent`` on a live env, episode by episode."""
    from qlearn.agents.tabular import TrainResult, run_in_chunks

    assert agent.tables is not None and agent.allowed is not None
    Q, allowed, rule = agent.tables, agent.allowed, agent.rule
    cfg = agent.config
    alpha_s, eps_s = as_schedule(cfg.alpha), as_schedule(cfg.epsilon)
    gamma, threshold = cfg.signed_gamma, cfg.penalty_threshold
    agent_rng = rs.agent_rng
    returns = np.zeros(episodes)
    lengths = np.zeros(episodes, np.int64)
    penalties = np.zeros(episodes, np.int64)

    def behaviour(s: int, epsilon: float) -> int:
        q = Q[0, s] if Q.shape[0] == 1 else Q[0, s] + Q[1, s]
        return epsilon_greedy(q, allowed[s], epsilon, agent_rng.random(), agent_rng.random())

    def run(lo: int, hi: int) -> None:
        for i in range(lo, hi):
            alpha, epsilon = alpha_s.at(i), eps_s.at(i)
            # info["action_mask"] (Taxi's) is a hint of which moves change the state,
            # not a rule: every action stays allowed, as in the FiniteMDP path.
            s, _ = env.reset(seed=rs.env_seed if i == 0 else None)
            a = behaviour(s, epsilon)
            G, n_pen, t = 0.0, 0, 0
            while True:
                s_next, r, terminated, truncated, _ = env.step(a)
                r, t = float(r), t + 1
                a_next = -1
                if rule == SARSA and not terminated:
                    a_next = behaviour(s_next, epsilon)
                table = 0
                if rule == DOUBLE_Q:
                    table = 0 if agent_rng.random() < 0.5 else 1
                target = td_target(
                    rule, Q, table, r, s_next, terminated, a_next, gamma, epsilon, allowed
                )
                Q[table, s, a] += alpha * (target - Q[table, s, a])
                G += r
                n_pen += r <= threshold
                if terminated or truncated:
                    break
                s = s_next
                a = a_next if rule == SARSA else behaviour(s, epsilon)
            returns[i], lengths[i], penalties[i] = G, t, n_pen

    t0 = time.perf_counter()
    run_in_chunks(run, episodes, progress, f"{agent.algorithm} (Python loop)")
    seconds = time.perf_counter() - t0
    return TrainResult(episodes, int(lengths.sum()), seconds, rs.seed, returns, lengths, penalties)
