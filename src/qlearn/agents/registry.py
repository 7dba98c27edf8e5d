"""Every learner qlearn offers, declared once: its name, its family, its class, and
the options it reads beyond the one-step TD settings. ``qlearn train --algo``, a
sweep's ``algo``, the page's learner choice, ``qlearn eval`` and ``qlearn export``
read this registry, so a learner is offered on every surface where its family makes
sense, and a new one is one declaration.

The family says what a learner can do:

- ``one-step``, ``multistep``, ``dyna``: a Q-table (Discrete states and actions, or a
  model); trained for a number of episodes; a run in pieces (``TrainingRun``);
  saved as a tabular file;
- ``linear``: a weight vector over tile-coded Box states; episodes; a linear file;
- ``dqn``: a network (the dqn extra, loaded only when used); steps; a DQN file.
"""

from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from qlearn.envs.adapters import spaces_of
from qlearn.errors import UserError

FAMILIES = ("one-step", "multistep", "dyna", "linear", "dqn")
TABLE_FAMILIES = ("one-step", "multistep", "dyna")


@dataclass(frozen=True)
class Learner:
    """One learner: what the surfaces need to offer it.

    Attributes
    ----------
    name : str
        Its name everywhere (``--algo``, a sweep's ``algo``, a saved file's).
    family : str
        One of ``FAMILIES``.
    target : str
        Its class, as ``"module:Class"`` (imported when first used).
    config : str
        Its config's class, as ``"module:Class"`` (importable without the extras).
    options : tuple of str
        The fields of its config it reads beyond the one-step TD settings (alpha,
        gamma, epsilon and the like): an option of another learner is refused.

    Examples
    --------
    >>> import qlearn
    >>> learner("tree-backup").options
    ('n', 'target_epsilon')
    >>> learner("dqn").budget, learner("q").budget
    ('steps', 'episodes')
    """

    name: str
    family: str
    target: str
    config: str
    options: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise UserError(f"unknown family {self.family!r}; valid: {', '.join(FAMILIES)}")

    @property
    def table(self) -> bool:
        """Whether it learns a Q-table (Discrete states and actions)."""
        return self.family in TABLE_FAMILIES

    @property
    def budget(self) -> str:
        """What its training is counted in: ``"steps"`` (DQN) or ``"episodes"``."""
        return "steps" if self.family == "dqn" else "episodes"

    @property
    def file_kind(self) -> str:
        """The kind its saved file says: ``"tabular"``, ``"linear"`` or ``"dqn"``."""
        return "tabular" if self.table else self.family

    def load(self) -> Any:
        """Its class, imported (the DQN's loads torch).

        Returns
        -------
        type

        Examples
        --------
        >>> import qlearn
        >>> learner("sarsa").load().__name__
        'Sarsa'
        """
        return _imported(self.target)

    def check_spaces(self, env: Any) -> None:
        """Refuse ``env`` (a Gymnasium env) where its spaces are not the family's: a table
        needs Discrete states and actions, a linear learner a flat Box of states, every
        learner Discrete actions.

        Parameters
        ----------
        env : gymnasium.Env

        Raises
        ------
        UserError
            The spaces it has, and what the learner needs.

        Examples
        --------
        >>> import gymnasium as gym, qlearn
        >>> learner("linear-sarsa").check_spaces(gym.make("MountainCar-v0"))
        >>> learner("q").check_spaces(gym.make("MountainCar-v0"))
        Traceback (most recent call last):
        ...
        qlearn.errors.UserError: a Q-table needs Discrete observation and action spaces, ...
        """
        obs, act = env.observation_space, env.action_space
        if self.table:
            spaces_of(env)
            return
        if not isinstance(act, gym.spaces.Discrete):
            raise UserError(f"{self.name} needs Discrete actions, got {act}")
        if self.family == "linear" and not (
            isinstance(obs, gym.spaces.Box) and len(obs.shape) == 1
        ):
            raise UserError(
                f"{self.name} learns over a flat Box of states, got {obs} (a table learner "
                "takes Discrete states)"
            )

    def settings(self) -> tuple[str, ...]:
        """The fields of its config it reads: all of them but the options only the other
        learners of that config read (``kappa`` is Dyna-Q+'s, not Dyna-Q's).

        Returns
        -------
        tuple of str

        Examples
        --------
        >>> import qlearn
        >>> "kappa" in learner("dyna-q").settings(), "kappa" in learner("dyna-q-plus").settings()
        (False, True)
        """
        others = {o for x in _REGISTRY.values() if x.config == self.config for o in x.options}
        unread = others - set(self.options)
        return tuple(f.name for f in dataclasses.fields(self.config_class) if f.name not in unread)

    @property
    def config_class(self) -> Any:
        """Its config's class (``TabularConfig``, ``DynaConfig``, ``DQNConfig``, ...),
        imported without loading the learner's extra."""
        return _imported(self.config)


def _imported(ref: str) -> Any:
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


_REGISTRY: dict[str, Learner] = {}


def declare_learner(
    name: str, family: str, target: str, config: str, options: tuple[str, ...] = ()
) -> None:
    """Add a learner to the registry (its module calls this once, where the class is).

    Parameters
    ----------
    name, family, target, config, options
        As ``Learner``'s.

    Raises
    ------
    UserError
        Another learner of that name is declared.

    Examples
    --------
    >>> import qlearn
    >>> declare_learner(  # the same again: a no-op
    ...     "q", "one-step", "qlearn.agents.tabular:QLearning", "qlearn.agents.config:TabularConfig"
    ... )
    """
    entry = Learner(name, family, target, config, tuple(options))
    known = _REGISTRY.get(name)
    if known is not None and known != entry:
        raise UserError(f"the learner {name!r} is declared twice")
    _REGISTRY[name] = entry


def learners(*families: str) -> tuple[Learner, ...]:
    """The declared learners of ``families`` (all where none is given), family by
    family in ``FAMILIES``'s order, each family's in the order declared.

    Parameters
    ----------
    *families : str
        Families from ``FAMILIES``.

    Returns
    -------
    tuple of Learner

    Examples
    --------
    >>> import qlearn
    >>> [x.name for x in learners("linear")]
    ['linear-sarsa', 'linear-q']
    """
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        raise UserError(f"unknown family {unknown[0]!r}; valid: {', '.join(FAMILIES)}")
    chosen = [x for x in _REGISTRY.values() if not families or x.family in families]
    return tuple(sorted(chosen, key=lambda x: FAMILIES.index(x.family)))  # stable


def learner(name: str) -> Learner:
    """The learner called ``name``.

    Parameters
    ----------
    name : str

    Returns
    -------
    Learner

    Raises
    ------
    UserError
        No such learner (the message lists them).

    Examples
    --------
    >>> import qlearn
    >>> learner("dyna-q").family
    'dyna'
    """
    if name not in _REGISTRY:
        raise UserError(f"unknown learner {name!r}; valid: {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def saved_class(name: Any, kind: str) -> Any:
    """The class of the learner ``name`` whose files are of ``kind``, or None (a file's
    ``algorithm`` that no learner of that kind has).

    Parameters
    ----------
    name : Any
        A file's ``algorithm``.
    kind : str
        Its ``kind``: ``"tabular"``, ``"linear"`` or ``"dqn"``.

    Returns
    -------
    type or None

    Examples
    --------
    >>> import qlearn
    >>> saved_class("sarsa", "tabular").__name__, saved_class("sarsa", "linear")
    ('Sarsa', None)
    """
    entry = _REGISTRY.get(name) if isinstance(name, str) else None
    return entry.load() if entry is not None and entry.file_kind == kind else None
