"""The greedy cache's fast paths give the numbers of a plain scan."""

import numpy as np
import pytest
from numba import njit

from qlearn.kernels.bits import lowest_bit, popcount
from qlearn.kernels.greedy import SMALL_A, greedy_cache, refresh, rescan
from qlearn.kernels.model import U


@njit
def _both(Q, allowed, A, double, scanned, rescanned):
    """Every state scanned into one cache and rescanned (after a scan) into another."""
    for s in range(scanned.shape[0]):
        refresh(Q, U(s), U(A), allowed, double, scanned)
        refresh(Q, U(s), U(A), allowed, double, rescanned)
        rescanned[s].best, rescanned[s].ties, rescanned[s].first = np.nan, 99, 99
        rescan(Q, U(s), U(A), allowed, double, rescanned)


@pytest.mark.parametrize("A", [1, 2, 3, 6, 8, SMALL_A + 1, 12])
@pytest.mark.parametrize("double", [False, True])
def test_rescan_equals_a_scan_in_order(A, double):
    """Rows drawn from a few values so that ties are common; signed zeros, masked
    actions and rows with nothing allowed included."""
    rng = np.random.default_rng(A)
    S = 400
    Q = rng.choice([-1.0, -0.0, 0.0, 2.5, 3.0], size=(2, S * A))
    allowed = rng.random(S * A) < 0.7
    allowed[:A] = False  # state 0: nothing allowed
    scanned, rescanned = greedy_cache(S, A), greedy_cache(S, A)
    _both(Q, allowed, A, double, scanned, rescanned)
    assert np.array_equal(scanned["ties"], rescanned["ties"])
    assert np.array_equal(scanned["first"], rescanned["first"])
    # the very same doubles: a leftmost maximum keeps a scan's signed zero
    assert np.array_equal(scanned["best"].view(np.uint64), rescanned["best"].view(np.uint64))
    assert scanned[0]["best"] == -np.inf and scanned[0]["ties"] == 0


@njit
def _bits(x):
    return popcount(x), lowest_bit(x)


@pytest.mark.parametrize("x", [1, 2, 0b101000, 2**63, 2**64 - 1, 12345678901234567])
def test_bit_counts(x):
    assert _bits(np.uint64(x)) == (bin(x).count("1"), (x & -x).bit_length() - 1)
