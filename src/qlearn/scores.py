"""What every application reports, and the statistics its reports rest on.

A scored policy or controller is one ``Scored`` value: its figure, a 95% interval
where the figure was sampled rather than computed exactly, its policy where it has
one, and ``to_json``. An application's record is ``Scored`` itself or a small
subclass that names its figure and adds its own (the traffic intersection's queue,
the news bandit's regret curve). The intervals and the categorical draw that the
applications' simulations use are here once.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qlearn.errors import UserError

Z95 = 1.959963984540054  # the standard normal's 97.5% point: a two-sided 95% interval


@dataclass(frozen=True)
class Scored:
    """A policy's or a controller's figure: ``value``, a 95% interval [low, high] where
    it was sampled (None where it is exact), and the policy (one action a state) where
    the controller is one.

    A subclass names its figure (``value_name``, the key ``to_json`` gives it) and adds
    fields for further figures, which ``to_json`` writes in the order they are declared.

    Attributes
    ----------
    value : float
        The figure.
    policy : ndarray of int64, optional
        One action a state, for a controller that is a policy.
    low, high : float, optional
        A 95% interval, where the figure was sampled.
    value_name : str
        The figure's key in ``to_json`` (a class attribute).
    has_policy : bool
        Whether ``to_json`` writes the policy (a class attribute).

    Examples
    --------
    >>> Scored(0.5, low=0.4, high=0.6).to_json()
    {'value': 0.5, 'low': 0.4, 'high': 0.6, 'policy': None}
    >>> Scored(1.0, np.array([0, 2])).to_json()
    {'value': 1.0, 'policy': [0, 2]}
    """

    value: float
    policy: NDArray[np.int64] | None = field(default=None, repr=False)
    low: float | None = None
    high: float | None = None

    value_name: ClassVar[str] = "value"
    has_policy: ClassVar[bool] = True  # False: a controller that is never a policy

    def covers(self, x: float) -> bool:
        """Whether ``x`` lies in the interval (False where there is none).

        Parameters
        ----------
        x : float

        Returns
        -------
        bool

        Examples
        --------
        >>> Scored(1.0, low=0.5, high=1.5).covers(1.2), Scored(1.0).covers(1.0)
        (True, False)
        """
        return self.low is not None and self.high is not None and self.low <= x <= self.high

    def actions(self) -> NDArray[np.int64]:
        """The policy, of a controller that is one (a UserError for one that is not).

        Returns
        -------
        ndarray of int64

        Raises
        ------
        UserError
            A controller without a policy.

        Examples
        --------
        >>> Scored(0.0, np.array([1, 0])).actions().tolist()
        [1, 0]
        """
        if self.policy is None:
            raise UserError(f"this controller ({self.value_name} {self.value:g}) is no policy")
        return self.policy

    def figures(self) -> dict[str, Any]:
        """The subclass's own fields, as ``to_json`` writes them (arrays as lists).

        Returns
        -------
        dict

        Examples
        --------
        >>> Scored(0.0).figures()
        {}
        """
        base = {f.name for f in dataclasses.fields(Scored)}
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name not in base:
                v = getattr(self, f.name)
                out[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    def to_json(self) -> dict[str, Any]:
        """The figure under its name, the subclass's figures, the interval where there
        is one, and the policy (None for a controller that is not one).

        Returns
        -------
        dict

        Examples
        --------
        >>> Scored(2.0, np.array([1])).to_json()
        {'value': 2.0, 'policy': [1]}
        """
        out: dict[str, Any] = {self.value_name: self.value, **self.figures()}
        if self.low is not None:
            out["low"], out["high"] = self.low, self.high
        if self.has_policy:
            out["policy"] = None if self.policy is None else self.policy.tolist()
        return out


def mean_interval(samples: ArrayLike, *, batches: int | None = None) -> Scored:
    """The mean of ``samples`` with a 95% normal interval: from their sample standard
    deviation over sqrt(n) where the samples are independent (episodes on their own
    seeds), or from ``batches`` batch means where they are one correlated run (the
    run cut into that many equal batches; a remainder at the end is left out).

    Parameters
    ----------
    samples : array_like
        Finite numbers.
    batches : int, optional
        Batch means of this many batches, for one correlated run.

    Returns
    -------
    Scored
        The mean as ``value``, with ``low`` and ``high``.

    Raises
    ------
    UserError
        No samples, a non-finite one, or a bad number of batches.

    Examples
    --------
    >>> s = mean_interval([1.0, 2.0, 3.0, 4.0])
    >>> s.value, round(s.low, 4), round(s.high, 4)
    (2.5, 1.2348, 3.7652)
    >>> mean_interval(np.arange(1000.0), batches=10).value
    499.5
    """
    x = np.asarray(samples, dtype=np.float64).ravel()
    if x.size == 0 or not np.isfinite(x).all():
        raise UserError("an interval needs at least one sample, all of them finite")
    mean = float(x.mean())
    if batches is not None:
        if not 2 <= batches <= x.size:
            raise UserError(f"batches must be 2 to {x.size}, got {batches}")
        means = x[: x.size - x.size % batches].reshape(batches, -1).mean(axis=1)
        half = Z95 * float(means.std(ddof=1)) / math.sqrt(batches)
    elif x.size > 1:
        half = Z95 * float(x.std(ddof=1)) / math.sqrt(x.size)
    else:
        half = math.nan
    return Scored(mean, low=mean - half, high=mean + half)


def wilson_interval(successes: float, n: int) -> tuple[float, float]:
    """The Wilson score 95% interval of a proportion: ``successes`` of ``n`` trials.

    Parameters
    ----------
    successes : float
        Successes seen.
    n : int
        Trials.

    Returns
    -------
    tuple of float
        (low, high).

    Raises
    ------
    UserError
        Counts that are no proportion.

    Examples
    --------
    >>> [round(x, 4) for x in wilson_interval(5, 10)]
    [0.2366, 0.7634]
    """
    if n <= 0 or not 0 <= successes <= n:
        raise UserError(f"a proportion needs 0 <= successes <= n and n > 0, got {successes}/{n}")
    p = successes / n
    centre = (p + Z95**2 / (2 * n)) / (1 + Z95**2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / (1 + Z95**2 / n)
    return centre - half, centre + half


def categorical(cdf: NDArray[np.float64], u: Any) -> Any:
    """The outcome a uniform draw ``u`` (a number or an array of them) picks from the
    cumulative probabilities ``cdf``: the first whose cdf exceeds u (as Gymnasium's
    ``categorical_sample``), and the last one where rounding leaves u at or past the
    end of the cdf.

    Parameters
    ----------
    cdf : ndarray
        Cumulative probabilities.
    u : float or ndarray
        Uniform draws in [0, 1).

    Returns
    -------
    int or ndarray
        The outcome each draw picks.

    Examples
    --------
    >>> cdf = np.cumsum([0.2, 0.5, 0.3])
    >>> categorical(cdf, 0.1), categorical(cdf, 0.7), categorical(cdf, 0.9999999999999999)
    (0, 2, 2)
    >>> categorical(cdf, np.array([0.25, 0.95])).tolist()
    [1, 2]
    """
    k = np.searchsorted(cdf, u, side="right")
    last = len(cdf) - 1
    return min(int(k), last) if np.ndim(k) == 0 else np.minimum(k, last)
