"""The in-kernel PCG64 is NumPy's PCG64, draw for draw, and hands its state back."""

import numpy as np
import pytest
from numba import njit

import qlearn
from qlearn.kernels.codes import NO_LIMIT, Rule
from qlearn.kernels.engine import Layout, flat_world, kernel_for
from qlearn.kernels.greedy import greedy_cache
from qlearn.kernels.model import NO_STEPS, episode_log, step_table
from qlearn.kernels.pcg import (
    as_double,
    below53,
    pcg_state,
    random,
    set_pcg_state,
    skip,
    step,
    top53,
)
from qlearn.kernels.schedule import ScheduleArgs
from qlearn.kernels.td import TDLearner, TDParams, td_learner
from qlearn.seeding import streams


@njit
def _draws(st, n):
    out = np.empty(n)
    for i in range(n):
        out[i] = random(st)
    return out


@njit
def _skip(st, n):
    for _ in range(n):
        step(st)


@pytest.mark.parametrize("seed", [0, 1, 12345, 2**63 + 7])
def test_draws_equal_numpy_generator(seed):
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
    st = pcg_state(rng)
    assert np.array_equal(_draws(st, 20_000), rng.random(20_000))
    assert np.array_equal(st, pcg_state(rng))  # both streams now stand at the same place


def test_step_advances_like_a_discarded_draw():
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    st = pcg_state(a)
    _skip(st, 1000)
    b.random(1000)
    set_pcg_state(a, st)
    assert a.random() == b.random()


@pytest.mark.parametrize("compact", [False, True], ids=["outcomes", "step-table"])
def test_kernel_draws_once_per_reset_and_step_from_the_env_stream(compact):
    """Deterministic steps only advance the stream, so they still count one draw each."""
    taxi = qlearn.from_gymnasium("taxi")
    rs = streams(4)
    env_st, agent_st = pcg_state(rs.env_rng), pcg_state(rs.agent_rng)
    n = 300
    log = episode_log(n)
    Q = np.zeros((1, taxi.n_states * taxi.n_actions))
    constant = ScheduleArgs(0, 0.1, 0.1, 0.0)
    params = TDParams(constant, constant, 0.9, -10.0)
    cache = greedy_cache(taxi.n_states)
    steps_table = step_table(taxi.flat) if compact else NO_STEPS
    assert len(steps_table) == (taxi.n_states * taxi.n_actions if compact else 0)
    train = kernel_for(flat_world(Layout(steps=compact)), td_learner(Rule.Q_LEARNING), params)
    W = (taxi.flat, taxi.flat, NO_LIMIT, steps_table)
    L = TDLearner(params, Q, cache, taxi.flat.allowed)
    steps, episodes = train(W, L, 0, env_st, agent_st, log, NO_LIMIT)
    assert episodes == n and steps == log.lengths.sum() > n
    rs.env_rng.random(n + steps)
    assert np.array_equal(env_st, pcg_state(rs.env_rng))


def test_refuses_other_bit_generators():
    with pytest.raises(ValueError, match="PCG64.*MT19937"):
        pcg_state(np.random.Generator(np.random.MT19937(0)))


@njit
def _skipped(st, n):
    return skip(st[0], st[1], st[2], st[3], n)


@pytest.mark.parametrize("n", [0, 1, 2, 254, 255, 256, 1000, 70_001])
def test_skip_lands_where_n_draws_do(n):
    rng = np.random.default_rng(9)
    st = pcg_state(rng)
    hi, lo = _skipped(st, n)
    _skip(st, n)
    assert (hi, lo) == (st[0], st[1])


@njit
def _is_below(hi, lo, p):
    return top53(hi, lo) < below53(p), as_double(hi, lo) < p


@pytest.mark.parametrize("p", [0.0, 2**-53, 0.1, 0.5, 1 / 3, 1 - 2**-53, 1.0])
def test_below53_decides_as_the_double_does(p):
    """On draws just below, at and above p (states made to give those bits)."""
    rng = np.random.default_rng(2)
    st = pcg_state(rng)
    for _ in range(2000):
        _skip(st, 1)
        a, b = _is_below(st[0], st[1], p)
        assert a == b
    # the integer at p itself and its neighbours: below iff < p * 2^53
    edge = int(np.ceil(p * 2**53))
    for top in (edge - 1, edge, edge + 1):
        if 0 <= top < 2**53:
            assert (top < edge) == (top * 2.0**-53 < p)
