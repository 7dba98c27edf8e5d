"""The in-kernel PCG64 is NumPy's PCG64, draw for draw, and hands its state back."""

import numpy as np
import pytest
from numba import njit

import qlearn
from qlearn.kernels.codes import Rule
from qlearn.kernels.greedy import greedy_cache
from qlearn.kernels.model import episode_log
from qlearn.kernels.pcg import pcg_state, random, set_pcg_state, step
from qlearn.kernels.schedule import ScheduleArgs
from qlearn.kernels.td import TRAIN, TDParams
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


def test_kernel_draws_once_per_reset_and_step_from_the_env_stream():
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
    steps = TRAIN[Rule.Q_LEARNING](taxi.flat, params, Q, cache, 0, env_st, agent_st, log)
    assert steps == log.lengths.sum() > n
    rs.env_rng.random(n + steps)
    assert np.array_equal(env_st, pcg_state(rs.env_rng))


def test_refuses_other_bit_generators():
    with pytest.raises(ValueError, match="PCG64.*MT19937"):
        pcg_state(np.random.Generator(np.random.MT19937(0)))
