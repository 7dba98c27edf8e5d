"""Tabular TD agents: QLearning, Sarsa, ExpectedSarsa, DoubleQLearning.

All four share the verbs fit, act, policy, save, load, and one kernel; the TD
rule is the only thing that differs (see qlearn.kernels.td).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import NDArray

from qlearn.io import ModelFileError, known_fields, load_npz, save_npz
from qlearn.mdp import FiniteMDP, as_problem
from qlearn.schedules import Schedule, as_schedule
from qlearn.seeding import Streams, streams

T = TypeVar("T", bound="TabularAgent")


@dataclass(frozen=True)
class TabularConfig:
    """Hyperparameters of a tabular TD agent."""

    alpha: float | Schedule = field(
        default=0.1, metadata={"help": "step size alpha, in (0, 1] (or a schedule)"}
    )
    gamma: float = field(default=0.6, metadata={"help": "discount factor gamma, in [0, 1]"})
    epsilon: float | Schedule = field(
        default=0.1, metadata={"help": "exploration rate epsilon, in [0, 1] (or a schedule)"}
    )
    penalty_threshold: float = field(
        default=-10.0, metadata={"help": "rewards at or below this count as penalties"}
    )
    zero_sum: bool = field(
        default=False,
        metadata={
            "help": "self-play in a two-player zero-sum game of alternating moves: s' is "
            "the opponent's turn, so its value counts against the mover "
            "(target r - gamma max_a' Q(s', a'), negamax)"
        },
    )

    @property
    def signed_gamma(self) -> float:
        """The factor on the next state's value: gamma, or -gamma in zero-sum self-play."""
        return -self.gamma if self.zero_sum else self.gamma

    def __post_init__(self) -> None:
        alpha, epsilon = as_schedule(self.alpha), as_schedule(self.epsilon)
        lo, hi = alpha.bounds()
        if not (0.0 < lo and hi <= 1.0):
            raise ValueError(f"alpha must be in (0, 1], got {_show(self.alpha)}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")
        lo, hi = epsilon.bounds()
        if not (0.0 <= lo and hi <= 1.0):
            raise ValueError(f"epsilon must be in [0, 1], got {_show(self.epsilon)}")
        if not np.isfinite(self.penalty_threshold):
            raise ValueError(f"penalty_threshold must be finite, got {self.penalty_threshold}")

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("alpha", "epsilon"):
            v = getattr(self, k)
            d[k] = v.to_json() if isinstance(v, Schedule) else v
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> TabularConfig:
        kw = known_fields(cls, d, "hyperparameters")
        for k in ("alpha", "epsilon"):
            if isinstance(kw.get(k), dict):
                kw[k] = Schedule(**kw[k])
        return cls(**kw)


def _show(v: float | Schedule) -> str:
    return repr(v) if isinstance(v, Schedule) else str(v)


@dataclass(frozen=True)
class TrainResult:
    """What one fit did: counts, time, and the per-episode curves."""

    episodes: int
    steps: int
    seconds: float
    seed: int
    returns: NDArray[np.float64]
    lengths: NDArray[np.int64]
    penalties: NDArray[np.int64]

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.seconds if self.seconds > 0 else float("inf")


def _check_episodes(episodes: int) -> int:
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes <= 0:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    return int(episodes)


class TabularAgent:
    """The shared machinery; use one of the four concrete agents.

    Example:
        >>> agent = QLearning(alpha=0.1, gamma=0.6, epsilon=0.1)
        >>> result = agent.fit("taxi", episodes=5_000, seed=0)
        >>> agent.q.shape, result.episodes
        ((500, 6), 5000)
    """

    algorithm: ClassVar[str] = ""
    rule: ClassVar[int] = -1
    n_tables: ClassVar[int] = 1

    def __init__(
        self,
        *,
        alpha: float | Schedule = 0.1,
        gamma: float = 0.6,
        epsilon: float | Schedule = 0.1,
        penalty_threshold: float = -10.0,
        zero_sum: bool = False,
    ) -> None:
        self.config = TabularConfig(alpha, gamma, epsilon, penalty_threshold, zero_sum)
        self.tables: NDArray[np.float64] | None = None
        self.allowed: NDArray[np.bool_] | None = None
        self.env_id: str | None = None
        self.env_kwargs: dict[str, Any] = {}
        self.seed: int | None = None

    def __repr__(self) -> str:
        c = self.config
        return (
            f"{type(self).__name__}(alpha={_show(c.alpha)}, gamma={c.gamma}, "
            f"epsilon={_show(c.epsilon)})"
        )

    # ------------------------------------------------------------------ table
    @property
    def q(self) -> NDArray[np.float64]:
        """The Q-table, shape (S, A) (for Double Q-learning, the mean of its two tables)."""
        return self._q_rows(slice(None))

    def _trained_tables(self) -> NDArray[np.float64]:
        if self.tables is None:
            raise ValueError(f"{type(self).__name__} has not been trained: call fit() first")
        return self.tables

    def _q_rows(self, index: int | slice) -> NDArray[np.float64]:
        t = self._trained_tables()[:, index]
        return t[0] if self.n_tables == 1 else t.mean(axis=0)

    def _greedy(self, index: int | slice) -> NDArray[np.int64]:
        """First allowed action of highest Q in the given state(s)."""
        q = self._q_rows(index)
        assert self.allowed is not None  # set together with the tables
        return np.argmax(np.where(self.allowed[index], q, -np.inf), axis=-1).astype(np.int64)

    def policy(self) -> NDArray[np.int64]:
        """The greedy policy: in each state the first allowed action of highest Q."""
        return self._greedy(slice(None))

    def act(self, state: int) -> int:
        """The greedy action in ``state``."""
        S = self._trained_tables().shape[1]
        if not (isinstance(state, (int, np.integer)) and 0 <= state < S):
            raise ValueError(f"state {state!r} is out of range 0..{S - 1}")
        return int(self._greedy(int(state)))

    # -------------------------------------------------------------------- fit
    def fit(
        self,
        env: Any,
        *,
        episodes: int,
        seed: int | None = None,
        progress: bool | None = None,
        warm_start: bool = False,
    ) -> TrainResult:
        """Learn Q on ``env``: a FiniteMDP, a Gymnasium id, or a Gymnasium env.

        A FiniteMDP (or an env whose dynamics are in ``unwrapped.P``) trains in
        the native kernel; any other env with Discrete spaces trains in a plain
        Python loop with the same update and the same random draws.
        ``progress``: None shows a bar when the run will take over ~2 s.
        ``warm_start`` continues from the current table instead of zeros.
        """
        episodes = _check_episodes(episodes)
        problem = as_problem(env)
        rs = streams(seed)
        if isinstance(problem, FiniteMDP):
            self._prepare(problem.n_states, problem.n_actions, problem.allowed, warm_start)
            self.env_id, self.env_kwargs = problem.env_id, dict(problem.env_kwargs)
            result = self._fit_mdp(problem, episodes, rs, progress)
        else:
            from qlearn.agents.loop import fit_env, spaces_of

            S, A = spaces_of(problem)
            mask = getattr(problem.unwrapped, "action_mask_table", None)  # legal moves, if listed
            self._prepare(S, A, np.ones((S, A), bool) if mask is None else mask, warm_start)
            spec = getattr(problem, "spec", None)
            self.env_id = spec.id if spec is not None else None
            self.env_kwargs = dict(spec.kwargs) if spec is not None else {}
            result = fit_env(self, problem, episodes, rs, progress)
        self.seed = rs.seed
        return result

    def _prepare(self, S: int, A: int, allowed: NDArray[np.bool_], warm_start: bool) -> None:
        if warm_start and self.tables is not None:
            if self.tables.shape[1:] != (S, A):
                raise ValueError(
                    f"warm_start: the table is {self.tables.shape[1:]}, the problem is {(S, A)}"
                )
        else:
            self.tables = np.zeros((self.n_tables, S, A))
        self.allowed = np.array(allowed, dtype=bool)

    def _fit_mdp(
        self, mdp: FiniteMDP, episodes: int, rs: Streams, progress: bool | None
    ) -> TrainResult:
        from qlearn.kernels.pcg import pcg_state, set_pcg_state
        from qlearn.kernels.td import _TRAIN, flat_model

        if (
            mdp.max_steps is None
            and not (mdp.terminated & (mdp.prob > 0) & mdp.allowed[:, :, None]).any()
        ):
            raise ValueError("episodes of this MDP never end: give it max_steps")
        assert self.tables is not None and self.allowed is not None
        returns = np.zeros(episodes)
        lengths = np.zeros(episodes, np.int64)
        penalties = np.zeros(episodes, np.int64)
        alpha = as_schedule(self.config.alpha).as_array()
        epsilon = as_schedule(self.config.epsilon).as_array()
        cdf = np.cumsum(mdp.initial)
        max_steps = mdp.max_steps or 0
        S, A = mdp.n_states, mdp.n_actions
        self.tables = np.ascontiguousarray(self.tables)
        tables = self.tables.reshape(self.n_tables, S * A)  # a view: updates land in place
        prob, next_state, reward, terminated, _ = flat_model(mdp)
        allowed = self.allowed.reshape(S * A)
        steps = 0
        train = _TRAIN[self.rule]
        env_st, agent_st = pcg_state(rs.env_rng), pcg_state(rs.agent_rng)
        best, counts = np.empty(S), np.empty((S, 3), np.int64)  # the kernel's scan cache

        def run(lo: int, hi: int) -> None:
            nonlocal steps
            steps += train(
                prob, next_state, reward, terminated, allowed, A, cdf, max_steps, tables,
                alpha, epsilon, self.config.signed_gamma, lo, self.config.penalty_threshold,
                env_st, agent_st, returns[lo:hi], lengths[lo:hi], penalties[lo:hi], best, counts,
            )  # fmt: skip

        run(0, 0)  # loads the compiled kernel from numba's cache outside the timing
        t0 = time.perf_counter()
        run_in_chunks(run, episodes, progress, f"{self.algorithm} on {mdp.env_id or 'MDP'}")
        seconds = time.perf_counter() - t0
        set_pcg_state(rs.env_rng, env_st)
        set_pcg_state(rs.agent_rng, agent_st)
        return TrainResult(episodes, steps, seconds, rs.seed, returns, lengths, penalties)

    # ------------------------------------------------------------- save, load
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the agent to ``path`` (.npz + JSON metadata, atomic, no pickle)."""
        if self.tables is None or self.allowed is None:
            raise ValueError(f"{type(self).__name__} has not been trained: nothing to save")
        save_npz(
            path,
            {"tables": self.tables, "allowed": self.allowed},
            {
                "kind": "tabular",
                "algorithm": self.algorithm,
                "config": self.config.to_json(),
                "env_id": self.env_id,
                "env_kwargs": self.env_kwargs,
                "seed": self.seed,
            },
        )

    @classmethod
    def load(cls: type[T], path: str | os.PathLike[str]) -> T:
        """Read an agent saved by ``save``. ``TabularAgent.load`` returns whichever
        algorithm the file holds; ``QLearning.load`` insists on Q-learning."""
        arrays, meta = load_npz(path, kind="tabular")
        algo = meta.get("algorithm")
        if algo not in ALGORITHMS:
            raise ModelFileError(f"{path}: unknown algorithm {algo!r}")
        klass = ALGORITHMS[algo]
        if cls is not TabularAgent and klass is not cls:
            raise ModelFileError(f"{path}: holds a {algo} agent, not {cls.algorithm}")
        try:
            config = TabularConfig.from_json(meta["config"])
            tables = np.asarray(arrays["tables"], dtype=np.float64)
            allowed = np.asarray(arrays["allowed"], dtype=bool)
        except (KeyError, TypeError, ValueError) as e:
            raise ModelFileError(f"{path}: corrupt qlearn model file ({e})") from None
        if (
            tables.ndim != 3
            or tables.shape[0] != klass.n_tables
            or allowed.shape != tables.shape[1:]
        ):
            raise ModelFileError(f"{path}: corrupt qlearn model file (table shapes)")
        agent = klass(**{f.name: getattr(config, f.name) for f in fields(config)})
        agent.tables, agent.allowed = tables, allowed
        agent.env_id, agent.env_kwargs = meta.get("env_id"), dict(meta.get("env_kwargs") or {})
        agent.seed = meta.get("seed")
        return agent  # type: ignore[return-value]


def run_in_chunks(
    run: Callable[[int, int], None], total: int, progress: bool | None, label: str
) -> None:
    """Call ``run(lo, hi)`` over [0, total) in chunks; a progress bar when it is long.

    Chunking never changes results: the kernels carry their state across calls.
    With ``progress=None`` the bar appears when the work is estimated past ~2 s.
    """
    first = min(total, max(1, total // 100), 2_000)
    t0 = time.perf_counter()
    run(0, first)
    if first == total:
        return
    per_item = (time.perf_counter() - t0) / first
    left = total - first
    if progress is False or (progress is None and per_item * left < 2.0):
        run(first, total)
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    chunk = max(1, int(0.2 / max(per_item, 1e-12)))
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeRemainingColumn())  # fmt: skip
    with Progress(*columns, transient=True) as bar:
        task = bar.add_task(label, total=total, completed=first)
        lo = first
        while lo < total:
            hi = min(total, lo + chunk)
            run(lo, hi)
            bar.update(task, completed=hi)
            lo = hi


def fit_many(
    agents: Sequence[TabularAgent],
    env: Any,
    *,
    episodes: int,
    seeds: Sequence[int],
    workers: int | None = None,
) -> list[TrainResult]:
    """Fit many independent runs (seeds, hyperparameter points) at once, across cores.

    Each agent is fitted with its own seed on threads (the kernel releases the
    GIL) and ends exactly as ``agent.fit(env, episodes=..., seed=...)`` would.

    Example:
        >>> agents = [QLearning(alpha=a) for a in (0.1, 0.5)]
        >>> results = fit_many(agents, "taxi", episodes=2_000, seeds=[0, 1])
        >>> len(results), agents[1].q.shape
        (2, (500, 6))
    """
    if len(agents) != len(seeds):
        raise ValueError(f"{len(agents)} agents but {len(seeds)} seeds")
    problem = as_problem(env)
    if not isinstance(problem, FiniteMDP):
        raise ValueError("fit_many needs a FiniteMDP (or an env with a P table)")
    n = workers or os.cpu_count() or 1

    def one(i: int) -> TrainResult:
        return agents[i].fit(problem, episodes=episodes, seed=seeds[i], progress=False)

    if n == 1:
        return [one(i) for i in range(len(agents))]
    with ThreadPoolExecutor(max_workers=n) as pool:
        return list(pool.map(one, range(len(agents))))


class QLearning(TabularAgent):
    """Q-learning (Watkins): target r + gamma max_a' Q(s', a').

    Example:
        >>> agent = QLearning(alpha=0.1, gamma=0.6, epsilon=0.1)
        >>> _ = agent.fit("FrozenLake-v1", episodes=2_000, seed=0)
        >>> agent.act(0) in range(4)
        True
    """

    algorithm = "q"
    rule = 0


class Sarsa(TabularAgent):
    """SARSA: on-policy, target r + gamma Q(s', a') with a' the action taken next."""

    algorithm = "sarsa"
    rule = 1


class ExpectedSarsa(TabularAgent):
    """Expected SARSA: target r + gamma sum_a' pi(a'|s') Q(s', a') under epsilon-greedy."""

    algorithm = "expected-sarsa"
    rule = 2


class DoubleQLearning(TabularAgent):
    """Double Q-learning (van Hasselt): two tables, each evaluated by the other."""

    algorithm = "double-q"
    rule = 3
    n_tables = 2


ALGORITHMS: dict[str, type[TabularAgent]] = {
    k.algorithm: k for k in (QLearning, Sarsa, ExpectedSarsa, DoubleQLearning)
}
