"""A reset's start state, found from the guide, is the one a search from 0 finds."""

import numpy as np
import pytest
from numba import njit

from qlearn.kernels.model import GUIDE_AT_MOST, bucket_shift, cdf_guide, flat_mdp, start_state


def _model(p):
    S = len(p)
    ones = np.ones((S, 1, 1))
    return flat_mdp(
        ones, np.zeros((S, 1, 1), np.int64), ones, ones > 1, np.ones((S, 1), bool), p, None
    )


@njit
def _starts(model, bits):
    shift = bucket_shift(model)
    out = np.empty(bits.shape[0], np.int64)
    for i in range(bits.shape[0]):
        out[i] = start_state(model, bits[i], shift)
    return out


def _searched(cdf, us):
    """The first index whose cdf exceeds u; 0 where none does (as Gymnasium's sample)."""
    k = np.searchsorted(cdf, us, side="right")
    return np.where(us < cdf[-1], k, 0)


@pytest.mark.parametrize(
    "p",
    [
        np.array([1.0]),
        np.array([0.0, 0.0, 1.0, 0.0]),
        np.full(300, 1 / 300),  # Taxi's spread: 300 of 500 states
        np.r_[np.full(499, 1e-9), 1 - 499e-9],  # nearly all mass at the end
        np.random.default_rng(0).dirichlet(np.full(1000, 0.05)),  # lumpy, many zeros
    ],
    ids=["one", "one-of-four", "uniform", "at-the-end", "lumpy"],
)
def test_the_guide_finds_the_searched_state(p):
    model = _model(p)
    cdf = model.initial_cdf
    m = model.initial_guide.shape[0]
    rng = np.random.default_rng(1)
    # random draws, the bucket edges j / m and the cdf's own values (ties of u and cdf)
    us = np.r_[rng.random(20_000), np.arange(m) / m, cdf[cdf < 1.0], 1 - 2**-53]
    bits = np.floor(us * 2.0**53).astype(np.uint64)  # a draw's 53 bits; u = bits / 2^53
    assert np.array_equal(_starts(model, bits), _searched(cdf, bits * 2.0**-53))


def test_guide_size_is_a_power_of_two_at_most_the_cap():
    assert cdf_guide(np.cumsum(np.full(500, 1 / 500))).shape == (512,)
    assert cdf_guide(np.ones(1)).shape == (1,)
    big = cdf_guide(np.linspace(0, 1, 3 * GUIDE_AT_MOST)[1:])
    assert big.shape == (GUIDE_AT_MOST,) and big.dtype == np.int32
