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

from qlearn.agents.config import TRACES, TabularConfig, check_traces, document_fields
from qlearn.agents.registry import declare_learner
from qlearn.agents.tabular import TabularAgent
from qlearn.errors import UserError, affordable, is_integer, unit_interval
from qlearn.kernels import nstep, traces
from qlearn.kernels.codes import Multistep, Rule, Trace
from qlearn.kernels.engine import LearnerUnits
from qlearn.schedules import as_schedule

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

    def learner_units(self) -> tuple[LearnerUnits, Any]:
        """This learner's units in the episode engine and their arrays over its table,
        with its trace or rings (``TabularAgent.learner_units``): its kernel's and its
        step-by-step learner's.

        Returns
        -------
        tuple of (LearnerUnits, NamedTuple)

        Examples
        --------
        >>> import numpy as np
        >>> agent = SarsaLambda(lam=0.5)
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> units, arrays = agent.learner_units()
        >>> arrays.params.lam, arrays.trace.where.shape
        (0.5, (6,))
        """
        assert self.tables is not None and self.allowed is not None
        c = self.config
        alphas, epsilons = as_schedule(c.alpha).args, as_schedule(c.epsilon).args
        n_pairs = self.tables[0].size
        mask = self.allowed.reshape(-1)
        if self.method in (Multistep.SARSA_LAMBDA, Multistep.WATKINS_Q_LAMBDA):
            affordable(24.0 * n_pairs, f"a trace over {n_pairs:,} pairs")
            kind = int(Trace[c.trace.upper()])
            params: Any = traces.TracesParams(
                alphas, epsilons, c.signed_gamma, float(c.lam), kind, c.penalty_threshold
            )
            Q, cache = self._table_arrays()
            arrays: Any = traces.TracesLearner(params, Q, cache, mask, traces.sparse_trace(n_pairs))
            return traces.traces_learner(self.method), arrays
        target = -1.0 if c.target_epsilon is None else float(c.target_epsilon)
        params = nstep.NStepParams(
            alphas, epsilons, c.signed_gamma, int(c.n), target, c.penalty_threshold
        )
        Q, cache = self._table_arrays()
        arrays = nstep.NStepLearner(params, Q, cache, mask, nstep.rings(int(c.n)))
        return nstep.nstep_learner(self.method, self.target_rule()), arrays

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
