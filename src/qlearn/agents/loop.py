"""The plain-Python training loop, for Gymnasium envs whose dynamics are not in a table.

Each step runs the episode loop's own compiled step (``StepLearner``: the same
choice, the rule's one unit, the same draws), so on an env where both paths apply
it gives the same Q-table bit for bit. The loop around it reads like the book's
boxed pseudo-code; the env is whatever Gymnasium env the user has.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.config import RateConfig, TrainResult
from qlearn.kernels.codes import SPECS, Rule
from qlearn.kernels.greedy import greedy_cache
from qlearn.kernels.pcg import pcg_state, set_pcg_state
from qlearn.kernels.td import act_step, learn_step, refresh_step
from qlearn.progress import run_in_chunks
from qlearn.schedules import as_schedule
from qlearn.seeding import Streams


class StepLearner:
    """A tabular agent's tables learning one transition at a time, through the episode
    loop's own compiled step (``kernels.td.act_step``, ``learn_step``: the rule's unit
    in ``kernels.rules``), so every path makes the same choices and the same updates
    from the same draws. ``Q`` (tables, S, A) is updated in place; the agent's stream
    lives in an array while the learner works and goes back with ``close``.

    Examples
    --------
    >>> Q, allowed = np.zeros((1, 2, 2)), np.ones((2, 2), bool)
    >>> rng = np.random.default_rng(0)
    >>> learner = StepLearner(Q, allowed, Rule.Q_LEARNING, rng)
    >>> a = learner.act(0, 0.1)
    >>> _ = learner.learn(0, a, 1.0, 1, True, gamma=0.9, alpha=0.5, epsilon=0.1)
    >>> learner.close(); float(Q[0, 0, a])
    0.5
    """

    def __init__(
        self,
        Q: NDArray[np.float64],
        allowed: NDArray[np.bool_],
        rule: Rule,
        agent_rng: np.random.Generator,
    ) -> None:
        if not Q.flags.c_contiguous:  # reshape would copy, and updates would be lost
            raise ValueError("StepLearner needs C-contiguous tables")
        self.rule, self.rng = rule, agent_rng
        self.n_actions = Q.shape[2]
        self.double = SPECS[rule].tables == 2
        self.flat_q = Q.reshape(Q.shape[0], -1)  # a view: updates land in Q
        self.allowed = np.ascontiguousarray(allowed, dtype=bool).reshape(-1)
        self.cache = greedy_cache(Q.shape[1], self.n_actions)
        refresh_step(self.flat_q, self.n_actions, self.allowed, self.double, self.cache)
        self.state = pcg_state(agent_rng)

    @property
    def picks_next(self) -> bool:
        """Whether ``learn`` picks the next action (SARSA's a', before its update): the
        loop then acts on it instead of asking ``act``."""
        return SPECS[self.rule].picks_next

    def act(self, s: int, epsilon: float) -> int:
        """The epsilon-greedy action in state s, ties broken at random."""
        args = (self.flat_q, self.cache, self.n_actions, self.allowed, int(s), self.double)
        return int(act_step(*args, float(epsilon), self.state))

    def learn(
        self,
        s: int,
        a: int,
        r: float,
        s_next: int,
        terminated: bool,
        *,
        gamma: float,
        alpha: float,
        epsilon: float,
        ended: bool = False,
    ) -> int:
        """The TD update of Q(s, a) from (s, a, r, s'), after SARSA's pick of a' (its
        epsilon-greedy action in s', returned; 0 for the other rules). ``ended``: the
        episode ends here (terminated or cut), which a one-step rule need not know."""
        a_next = 0
        if SPECS[self.rule].picks_next and not terminated:
            a_next = self.act(s_next, epsilon)
        learn_step(
            self.rule,
            self.flat_q,
            self.cache,
            self.n_actions,
            self.allowed,
            int(s),
            int(a),
            float(r),
            int(s_next),
            a_next,
            bool(terminated),
            float(gamma),
            float(alpha),
            float(epsilon),
            self.state,
        )
        return a_next

    def begin(self, s: int) -> None:
        """An episode starts in state s (a learner that keeps a model counts it)."""

    def close(self) -> None:
        """Hand the agent's stream back to its Generator."""
        set_pcg_state(self.rng, self.state)


def fit_env(
    config: RateConfig,
    env: Any,
    episodes: int,
    rs: Streams,
    progress: bool | None,
    label: str,
    first_episode: int = 0,
    *,
    learner: StepLearner,
    step_budget: int | None = None,
) -> TrainResult:
    """Train ``learner`` (a table's ``StepLearner``, a Dyna agent's that keeps its
    model, a linear agent's over its features) on a live env, in place; the
    schedules are read at ``first_episode`` + the episode's index. ``step_budget``:
    stop after that many steps in all, the episode then cut short counted as the
    last. Every agent's Python loop is this one.

    Parameters
    ----------
    config : RateConfig
        alpha, epsilon (or their schedules), gamma and the penalty threshold.
    env : gymnasium.Env
    episodes : int
    rs : Streams
    progress : bool or None
    label : str
        The progress bar's.
    first_episode : int, default 0
    learner : StepLearner
    step_budget : int, optional

    Returns
    -------
    TrainResult

    Examples
    --------
    >>> import gymnasium as gym
    >>> from qlearn.agents.config import TabularConfig
    >>> from qlearn.seeding import streams
    >>> Q, allowed, rs = np.zeros((1, 16, 4)), np.ones((16, 4), bool), streams(0)
    >>> learner = StepLearner(Q, allowed, Rule.Q_LEARNING, rs.agent_rng)
    >>> env = gym.make("FrozenLake-v1")
    >>> fit_env(TabularConfig(), env, 20, rs, False, "demo", learner=learner).episodes
    20
    """
    alpha_s, eps_s = as_schedule(config.alpha), as_schedule(config.epsilon)
    gamma, threshold = config.signed_gamma, config.penalty_threshold
    returns, lengths, penalties = np.zeros(episodes), *np.zeros((2, episodes), np.int64)
    budget = step_budget if step_budget is not None else np.iinfo(np.int64).max
    steps, done = 0, 0

    def run(lo: int, hi: int) -> None:
        nonlocal steps, done
        for i in range(lo, hi):
            if steps >= budget:
                return
            alpha, epsilon = alpha_s.at(first_episode + i), eps_s.at(first_episode + i)
            # info["action_mask"] (Taxi's) is a hint of which moves change the state,
            # not a rule: every action stays allowed, as in the FiniteMDP path.
            s, _ = env.reset(seed=rs.env_seed if i == 0 else None)
            learner.begin(s)
            a = learner.act(s, epsilon)
            G, n_pen, t = 0.0, 0, 0
            while True:
                s_next, r, terminated, truncated, _ = env.step(a)
                r, t = float(r), t + 1
                ended = bool(terminated or truncated or steps + t >= budget)
                a_next = learner.learn(
                    s, a, r, s_next, terminated, gamma=gamma, alpha=alpha, epsilon=epsilon,
                    ended=ended,
                )  # fmt: skip
                G += r
                n_pen += r <= threshold
                if ended:
                    break
                s = s_next
                a = a_next if learner.picks_next else learner.act(s, epsilon)
            returns[i], lengths[i], penalties[i] = G, t, n_pen
            steps, done = steps + t, done + 1

    t0 = time.perf_counter()
    try:
        run_in_chunks(run, episodes, progress, label)
    finally:
        learner.close()
    seconds = time.perf_counter() - t0
    return TrainResult(
        done, steps, seconds, rs.seed, returns[:done], lengths[:done], penalties[:done]
    )
