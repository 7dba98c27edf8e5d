"""The in-kernel PCG64 is NumPy's PCG64, draw for draw, and hands its state back."""

import numpy as np
import pytest
from numba import njit

from qlearn import FiniteMDP
from qlearn.kernels.pcg import _random, _step, pcg_state, set_pcg_state
from qlearn.seeding import streams


@njit
def _draws(st, n):
    out = np.empty(n)
    for i in range(n):
        out[i] = _random(st)
    return out


@njit
def _skip(st, n):
    for _ in range(n):
        _step(st)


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
    from qlearn.kernels.td import _TRAIN, RULE_Q, flat_model

    taxi = FiniteMDP.from_gymnasium("taxi")
    rs = streams(4)
    env_st, agent_st = pcg_state(rs.env_rng), pcg_state(rs.agent_rng)
    n = 300
    returns, lengths, penalties = np.zeros(n), np.zeros(n, np.int64), np.zeros(n, np.int64)
    Q = np.zeros((1, taxi.n_states * taxi.n_actions))
    constant = np.array([0.0, 0.1, 0.1, 0.0])
    steps = _TRAIN[RULE_Q](
        *flat_model(taxi)[:4], taxi.allowed.reshape(-1), taxi.n_actions,
        np.cumsum(taxi.initial), taxi.max_steps, Q, constant, constant, 0.9, 0, -10.0,
        env_st, agent_st, returns, lengths, penalties,
        np.empty(taxi.n_states), np.empty((taxi.n_states, 3), np.int64),
    )  # fmt: skip
    assert steps == lengths.sum() > n
    rs.env_rng.random(n + steps)
    assert np.array_equal(env_st, pcg_state(rs.env_rng))


def test_refuses_other_bit_generators():
    with pytest.raises(ValueError, match="PCG64.*MT19937"):
        pcg_state(np.random.Generator(np.random.MT19937(0)))
