"""The integer codes the kernels branch on, one IntEnum each, used everywhere.

numba reads an IntEnum member as a compile-time constant, so a kernel compiled
for one TD rule keeps only that rule's branches.
"""

from __future__ import annotations

from enum import IntEnum


class Rule(IntEnum):
    """The TD rules: what the target bootstraps from (see ``kernels.td``)."""

    Q_LEARNING = 0
    SARSA = 1
    EXPECTED_SARSA = 2
    DOUBLE_Q = 3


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
