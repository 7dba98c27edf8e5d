"""Tabular TD agents: QLearning, Sarsa, ExpectedSarsa, DoubleQLearning.

All four share the verbs of the agent contract (fit, act, evaluate, save, load,
and q and policy()) and one kernel; the TD rule is the only thing that differs
(see qlearn.kernels.td).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple, TypeVar

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.base import SavedAgent
from qlearn.agents.config import TabularConfig, TrainResult, make_config
from qlearn.agents.loop import StepLearner, fit_env
from qlearn.agents.registry import declare_learner
from qlearn.envs.adapters import as_problem, origin, spaces_of
from qlearn.envs.mazes import moving_walls
from qlearn.errors import ModelFileError, UserError, affordable, is_integer, positive_int
from qlearn.errors import action_mask as action_mask_of
from qlearn.evaluate import EvalReport, evaluate
from qlearn.io import Q_TABLE_FORMAT, atomic_write_bytes
from qlearn.kernels.codes import NO_LIMIT, SPECS, Rule
from qlearn.kernels.engine import Layout, LearnerUnits, flat_world, kernel_for
from qlearn.kernels.greedy import greedy_cache
from qlearn.kernels.model import NO_STEPS, FlatMDP, episode_log, log_slice, step_table
from qlearn.kernels.pcg import pcg_state, set_pcg_state
from qlearn.kernels.prefetch import worth_prefetching
from qlearn.kernels.td import TDLearner, TDParams, env_step, reset_step, td_learner
from qlearn.mdp import FiniteMDP
from qlearn.progress import run_in_chunks
from qlearn.protocol import TableAgent
from qlearn.schedules import as_schedule
from qlearn.seeding import Streams, streams

T = TypeVar("T", bound="TabularAgent")


class TabularAgent(SavedAgent):
    """The shared machinery; use one of the four concrete agents.

    ``TabularAgent(config)`` or ``QLearning(alpha=..., gamma=..., ...)``: the
    keywords are TabularConfig's fields.

    Parameters
    ----------
    config : TabularConfig, optional
        The hyperparameters, or give them as keywords.
    **hyperparameters
        TabularConfig's fields (alpha, gamma, epsilon, penalty_threshold, zero_sum).

    Attributes
    ----------
    tables : ndarray, shape (n_tables, S, A)
        The learned table(s); None before fit.
    allowed : ndarray of bool, shape (S, A)
        The action mask the agent acts under.
    env_id, env_kwargs, seed
        What it was trained on, and with which seed.

    Examples
    --------
    >>> agent = QLearning(alpha=0.1, gamma=0.6, epsilon=0.1)
    >>> result = agent.fit("taxi", episodes=5_000, seed=0)
    >>> agent.q.shape, result.episodes
    ((500, 6), 5000)
    """

    algorithm: ClassVar[str] = ""
    rule: ClassVar[Rule]
    n_tables: ClassVar[int] = 1
    file_kind: ClassVar[str] = "tabular"
    counts_steps: ClassVar[bool] = False  # fit takes a budget of real steps (Dyna's)
    config_class: ClassVar[type[TabularConfig]] = TabularConfig

    def __init__(self, config: TabularConfig | None = None, **hyperparameters: Any) -> None:
        self.config = make_config(self.config_class, config, hyperparameters)
        self.tables: NDArray[np.float64] | None = None
        self.allowed: NDArray[np.bool_] | None = None
        self.env_id: str | None = None
        self.env_kwargs: dict[str, Any] = {}
        self.seed: int | None = None

    def __repr__(self) -> str:
        c = self.config
        return f"{type(self).__name__}(alpha={c.alpha!r}, gamma={c.gamma}, epsilon={c.epsilon!r})"

    # ------------------------------------------------------------------ table
    @property
    def q(self) -> NDArray[np.float64]:
        """The Q-table, shape (S, A) (for Double Q-learning, the mean of its two tables)."""
        return self._q_rows(slice(None))

    def _trained_tables(self) -> NDArray[np.float64]:
        if self.tables is None:
            raise UserError(f"{type(self).__name__} has not been trained: call fit() first")
        return self.tables

    def _q_rows(self, index: int | slice) -> NDArray[np.float64]:
        t = self._trained_tables()[:, index]
        return t[0] if self.n_tables == 1 else t.mean(axis=0)

    def _greedy(self, index: int | slice, mask: Any = None) -> NDArray[np.int64]:
        """First allowed action of highest Q in the given state(s)."""
        q = self._q_rows(index)
        assert self.allowed is not None  # set together with the tables
        allowed = self.allowed[index]
        if mask is not None:
            allowed = allowed & action_mask_of(mask, allowed.shape[-1])
            if not allowed.any():
                raise UserError("action_mask allows none of the actions the model allows here")
        return np.argmax(np.where(allowed, q, -np.inf), axis=-1).astype(np.int64)

    def policy(self) -> NDArray[np.int64]:
        """The greedy policy: in each state the first allowed action of highest Q.

        Returns
        -------
        ndarray of int64, shape (S,)
            In each state the first allowed action of highest Q.

        Examples
        --------
        >>> agent = QLearning()
        >>> _ = agent.fit("FrozenLake-v1", episodes=500, seed=0)
        >>> agent.policy().shape
        (16,)
        """
        return self._greedy(slice(None))

    def act(self, obs: int, action_mask: Any | None = None) -> int:
        """The greedy action in state ``obs`` (among ``action_mask``'s, where given).

        Parameters
        ----------
        obs : int
            A state.
        action_mask : array_like of bool, optional
            The actions it may take (all the agent's allowed ones by default).

        Returns
        -------
        int
            The greedy action.

        Raises
        ------
        UserError
            Untrained, or a state out of range.

        Examples
        --------
        >>> agent = QLearning()
        >>> _ = agent.fit("taxi", episodes=2_000, seed=0)
        >>> agent.act(0) in range(6)
        True
        """
        S = self._trained_tables().shape[1]
        if not (isinstance(obs, (int, np.integer)) and 0 <= obs < S):
            raise UserError(f"state {obs!r} is out of range 0..{S - 1}")
        return int(self._greedy(int(obs), action_mask))

    def evaluate(self, env: Any, *, episodes: int = 100, seed: int | None = 0) -> EvalReport:
        """``qlearn.evaluate`` of the greedy policy, counting penalties at this agent's
        threshold (with the certificate on a model).

        Parameters
        ----------
        env : FiniteMDP, gymnasium.Env or str
            Where to play.
        episodes : int, default 100
        seed : int or None, default 0

        Returns
        -------
        EvalReport
            As ``qlearn.evaluate``'s.

        Examples
        --------
        >>> agent = QLearning()
        >>> _ = agent.fit("taxi", episodes=20_000, seed=0)
        >>> agent.evaluate("taxi", episodes=10).mean_penalties
        0.0
        """
        return evaluate(
            self, env, episodes=episodes, seed=seed, penalty_threshold=self.config.penalty_threshold
        )

    # -------------------------------------------------------------------- fit
    def fit(
        self,
        env: Any,
        *,
        episodes: int | None = None,
        steps: int | None = None,
        seed: int | None = None,
        progress: bool | None = None,
        warm_start: bool = False,
        first_episode: int = 0,
    ) -> TrainResult:
        """Learn Q on ``env``: a FiniteMDP, a Gymnasium id, or a Gymnasium env.

        A FiniteMDP (or an env whose dynamics are in ``unwrapped.P``, or one of the
        book's mazes whose wall moves) trains in the native kernel; any other env with
        Discrete spaces trains in a plain Python loop with the same update and the
        same random draws. ``progress``: None shows a bar when the run will take over
        ~2 s. ``warm_start`` continues from the current table (and a Dyna learner's
        model) instead of zeros, and ``first_episode`` is this call's first episode in
        the alpha and epsilon schedules (to continue them where an earlier fit stopped).

        Parameters
        ----------
        env : FiniteMDP, gymnasium.Env or str
            A model (trained in the kernel), an env with a P table, or any env with Discrete
            spaces (trained in the Python loop).
        episodes : int
            Training episodes (at most this many, where ``steps`` is given too).
        steps : int, optional
            The Dyna learners' (``counts_steps``): at most this many real steps, the
            episode then cut short the last (the book's Figures 8.4 and 8.5 count steps).
        seed : int or None
            One seed for everything (the env's and the agent's streams).
        progress : bool or None
            A progress bar: None past about 2 s.
        warm_start : bool, default False
            Continue from the current table instead of zeros.
        first_episode : int, default 0
            This call's first episode in the alpha and epsilon schedules.

        Returns
        -------
        TrainResult
            Each episode's return, length and penalties; steps and seconds.

        Raises
        ------
        UserError
            Bad arguments, an env without Discrete spaces, a warm start of another shape.

        Examples
        --------
        >>> agent = QLearning()
        >>> agent.fit("taxi", episodes=1_000, seed=0).episodes
        1000
        >>> agent.fit("taxi", episodes=1_000, seed=1, warm_start=True, first_episode=1_000).episodes
        1000
        """
        episodes, budget = self._budget(episodes, steps, first_episode)
        problem: Any = as_problem(env)
        rs = streams(seed)
        walls = moving_walls(problem)
        if isinstance(problem, FiniteMDP) or walls is not None:
            mdp, after, left = (problem, None, NO_LIMIT) if walls is None else walls
            self.setup_tables(mdp.n_states, mdp.n_actions, mdp.allowed, warm_start)
            self.env_id, self.env_kwargs = origin(problem)
            more: dict[str, Any] = {"steps": budget} if self.counts_steps else {}
            result = self.learn_model(
                mdp, episodes, rs, progress, first_episode, after=after, change_in=left, **more
            )
            if walls is not None:
                problem.unwrapped.advance_clock(result.steps)
        else:
            self.setup_live(problem, warm_start)
            assert self.tables is not None and self.allowed is not None
            result = fit_env(
                self.config, problem, episodes, rs, progress, f"{self.algorithm} (Python loop)",
                first_episode, learner=self.step_learner(rs.agent_rng), step_budget=budget,
            )  # fmt: skip
        self.seed = rs.seed
        return result

    def _budget(self, episodes: Any, steps: Any, first_episode: Any) -> tuple[int, int]:
        """``fit``'s episodes and steps, checked: (episodes, the most steps)."""
        if steps is not None and not self.counts_steps:
            raise UserError(
                f"steps is for the learners that count real steps (Dyna's), not "
                f"{self.algorithm}: give episodes"
            )
        if episodes is None and steps is None:
            raise UserError("give episodes" + (", steps or both" if self.counts_steps else ""))
        budget = NO_LIMIT if steps is None else positive_int("steps", steps)
        if episodes is None:  # every episode takes a step at least: a log as long as steps
            affordable(32.0 * budget, f"a log of up to {budget:,} episodes (give fewer steps)")
            episodes = budget
        return check_fit_args(episodes, first_episode), budget

    def setup_live(self, env: Any, warm_start: bool) -> None:
        """``fit``'s setup on a live env: the tables for its Discrete spaces (under the
        env's ``action_mask_table`` where it lists legal moves), and where it came from.

        Parameters
        ----------
        env : gymnasium.Env
        warm_start : bool

        Examples
        --------
        >>> import gymnasium as gym
        >>> agent = QLearning()
        >>> agent.setup_live(gym.make("FrozenLake-v1"), False)
        >>> agent.tables.shape, agent.env_id
        ((1, 16, 4), 'FrozenLake-v1')
        """
        S, A = spaces_of(env)
        mask = getattr(env.unwrapped, "action_mask_table", None)  # legal moves, if listed
        self.setup_tables(S, A, np.ones((S, A), bool) if mask is None else mask, warm_start)
        self.env_id, self.env_kwargs = origin(env)

    def step_learner(self, agent_rng: np.random.Generator) -> StepLearner:
        """The learner that makes this agent's updates one step at a time (the Python
        loop's and ``TrainingRun.step``'s), on its tables, drawing from ``agent_rng``.

        Parameters
        ----------
        agent_rng : numpy.random.Generator

        Returns
        -------
        StepLearner

        Examples
        --------
        >>> agent = QLearning()
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> agent.step_learner(np.random.default_rng(0)).act(0, 0.1) in (0, 1)
        True
        """
        units, arrays = self.learner_units()
        assert self.tables is not None
        return StepLearner(units, arrays, self.tables.shape[2], agent_rng)

    def learner_units(self) -> tuple[LearnerUnits, Any]:
        """This learner's units in the episode engine (``kernels.engine``) and their
        arrays over its tables (a view: updates land in them), a fresh greedy cache
        among them: what its kernel (``learn_model``) and its step-by-step learner
        (``step_learner``) both run.

        Returns
        -------
        tuple of (LearnerUnits, NamedTuple)

        Examples
        --------
        >>> agent = Sarsa()
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> units, arrays = agent.learner_units()
        >>> units.picks_in_step, arrays.Q.shape
        (True, (1, 6))
        """
        assert self.tables is not None and self.allowed is not None
        c = self.config
        params = TDParams(
            as_schedule(c.alpha).args, as_schedule(c.epsilon).args, c.signed_gamma,
            c.penalty_threshold,
        )  # fmt: skip
        Q, cache = self._table_arrays()
        return td_learner(self.rule), TDLearner(params, Q, cache, self.allowed.reshape(-1))

    def _table_arrays(self) -> tuple[NDArray[np.float64], Any]:
        """The tables as the kernels read them, (tables, S*A), a view (made C-contiguous
        first, so updates land in them), and a greedy cache of their size."""
        assert self.tables is not None
        self.tables = np.ascontiguousarray(self.tables)
        _, S, A = self.tables.shape
        return self.tables.reshape(self.tables.shape[0], -1), greedy_cache(S, A)

    def setup_tables(self, S: int, A: int, allowed: NDArray[np.bool_], warm_start: bool) -> None:
        """``fit``'s setup: tables of zeros for S states x A actions (or, with
        ``warm_start``, the current ones, which must have that shape) and the mask the
        agent keeps. ``TrainingRun`` and ``qlearn bench scale`` call it as fit does.

        Parameters
        ----------
        S, A : int
            States and actions.
        allowed : ndarray of bool, shape (S, A)
            The action mask.
        warm_start : bool
            Keep the current tables (of that shape).

        Examples
        --------
        >>> agent = QLearning()
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> agent.tables.shape
        (1, 3, 2)
        """
        if warm_start and self.tables is not None:
            if self.tables.shape[1:] != (S, A):
                raise UserError(
                    f"warm_start: the table is {self.tables.shape[1:]}, the problem is {(S, A)}"
                )
        else:
            affordable(8.0 * self.n_tables * S * A, f"a Q-table of {S:,} states x {A} actions")
            self.tables = np.zeros((self.n_tables, S, A))
        self.allowed = np.array(allowed, dtype=bool)

    def learn_model(
        self,
        mdp: FiniteMDP,
        episodes: int,
        rs: Streams,
        progress: bool | None,
        first: int = 0,
        layout: tuple[FlatMDP, bool] | None = None,
        *,
        after: FiniteMDP | None = None,
        change_in: int = NO_LIMIT,
    ) -> TrainResult:
        """``fit``'s training on a model, from the streams ``rs``, after ``setup_tables``
        (``first``: the first episode in the schedules). ``layout``: the same numbers in
        other arrays, read as they are (no step table), and whether to prefetch, instead
        of the model's own table (``qlearn bench scale`` runs the layout before the
        packed table this way, side by side with it).

        Parameters
        ----------
        mdp : FiniteMDP
        episodes : int
        rs : Streams
            The env's and the agent's streams (``seeding.streams``), continued in place.
        progress : bool or None
        first : int, default 0
        layout : tuple of (FlatMDP, bool), optional
            Other arrays of the same model and whether to prefetch (benchmarks).
        after : FiniteMDP, optional
            The world from ``change_in`` steps on (a maze whose wall moves: the same
            states, actions, start and time limit).
        change_in : int
            The steps before the change.

        Returns
        -------
        TrainResult

        Examples
        --------
        >>> from qlearn.seeding import streams
        >>> from qlearn.envs.adapters import from_gymnasium
        >>> mdp = from_gymnasium("taxi")
        >>> agent = QLearning()
        >>> agent.setup_tables(mdp.n_states, mdp.n_actions, mdp.allowed, False)
        >>> agent.learn_model(mdp, 10, streams(0), False).episodes
        10
        """
        check_trainable(mdp, self.config.gamma)
        assert self.tables is not None and self.allowed is not None
        units, L = self.learner_units()
        # The agent's own mask (a warm start keeps the one it was trained with).
        flat = mdp.flat if layout is None else layout[0]
        model = flat._replace(allowed=self.allowed.reshape(-1))
        switch = after is not None and change_in < NO_LIMIT
        records = step_table(flat) if layout is None and not switch else NO_STEPS  # scratch
        read = records if len(records) else mdp.outcomes  # what a step reads
        prefetch = worth_prefetching(read.nbytes) if layout is None else layout[1]
        layout_ = Layout(switch=True) if switch else Layout(len(records) > 0, prefetch)
        world = model if after is None else after.flat._replace(allowed=model.allowed)
        train = kernel_for(flat_world(layout_), units, L.params)

        def piece(lo: int, steps: int, log: Any, env_st: Any, agent_st: Any) -> tuple[int, int]:
            change_at = max(0, change_in - steps)  # (this call's steps until the change)
            W = (model, world, change_at, records)
            return train(W, L, first + lo, env_st, agent_st, log, NO_LIMIT)

        label = f"{self.algorithm} on {mdp.env_id or 'MDP'}"
        return kernel_episodes(piece, episodes, progress, label, rs)

    # ------------------------------------------------------------- save, load
    def to_json(self) -> dict[str, Any]:
        """The Q-table as plain JSON data (``io.Q_TABLE_FORMAT``): the table, the greedy
        policy, the allowed actions, and what the agent was (algorithm, config, env,
        seed). Floats are written exactly (JSON's shortest round-trip repr).

        Returns
        -------
        dict

        Raises
        ------
        UserError
            Untrained, or a table holding a value that is not finite.

        Examples
        --------
        >>> agent = QLearning()
        >>> _ = agent.fit("FrozenLake-v1", episodes=100, seed=0)
        >>> data = agent.to_json()
        >>> data["format"], data["n_states"], len(data["q"][0])
        ('qlearn-q-table', 16, 4)
        """
        q, allowed = self.q, self.allowed
        assert allowed is not None
        if not np.isfinite(q).all():
            raise UserError(f"{type(self).__name__}'s Q-table holds values that are not finite")
        return {
            "format": Q_TABLE_FORMAT,
            "version": 1,
            **self.provenance(),
            "n_states": int(q.shape[0]),
            "n_actions": int(q.shape[1]),
            "q": q.tolist(),
            "policy": self.policy().tolist(),
            "allowed": np.asarray(allowed, bool).tolist(),
        }

    def export_json(self, path: str | os.PathLike[str]) -> None:
        """Write ``to_json`` to ``path`` (atomic); ``io.load_q_table`` reads it back.

        Parameters
        ----------
        path : str or PathLike
            The .json file.

        Raises
        ------
        UserError
            Untrained, or a path that cannot be written.

        Examples
        --------
        >>> import os, tempfile
        >>> from qlearn.io import load_q_table
        >>> agent = QLearning()
        >>> _ = agent.fit("taxi", episodes=500, seed=0)
        >>> path = os.path.join(tempfile.mkdtemp(), "taxi.json")
        >>> agent.export_json(path)
        >>> q, meta = load_q_table(path)
        >>> bool((q == agent.q).all()), meta["algorithm"]
        (True, 'q')
        """
        text = json.dumps(self.to_json(), allow_nan=False, separators=(",", ":"))
        atomic_write_bytes(path, text.encode())

    @classmethod
    def from_file(
        cls: type[T], config: Any, arrays: dict[str, Any], meta: dict[str, Any], path: str
    ) -> T:
        """The agent a saved file holds (``SavedAgent.load`` calls it): its tables and
        mask, checked, then ``load_more``.

        Parameters
        ----------
        config : TabularConfig
        arrays : dict of str to ndarray
        meta : dict
        path : str

        Returns
        -------
        TabularAgent

        Raises
        ------
        ModelFileError
            Tables of another shape, or holding NaN or inf.

        Examples
        --------
        >>> arrays = {"tables": np.zeros((1, 2, 2)), "allowed": np.ones((2, 2), bool)}
        >>> QLearning.from_file(TabularConfig(), arrays, {}, "x.npz").q.shape
        (2, 2)
        """
        try:
            tables = np.asarray(arrays["tables"], dtype=np.float64)
            allowed = np.asarray(arrays["allowed"], dtype=bool)
        except (KeyError, TypeError, ValueError) as e:
            raise ModelFileError(f"{path}: corrupt qlearn model file ({e})") from None
        if tables.ndim != 3 or tables.shape[0] != cls.n_tables or allowed.shape != tables.shape[1:]:
            raise ModelFileError(f"{path}: corrupt qlearn model file (table shapes)")
        if not np.isfinite(tables).all():
            raise ModelFileError(f"{path}: corrupt qlearn model file (the tables hold NaN or inf)")
        agent = cls(config)
        agent.tables, agent.allowed = tables, allowed
        agent.load_more(path, arrays)
        return agent

    def load_more(self, path: str | os.PathLike[str], arrays: dict[str, Any]) -> None:
        """What a subclass keeps beside the tables, read back from a file's arrays
        (``load`` calls it last; the TD agents keep nothing more).

        Parameters
        ----------
        path : str or PathLike
            The file, to name in errors.
        arrays : dict of str to ndarray
            The file's arrays.

        Examples
        --------
        >>> QLearning().load_more("a.npz", {})
        """

    def arrays_to_save(self) -> dict[str, Any]:
        """The arrays ``save`` writes: the tables and the mask (a subclass adds its own).

        Returns
        -------
        dict of str to ndarray

        Examples
        --------
        >>> agent = QLearning()
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> sorted(agent.arrays_to_save())
        ['allowed', 'tables']
        """
        if self.tables is None or self.allowed is None:
            raise UserError(f"{type(self).__name__} has not been trained: nothing to save")
        return {"tables": self.tables, "allowed": self.allowed}


def kernel_episodes(
    piece: Callable[..., tuple[int, int]],
    episodes: int,
    progress: bool | None,
    label: str,
    rs: Streams,
) -> TrainResult:
    """Every kernel learner's run, written once: ``episodes`` episodes in chunks (a bar
    when long) through ``piece(lo, steps, log, env_st, agent_st)``, which trains the
    chunk from episode ``lo`` into ``log`` (its slice of the episode log), ``steps``
    real steps having been taken so far, on the streams' kernel states, and returns
    (its steps, its episodes). The kernel is loaded first, outside the timing
    (an empty chunk), and the states are handed back to ``rs``'s Generators.

    Parameters
    ----------
    piece : callable
    episodes : int
    progress : bool or None
    label : str
        The bar's.
    rs : Streams

    Returns
    -------
    TrainResult
        The episodes the pieces ran (fewer where a step budget ran out).

    Examples
    --------
    >>> from qlearn.seeding import streams
    >>> def piece(lo, steps, log, env_st, agent_st):   # every episode: 2 steps, return 1
    ...     log.returns[:], log.lengths[:] = 1.0, 2
    ...     return 2 * len(log.returns), len(log.returns)
    >>> r = kernel_episodes(piece, 3, False, "demo", streams(0))
    >>> r.episodes, r.steps, r.returns.tolist()
    (3, 6, [1.0, 1.0, 1.0])
    """
    log = episode_log(episodes)
    env_st, agent_st = pcg_state(rs.env_rng), pcg_state(rs.agent_rng)
    steps, done = 0, 0

    def run(lo: int, hi: int) -> None:
        nonlocal steps, done
        ran, n = piece(lo, steps, log_slice(log, lo, hi), env_st, agent_st)
        steps, done = steps + ran, done + n

    run(0, 0)  # loads the compiled kernel from numba's cache outside the timing
    t0 = time.perf_counter()
    run_in_chunks(run, episodes, progress, label)
    seconds = time.perf_counter() - t0
    set_pcg_state(rs.env_rng, env_st)
    set_pcg_state(rs.agent_rng, agent_st)
    return TrainResult(
        done, steps, seconds, rs.seed, log.returns[:done], log.lengths[:done],
        log.penalties[:done],
    )  # fmt: skip


def check_fit_args(episodes: int, first_episode: int) -> int:
    """``fit``'s checks of its counts: a UserError naming a bad one; the episodes.

    Parameters
    ----------
    episodes : int
    first_episode : int

    Returns
    -------
    int
        The episodes.

    Raises
    ------
    UserError
        Not a whole number in range, or a log too large for the machine.

    Examples
    --------
    >>> check_fit_args(10, 0)
    10
    """
    episodes = positive_int("episodes", episodes)
    if not is_integer(first_episode) or first_episode < 0:
        raise UserError(f"first_episode must be a whole number >= 0, got {first_episode!r}")
    affordable(32.0 * episodes, f"a log of {episodes:,} episodes")
    return episodes


def check_trainable(mdp: FiniteMDP, gamma: float) -> None:
    """A UserError where no episode kernel can train on ``mdp`` (every ``learn_model``'s
    checks): episodes that never end (no time limit, no reachable end), or rewards
    this large carrying Q past the range of a float: |Q| <= max |r| / (1 - gamma), or
    max |r| * max_steps when gamma is 1.

    Parameters
    ----------
    mdp : FiniteMDP
    gamma : float

    Raises
    ------
    UserError
        Endless episodes, or values past the range of a float.

    Examples
    --------
    >>> from qlearn.envs.mazes import maze_mdp
    >>> check_trainable(maze_mdp(), 0.95)
    """
    if mdp.max_steps is None:
        if not mdp.episodes_end():
            raise UserError("episodes of this MDP never end: give it max_steps")
        endless = mdp.endless_states()
        if len(endless):
            raise UserError(
                f"an episode can reach state {mdp.state_name(int(endless[0]))} and never end "
                f"from there ({len(endless):,} such states, no time limit): make an end "
                "reachable from every state, or give the model max_steps"
            )
    r_max = mdp.live_reward_bound
    horizon = 1.0 / (1.0 - gamma) if gamma < 1.0 else float(mdp.max_steps or 1)
    with np.errstate(over="ignore"):
        bound = r_max * horizon
    if not bound < 1e300:
        raise UserError(
            f"rewards up to {r_max:g} with gamma {gamma} give values past the range of a "
            "float: scale the rewards down"
        )


class TrainingRun:
    """One fit in pieces: each ``run(episodes)`` continues the table, the alpha and
    epsilon schedules and the random streams where the last stopped, so pieces of
    n1, n2, ... episodes end exactly as one ``fit`` of n1 + n2 + ... would, bit for
    bit (what a page that watches learning, or a caller that checks on the way,
    needs). The problem must be a model (a FiniteMDP, or an env with a P table).

    Parameters
    ----------
    agent : TabularAgent
        The agent to train (its table is started anew).
    env : FiniteMDP, gymnasium.Env or str
        A model (or an env with a P table).
    seed : int or None
        As ``fit``'s.

    Examples
    --------
    >>> whole, pieces = QLearning(), QLearning()
    >>> _ = whole.fit("taxi", episodes=3_000, seed=5)
    >>> run = TrainingRun(pieces, "taxi", seed=5)
    >>> _ = run.run(1_000), run.run(2_000)
    >>> bool((whole.q == pieces.q).all()), run.done
    (True, 3000)
    """

    def __init__(self, agent: TabularAgent, env: Any, *, seed: int | None = None) -> None:
        problem = as_problem(env)
        if not isinstance(problem, FiniteMDP):
            raise UserError("a training run in pieces needs a model (a FiniteMDP or a P table)")
        self.agent, self.problem, self.streams = agent, problem, streams(seed)
        agent.setup_tables(problem.n_states, problem.n_actions, problem.allowed, False)
        agent.env_id, agent.env_kwargs = problem.env_id, dict(problem.env_kwargs)
        agent.seed = self.streams.seed
        self.done = 0  # episodes run so far
        self._episode: tuple[int, int, int] | None = None  # step's (s, a, t) mid-episode
        self._learner: StepLearner | None = None  # step's, while no piece runs between

    def run(self, episodes: int) -> TrainResult:
        """Train ``episodes`` more episodes (the piece's own TrainResult). An episode
        that ``step`` began is finished first, update by update, and counts as one.

        Parameters
        ----------
        episodes : int
            Episodes more.

        Returns
        -------
        TrainResult
            This piece's.

        Examples
        --------
        >>> run = TrainingRun(QLearning(), "taxi", seed=0)
        >>> run.run(100).episodes, run.done
        (100, 100)
        """
        episodes = positive_int("episodes", episodes)
        finished: list[Update] = []
        while self._episode is not None:
            finished.append(self.step())
        rest = episodes - (1 if finished else 0)
        self._learner = None  # the kernel changes the table its cache describes
        if rest == 0:
            G = float(sum(u.r for u in finished))
            pen = sum(u.r <= self.agent.config.penalty_threshold for u in finished)
            lengths = np.array([len(finished)])
            return TrainResult(
                1, len(finished), 0.0, self.streams.seed, np.array([G]), lengths, np.array([pen])
            )
        result = self.agent.learn_model(self.problem, rest, self.streams, False, self.done)
        self.done += rest
        return result

    @property
    def midway(self) -> bool:
        """Whether single updates have begun an episode that is not over."""
        return self._episode is not None

    def step(self) -> Update:
        """One TD update, as the kernel would make it (its own compiled step, the same
        draws from the same streams): an episode begun here and finished by ``run`` or
        by more steps gives the table one fit gives.

        Returns
        -------
        Update
            The transition learned from and the episodes finished so far.

        Examples
        --------
        >>> run = TrainingRun(QLearning(), "FrozenLake-v1", seed=0)
        >>> u = run.step()
        >>> u.s, u.episodes
        (0, 0)
        """
        agent, mdp, rs = self.agent, self.problem, self.streams
        assert agent.tables is not None and agent.allowed is not None
        c = agent.config
        alpha = as_schedule(c.alpha).at(self.done)
        epsilon = as_schedule(c.epsilon).at(self.done)
        if self._learner is None:  # after a piece of the kernel: its table and stream
            self._learner = agent.step_learner(rs.agent_rng)
        learner = self._learner
        env_st = pcg_state(rs.env_rng)
        if self._episode is None:  # the kernel's reset: one draw on the start's cdf
            s = int(reset_step(mdp.flat, env_st))
            learner.begin(s)
            self._episode = (s, learner.act(s, epsilon), 0)
        s, a, t = self._episode
        s_next, r, terminated = env_step(mdp.flat, s, a, env_st)
        s_next, r, terminated, t = int(s_next), float(r), bool(terminated), t + 1
        set_pcg_state(rs.env_rng, env_st)
        truncated = mdp.max_steps is not None and t >= mdp.max_steps
        a_next = learner.learn(
            s, a, r, s_next, terminated, alpha=alpha, epsilon=epsilon, ended=terminated or truncated
        )
        if terminated or truncated:
            self._episode = None
            self.done += 1
        else:
            a2 = a_next if learner.picks_next else learner.act(s_next, epsilon)
            self._episode = (s_next, a2, t)
        learner.close()  # the stream back in its Generator: a piece may come next
        return Update(s, a, r, s_next, terminated, truncated, self.done)


class Update(NamedTuple):
    """What one ``TrainingRun.step`` did: the transition it learned from, and the
    episodes finished so far."""

    s: int
    a: int
    r: float
    s_next: int
    terminated: bool
    truncated: bool
    episodes: int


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

    Parameters
    ----------
    agents : sequence of TabularAgent
        One agent a run.
    env : FiniteMDP, gymnasium.Env or str
        A model (or an env with a P table).
    episodes : int
        Each run's episodes.
    seeds : sequence of int
        One seed a run.
    workers : int, optional
        Threads (default: every core).

    Returns
    -------
    list of TrainResult
        In the agents' order.

    Raises
    ------
    UserError
        As many seeds as agents are needed, and a model.

    Examples
    --------
    >>> agents = [QLearning(alpha=a) for a in (0.1, 0.5)]
    >>> results = fit_many(agents, "taxi", episodes=2_000, seeds=[0, 1])
    >>> len(results), agents[1].q.shape
    (2, (500, 6))
    """
    if len(agents) != len(seeds):
        raise UserError(f"{len(agents)} agents but {len(seeds)} seeds")
    problem = as_problem(env)
    if not isinstance(problem, FiniteMDP):
        raise UserError("fit_many needs a FiniteMDP (or an env with a P table)")
    n = workers or os.cpu_count() or 1

    def one(i: int) -> TrainResult:
        return agents[i].fit(problem, episodes=episodes, seed=seeds[i], progress=False)

    if n == 1:
        return [one(i) for i in range(len(agents))]
    with ThreadPoolExecutor(max_workers=n) as pool:
        return list(pool.map(one, range(len(agents))))


class QLearning(TabularAgent):
    """Q-learning (Watkins): target r + gamma max_a' Q(s', a').

    Parameters
    ----------
    config : TabularConfig, optional
        The hyperparameters, or give them as keywords.
    **hyperparameters
        TabularConfig's fields.

    Examples
    --------
    >>> agent = QLearning(alpha=0.1, gamma=0.6, epsilon=0.1)
    >>> _ = agent.fit("FrozenLake-v1", episodes=2_000, seed=0)
    >>> agent.act(0) in range(4)
    True
    """

    rule = Rule.Q_LEARNING
    algorithm = SPECS[rule].name


class Sarsa(TabularAgent):
    """SARSA: on-policy, target r + gamma Q(s', a') with a' the action taken next.

    Parameters
    ----------
    config : TabularConfig, optional
        The hyperparameters, or give them as keywords.
    **hyperparameters
        TabularConfig's fields.

    Examples
    --------
    >>> agent = Sarsa(epsilon=0.2)
    >>> agent.fit("taxi", episodes=1_000, seed=0).episodes
    1000
    """

    rule = Rule.SARSA
    algorithm = SPECS[rule].name


class ExpectedSarsa(TabularAgent):
    """Expected SARSA: target r + gamma sum_a' pi(a'|s') Q(s', a') under epsilon-greedy.

    Parameters
    ----------
    config : TabularConfig, optional
        The hyperparameters, or give them as keywords.
    **hyperparameters
        TabularConfig's fields.

    Examples
    --------
    >>> ExpectedSarsa().fit("FrozenLake-v1", episodes=500, seed=0).steps > 0
    True
    """

    rule = Rule.EXPECTED_SARSA
    algorithm = SPECS[rule].name


class DoubleQLearning(TabularAgent):
    """Double Q-learning (van Hasselt): two tables, each evaluated by the other.

    Parameters
    ----------
    config : TabularConfig, optional
        The hyperparameters, or give them as keywords.
    **hyperparameters
        TabularConfig's fields.

    Examples
    --------
    >>> agent = DoubleQLearning()
    >>> _ = agent.fit("taxi", episodes=500, seed=0)
    >>> agent.tables.shape, agent.q.shape
    ((2, 500, 6), (500, 6))
    """

    rule = Rule.DOUBLE_Q
    algorithm = SPECS[rule].name
    n_tables = SPECS[rule].tables


# The one-step TD rules, by name (the kernels' rules; every surface offers the
# learners of agents/registry.py, these among them).
ALGORITHMS: dict[str, type[TabularAgent]] = {
    k.algorithm: k for k in (QLearning, Sarsa, ExpectedSarsa, DoubleQLearning)
}
for _cls in ALGORITHMS.values():
    declare_learner(
        _cls.algorithm,
        "one-step",
        f"{__name__}:{_cls.__name__}",
        "qlearn.agents.config:TabularConfig",
    )


if TYPE_CHECKING:  # mypy checks the contract: every tabular agent is a TableAgent

    def _contract(agent: TabularAgent) -> TableAgent:
        return agent
