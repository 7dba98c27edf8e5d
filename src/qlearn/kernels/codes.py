"""The integer codes the kernels branch on, one IntEnum each, used everywhere.

numba reads an IntEnum member as a compile-time constant, so a kernel compiled
for one TD rule keeps only that rule's branches.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

# "No limit" for a count of steps or episodes: the largest int64, so it fits the
# kernels' int64 counters and compares above every real count.
NO_LIMIT = 2**63 - 1


class Rule(IntEnum):
    """The TD rules: what the target bootstraps from (see ``kernels.td``)."""

    Q_LEARNING = 0
    SARSA = 1
    EXPECTED_SARSA = 2
    DOUBLE_Q = 3


class RuleSpec(NamedTuple):
    """What the code outside a rule's unit needs to know of it, written once.

    Examples
    --------
    >>> SPECS[Rule.SARSA].picks_next, SPECS[Rule.DOUBLE_Q].tables
    (True, 2)
    """

    code: Rule
    name: str  # the command line's (qlearn train --algo)
    picks_next: bool  # a' is chosen before the update, and is the next step's action
    tables: int  # the Q-tables it keeps (Double Q: two)


SPECS = {
    spec.code: spec
    for spec in (
        RuleSpec(Rule.Q_LEARNING, "q", picks_next=False, tables=1),
        RuleSpec(Rule.SARSA, "sarsa", picks_next=True, tables=1),
        RuleSpec(Rule.EXPECTED_SARSA, "expected-sarsa", picks_next=False, tables=1),
        RuleSpec(Rule.DOUBLE_Q, "double-q", picks_next=False, tables=2),
    )
}


class Trace(IntEnum):
    """How an eligibility trace marks the features just used (``kernels.traces``)."""

    REPLACING = 0  # z_i <- 1
    ACCUMULATING = 1  # z_i <- z_i + 1
    DUTCH = 2  # z_i <- z_i + 1 - alpha sum_F z (the book's (12.11))


class Multistep(IntEnum):
    """The learners past one step (``kernels.traces``, ``kernels.nstep``)."""

    SARSA_LAMBDA = 0  # Sarsa(lambda): the traces decay by gamma lambda every step
    WATKINS_Q_LAMBDA = 1  # Watkins's Q(lambda): cut to zero after an exploratory action
    N_STEP_SARSA = 2  # n-step SARSA (7.2)
    TREE_BACKUP = 3  # n-step tree backup (7.5)


class ScheduleKind(IntEnum):
    """How a schedule's value moves with the episode (see ``kernels.schedule``)."""

    CONSTANT = 0
    LINEAR = 1
    EXPONENTIAL = 2


class Ending(IntEnum):
    """How an episode ended, as the rollout kernel records it."""

    TRUNCATED = 0
    TERMINATED = 1
    SUCCESS = 2  # terminated on the MDP's best terminal reward
