"""The plain-Python training loop, for Gymnasium envs whose dynamics are not in a table.

Each step runs the episode engine's own learner units (``StepLearner``: the same
choice, the rule's one unit, the same draws), so on an env where both paths apply
it gives the same Q-table bit for bit. The loop around it reads like the book's
boxed pseudo-code; the env is whatever Gymnasium env the user has.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from qlearn.agents.config import RateConfig, TrainResult
from qlearn.kernels.engine import LearnerUnits, step_by_step
from qlearn.kernels.pcg import pcg_state, set_pcg_state
from qlearn.progress import run_in_chunks
from qlearn.schedules import as_schedule
from qlearn.seeding import Streams


class StepLearner:
    """A learner's engine units (``kernels.engine.LearnerUnits``) learning one
    transition at a time, compiled (``engine.step_by_step``), so every path makes the
    kernel's choices and updates from the same draws. The arrays ``L`` are updated
    in place; the agent's stream lives in an array while the learner works and goes
    back with ``close``.

    Parameters
    ----------
    units : LearnerUnits
    arrays : NamedTuple
        The units' ``L``.
    n_actions : int
    agent_rng : numpy.random.Generator

    Examples
    --------
    >>> from qlearn.agents.tabular import QLearning
    >>> agent = QLearning(alpha=0.5, gamma=0.9)
    >>> agent.setup_tables(2, 2, np.ones((2, 2), bool), False)
    >>> learner = agent.step_learner(np.random.default_rng(0))
    >>> learner.begin(0); a = learner.act(0, 0.1)
    >>> _ = learner.learn(0, a, 1.0, 1, True, alpha=0.5, epsilon=0.1)
    >>> learner.close(); float(agent.q[0, a])
    0.5
    """

    def __init__(
        self, units: LearnerUnits, arrays: Any, n_actions: int, agent_rng: np.random.Generator
    ) -> None:
        self.units, self.arrays, self.n_actions, self.rng = units, arrays, n_actions, agent_rng
        self.compiled = step_by_step(units)
        self.compiled.prepare(arrays, n_actions)
        self.state = pcg_state(agent_rng)
        self.t = 0  # the step's index in its episode

    @property
    def picks_next(self) -> bool:
        """Whether ``learn`` picks the next action (SARSA's a', before its update; the
        traces' and n-step returns'): the loop then acts on it instead of asking ``act``."""
        return bool(self.units.picks_in_step)

    def index(self, s: Any, after: bool = False) -> int:
        """The units' index of the env's state s (``after``: the step's next state): a
        table's is s itself; a learner over features writes their point instead."""
        return int(s)

    def begin(self, s: Any) -> None:
        """An episode starts in state s (the units' ``start``)."""
        self.t = 0
        self.compiled.start(self.arrays, self.index(s))

    def act(self, s: Any, epsilon: float) -> int:
        """The epsilon-greedy action in state s, ties broken at random."""
        i = self.index(s)
        return int(self.compiled.act(self.arrays, self.n_actions, i, float(epsilon), self.state))

    def learn(
        self,
        s: Any,
        a: int,
        r: float,
        s_next: Any,
        terminated: bool,
        *,
        alpha: float,
        epsilon: float,
        ended: bool = False,
    ) -> int:
        """The units' step after (s, a) -> (r, s'): the update, and where the learner
        picks it (``picks_next``) the next action, returned (else 0). ``ended``: the
        episode ends here (terminated or cut)."""
        step = (float(r), self.index(s_next, True), bool(terminated), bool(ended))
        a_next = self.update(self.index(s), int(a), *step, float(alpha), float(epsilon))
        self.t += 1
        return a_next

    def update(self, *step: Any) -> int:
        """The units' compiled step of (s, a, r, s', terminated, ended, alpha, epsilon),
        the states as ``index`` gives them; the next action (or 0)."""
        return int(self.compiled.step(self.arrays, self.n_actions, self.t, *step, self.state))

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
    >>> from qlearn.agents.tabular import QLearning
    >>> agent, rs = QLearning(), streams(0)
    >>> agent.setup_tables(16, 4, np.ones((16, 4), bool), False)
    >>> learner = agent.step_learner(rs.agent_rng)
    >>> env = gym.make("FrozenLake-v1")
    >>> fit_env(TabularConfig(), env, 20, rs, False, "demo", learner=learner).episodes
    20
    """
    alpha_s, eps_s = as_schedule(config.alpha), as_schedule(config.epsilon)
    threshold = config.penalty_threshold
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
                    s, a, r, s_next, terminated, alpha=alpha, epsilon=epsilon, ended=ended
                )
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
