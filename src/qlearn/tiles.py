"""``TileCoder``: continuous states as the binary features of tile coding (Sutton and
Barto, 2nd edition, section 9.5.4), the tilings of Sutton's tiles3 software.

Each variable's range [low, high] is cut into ``tiles_per_dim`` tiles; ``tilings``
copies of that grid, offset from each other by the book's asymmetric offsets,
give ``tilings`` active features for every point. The coordinates are tiles3's
own, so ``hashed_size=N`` numbers them as tiles3's ``IHT(N)`` does (in the order
first met, then hashing once full); without it each tiling's tiles are numbered
densely (no table, no collisions, the same partition of the space).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qlearn.errors import (
    ModelFileError,
    UserError,
    affordable,
    integer_in,
    is_integer,
    positive_int,
    shown,
)
from qlearn.kernels.tiles import (
    IndexHashTable,
    TileSpec,
    iht_index,
    index_hash_table,
    no_table,
    tile_features,
    tile_spec,
)

MAX_INTS = 8  # integers a ``tiles`` call may add to the coordinates (tiles3's ints)
# A point's coordinate in a tiling is floor(x * tiles_per_dim * tilings): with these
# bounds it stays below 2**47, exact in float64 and int64 (tiles3 uses 8 to 64 tilings).
MOST_TILINGS = 2**16
MOST_TILES_PER_DIM = 2**31


class TileCoder:
    """Tile coding of points in a box [low, high] of D variables.

    Parameters
    ----------
    low, high : array_like of float, shape (D,)
        The box. Values outside it are read as the nearest bound.
    tilings : int, default 8
        T, the number of tilings: each point has T active features.
    tiles_per_dim : int or sequence of int, default 8
        Tiles across each variable's range, in one tiling (one tile is
        (high - low) / tiles_per_dim wide; each tiling has one or two more to cover
        its offset).
    hashed_size : int, optional
        Number the features as tiles3's IHT of this size does (the book's Mountain
        Car: 2048), instead of densely.

    Attributes
    ----------
    n_features : int
        How many distinct features there can be (hashed: ``hashed_size``).

    Examples
    --------
    >>> coder = TileCoder([-1.2, -0.07], [0.5, 0.07], tilings=8, tiles_per_dim=8)
    >>> coder.tiles([-0.5, 0.0]).shape, coder.n_features
    ((8,), 880)
    """

    def __init__(
        self,
        low: ArrayLike,
        high: ArrayLike,
        tilings: int = 8,
        tiles_per_dim: int | Sequence[int] = 8,
        hashed_size: int | None = None,
    ) -> None:
        self.low, self.high = _box(low, high)
        D = len(self.low)
        self.tilings = integer_in("tilings", tilings, 1, MOST_TILINGS)
        self.tiles_per_dim = _per_dim(tiles_per_dim, D)
        _exact_coordinates(self.low, self.high, self.tilings, self.tiles_per_dim)
        if hashed_size is not None:
            hashed_size = positive_int("hashed_size", hashed_size)
            affordable(8.0 * (D + 4) * hashed_size, f"a hash table of {hashed_size:,} tiles")
        self.hashed_size = hashed_size
        self.spec: TileSpec = tile_spec(
            self.low, self.high, self.tilings, self.tiles_per_dim, hashed_size is not None
        )
        dense = float(self.tilings) * self.spec.per_tiling
        if hashed_size is None and (dense > 2**40 or self.spec.per_tiling == 0):
            raise UserError(
                f"{self.tilings} tilings of {self.tiles_per_dim.tolist()} tiles are "
                f"{dense:.3g} features: give hashed_size, or fewer tiles"
            )
        self.n_features = int(hashed_size if hashed_size is not None else dense)
        self.table: IndexHashTable = (
            index_hash_table(hashed_size, D + 1 + MAX_INTS) if hashed_size else no_table()
        )

    @property
    def dims(self) -> int:
        """D, the variables of a point."""
        return len(self.low)

    def __repr__(self) -> str:
        hashed = "" if self.hashed_size is None else f", hashed_size={self.hashed_size}"
        return (
            f"TileCoder(low={self.low.tolist()}, high={self.high.tolist()}, "
            f"tilings={self.tilings}, tiles_per_dim={self.tiles_per_dim.tolist()}{hashed})"
        )

    def tiles(self, x: ArrayLike, ints: Sequence[int] = ()) -> NDArray[np.int64]:
        """The T active features of point x: where hashed, tiles3's
        ``tiles(iht, T, x * scale, ints)`` (numbering new tiles as it does); else the
        dense tile numbers (``ints`` must then be empty).

        Parameters
        ----------
        x : array_like of float, shape (D,)
        ints : sequence of int
            More coordinates (tiles3's ``ints``: an action, say); hashed only.

        Returns
        -------
        ndarray of int64, shape (T,)

        Raises
        ------
        UserError
            A point of another length or not finite, or ints where they cannot go.

        Examples
        --------
        >>> coder = TileCoder([-50, -50], [50, 50], tilings=8, tiles_per_dim=100,
        ...                   hashed_size=1024)
        >>> coder.tiles([3.6, 7.21]).tolist()
        [0, 1, 2, 3, 4, 5, 6, 7]
        >>> coder.tiles([3.7, 7.21]).tolist()
        [0, 1, 2, 8, 4, 5, 6, 7]
        """
        point = self.point(x)
        extra = _ints(ints)
        if len(extra) and self.hashed_size is None:
            raise UserError("ints go into hashed tiles only: give the coder a hashed_size")
        if len(extra) > MAX_INTS:
            raise UserError(f"at most {MAX_INTS} ints, got {len(extra)}")
        out = np.zeros(self.tilings, np.int64)
        key = np.zeros(self.dims + 1 + MAX_INTS, np.int64)
        tile_features(self.spec, self.table, point, extra, len(extra), key, False, out)
        return out

    def point(self, x: ArrayLike) -> NDArray[np.float64]:
        """``x`` checked: D finite numbers, as float64.

        Parameters
        ----------
        x : array_like of float

        Returns
        -------
        ndarray of float64, shape (D,)

        Examples
        --------
        >>> TileCoder([0], [1]).point([0.5])
        array([0.5])
        """
        try:
            point = np.asarray(x, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise UserError(f"a point must be {self.dims} numbers, got {shown(x)}") from None
        if point.shape != (self.dims,) or not np.isfinite(point).all():
            raise UserError(f"a point must be {self.dims} finite numbers, got {shown(x)}")
        return point

    def to_json(self) -> dict[str, Any]:
        """The coder's settings (its table's contents go with ``arrays``).

        Returns
        -------
        dict

        Examples
        --------
        >>> TileCoder([0], [1], tilings=4).to_json()["tilings"]
        4
        """
        return {
            "low": self.low.tolist(),
            "high": self.high.tolist(),
            "tilings": self.tilings,
            "tiles_per_dim": self.tiles_per_dim.tolist(),
            "hashed_size": self.hashed_size,
        }

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The hash table's numbered tiles, to save (empty for a dense coder).

        Returns
        -------
        dict of str to ndarray

        Examples
        --------
        >>> sorted(TileCoder([0], [1], hashed_size=16).arrays())
        ['iht_keys', 'iht_widths']
        """
        if self.hashed_size is None:
            return {}
        n = int(self.table.counts[0])
        return {"iht_keys": self.table.keys[:n], "iht_widths": self.table.widths[:n]}

    @classmethod
    def from_saved(cls, settings: Any, arrays: dict[str, NDArray[Any]], path: str) -> TileCoder:
        """The coder ``to_json`` and ``arrays`` describe, its hash table rebuilt from
        the numbered tiles (checked, never trusted).

        Parameters
        ----------
        settings : dict
        arrays : dict of str to ndarray
        path : str
            The file, to name in errors.

        Returns
        -------
        TileCoder

        Raises
        ------
        ModelFileError
            Settings or tiles that no coder has.

        Examples
        --------
        >>> coder = TileCoder([0], [1], hashed_size=16)
        >>> _ = coder.tiles([0.3])
        >>> int(TileCoder.from_saved(coder.to_json(), coder.arrays(), "m.npz").table.counts[0])
        8
        """
        try:
            coder = cls(
                settings["low"],
                settings["high"],
                settings["tilings"],
                settings["tiles_per_dim"],
                settings["hashed_size"],
            )
        except (KeyError, TypeError, UserError) as e:
            raise ModelFileError(f"{path}: corrupt qlearn model file (tile coder: {e})") from None
        if coder.hashed_size is not None:
            _refill(coder, arrays, path)
        return coder


def _box(low: ArrayLike, high: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    try:
        lo = np.asarray(low, dtype=np.float64).reshape(-1)
        hi = np.asarray(high, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise UserError(f"low and high must be numbers, got {shown(low)}, {shown(high)}") from None
    if lo.shape != hi.shape or len(lo) == 0:
        raise UserError(f"low and high must be two lists of one length, got {shown(low)}, "
                        f"{shown(high)}")  # fmt: skip
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (lo < hi).all()):
        raise UserError(
            f"each low must be finite and below its high, got low={lo.tolist()}, high={hi.tolist()}"
        )
    return lo, hi


def _ints(ints: Any) -> NDArray[np.int64]:
    """tiles3's ``ints`` as int64: integers (not bools) within int64, else a UserError."""
    values = list(ints) if isinstance(ints, (list, tuple, np.ndarray)) else None
    if values is None or not all(
        is_integer(v) and -(2**63) <= v < 2**63
        for v in values
    ):  # fmt: skip
        raise UserError(f"ints must be a list of integers within int64, got {shown(ints)}")
    return np.array(values, dtype=np.int64).reshape(-1)


def _exact_coordinates(
    low: NDArray[np.float64], high: NDArray[np.float64], tilings: int, per_dim: NDArray[np.int64]
) -> None:
    """A UserError where a point of the box would have a tile coordinate,
    floor(x * tiles_per_dim / (high - low) * tilings), past 2**53: float64 no longer
    holds it exactly (or the width high - low is no finite number)."""
    with np.errstate(over="ignore", invalid="ignore"):
        width = high - low
        reach = np.maximum(np.abs(low), np.abs(high)) / width * per_dim * float(tilings)
    if not (np.isfinite(width).all() and np.isfinite(reach).all() and (reach < 2.0**53).all()):
        raise UserError(
            f"the box low={low.tolist()}, high={high.tolist()} with {tilings} tilings of "
            f"{per_dim.tolist()} tiles puts tile coordinates past 2**53: give a narrower "
            "box, nearer 0, or fewer tiles"
        )


def _per_dim(tiles_per_dim: Any, D: int) -> NDArray[np.int64]:
    values = [tiles_per_dim] * D if not isinstance(tiles_per_dim, Sequence) else tiles_per_dim
    if len(values) != D:
        raise UserError(f"tiles_per_dim must give {D} numbers, got {shown(tiles_per_dim)}")
    return np.array(
        [integer_in("tiles_per_dim", v, 1, MOST_TILES_PER_DIM) for v in values], dtype=np.int64
    )


def _refill(coder: TileCoder, arrays: dict[str, NDArray[Any]], path: str) -> None:
    """Number the saved tiles again, in order, in the coder's fresh table."""
    keys, widths = arrays.get("iht_keys"), arrays.get("iht_widths")
    table = coder.table
    size, width = table.keys.shape
    if (
        keys is None
        or widths is None
        or keys.dtype != np.int64
        or widths.dtype != np.int64
        or keys.ndim != 2
        or keys.shape[1] != width
        or widths.shape != (keys.shape[0],)
        or keys.shape[0] > size
        or not ((widths >= 1) & (widths <= width)).all()
    ):
        raise ModelFileError(f"{path}: corrupt qlearn model file (the tile hash table)")
    for n in range(keys.shape[0]):
        if iht_index(table, keys[n], int(widths[n]), False) != n:
            raise ModelFileError(
                f"{path}: corrupt qlearn model file (tile {n} of the hash table repeats one)"
            )
    table.counts[1] = 0
