"""What the kernels take: the model as one value, and the records they fill.

The model arrays come flat: row ``sa = s * A + a`` of ``prob``, ``next_state``,
``reward`` and ``terminated`` (shape (S*A, K)) is what a FiniteMDP holds at
[s, a]; ``allowed`` has shape (S*A,). Kernels index them with unsigned integers,
so numba emits no negative-index fix-up on each access.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from qlearn.kernels.jit import U, inline, jit
from qlearn.kernels.pcg import advance, as_double, unit

# One outcome of an (s, a), packed (25 bytes, no padding): a FiniteMDP keeps its
# outcomes as one (S, A, K) table of these, and its prob, next_state, reward and
# terminated are the table's fields. A TD step reads an outcome's four numbers, and
# the outcomes of an (s, a) are adjacent, so on a model too big for the caches a
# step waits for one or two cache lines where four separate arrays cost four.
OUTCOME = np.dtype(
    [
        ("prob", np.float64),
        ("next_state", np.int64),
        ("reward", np.float64),
        ("terminated", np.bool_),
    ]
)
OUTCOME_FIELDS = ("prob", "next_state", "reward", "terminated")


class FlatMDP(NamedTuple):
    """A FiniteMDP as the kernels read it (``FiniteMDP.flat`` builds it once)."""

    prob: NDArray[np.float64]  # (S*A, K)
    next_state: NDArray[np.int64]  # (S*A, K)
    reward: NDArray[np.float64]  # (S*A, K)
    terminated: NDArray[np.bool_]  # (S*A, K)
    allowed: NDArray[np.bool_]  # (S*A,)
    n_actions: int
    initial_cdf: NDArray[np.float64]  # (S,): np.cumsum of the start distribution
    max_steps: int  # 0: no time limit
    # (m,), m a power of two: guide[j] is the first state whose cdf exceeds j / m, so a
    # reset searches from there instead of bisecting (``start_state``, ``bucket_shift``).
    initial_guide: NDArray[np.int32]


def flat_mdp(
    prob: NDArray[np.float64],
    next_state: NDArray[np.int64],
    reward: NDArray[np.float64],
    terminated: NDArray[np.bool_],
    allowed: NDArray[np.bool_],
    initial: NDArray[np.float64],
    max_steps: int | None,
) -> FlatMDP:
    """Views of (S, A, K) arrays with one row per (s, a), and the start's cumulative sum.

    Examples
    --------
    >>> p = np.ones((2, 3, 1))
    >>> m = flat_mdp(p, np.zeros(p.shape, np.int64), p, p > 0, np.ones((2, 3), bool),
    ...              np.array([0.5, 0.5]), None)
    >>> m.prob.shape, m.allowed.shape, m.n_actions, m.max_steps
    ((6, 1), (6,), 3, 0)
    """
    S, A = prob.shape[:2]

    def rows(a: NDArray[Any]) -> NDArray[Any]:
        return a.reshape(S * A, -1)  # a view, also of a table's field (its strides allow it)

    cdf = np.cumsum(initial)
    return FlatMDP(
        rows(prob),
        rows(next_state),
        rows(reward),
        rows(terminated),
        np.ascontiguousarray(allowed).reshape(S * A),
        int(A),
        cdf,
        int(max_steps or 0),
        cdf_guide(cdf),
    )


GUIDE_AT_MOST = 1 << 20  # 4 MiB of guide for a model of a million start states


def cdf_guide(cdf: NDArray[np.float64]) -> NDArray[np.int32]:
    """The guide table of a cumulative distribution (Chen and Asau's indexed search):
    entry j of m (a power of two, the first at or past len(cdf), at most 2^20) is the
    first index whose cdf exceeds j / m, the last index where none does.

    Examples
    --------
    >>> cdf_guide(np.cumsum([0.5, 0.25, 0.25])).tolist()
    [0, 0, 1, 2]
    """
    m = min(1 << max(0, int(len(cdf) - 1).bit_length()), GUIDE_AT_MOST)
    first = np.searchsorted(cdf, np.arange(m) / m, side="right")  # j / m: exact
    return np.minimum(first, len(cdf) - 1).astype(np.int32)


# Where every action has one outcome and every reward is exact in float32, a TD step
# needs 8 bytes of the model: the next state (its top bit: the step terminates) and
# the reward. A fit builds this table for itself (``step_table``), as it does the
# greedy cache, so the model keeps no second copy. Taxi's 3,000 records (24 kB
# instead of 75) fit in the core's L1 cache beside its Q-table: measured, a step
# 10.3 ns instead of 12.2, the same numbers.
STEP = np.dtype([("next_state", np.uint32), ("reward", np.float32)])
TERMINATES = np.uint32(1 << 31)
NO_STEPS = np.empty((0, 1), STEP)  # the model does not qualify: read its outcomes


def step_table(model: FlatMDP) -> NDArray[np.void]:
    """The model's (S*A, 1) table of STEP records, or NO_STEPS (0 rows) where some
    action has two outcomes, a reward is not exact in float32 (its float64 value
    would change) or a state index needs more than 31 bits.

    Examples
    --------
    >>> p = np.ones((2, 1, 1))
    >>> m = flat_mdp(p, np.array([[[1]], [[0]]]), np.array([[[-1.0]], [[20.0]]]),
    ...              np.array([[[False]], [[True]]]), np.ones((2, 1), bool), p[:, 0, 0], None)
    >>> t = step_table(m)
    >>> (t["next_state"] & ~TERMINATES).ravel().tolist(), t["reward"].ravel().tolist()
    ([1, 0], [-1.0, 20.0])
    >>> step_table(m._replace(reward=m.reward + 0.1)).shape  # 19.9 is not a float32
    (0, 1)
    """
    n_rows, K = model.prob.shape
    if K != 1 or n_rows // model.n_actions > int(TERMINATES):
        return NO_STEPS
    with np.errstate(over="ignore"):  # a reward past float32's range becomes inf: no table
        reward = model.reward.astype(np.float32)
    if not np.array_equal(reward, model.reward):  # compared as float64: exact
        return NO_STEPS
    table = np.empty((n_rows, 1), STEP)
    table["reward"] = reward
    table["next_state"] = model.next_state
    table["next_state"] |= np.where(model.terminated, TERMINATES, np.uint32(0))
    return table


class EpisodeLog(NamedTuple):
    """What a kernel records per episode, into arrays the wrapper allocates."""

    returns: NDArray[np.float64]
    lengths: NDArray[np.int64]
    penalties: NDArray[np.int64]  # rewards at or below the penalty threshold
    endings: NDArray[np.int64]  # a codes.Ending


def episode_log(n: int) -> EpisodeLog:
    """An empty log of ``n`` episodes, its memory written (zeros) before a kernel runs:
    np.zeros would leave its pages to be faulted in by the kernel, inside the time a
    fit reports as training.

    Examples
    --------
    >>> episode_log(3).lengths.tolist()
    [0, 0, 0]
    """
    log = EpisodeLog(np.empty(n), *(np.empty(n, np.int64) for _ in range(3)))
    for a in log:
        a.fill(0)
    return log


def log_slice(log: EpisodeLog, lo: int, hi: int) -> EpisodeLog:
    """Episodes lo..hi of ``log``, as views: a kernel writes them in place."""
    return EpisodeLog(
        log.returns[lo:hi], log.lengths[lo:hi], log.penalties[lo:hi], log.endings[lo:hi]
    )


@inline
def record_episode(log, i, G, t, n_penalties, ending):  # type: ignore[no-untyped-def]
    """Episode i's line of the log: its return, length, penalties and ending (an
    Ending code), as every episode loop writes it."""
    log.returns[i] = G
    log.lengths[i] = t
    log.penalties[i] = n_penalties
    log.endings[i] = ending


@inline
def sample(prob, sa, u):  # type: ignore[no-untyped-def]
    """First k whose cumulative prob[sa, :k+1] exceeds ``u`` (Gymnasium's categorical_sample)."""
    c = 0.0
    for k in range(prob.shape[1]):
        c += prob[sa, U(k)]
        if c > u:
            return U(k)
    return U(0)


@inline
def bucket_shift(model):  # type: ignore[no-untyped-def]
    """53 - log2(m) for the model's guide of m entries: a draw's 53 bits shifted right
    by it are floor(u * m), its bucket (``start_state``)."""
    shift = U(53)
    m = model.initial_guide.shape[0]
    while m > 1:
        m >>= 1
        shift -= U(1)
    return shift


@inline
def start_state(model, bits, shift):  # type: ignore[no-untyped-def]
    """``sample`` of the start distribution for the draw u = bits / 2^53 (``pcg.top53``):
    the first state whose cumulative probability exceeds u, found from the guide.
    With j = floor(u m) = bits >> shift, every state before guide[j] has cdf <= j / m
    <= u, so the search from there gives the same answer as one from 0 (in one or two
    comparisons where the start is spread out)."""
    u = unit(bits)
    cdf = model.initial_cdf
    if not u < cdf[-1]:
        return U(0)
    k = U(model.initial_guide[bits >> shift])
    k += U(not cdf[k] > u)  # the first step without a branch: a bucket rarely holds two
    while not cdf[k] > u:
        k += U(1)
    return k


class BackupModel(NamedTuple):
    """The model as a Bellman backup reads it (``FiniteMDP.backup`` builds it once).

    Q(s, a) = expected_reward[sa] + gamma * sum_k weight[sa, k] * V[next_state[sa, k]]:
    the rewards folded into one number per (s, a), terminating outcomes folded into a
    weight of 0, and 32-bit state indices where S allows. A sweep reads 12 bytes per
    outcome instead of 25; a disallowed action has expected_reward -inf.
    """

    expected_reward: NDArray[np.float64]  # (S*A,)
    weight: NDArray[np.float64]  # (S*A, K): p_k (1 - terminated_k)
    next_state: NDArray[np.int32] | NDArray[np.int64]  # (S*A, K); 0 where weight is 0
    n_actions: int
    # K as the length of a tuple, up to UNROLLED_UP_TO (empty past it): numba compiles
    # the kernels for each length, so their sum over outcomes unrolls (measured: a
    # 1e4 x 10 x 5 sweep in 0.33 ms instead of 0.42, the same sum term by term).
    unroll: tuple[int, ...] = ()


UNROLLED_UP_TO = 8


def unroll_token(K: int) -> tuple[int, ...]:
    """``BackupModel.unroll`` for K outcomes an action.

    Examples
    --------
    >>> unroll_token(3), unroll_token(9)
    ((0, 0, 0), ())
    """
    return (0,) * K if K <= UNROLLED_UP_TO else ()


def backup_model(model: FlatMDP) -> BackupModel:
    """The backup form of a flat model, filled in one pass (no (S*A, K) temporaries).

    Examples
    --------
    >>> p = np.array([[[0.5, 0.5]]])                 # one state, one action
    >>> m = flat_mdp(p, np.zeros((1, 1, 2), np.int64), np.array([[[2.0, 4.0]]]),
    ...              np.array([[[False, True]]]), np.ones((1, 1), bool), np.ones(1), None)
    >>> b = backup_model(m)
    >>> b.expected_reward.tolist(), b.weight.tolist(), b.next_state.dtype.name
    ([3.0], [[0.5, 0.0]], 'int32')
    """
    n_rows, K = model.prob.shape
    S = n_rows // model.n_actions
    index = np.int32 if S <= np.iinfo(np.int32).max else np.int64
    expected = np.empty(n_rows)
    weight = np.empty((n_rows, K))
    next_state = np.empty((n_rows, K), index)
    _fill_backup(model, expected, weight, next_state)
    return BackupModel(expected, weight, next_state, model.n_actions, unroll_token(K))


@jit
def _fill_backup(model, expected, weight, next_state):  # type: ignore[no-untyped-def]
    for x in range(model.prob.shape[0]):
        sa = U(x)
        r = 0.0
        for k in range(model.prob.shape[1]):
            p = model.prob[sa, U(k)]
            live = p != 0.0 and model.allowed[sa]
            if live:
                r += p * model.reward[sa, U(k)]
            if live and not model.terminated[sa, U(k)]:
                weight[sa, U(k)] = p
                next_state[sa, U(k)] = model.next_state[sa, U(k)]
            else:
                weight[sa, U(k)] = 0.0
                next_state[sa, U(k)] = 0
        expected[sa] = r if model.allowed[sa] else -np.inf


@inline
def draw_outcome(model, sa, one_outcome, env):  # type: ignore[no-untyped-def]
    """The outcome k of (s, a) = row ``sa`` of ``model``, drawn from the env's stream
    env = (hi, lo, inc_hi, inc_lo) as Gymnasium's step draws it: one ``random()``
    a step. ``one_outcome`` (every action of the model has one): no draw is made,
    the caller skips them at the next reset (``pcg.skip``); a deterministic action
    only advances the stream. Returns (k, hi, lo)."""
    hi, lo, inc_hi, inc_lo = env
    if one_outcome:
        return U(0), hi, lo
    hi, lo = advance(hi, lo, inc_hi, inc_lo)
    if model.prob[sa, 0] == 1.0:  # deterministic: the draw cannot matter
        return U(0), hi, lo
    return sample(model.prob, sa, as_double(hi, lo)), hi, lo


@inline
def step_outcome(model, sa, one_outcome, env):  # type: ignore[no-untyped-def]
    """The step from row ``sa`` of ``model``: its outcome drawn as ``draw_outcome``
    draws it; returns (s', r, terminated, hi, lo), the env stream's state after."""
    k, hi, lo = draw_outcome(model, sa, one_outcome, env)
    return U(model.next_state[sa, k]), model.reward[sa, k], model.terminated[sa, k], hi, lo
