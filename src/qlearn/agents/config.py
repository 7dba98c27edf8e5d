"""What a tabular agent is given (TabularConfig) and what a fit gives back (TrainResult,
a RunResult), and the two helpers every config dataclass shares."""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import asdict, dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError, is_real, unit_interval
from qlearn.kernels.codes import Trace
from qlearn.schedules import Schedule, as_schedule

C = TypeVar("C")
R = TypeVar("R", bound="RateConfig")


def known_fields(cls: Any, d: Any, what: str) -> dict[str, Any]:
    """A copy of ``d``, a config dataclass's fields as a file or a caller gave them; a
    UserError naming any key the dataclass does not have (and, for a name the class
    lists in its ``renamed``, the names that replaced it)."""
    if not isinstance(d, dict):
        raise UserError(f"{what} must be a mapping of names to values, got {type(d).__name__}")
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(d) - set(names))
    renamed = [k for k in unknown if k in getattr(cls, "renamed", {})]
    if renamed:
        k = renamed[0]
        raise UserError(f"{k} was replaced by {cls.renamed[k]}")
    if unknown:
        raise UserError(f"unknown {what} {unknown}; valid: {', '.join(names)}")
    return dict(d)


def document_fields(cls: type[C]) -> type[C]:
    """A config dataclass whose docstring gains an Attributes section (numpydoc) from
    its fields' help, the text the CLI's options show: one text for both.

    Examples
    --------
    >>> "epsilon : float | Schedule, default 0.1" in TabularConfig.__doc__
    True
    """
    lines = ["Attributes", "----------"]
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        factory: Any = f.default_factory
        default = f.default if f.default is not dataclasses.MISSING else factory()
        lines += [f"{f.name} : {f.type}, default {default!r}", f"    {f.metadata.get('help', '')}"]
    doc = inspect.cleandoc(cls.__doc__ or "")
    head, sep, examples = doc.partition("Examples\n--------")
    cls.__doc__ = (
        head.rstrip() + "\n\n" + "\n".join(lines) + ("\n\n" + sep + examples if sep else "")
    )
    return cls


def make_config(cls: type[C], config: C | None, overrides: dict[str, Any]) -> C:
    """``config`` as given, or ``cls(**overrides)``, never both: what an agent's
    ``__init__(config=None, **hyperparameters)`` builds."""
    if config is not None:
        if overrides:
            raise UserError(f"give a {cls.__name__} or keyword arguments, not both")
        if not isinstance(config, cls):
            raise UserError(f"config must be a {cls.__name__}, got {type(config).__name__}")
        return config
    return cls(**known_fields(cls, overrides, "hyperparameters"))


TRACES = tuple(t.name.lower() for t in Trace)  # the trace kinds, as configs name them


def check_traces(lam: Any, trace: Any) -> None:
    """A UserError unless ``lam`` is a number in [0, 1] and ``trace`` a trace kind: the
    checks of every config with eligibility traces (the table's and the linear ones).

    Examples
    --------
    >>> check_traces(0.9, "dutch")
    >>> check_traces(0.9, "sticky")
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: trace must be one of replacing, accumulating, dutch, got 'sticky'
    """
    if not is_real(lam):
        raise UserError(f"lam must be a number in [0, 1], got {lam!r}")
    unit_interval("lam", lam)
    if trace not in TRACES:
        raise UserError(f"trace must be one of {', '.join(TRACES)}, got {trace!r}")


def _show(v: float | Schedule) -> str:
    return repr(v) if isinstance(v, Schedule) else str(v)


@dataclass(frozen=True)
class RateConfig:
    """What every value-learning agent's config has: alpha, gamma, epsilon and the
    penalty threshold, checked, and JSON with schedules as their four fields. The
    configs of the agents subclass it (TabularConfig, LinearConfig).

    Examples
    --------
    >>> RateConfig(alpha=0.5).to_json()["alpha"]
    0.5
    """

    alpha: float | Schedule = field(
        default=0.1, metadata={"help": "step size alpha, in (0, 1] (or a schedule)"}
    )
    gamma: float = field(default=0.6, metadata={"help": "discount factor gamma, in [0, 1]"})
    epsilon: float | Schedule = field(
        default=0.1, metadata={"help": "exploration rate epsilon, in [0, 1] (or a schedule)"}
    )
    penalty_threshold: float = field(
        default=-10.0, metadata={"help": "rewards at or below this count as penalties"}
    )

    @property
    def signed_gamma(self) -> float:
        """The factor on the next state's value: gamma (a zero-sum table's is -gamma).

        Examples
        --------
        >>> RateConfig().signed_gamma == RateConfig().gamma
        True
        """
        return float(self.gamma)

    def __post_init__(self) -> None:
        for name, low_open in (("alpha", True), ("epsilon", False)):
            value = getattr(self, name)
            if isinstance(value, str):  # "linear:1:0.05:50000", as the command line writes it
                value = as_schedule(value)
                object.__setattr__(self, name, value)
            for bound in as_schedule(value).bounds():
                try:
                    unit_interval(name, bound, open_low=low_open)
                except UserError:
                    interval = "(0, 1]" if low_open else "[0, 1]"
                    raise UserError(f"{name} must be in {interval}, got {_show(value)}") from None
        unit_interval("gamma", self.gamma)
        threshold = self.penalty_threshold
        if not is_real(threshold):
            raise UserError(f"penalty_threshold must be a number, got {threshold!r}")
        if not np.isfinite(threshold):
            raise UserError(f"penalty_threshold must be finite, got {threshold}")

    def to_json(self) -> dict[str, Any]:
        """The config as JSON, schedules as their four fields.

        Returns
        -------
        dict

        Examples
        --------
        >>> TabularConfig().to_json()['alpha']
        0.1
        """
        d = asdict(self)
        for k in ("alpha", "epsilon"):
            v = getattr(self, k)
            d[k] = v.to_json() if isinstance(v, Schedule) else v
        return d

    @classmethod
    def from_json(cls: type[R], d: dict[str, Any]) -> R:
        """The config a file holds; an unknown key is refused, naming it.

        Parameters
        ----------
        d : dict
            What ``to_json`` wrote.

        Returns
        -------
        RateConfig
            Of this class.

        Raises
        ------
        UserError
            An unknown key or a bad value.

        Examples
        --------
        >>> TabularConfig.from_json({'gamma': 0.9}).gamma
        0.9
        """
        kw = known_fields(cls, d, "hyperparameters")
        for k in ("alpha", "epsilon"):
            if isinstance(kw.get(k), dict):
                kw[k] = as_schedule(kw[k])
        return cls(**kw)


@document_fields
@dataclass(frozen=True)
class TabularConfig(RateConfig):
    """Hyperparameters of a tabular TD agent (the field docs are the CLI's help).

    Examples
    --------
    >>> TabularConfig(alpha=0.5).gamma
    0.6
    """

    zero_sum: bool = field(
        default=False,
        metadata={
            "help": "self-play in a two-player zero-sum game of alternating moves: s' is "
            "the opponent's turn, so its value counts against the mover "
            "(target r - gamma max_a' Q(s', a'), negamax)"
        },
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.zero_sum, (bool, np.bool_)):
            raise UserError(f"zero_sum must be True or False, got {self.zero_sum!r}")

    @property
    def signed_gamma(self) -> float:
        """The factor on the next state's value: gamma, or -gamma in zero-sum self-play."""
        return -self.gamma if self.zero_sum else self.gamma


@dataclass(frozen=True)
class RunResult:
    """What one fit of any agent did: counts, time, and the per-episode curves.

    Attributes
    ----------
    episodes, steps : int
        What the fit ran.
    seconds : float
        Its time.
    seed : int
        The seed it ran with.
    returns : ndarray
        Each episode's return.
    lengths : ndarray of int64
        Each episode's steps.

    Examples
    --------
    >>> import qlearn
    >>> r = qlearn.QLearning().fit("taxi", episodes=100, seed=0)
    >>> r.episodes, len(r.returns)
    (100, 100)
    """

    episodes: int
    steps: int
    seconds: float
    seed: int
    returns: NDArray[np.float64]
    lengths: NDArray[np.int64]

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.seconds if self.seconds > 0 else float("inf")


@dataclass(frozen=True)
class TrainResult(RunResult):
    """What one fit of a tabular agent did; also each episode's penalties.

    Attributes
    ----------
    penalties : ndarray of int64
        Each episode's rewards at or below the penalty threshold.

    Examples
    --------
    >>> import qlearn
    >>> qlearn.QLearning().fit("taxi", episodes=100, seed=0).penalties.shape
    (100,)
    """

    penalties: NDArray[np.int64]
