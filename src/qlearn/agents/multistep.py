"""Tabular learners past one step (Sutton and Barto, 2nd edition, chapters 7 and 12):
NStepSarsa and TreeBackup (n-step returns), SarsaLambda and WatkinsQLambda
(eligibility traces). They share the tabular agents' verbs (fit, act, evaluate,
save, load, q, policy) and train in native kernels (``kernels.nstep``,
``kernels.traces``) on a model (a FiniteMDP or an env with a P table), and on any
other env with Discrete spaces in the plain-Python loop through the kernels' own
compiled step. With n = 1 or lambda = 0 each is its one-step rule, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from qlearn.agents.config import TRACES, TabularConfig, TrainResult, check_traces, document_fields
from qlearn.agents.loop import StepLearner
from qlearn.agents.registry import declare_learner
from qlearn.agents.tabular import TabularAgent, check_trainable, kernel_episodes
from qlearn.errors import UserError, affordable, is_integer, unit_interval
from qlearn.kernels import nstep, traces
from qlearn.kernels.codes import NO_LIMIT, Multistep, Rule, Trace
from qlearn.kernels.greedy import greedy_cache
from qlearn.kernels.model import NO_STEPS
from qlearn.mdp import FiniteMDP
from qlearn.schedules import as_schedule
from qlearn.seeding import Streams

MAX_N = 10_000


@document_fields
@dataclass(frozen=True)
class MultistepConfig(TabularConfig):
    """Hyperparameters of an n-step or trace learner: a tabular agent's and its own
    (the field docs are the CLI's help).

    Examples
    --------
    >>> MultistepConfig(n=4).n, MultistepConfig(lam=0.9).trace
    (4, 'replacing')
    """

    n: int = field(
        default=4,
        metadata={
            "help": "n, the steps of an n-step return (n-step-sarsa, tree-backup; 1..10,000)"
        },
    )
    lam: float = field(
        default=0.9,
        metadata={"help": "lambda, the traces' decay, in [0, 1] (sarsa-lambda, watkins-q-lambda)"},
    )
    trace: str = field(
        default="replacing",
        metadata={
            "help": "how a trace marks the pair just tried: replacing (z = 1), "
            "accumulating (z + 1) or dutch ((1 - alpha) z + 1) (sarsa-lambda, "
            "watkins-q-lambda)",
            "choices": TRACES,
        },
    )
    target_epsilon: float | None = field(
        default=None,
        metadata={
            "help": "the tree backup's target policy: epsilon-greedy with this epsilon "
            "(0: greedy, Q-learning's max), by default the behaviour's (Expected SARSA's)"
        },
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        n = self.n
        if not is_integer(n) or not 1 <= n <= MAX_N:
            raise UserError(f"n must be a whole number in 1..{MAX_N:,}, got {n!r}")
        check_traces(self.lam, self.trace)
        if self.target_epsilon is not None:
            unit_interval("target_epsilon", self.target_epsilon)


class MultistepAgent(TabularAgent):
    """The shared machinery; use NStepSarsa, TreeBackup, SarsaLambda or WatkinsQLambda.

    Parameters
    ----------
    config : MultistepConfig, optional
        The hyperparameters, or give them as keywords.
    **hyperparameters
        MultistepConfig's fields.

    Examples
    --------
    >>> agent = SarsaLambda(lam=0.9, alpha=0.5, gamma=0.95)
    >>> agent.fit("FrozenLake-v1", episodes=2_000, seed=0).episodes
    2000
    """

    config_class = MultistepConfig
    config: MultistepConfig
    method: ClassVar[Multistep]

    def __repr__(self) -> str:
        c = self.config
        n_step = self.method in (Multistep.N_STEP_SARSA, Multistep.TREE_BACKUP)
        own = f"n={c.n}" if n_step else f"lam={c.lam}, trace={c.trace!r}"
        rates = f"alpha={c.alpha!r}, gamma={c.gamma}, epsilon={c.epsilon!r}"
        return f"{type(self).__name__}({own}, {rates})"

    def step_learner(self, agent_rng: np.random.Generator) -> StepLearner:
        """The learner of the plain-Python loop and ``TrainingRun.step``: the kernel's
        own step, compiled (``kernels.traces.lambda_step``, ``kernels.nstep.nstep_step``),
        on this agent's table, with its trace or rings.

        Parameters
        ----------
        agent_rng : numpy.random.Generator

        Returns
        -------
        StepLearner

        Examples
        --------
        >>> agent = SarsaLambda()
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> type(agent.step_learner(np.random.default_rng(0))).__name__
        'MultistepLearner'
        """
        return MultistepLearner(self, agent_rng)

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
    ) -> TrainResult:
        """``fit``'s training on a model, after ``setup_tables``, as TabularAgent's.

        Parameters
        ----------
        mdp : FiniteMDP
        episodes : int
        rs : Streams
        progress : bool or None
        first : int, default 0
        layout : None
            These kernels read the model's own arrays (no other layout).
        after : FiniteMDP, optional
        change_in : int

        Returns
        -------
        TrainResult

        Examples
        --------
        >>> from qlearn.seeding import streams
        >>> from qlearn.envs.mazes import maze_mdp
        >>> mdp, agent = maze_mdp(), TreeBackup(n=3)
        >>> agent.setup_tables(mdp.n_states, mdp.n_actions, mdp.allowed, False)
        >>> agent.learn_model(mdp, 5, streams(0), False).episodes
        5
        """
        if layout is not None:
            raise UserError(f"{self.algorithm} reads the model's own arrays: no layout")
        check_trainable(mdp, self.config.gamma)
        assert self.tables is not None and self.allowed is not None
        S, A = mdp.n_states, mdp.n_actions
        mask = self.allowed.reshape(-1)
        model = mdp.flat._replace(allowed=mask)
        world = model if after is None else after.flat._replace(allowed=mask)
        kernel, params, scratch = self.kernel(S * A)
        self.tables = np.ascontiguousarray(self.tables)
        Q = self.tables.reshape(1, -1)
        cache = greedy_cache(S, A)
        arrays = (
            traces.TracesLearner if isinstance(scratch, traces.SparseTrace) else nstep.NStepLearner
        )
        L = arrays(params, Q, cache, mask, scratch)

        def piece(lo: int, steps: int, log: Any, env_st: Any, agent_st: Any) -> tuple[int, int]:
            change_at = max(0, change_in - steps) if after is not None else NO_LIMIT
            W = (model, world, change_at, NO_STEPS)
            return kernel(W, L, first + lo, env_st, agent_st, log, NO_LIMIT)

        label = f"{self.algorithm} on {mdp.env_id or 'MDP'}"
        return kernel_episodes(piece, episodes, progress, label, rs)

    def kernel(self, n_pairs: int) -> tuple[Any, Any, Any]:
        """The kernel, its parameters and its scratch (rings or a trace) for a table
        of ``n_pairs`` (s, a) pairs.

        Parameters
        ----------
        n_pairs : int

        Returns
        -------
        tuple

        Examples
        --------
        >>> _, params, scratch = SarsaLambda(lam=0.5).kernel(6)
        >>> params.lam, scratch.where.shape
        (0.5, (6,))
        """
        c = self.config
        alphas, epsilons = as_schedule(c.alpha).args, as_schedule(c.epsilon).args
        if self.method in (Multistep.SARSA_LAMBDA, Multistep.WATKINS_Q_LAMBDA):
            affordable(24.0 * n_pairs, f"a trace over {n_pairs:,} pairs")
            kind = int(Trace[c.trace.upper()])
            params: Any = traces.TracesParams(
                alphas, epsilons, c.signed_gamma, float(c.lam), kind, c.penalty_threshold
            )
            return traces.train_kernel(self.method, params), params, traces.sparse_trace(n_pairs)
        target = -1.0 if c.target_epsilon is None else float(c.target_epsilon)
        params = nstep.NStepParams(
            alphas, epsilons, c.signed_gamma, int(c.n), target, c.penalty_threshold
        )
        kernel = nstep.train_kernel(self.method, self.target_rule(), params)
        return kernel, params, nstep.rings(int(c.n))

    def target_rule(self) -> Rule:
        """The one-step unit an n-step target bootstraps from: SARSA's for n-step SARSA;
        for the tree backup Q-learning's max (a greedy target) or Expected SARSA's sum.

        Returns
        -------
        Rule

        Examples
        --------
        >>> TreeBackup(target_epsilon=0.0).target_rule().name
        'Q_LEARNING'
        """
        if self.method != Multistep.TREE_BACKUP:
            return Rule.SARSA
        greedy = self.config.target_epsilon == 0.0
        return Rule.Q_LEARNING if greedy else Rule.EXPECTED_SARSA


class NStepSarsa(MultistepAgent):
    """n-step SARSA (Sutton and Barto, section 7.2): Q(S_t, A_t) moves toward the n
    rewards that follow and gamma^n Q(S_t+n, A_t+n). ``n=1`` is Sarsa, bit for bit.

    Parameters
    ----------
    config : MultistepConfig, optional
    **hyperparameters
        MultistepConfig's fields.

    Examples
    --------
    >>> agent = NStepSarsa(n=4, alpha=0.5, gamma=0.95)
    >>> int(agent.fit("dynamaze", episodes=50, seed=0).lengths[-1]) < 50
    True
    """

    algorithm = "n-step-sarsa"
    rule = Rule.SARSA
    method = Multistep.N_STEP_SARSA


class TreeBackup(MultistepAgent):
    """The n-step tree backup (Sutton and Barto, section 7.5): off-policy n-step
    returns with no importance sampling, each step's untaken actions weighted by the
    target policy. ``n=1`` is Expected SARSA (``target_epsilon=0``: Q-learning), bit
    for bit.

    Parameters
    ----------
    config : MultistepConfig, optional
    **hyperparameters
        MultistepConfig's fields.

    Examples
    --------
    >>> agent = TreeBackup(n=3, target_epsilon=0.0, alpha=0.5, gamma=0.95)
    >>> int(agent.fit("dynamaze", episodes=50, seed=0).lengths[-1]) < 50
    True
    """

    algorithm = "tree-backup"
    rule = Rule.EXPECTED_SARSA
    method = Multistep.TREE_BACKUP


class SarsaLambda(MultistepAgent):
    """Sarsa(lambda) (Sutton and Barto, section 12.7) with sparse eligibility traces:
    replacing, accumulating or dutch. ``lam=0`` is Sarsa, bit for bit.

    Parameters
    ----------
    config : MultistepConfig, optional
    **hyperparameters
        MultistepConfig's fields.

    Examples
    --------
    >>> agent = SarsaLambda(lam=0.9, trace="accumulating", alpha=0.5, gamma=0.95)
    >>> int(agent.fit("dynamaze", episodes=50, seed=0).lengths[-1]) < 50
    True
    """

    algorithm = "sarsa-lambda"
    rule = Rule.SARSA
    method = Multistep.SARSA_LAMBDA


class WatkinsQLambda(MultistepAgent):
    """Watkins's Q(lambda) (Sutton and Barto, section 12.10): Q-learning's target with
    traces, cut to zero whenever an exploratory action is taken. ``lam=0`` is
    Q-learning, bit for bit.

    Parameters
    ----------
    config : MultistepConfig, optional
    **hyperparameters
        MultistepConfig's fields.

    Examples
    --------
    >>> agent = WatkinsQLambda(lam=0.9, alpha=0.5, gamma=0.95)
    >>> int(agent.fit("dynamaze", episodes=50, seed=0).lengths[-1]) < 50
    True
    """

    algorithm = "watkins-q-lambda"
    rule = Rule.Q_LEARNING
    method = Multistep.WATKINS_Q_LAMBDA


# Each learner and the options of MultistepConfig it reads (agents/registry.py).
for _cls, _options in (
    (NStepSarsa, ("n",)),
    (TreeBackup, ("n", "target_epsilon")),
    (SarsaLambda, ("lam", "trace")),
    (WatkinsQLambda, ("lam", "trace")),
):
    declare_learner(
        _cls.algorithm,
        "multistep",
        f"{__name__}:{_cls.__name__}",
        f"{__name__}:MultistepConfig",
        _options,
    )


class MultistepLearner(StepLearner):
    """A multi-step agent's table learning one real step at a time through its kernel's
    compiled step, with the same draws: Sarsa(lambda) and n-step SARSA pick the next
    action inside ``learn`` (before their updates), Watkins's Q(lambda) and the tree
    backup inside ``learn`` too, after theirs (so ``picks_next`` is always True). An
    n-step learner makes its last n - 1 updates when told the episode ``ended``.

    Parameters
    ----------
    agent : MultistepAgent
        Its tables set up.
    agent_rng : numpy.random.Generator

    Examples
    --------
    >>> agent = NStepSarsa(n=2)
    >>> agent.setup_tables(2, 2, np.ones((2, 2), bool), False)
    >>> learner = MultistepLearner(agent, np.random.default_rng(0))
    >>> learner.begin(0); a = learner.act(0, 0.1)
    >>> _ = learner.learn(0, a, 1.0, 1, True, gamma=0.9, alpha=0.5, epsilon=0.1, ended=True)
    >>> learner.close(); float(agent.q[0, a])
    0.5
    """

    def __init__(self, agent: MultistepAgent, agent_rng: np.random.Generator) -> None:
        assert agent.tables is not None and agent.allowed is not None
        super().__init__(agent.tables, agent.allowed, agent.rule, agent_rng)
        self.method = agent.method
        _, self.params, self.scratch = agent.kernel(self.flat_q.shape[1])
        self.target_rule = agent.target_rule()
        self.t = 0

    @property
    def picks_next(self) -> bool:
        """Always: each of these learners picks the next action in ``learn``."""
        return True

    def begin(self, s: int) -> None:
        """An episode starts in state s: the trace cut, or the rings started."""
        self.t = 0
        if isinstance(self.scratch, traces.SparseTrace):
            traces.trace_reset(self.scratch)
        else:
            self.scratch.states[0] = s

    def act(self, s: int, epsilon: float) -> int:
        """The episode's first action (the rings keep it)."""
        a = super().act(s, epsilon)
        if not isinstance(self.scratch, traces.SparseTrace):
            self.scratch.actions[0] = a
        return a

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
        """The kernel's step after (s, a) -> (r, s'); returns the next action."""
        common = (self.params, self.flat_q, self.cache, self.n_actions, self.allowed, self.scratch)
        step = (float(r), int(s_next), bool(terminated), bool(ended), float(alpha), float(epsilon))
        if isinstance(self.scratch, traces.SparseTrace):
            watkins = self.method == Multistep.WATKINS_Q_LAMBDA
            a_next = traces.lambda_learn_step(watkins, *common, int(s), int(a), *step, self.state)
            return int(a_next)
        tree = self.method == Multistep.TREE_BACKUP
        r_, s2, *rest = step  # (the rings hold s and a: the step takes r before s')
        a_next = nstep.nstep_learn_step(
            tree, int(self.target_rule), *common, self.t, s2, r_, *rest, self.state
        )
        self.t += 1
        return int(a_next)
