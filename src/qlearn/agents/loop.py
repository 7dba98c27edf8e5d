"""The plain-Python training loop, for Gymnasium envs whose dynamics are not in a table.

It applies the kernel's update with the kernel's random draws, step for step,
so on an env where both paths apply it gives the same Q-table bit for bit.
It reads like the book's boxed pseudo-code; the kernel is its fast twin.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.config import TabularConfig, TrainResult
from qlearn.kernels.codes import Rule
from qlearn.progress import run_in_chunks
from qlearn.schedules import as_schedule
from qlearn.seeding import Streams, uniform_pick


def epsilon_greedy(
    q: NDArray[np.float64], allowed: NDArray[np.bool_], epsilon: float, u: float, v: float
) -> int:
    """As the kernel: u < epsilon explores (v picks the action), else greedy with
    ties broken by v.

    Example:
        >>> epsilon_greedy(np.array([0.0, 2.0, 2.0]), np.ones(3, bool), 0.1, 0.5, 0.9)
        2
    """
    if u < epsilon:
        return uniform_pick(np.flatnonzero(allowed), v)
    return random_argmax(q, allowed, v)


def random_argmax(q: NDArray[np.float64], allowed: NDArray[np.bool_], v: float) -> int:
    """An allowed action of highest q, ties broken by the draw v (as the kernels do).

    Example:
        >>> random_argmax(np.array([1.0, 3.0, 3.0]), np.ones(3, bool), 0.2)
        1
    """
    best = np.max(q[allowed])
    return uniform_pick(np.flatnonzero(allowed & (q == best)), v)


def value_next(
    rule: Rule,
    Q: NDArray[np.float64],
    table: int,
    s_next: int,
    a_next: int,
    epsilon: float,
    allowed: NDArray[np.bool_],
    u: float,
) -> float:
    """v_next, the value of s' that each rule bootstraps from (s' not terminal); ``u``
    breaks Double Q's ties in argmax_a' Q_A(s', a')."""
    q_next = Q[table, s_next]
    mask = allowed[s_next]
    if rule == Rule.Q_LEARNING:
        return float(np.max(q_next[mask]))
    if rule == Rule.SARSA:
        return float(Q[0, s_next, a_next])
    if rule == Rule.EXPECTED_SARSA:
        n, total = 0, 0.0
        for a in np.flatnonzero(mask):  # the kernel's summation order
            n += 1
            total += q_next[a]
        return epsilon * (total / n) + (1.0 - epsilon) * float(np.max(q_next[mask]))
    return float(Q[1 - table, s_next, random_argmax(q_next, mask, u)])


def td_update(
    Q: NDArray[np.float64],
    allowed: NDArray[np.bool_],
    rule: Rule,
    gamma: float,
    alpha: float,
    epsilon: float,
    s: int,
    a: int,
    r: float,
    s_next: int,
    terminated: bool,
    behaviour: Any,
    agent_rng: np.random.Generator,
) -> int:
    """One TD update of Q[., s, a], with the kernel's draws in the kernel's order:
    SARSA's a' (``behaviour(s_next, epsilon)``) first, Double Q's coin, then its argmax
    tie-break. Returns SARSA's a' (-1 for the other rules)."""
    a_next = -1
    if rule == Rule.SARSA and not terminated:
        a_next = behaviour(s_next, epsilon)
    table = 0
    if rule == Rule.DOUBLE_Q:
        table = 0 if agent_rng.random() < 0.5 else 1
    v_next = 0.0
    if not terminated:
        u = agent_rng.random() if rule == Rule.DOUBLE_Q else 0.0
        v_next = value_next(rule, Q, table, s_next, a_next, epsilon, allowed, u)
    target = r + gamma * v_next
    Q[table, s, a] += alpha * (target - Q[table, s, a])
    return a_next


def fit_env(
    Q: NDArray[np.float64],
    allowed: NDArray[np.bool_],
    rule: Rule,
    config: TabularConfig,
    env: Any,
    episodes: int,
    rs: Streams,
    progress: bool | None,
    label: str,
    first_episode: int = 0,
) -> TrainResult:
    """Train the tables ``Q`` (shape (tables, S, A)) on a live env, in place; the
    schedules are read at ``first_episode`` + the episode's index."""
    alpha_s, eps_s = as_schedule(config.alpha), as_schedule(config.epsilon)
    gamma, threshold = config.signed_gamma, config.penalty_threshold
    agent_rng = rs.agent_rng
    returns = np.zeros(episodes)
    lengths = np.zeros(episodes, np.int64)
    penalties = np.zeros(episodes, np.int64)

    def behaviour(s: int, epsilon: float) -> int:
        q = Q[0, s] if Q.shape[0] == 1 else Q[0, s] + Q[1, s]
        return epsilon_greedy(q, allowed[s], epsilon, agent_rng.random(), agent_rng.random())

    def run(lo: int, hi: int) -> None:
        for i in range(lo, hi):
            alpha, epsilon = alpha_s.at(first_episode + i), eps_s.at(first_episode + i)
            # info["action_mask"] (Taxi's) is a hint of which moves change the state,
            # not a rule: every action stays allowed, as in the FiniteMDP path.
            s, _ = env.reset(seed=rs.env_seed if i == 0 else None)
            a = behaviour(s, epsilon)
            G, n_pen, t = 0.0, 0, 0
            while True:
                s_next, r, terminated, truncated, _ = env.step(a)
                r, t = float(r), t + 1
                a_next = td_update(
                    Q,
                    allowed,
                    rule,
                    gamma,
                    alpha,
                    epsilon,
                    s,
                    a,
                    r,
                    s_next,
                    terminated,
                    behaviour,
                    agent_rng,
                )
                G += r
                n_pen += r <= threshold
                if terminated or truncated:
                    break
                s = s_next
                a = a_next if rule == Rule.SARSA else behaviour(s, epsilon)
            returns[i], lengths[i], penalties[i] = G, t, n_pen

    t0 = time.perf_counter()
    run_in_chunks(run, episodes, progress, label)
    seconds = time.perf_counter() - t0
    return TrainResult(episodes, int(lengths.sum()), seconds, rs.seed, returns, lengths, penalties)
