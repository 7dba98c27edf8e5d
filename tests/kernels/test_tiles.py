"""The tile coder against tiles3: its reference manual's published example, a port of
its algorithm on random points (the same indices in the same order of first use,
collisions included once the table is full), and the dense layout's partition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qlearn import TileCoder, UserError
from qlearn.kernels.tiles import python_tuple_hash


class Tiles3:
    """tiles3.py's IHT and tiles() (Sutton, incompleteideas.net/tiles/tiles3.html),
    restated from its algorithm for the comparison."""

    def __init__(self, size: int) -> None:
        self.size, self.numbered, self.overfull = size, {}, 0

    def index(self, coords: tuple[int, ...]) -> int:
        if coords in self.numbered:
            return self.numbered[coords]
        if len(self.numbered) >= self.size:
            self.overfull += 1
            return hash(coords) % self.size
        self.numbered[coords] = len(self.numbered)
        return self.numbered[coords]

    def tiles(self, tilings: int, floats: list[float], ints: tuple[int, ...] = ()) -> list[int]:
        q = [math.floor(f * tilings) for f in floats]
        out = []
        for tiling in range(tilings):
            coords, b = [tiling], tiling
            for qf in q:
                coords.append((qf + b) // tilings)
                b += tiling * 2
            out.append(self.index((*coords, *ints)))
        return out


def test_the_manual_s_example():
    """tiles3's reference manual: IHT(1024), 8 tilings, these points in this order
    (the floats given as they are: a box of 100 tiles over [-50, 50] scales by 1)."""
    coder = TileCoder([-50, -50], [50, 50], tilings=8, tiles_per_dim=100, hashed_size=1024)
    assert coder.tiles([3.6, 7.21]).tolist() == [0, 1, 2, 3, 4, 5, 6, 7]
    assert coder.tiles([3.7, 7.21]).tolist() == [0, 1, 2, 8, 4, 5, 6, 7]
    assert coder.tiles([4, 7]).tolist() == [9, 10, 11, 8, 4, 12, 6, 7]
    assert coder.tiles([-37.2, 7]).tolist() == [13, 14, 15, 16, 17, 18, 19, 20]
    assert coder.tiles([3.6, 7.21]).tolist() == [0, 1, 2, 3, 4, 5, 6, 7]  # seen: the same


@pytest.mark.parametrize("size", [4096, 60])  # roomy, and full after a few points
def test_tiles3_on_random_points_with_actions(size):
    """The book's Mountain Car use: scaled points and the action as an int."""
    low, high = np.array([-1.2, -0.07]), np.array([0.5, 0.07])
    coder = TileCoder(low, high, tilings=8, tiles_per_dim=8, hashed_size=size)
    ref = Tiles3(size)
    scale = 8 / (high - low)
    rng = np.random.default_rng(0)
    for _ in range(500):
        x = rng.uniform(low, high)
        a = int(rng.integers(3))
        assert coder.tiles(x, [a]).tolist() == ref.tiles(8, list(x * scale), (a,))
    assert int(coder.table.counts[1]) == ref.overfull
    assert (ref.overfull > 0) == (size == 60)


def test_python_s_tuple_hash():
    rng = np.random.default_rng(1)
    for _ in range(2_000):
        width = int(rng.integers(0, 7))
        key = (
            rng.integers(-(2**62), 2**62, width)
            if rng.random() < 0.5
            else rng.integers(-3, 3, width)
        )
        assert python_tuple_hash(key, width) == hash(tuple(int(k) for k in key))


def test_dense_tiles_are_the_same_partition():
    """Two points share a dense feature in a tiling exactly when tiles3 gives them the
    same tile there: the layouts differ only in the numbers."""
    low, high = [-1.2, -0.07], [0.5, 0.07]
    dense = TileCoder(low, high, tilings=8, tiles_per_dim=8)
    hashed = TileCoder(low, high, tilings=8, tiles_per_dim=8, hashed_size=4096)
    rng = np.random.default_rng(2)
    points = rng.uniform(low, high, (300, 2))
    D = np.array([dense.tiles(p) for p in points])
    H = np.array([hashed.tiles(p) for p in points])
    assert ((D >= 0) & (D < dense.n_features)).all()
    assert (D // dense.spec.per_tiling == np.arange(8)).all()  # tiling t in block t
    assert np.array_equal(D[:, None, :] == D[None, :, :], H[:, None, :] == H[None, :, :])


def test_offsets_are_the_book_s():
    """One tile wide per 1/tiles_per_dim of the range; tiling t shifted by t/T of a tile
    in the first variable and 3t/T in the second (the first odd numbers)."""
    coder = TileCoder([0.0, 0.0], [1.0, 1.0], tilings=4, tiles_per_dim=1)
    # a point moved by a quarter tile in x crosses tiling 3's edge only (3/4 + 1/4 = 1)
    a, b = coder.tiles([0.0, 0.0]), coder.tiles([0.25, 0.0])
    assert (a != b).tolist() == [False, False, False, True]
    # in y tiling t is shifted by 3t/4 of a tile, 0, 3/4, 1/2 and 1/4 past whole tiles:
    # only tiling 1's edge lies a quarter tile up
    c = coder.tiles([0.0, 0.25])
    assert (a != c).tolist() == [False, True, False, False]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"low": [0, 1], "high": [1]}, "two lists of one length"),
        ({"low": [1.0], "high": [0.0]}, "below its high"),
        ({"low": [0.0], "high": [float("inf")]}, "finite"),
        ({"low": [0.0], "high": [1.0], "tilings": 0}, r"tilings must be an integer in \[1,"),
        ({"low": [0.0], "high": [1.0], "tiles_per_dim": [2, 2]}, "must give 1 numbers"),
        ({"low": [0.0], "high": [1.0], "hashed_size": -5}, "hashed_size"),
        ({"low": [0.0] * 8, "high": [1.0] * 8, "tiles_per_dim": 1000}, "give hashed_size"),
    ],
)
def test_bad_coders_are_refused(kwargs, message):
    with pytest.raises(UserError, match=message):
        TileCoder(**kwargs)


def test_bad_points_are_refused():
    coder = TileCoder([0.0, 0.0], [1.0, 1.0])
    for bad in ([0.5], [0.5, float("nan")], "ab"):
        with pytest.raises(UserError, match="a point must be 2"):
            coder.tiles(bad)
    with pytest.raises(UserError, match="hashed tiles only"):
        coder.tiles([0.5, 0.5], [1])
