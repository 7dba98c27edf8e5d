"""What the table and linear agents share: where they came from, and their files.

A subclass names its file's ``file_kind`` once, at the root of its family
(``TabularAgent``: "tabular", ``LinearAgent``: "linear"), says what it saves
(``arrays_to_save``, ``meta_to_save``) and how it is made again from a file
(``from_file``); ``save`` and ``load`` are written here, once: the .npz and its JSON
(atomic, no pickle), the learner the file names found in the registry, another
learner's file refused, the config read back, the provenance restored.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar, TypeVar

from qlearn.agents.registry import saved_class
from qlearn.errors import ModelFileError, UserError
from qlearn.io import load_npz, save_npz

A = TypeVar("A", bound="SavedAgent")


class SavedAgent:
    """The provenance and the file of a table or linear agent (see the module's doc).

    Examples
    --------
    >>> import qlearn
    >>> issubclass(qlearn.QLearning, SavedAgent), issubclass(qlearn.LinearQ, SavedAgent)
    (True, True)
    """

    algorithm: ClassVar[str] = ""
    file_kind: ClassVar[str]  # set by the family's root class
    config_class: ClassVar[Any]
    config: Any
    env_id: str | None
    env_kwargs: dict[str, Any]
    seed: int | None

    def provenance(self) -> dict[str, Any]:
        """What made this agent, as a saved file and an export say: its algorithm,
        config, env and seed.

        Returns
        -------
        dict

        Examples
        --------
        >>> import qlearn
        >>> sorted(qlearn.QLearning().provenance())
        ['algorithm', 'config', 'env_id', 'env_kwargs', 'seed']
        """
        return {
            "algorithm": self.algorithm,
            "config": self.config.to_json(),
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "seed": self.seed,
        }

    def arrays_to_save(self) -> dict[str, Any]:
        """The arrays ``save`` writes (a UserError where there is nothing to save yet).

        Returns
        -------
        dict of str to ndarray

        Examples
        --------
        >>> import numpy as np, qlearn
        >>> agent = qlearn.QLearning()
        >>> agent.setup_tables(3, 2, np.ones((3, 2), bool), False)
        >>> sorted(agent.arrays_to_save())
        ['allowed', 'tables']
        """
        raise NotImplementedError

    def meta_to_save(self) -> dict[str, Any]:
        """What ``save`` writes in the JSON beside the provenance (none by default).

        Returns
        -------
        dict

        Examples
        --------
        >>> import qlearn
        >>> qlearn.QLearning().meta_to_save()
        {}
        """
        return {}

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the agent to ``path``: its arrays as .npz, the rest as JSON (atomic, no
        pickle).

        Parameters
        ----------
        path : str or PathLike
            The .npz file to write.

        Raises
        ------
        UserError
            Untrained, or a path that cannot be written.

        Examples
        --------
        >>> import os, tempfile, qlearn
        >>> agent = qlearn.QLearning()
        >>> _ = agent.fit("FrozenLake-v1", episodes=100, seed=0)
        >>> path = os.path.join(tempfile.mkdtemp(), "agent.npz")
        >>> agent.save(path)
        >>> bool((qlearn.TabularAgent.load(path).q == agent.q).all())
        True
        """
        arrays = self.arrays_to_save()
        save_npz(path, arrays, {"kind": self.file_kind, **self.provenance(), **self.meta_to_save()})

    @classmethod
    def from_file(
        cls: type[A], config: Any, arrays: dict[str, Any], meta: dict[str, Any], path: str
    ) -> A:
        """The agent a file holds, from its config, arrays and JSON, each checked (a
        ModelFileError naming ``path`` where one is not what this learner saves).

        Parameters
        ----------
        config
            The file's config, read back.
        arrays : dict of str to ndarray
        meta : dict
        path : str
            For the messages.

        Returns
        -------
        SavedAgent

        Examples
        --------
        >>> import numpy as np, qlearn
        >>> arrays = {"tables": np.zeros((1, 2, 2)), "allowed": np.ones((2, 2), bool)}
        >>> agent = qlearn.QLearning.from_file(qlearn.TabularConfig(), arrays, {}, "x.npz")
        >>> agent.q.shape
        (2, 2)
        """
        raise NotImplementedError

    @classmethod
    def load(cls: type[A], path: str | os.PathLike[str]) -> A:
        """Read an agent ``save`` wrote. The family's root (``TabularAgent.load``,
        ``LinearAgent.load``) returns whichever learner the file holds; a learner's own
        (``QLearning.load``) refuses another's file.

        Parameters
        ----------
        path : str or PathLike
            A file ``save`` wrote.

        Returns
        -------
        SavedAgent
            The agent of the learner the file holds.

        Raises
        ------
        ModelFileError
            A missing, corrupt or foreign file, or another learner's.

        Examples
        --------
        >>> import qlearn
        >>> qlearn.TabularAgent.load("no-such-file.npz")
        Traceback (most recent call last):
        ...
        qlearn.errors.ModelFileError: no-such-file.npz: no such file
        """
        arrays, meta = load_npz(path, kind=cls.file_kind)
        algo = meta.get("algorithm")
        klass = saved_class(algo, cls.file_kind)
        if klass is None:
            raise ModelFileError(f"{path}: unknown algorithm {algo!r}")
        if "file_kind" not in vars(cls) and klass is not cls:  # not the family's root
            raise ModelFileError(f"{path}: holds a {klass.algorithm} agent, not {cls.algorithm}")
        try:
            config = klass.config_class.from_json(meta["config"])
        except (KeyError, TypeError, ValueError, UserError) as e:
            raise ModelFileError(f"{path}: corrupt qlearn model file ({e})") from None
        agent: A = klass.from_file(config, arrays, meta, str(path))
        agent.env_id, agent.env_kwargs = meta.get("env_id"), dict(meta.get("env_kwargs") or {})
        agent.seed = meta.get("seed")
        return agent
