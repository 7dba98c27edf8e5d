"""Dyna agents (Sutton and Barto, 2nd edition, chapter 8): DynaQ, DynaQPlus and
PrioritizedSweeping. Each learns Q from real steps, a model of what it has seen,
and makes ``planning_steps`` more updates from that model after every real step
(``kernels.dyna`` has the algorithms). They share the tabular agents' verbs (fit,
act, evaluate, save, load, q, policy) and add ``model``: what they learned of the
world, as a FiniteMDP that qlearn's planners solve.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from qlearn.agents.config import TabularConfig, TrainResult, document_fields
from qlearn.agents.loop import StepLearner
from qlearn.agents.registry import declare_learner
from qlearn.agents.tabular import (
    TabularAgent,
    check_trainable,
    kernel_episodes,
)
from qlearn.envs.adapters import as_problem
from qlearn.envs.mazes import moving_walls
from qlearn.errors import ModelFileError, UserError, affordable, is_real
from qlearn.evaluate import EvalReport, Optimality, optimality
from qlearn.kernels.codes import NO_LIMIT, Rule
from qlearn.kernels.dyna import (
    DYNA,
    N_EDGES,
    NOW,
    OUTCOMES_FULL,
    RECORDED,
    UPDATES,
    DynaLearner,
    DynaParams,
    DynaRates,
    LearnedModel,
    Planner,
    dyna_step,
    grown,
    learned_model,
)
from qlearn.kernels.engine import Layout, LearnerUnits, flat_world, kernel_for
from qlearn.kernels.model import NO_STEPS
from qlearn.mdp import FiniteMDP
from qlearn.planning import value_iteration
from qlearn.schedules import as_schedule
from qlearn.seeding import Streams

MODELS = ("counts", "last")
MAX_PLANNING_STEPS = 10_000  # (the book plans 5 to 50; a step of 10,000 takes about 0.2 ms)


@document_fields
@dataclass(frozen=True)
class DynaConfig(TabularConfig):
    """Hyperparameters of a Dyna agent: a tabular agent's and the planner's (the
    field docs are the CLI's help).

    Examples
    --------
    >>> DynaConfig(planning_steps=50).planning_steps
    50
    """

    planning_steps: int = field(
        default=5,
        metadata={"help": "n, the model's updates after each real step (0 to 10,000)"},
    )
    kappa: float = field(
        default=1e-3,
        metadata={
            "help": "Dyna-Q+'s bonus: plans with r + kappa sqrt(tau), tau the steps since "
            "(s, a) was last tried (dyna-q-plus only; 0 or more)"
        },
    )
    theta: float = field(
        default=1e-4,
        metadata={
            "help": "prioritized sweeping queues (s, a) where its |TD error| exceeds theta "
            "(prioritized-sweeping only; 0 or more)"
        },
    )
    model: str = field(
        default="counts",
        metadata={
            "help": "the learned model: counts (each (s, a)'s outcomes, by how often "
            "seen) or last (its latest outcome only: the book's, for a deterministic "
            "world that may change)",
            "choices": MODELS,
        },
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        n = self.planning_steps
        if (
            isinstance(n, bool)
            or not isinstance(n, (int, np.integer))
            or not 0 <= n <= MAX_PLANNING_STEPS
        ):
            raise UserError(
                f"planning_steps must be a whole number in 0..{MAX_PLANNING_STEPS:,}, got {n!r}"
            )
        for name in ("kappa", "theta"):
            v = getattr(self, name)
            if not is_real(v):
                raise UserError(f"{name} must be a number >= 0, got {v!r}")
            if not (math.isfinite(v) and v >= 0):
                raise UserError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.model not in MODELS:
            raise UserError(f"model must be one of {', '.join(MODELS)}, got {self.model!r}")


# The fields only one Dyna learner reads (the others refuse a value other than the default).
OWN_FIELDS = {"kappa": "dyna-q-plus", "theta": "prioritized-sweeping"}
DEFAULTS = {f.name: f.default for f in dataclasses.fields(DynaConfig)}


class DynaAgent(TabularAgent):
    """The shared machinery; use DynaQ, DynaQPlus or PrioritizedSweeping.

    Parameters
    ----------
    config : DynaConfig, optional
        The hyperparameters, or give them as keywords.
    **hyperparameters
        DynaConfig's fields.

    Attributes
    ----------
    learned : LearnedModel or None
        The model in the kernels' arrays (``model`` is the same as a FiniteMDP).

    Examples
    --------
    >>> agent = DynaQ(planning_steps=5, alpha=0.1, gamma=0.95)
    >>> result = agent.fit("dynamaze", episodes=20, seed=0)
    >>> int(result.lengths[-1]) < int(result.lengths[0])
    True
    """

    planner: ClassVar[Planner]
    counts_steps: ClassVar[bool] = True  # the book's Figures 8.4 and 8.5 count real steps
    rule = Rule.Q_LEARNING
    config_class = DynaConfig
    config: DynaConfig

    def __init__(self, config: DynaConfig | None = None, **hyperparameters: Any) -> None:
        super().__init__(config, **hyperparameters)
        for name, owner in OWN_FIELDS.items():  # a field another learner reads is refused
            if owner != self.algorithm and getattr(self.config, name) != DEFAULTS[name]:
                raise UserError(
                    f"{name} is for {owner} only; {type(self).__name__} has no use for it"
                )
        self.learned: LearnedModel | None = None
        self.max_steps: int | None = None

    def __repr__(self) -> str:
        c = self.config
        return (
            f"{type(self).__name__}(planning_steps={c.planning_steps}, alpha={c.alpha!r}, "
            f"gamma={c.gamma}, epsilon={c.epsilon!r})"
        )

    @property
    def updates(self) -> int:
        """The Q updates made so far, real and planned (prioritized sweeping makes
        none from the real step itself).

        Examples
        --------
        >>> agent = DynaQ(planning_steps=5)
        >>> result = agent.fit("dynamaze", episodes=3, seed=0)
        >>> agent.updates == 6 * result.steps
        True
        """
        return 0 if self.learned is None else int(self.learned.counters[UPDATES])

    def params(self) -> DynaParams:
        """The settings as the kernels take them.

        Returns
        -------
        DynaParams

        Examples
        --------
        >>> DynaQ(planning_steps=7).params().planning_steps
        7
        """
        c = self.config
        return DynaParams(
            int(self.planner),
            int(c.planning_steps),
            float(c.kappa),
            float(c.theta),
            c.model == "last",
            c.signed_gamma,
            float(c.penalty_threshold),
        )

    # -------------------------------------------------------------------- fit
    def setup_tables(self, S: int, A: int, allowed: NDArray[np.bool_], warm_start: bool) -> None:
        """As TabularAgent's; the learned model is started anew too unless ``warm_start``.

        Parameters
        ----------
        S, A : int
        allowed : ndarray of bool, shape (S, A)
        warm_start : bool

        Examples
        --------
        >>> agent = DynaQ()
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> agent.learned is None
        True
        """
        super().setup_tables(S, A, allowed, warm_start)
        if not warm_start:
            self.learned = None

    def reserve_model(self, S: int, A: int, K: int) -> LearnedModel:
        """The learned model, made for S states x A actions where there is none (or one
        of another shape), and grown to hold K more outcomes an (s, a) than it has, and
        as many more predecessor links as they may need: what a kernel run on a model
        of K outcomes can add, so it never runs out of room.

        Parameters
        ----------
        S, A, K : int

        Returns
        -------
        LearnedModel

        Examples
        --------
        >>> DynaQ().reserve_model(3, 2, 2).counts.shape
        (6, 2)
        """
        m = self.learned
        if m is None or m.seen.shape[0] != S or m.actions.shape[1] != A:
            affordable(
                (8 * 4 * K + 8 * 8) * S * A, f"a learned model of {S:,} states x {A} actions"
            )
            m = learned_model(S, A, K)
        while m.counts.shape[1] < K + int(m.n_outcomes.max(initial=0)):
            m = grown(m, True)
        while m.pred_sa.shape[0] < S * A * K + int(m.counters[N_EDGES]):
            m = grown(m, False)
        self.learned = m
        return m

    def learner_units(self) -> tuple[LearnerUnits, Any]:
        """Dyna's units in the episode engine (``kernels.dyna.DYNA``) and their arrays:
        the parameters, the learned model (reserved where there is none), the table
        and a greedy cache (``TabularAgent.learner_units``).

        Returns
        -------
        tuple of (LearnerUnits, DynaLearner)

        Examples
        --------
        >>> agent = DynaQ(planning_steps=5)
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> units, arrays = agent.learner_units()
        >>> units.budgeted, arrays.params.planning_steps
        (True, 5)
        """
        assert self.tables is not None and self.allowed is not None
        _, S, A = self.tables.shape
        m = self.learned if self.learned is not None else self.reserve_model(S, A, 1)
        Q, cache = self._table_arrays()
        c = self.config
        rates = DynaRates(as_schedule(c.alpha).args, as_schedule(c.epsilon).args,
                          float(c.penalty_threshold))  # fmt: skip
        return DYNA, DynaLearner(rates, self.params(), m, Q, cache, self.allowed.reshape(-1))

    def step_learner(self, agent_rng: np.random.Generator) -> StepLearner:
        """A ``ModelLearner``: the Dyna update one real step at a time.

        Parameters
        ----------
        agent_rng : numpy.random.Generator

        Returns
        -------
        StepLearner

        Examples
        --------
        >>> agent = DynaQ()
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> type(agent.step_learner(np.random.default_rng(0))).__name__
        'ModelLearner'
        """
        return ModelLearner(self, agent_rng)

    def setup_live(self, env: Any, warm_start: bool) -> None:
        """``TabularAgent.setup_live``, and the episode's time limit, which the learned
        model keeps (the env's spec's, where it says one).

        Parameters
        ----------
        env : gymnasium.Env
        warm_start : bool

        Examples
        --------
        >>> import gymnasium as gym
        >>> agent = DynaQ()
        >>> agent.setup_live(gym.make("FrozenLake-v1"), False)
        >>> agent.max_steps
        100
        """
        super().setup_live(env, warm_start)
        self.max_steps = env.spec.max_episode_steps if env.spec is not None else None

    def learn_model(
        self,
        mdp: FiniteMDP,
        episodes: int,
        rs: Streams,
        progress: bool | None,
        first: int = 0,
        layout: Any = None,
        *,
        after: FiniteMDP | None = None,
        change_in: int = NO_LIMIT,
        steps: int = NO_LIMIT,
    ) -> TrainResult:
        """``fit``'s training on a model, from the streams ``rs``, after ``setup_tables``
        (``TrainingRun`` calls it so, piece by piece). ``after``: the model from
        ``change_in`` real steps on (a maze whose wall moves); ``steps``: the most real
        steps.

        Parameters
        ----------
        mdp : FiniteMDP
        episodes : int
        rs : Streams
        progress : bool or None
        first : int, default 0
        layout : None
            Dyna reads the model's own arrays (no other layout).
        after : FiniteMDP, optional
        change_in : int
        steps : int

        Returns
        -------
        TrainResult

        Examples
        --------
        >>> from qlearn.seeding import streams
        >>> from qlearn.envs.mazes import maze_mdp
        >>> mdp, agent = maze_mdp(), PrioritizedSweeping()
        >>> agent.setup_tables(mdp.n_states, mdp.n_actions, mdp.allowed, False)
        >>> agent.learn_model(mdp, 5, streams(0), False).episodes
        5
        """
        _check_trainable(mdp, layout, self.config.gamma)
        after = mdp if after is None else after
        assert self.tables is not None and self.allowed is not None
        S, A = mdp.n_states, mdp.n_actions
        K = mdp.n_outcomes + (after.n_outcomes if after is not mdp else 0)
        m = self.reserve_model(S, A, K)
        self.max_steps = mdp.max_steps
        mask = self.allowed.reshape(-1)
        worlds = (mdp.flat._replace(allowed=mask), after.flat._replace(allowed=mask))
        change_at = NO_LIMIT if change_in == NO_LIMIT else int(m.counters[NOW]) + change_in
        units, L = self.learner_units()
        train = kernel_for(flat_world(Layout(switch=True)), units, L.rates)

        def piece(lo: int, total: int, log: Any, env_st: Any, agent_st: Any) -> tuple[int, int]:
            # the world switches on the model's clock: the steps from now until then
            now = int(m.counters[NOW])
            W = (*worlds, NO_LIMIT if change_at == NO_LIMIT else max(0, change_at - now), NO_STEPS)
            ran, n = train(W, L, first + lo, env_st, agent_st, log, steps - total)
            return int(ran), int(n)

        label = f"{self.algorithm} on {mdp.env_id or 'MDP'}"
        return kernel_episodes(piece, episodes, progress, label, rs)

    # ------------------------------------------------------------ the model
    def _learned(self) -> LearnedModel:
        if self.learned is None or int(self.learned.counters[NOW]) == 0:
            raise UserError(f"{type(self).__name__} has learned no model yet: call fit() first")
        return self.learned

    @property
    def model_states(self) -> NDArray[np.int64]:
        """The env's states the learned model holds, in its order: those acted from,
        those seen reached, and the starts.

        Examples
        --------
        >>> agent = DynaQ()
        >>> _ = agent.fit("dynamaze", episodes=5, seed=0)
        >>> bool(np.isin(18, agent.model_states))   # the start
        True
        """
        m = self._learned()
        n_seen = int(m.counters[0])
        tried = m.counts > 0
        return np.union1d(
            np.union1d(m.seen[:n_seen], m.next_state[tried]), np.flatnonzero(m.starts)
        ).astype(np.int64)

    @property
    def model(self) -> FiniteMDP:
        """What the agent learned of its world, as a FiniteMDP over ``model_states``
        (state i of the model is env state ``model_states[i]``, and its name): each
        tried (s, a) with its outcomes at the frequencies seen; an untried action is
        not allowed; a state never acted from ends the episode whatever is done
        there (nothing is known of it); the start as often as seen.

        Examples
        --------
        >>> import qlearn
        >>> agent = DynaQ(planning_steps=5)
        >>> _ = agent.fit("dynamaze", episodes=10, seed=0)
        >>> plan = qlearn.value_iteration(agent.model, 0.95)
        >>> plan.policy.shape == (len(agent.model_states),)
        True
        """
        m = self._learned()
        states = self.model_states
        S, A = m.seen.shape[0], m.actions.shape[1]
        n = len(states)
        index = np.full(S, -1, np.int64)
        index[states] = np.arange(n)
        sa = np.flatnonzero(m.n_outcomes > 0)
        K = max(1, int(m.n_outcomes.max()))
        row, a = index[sa // A], sa % A
        counts = m.counts[sa, :K]
        seen = counts > 0
        prob = np.zeros((n, A, K))
        prob[:, :, 0] = 1.0  # disallowed and unknown rows: one outcome, staying put
        next_state = np.broadcast_to(np.arange(n)[:, None, None], (n, A, K)).copy()
        reward = np.zeros((n, A, K))
        terminated = np.zeros((n, A, K), bool)
        allowed = np.zeros((n, A), bool)
        prob[row, a] = counts / counts.sum(axis=1, keepdims=True)
        next_state[row, a] = np.where(seen, index[m.next_state[sa, :K]], row[:, None])
        reward[row, a] = np.where(seen, m.reward[sa, :K], 0.0)
        terminated[row, a] = seen & m.terminated[sa, :K]
        allowed[row, a] = True
        unknown = ~allowed.any(axis=1)
        allowed[unknown] = True
        terminated[unknown, :, 0] = True
        starts = m.starts[states].astype(np.float64)
        return FiniteMDP(
            prob=prob,
            next_state=next_state,
            reward=reward,
            terminated=terminated,
            allowed=allowed,
            initial=starts / starts.sum(),
            max_steps=self.max_steps,
            state_names=tuple(str(s) for s in states),
        )

    def model_policy(self) -> NDArray[np.int64]:
        """The learned model's optimal policy (value iteration at the agent's gamma)
        in the env's states: where the agent acted, the model's optimal action; in
        the states it never acted from, its greedy one.

        Returns
        -------
        ndarray of int64, shape (S,)

        Examples
        --------
        >>> agent = DynaQ(planning_steps=5)
        >>> _ = agent.fit("dynamaze", episodes=10, seed=0)
        >>> agent.model_policy().shape
        (54,)
        """
        m = self._learned()
        states = self.model_states
        plan = value_iteration(self.model, self.config.gamma, progress=False)
        pi = self.policy().copy()
        acted = m.seen[: int(m.counters[0])]
        pi[acted] = plan.policy[np.searchsorted(states, acted)]
        return pi

    def model_optimality(self, mdp: FiniteMDP) -> Optimality:
        """The certificate (``qlearn.optimality``) of the learned model's optimal policy
        on the true model ``mdp``: how far planning on what it learned is from the
        true optimum.

        Parameters
        ----------
        mdp : FiniteMDP
            The true model.

        Returns
        -------
        Optimality

        Examples
        --------
        >>> from qlearn.envs.mazes import maze_mdp
        >>> agent = DynaQ(planning_steps=50, gamma=0.95)
        >>> _ = agent.fit(maze_mdp(), episodes=30, seed=0)
        >>> agent.model_optimality(maze_mdp()).gap
        0.0
        """
        return optimality(mdp, self.model_policy(), gamma=self.config.gamma)

    def evaluate(self, env: Any, *, episodes: int = 100, seed: int | None = 0) -> EvalReport:
        """As TabularAgent's, and on a model (or a maze, on the walls in force) the
        learned model's certificate beside the agent's own (``model_optimality``).

        Parameters
        ----------
        env : FiniteMDP, gymnasium.Env or str
        episodes : int, default 100
        seed : int or None, default 0

        Returns
        -------
        EvalReport

        Examples
        --------
        >>> agent = DynaQ(planning_steps=50, gamma=0.95)
        >>> _ = agent.fit("dynamaze", episodes=30, seed=0)
        >>> agent.evaluate("dynamaze", episodes=5).model_optimality.gap
        0.0
        """
        problem: Any = as_problem(env)
        world = moving_walls(problem)
        truth: Any = problem if world is None else problem.unwrapped.model
        report = super().evaluate(truth, episodes=episodes, seed=seed)
        if isinstance(truth, FiniteMDP) and truth.n_states == self.q.shape[0]:
            report = dataclasses.replace(report, model_optimality=self.model_optimality(truth))
        return report

    # ------------------------------------------------------------- save, load
    def arrays_to_save(self) -> dict[str, Any]:
        """The tables, the mask and the learned model's arrays (``model_`` + each name).

        Returns
        -------
        dict of str to ndarray

        Examples
        --------
        >>> agent = DynaQ()
        >>> _ = agent.fit("dynamaze", episodes=2, seed=0)
        >>> "model_counts" in agent.arrays_to_save()
        True
        """
        arrays = super().arrays_to_save()
        if self.learned is not None:
            arrays.update({f"model_{k}": v for k, v in self.learned._asdict().items()})
            arrays["max_steps"] = np.array([self.max_steps or 0], np.int64)
        return arrays

    def load_more(self, path: str | os.PathLike[str], arrays: dict[str, Any]) -> None:
        """The learned model from a file ``save`` wrote, checked before any kernel reads
        it (shapes, and every index in range).

        Parameters
        ----------
        path : str or PathLike
        arrays : dict of str to ndarray

        Raises
        ------
        ModelFileError
            A model whose arrays do not fit together.

        Examples
        --------
        >>> import os, tempfile
        >>> path = os.path.join(tempfile.mkdtemp(), "dyna.npz")
        >>> agent = DynaQ()
        >>> _ = agent.fit("dynamaze", episodes=3, seed=0)
        >>> agent.save(path)
        >>> back = TabularAgent.load(path)
        >>> bool((back.model.prob == agent.model.prob).all())
        True
        """
        names = LearnedModel._fields
        if not any(f"model_{k}" in arrays for k in names):
            return
        assert self.tables is not None
        try:
            m = LearnedModel(*(np.array(arrays[f"model_{k}"]) for k in names))
            steps = int(np.asarray(arrays["max_steps"]).reshape(-1)[0])
        except (KeyError, IndexError, TypeError, ValueError) as e:
            raise ModelFileError(f"{path}: corrupt learned model ({e})") from None
        problem = _model_problem(m, *self.tables.shape[1:])
        if problem:
            raise ModelFileError(f"{path}: corrupt learned model ({problem})")
        self.learned, self.max_steps = m, steps or None


def _check_trainable(mdp: FiniteMDP, layout: Any, gamma: float) -> None:
    """A UserError where the kernel cannot train on ``mdp`` (``learn_model``'s checks)."""
    if layout is not None:
        raise UserError("a Dyna agent reads the model's own arrays: no other layout")
    check_trainable(mdp, gamma)


def _model_problem(m: LearnedModel, S: int, A: int) -> str | None:
    """What is wrong with a learned model read from a file for S states x A actions."""
    SA = S * A
    want = {
        "next_state": (np.int64, 2), "reward": (np.float64, 2), "terminated": (np.bool_, 2),
        "counts": (np.int64, 2), "n_outcomes": (np.int64, 1), "last_tried": (np.int64, 1),
        "listed": (np.bool_, 1), "seen": (np.int64, 1), "seen_at": (np.int64, 1),
        "actions": (np.int64, 2), "n_listed": (np.int64, 1), "starts": (np.int64, 1),
        "pred_head": (np.int64, 1), "pred_next": (np.int64, 1), "pred_sa": (np.int64, 1),
        "heap": (np.int64, 1), "heap_pos": (np.int64, 1), "priority": (np.float64, 1),
        "pushed": (np.int64, 1), "counters": (np.int64, 1),
    }  # fmt: skip
    for name, (dtype, ndim) in want.items():
        a = getattr(m, name)
        if a.dtype != dtype or a.ndim != ndim:
            return f"{name} is {a.dtype} of {a.ndim} dimensions"
    K, E = m.counts.shape[1], len(m.pred_sa)
    shapes = [  # (a list: two of the shapes may be equal)
        ((SA, K), ("next_state", "reward", "terminated", "counts")),
        ((SA,), ("n_outcomes", "last_tried", "listed", "heap", "heap_pos", "priority", "pushed")),
        ((S,), ("seen", "seen_at", "n_listed", "starts", "pred_head")),
        ((S, A), ("actions",)),
        ((E,), ("pred_next", "pred_sa")),
        ((6,), ("counters",)),
    ]
    for shape, names in shapes:
        for name in names:
            if getattr(m, name).shape != shape:
                return f"{name} has shape {getattr(m, name).shape}, not {shape}"
    n_seen, n_edges, heap_size = (int(x) for x in m.counters[:3])
    checks = {
        "counters": bool((m.counters >= 0).all()) and n_seen <= S and n_edges <= E
        and heap_size <= SA,
        "n_outcomes": bool(((m.n_outcomes >= 0) & (m.n_outcomes <= K)).all()),
        "counts": bool((m.counts >= 0).all()),
        "next_state": bool(((m.next_state >= 0) & (m.next_state < S)).all()),
        "reward": bool(np.isfinite(m.reward).all()),
        "seen": bool(((m.seen[:n_seen] >= 0) & (m.seen[:n_seen] < S)).all()),
        "seen_at": bool(((m.seen_at >= -1) & (m.seen_at < S)).all()),
        "n_listed": bool(((m.n_listed >= 0) & (m.n_listed <= A)).all()),
        "actions": bool(((m.actions >= 0) & (m.actions < A)).all()),
        "starts": bool((m.starts >= 0).all()),
        "pred_head": bool(((m.pred_head >= -1) & (m.pred_head < E)).all()),
        "pred_next": bool(((m.pred_next >= -1) & (m.pred_next < E)).all()),
        "pred_sa": bool(((m.pred_sa >= 0) & (m.pred_sa < max(SA, 1))).all()),
        "heap": bool(((m.heap >= 0) & (m.heap < max(SA, 1))).all()),
        "heap_pos": bool(((m.heap_pos >= -1) & (m.heap_pos < SA)).all()),
        "priority": bool(np.isfinite(m.priority).all()),
    }  # fmt: skip
    bad = [k for k, ok in checks.items() if not ok]
    return f"{bad[0]} out of range" if bad else _model_inconsistency(m, heap_size, n_seen)


def _model_inconsistency(m: LearnedModel, heap_size: int, n_seen: int) -> str | None:
    """What would send a kernel astray in arrays whose every value is in range: a
    predecessor list that loops, a queue whose positions disagree, an outcome counted
    0 times, a seen state with nothing to plan."""
    links = np.concatenate([m.pred_head, m.pred_next])
    if (np.bincount(links[links >= 0], minlength=len(m.pred_sa)) > 1).any():
        return "a predecessor list loops"
    queued = m.heap[:heap_size]
    if (m.heap_pos[queued] != np.arange(heap_size)).any() or int(
        (m.heap_pos >= 0).sum()
    ) != heap_size:
        return "the queue's positions disagree"
    slots = np.arange(m.counts.shape[1]) < m.n_outcomes[:, None]
    if (m.counts[slots] < 1).any():
        return "an outcome is counted 0 times"
    seen = m.seen[:n_seen]
    if (
        len(np.unique(seen)) != n_seen
        or (m.seen_at[seen] != np.arange(n_seen)).any()
        or int((m.seen_at >= 0).sum()) != n_seen
    ):
        return "the seen states disagree"
    if (m.n_listed[seen] < 1).any():
        return "a seen state has no action to plan"
    S, A = m.actions.shape
    unseen = np.ones(S, bool)
    unseen[seen] = False
    if (m.listed.reshape(S, A).sum(axis=1) != m.n_listed).any() or (m.n_listed[unseen] > 0).any():
        return "the listed actions disagree"
    return None


class ModelLearner(StepLearner):
    """A Dyna agent's step in the plain-Python loop: its engine units (the choice, an
    episode's start counted) and, after each real step, ``kernels.dyna.dyna_step``,
    the kernel's own update (the model, the direct update, the planning), growing the
    model's arrays where an env shows more outcomes than they hold.

    Parameters
    ----------
    agent : DynaAgent
        Its tables and model are updated in place.
    agent_rng : numpy.random.Generator
        The agent's stream.

    Examples
    --------
    >>> agent = DynaQ()
    >>> agent.setup_tables(2, 2, np.ones((2, 2), bool), False)
    >>> learner = ModelLearner(agent, np.random.default_rng(0))
    >>> learner.learn(0, 1, 1.0, 1, True, alpha=0.5, epsilon=0.1)
    0
    """

    def __init__(self, agent: DynaAgent, agent_rng: np.random.Generator) -> None:
        assert agent.tables is not None
        super().__init__(*agent.learner_units(), agent.tables.shape[2], agent_rng)
        self.agent = agent
        self.n_states = agent.tables.shape[1]

    def index(self, s: Any, after: bool = False) -> int:
        """s itself, refused where it is not a state of the model's space."""
        if not (isinstance(s, (int, np.integer)) and 0 <= s < self.n_states):
            raise UserError(f"the env gave state {s!r}, out of its space 0..{self.n_states - 1}")
        return int(s)

    def update(self, *step: Any) -> int:
        """The Dyna update of (s, a, r, s', terminated, ended, alpha, epsilon), the model
        grown where it is full; 0 (the next action is ``act``'s)."""
        s, a, r, s_next, terminated, _, alpha, epsilon = step
        if not math.isfinite(r):
            raise UserError(f"the env gave the reward {r!r}: a Dyna model needs finite rewards")
        L = self.arrays
        while True:
            status = dyna_step(L.model, L.params, L.Q, L.cache, self.n_actions, L.allowed, s, a,
                               r, s_next, terminated, alpha, epsilon, self.state)  # fmt: skip
            if status == RECORDED:
                return 0
            L = self.arrays = L._replace(model=grown(L.model, status == OUTCOMES_FULL))
            self.agent.learned = L.model


class DynaQ(DynaAgent):
    """Dyna-Q (the book's boxed Tabular Dyna-Q, section 8.2): Q-learning from each real
    step, then ``planning_steps`` updates from the learned model, each from a
    previously seen state and one of its tried actions, drawn uniformly.
    ``planning_steps=0`` is Q-learning, bit for bit.

    Parameters
    ----------
    config : DynaConfig, optional
    **hyperparameters
        DynaConfig's fields.

    Examples
    --------
    >>> agent = DynaQ(planning_steps=50, alpha=0.1, gamma=0.95)
    >>> result = agent.fit("dynamaze", episodes=5, seed=0)
    >>> int(result.lengths[-1]) <= 20
    True
    """

    algorithm = "dyna-q"
    planner = Planner.DYNA_Q


class DynaQPlus(DynaQ):
    """Dyna-Q+ (section 8.3): Dyna-Q planning with the reward r + kappa sqrt(tau), tau
    the real steps since (s, a) was last tried, and the untried actions of seen
    states open to planning (staying put, reward 0): it goes back to look where the
    world may have changed.

    Parameters
    ----------
    config : DynaConfig, optional
    **hyperparameters
        DynaConfig's fields (``kappa``).

    Examples
    --------
    >>> agent = DynaQPlus(planning_steps=10, kappa=1e-4, alpha=1.0, gamma=0.95)
    >>> agent.fit("blockingmaze", steps=2_000, seed=0).steps
    2000
    """

    algorithm = "dyna-q-plus"
    planner = Planner.DYNA_Q_PLUS


class PrioritizedSweeping(DynaAgent):
    """Prioritized sweeping (section 8.4, the boxed algorithm): each real step queues
    (s, a) by |TD error| where it exceeds ``theta``; then up to ``planning_steps``
    updates, each of the queue's first, whose predecessors are queued in turn.

    Parameters
    ----------
    config : DynaConfig, optional
    **hyperparameters
        DynaConfig's fields (``theta``).

    Examples
    --------
    >>> agent = PrioritizedSweeping(planning_steps=5, alpha=0.5, gamma=0.95)
    >>> _ = agent.fit("dynamaze", episodes=20, seed=0)
    >>> agent.updates > 0
    True
    """

    algorithm = "prioritized-sweeping"
    planner = Planner.PRIORITIZED_SWEEPING


DYNA_AGENTS: dict[str, type[DynaAgent]] = {
    k.algorithm: k for k in (DynaQ, DynaQPlus, PrioritizedSweeping)
}
# Each reads DynaConfig's fields past the TD settings, but the ones another owns.
_TD = {f.name for f in dataclasses.fields(TabularConfig)}
_SHARED = tuple(n for n in DEFAULTS if n not in _TD and n not in OWN_FIELDS)
for _cls in DYNA_AGENTS.values():
    _own = tuple(k for k, owner in OWN_FIELDS.items() if owner == _cls.algorithm)
    declare_learner(
        _cls.algorithm,
        "dyna",
        f"{__name__}:{_cls.__name__}",
        f"{__name__}:DynaConfig",
        _SHARED + _own,
    )
