"""The registry of qlearn's applications: each package under ``qlearn.apps`` declares
itself once, in its ``__init__.py`` (``declare``), and every surface that lists the
applications reads this registry: the command line registers their commands, the
documentation's reference page documents each, and the tests check each one's shape
and docstrings. A new application is a new package with its declaration; nothing
else names it.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from qlearn.errors import UserError

PARTS = ("model", "env", "baselines", "report", "cli", "plots")
"""The modules an application may have (ARCHITECTURE.md, "One shape per app")."""


@dataclass(frozen=True)
class Application:
    """One application: its package, its title, its commands, and what it has beyond
    the parts.

    Attributes
    ----------
    name : str
        The package under ``qlearn.apps``.
    title : str
        Its heading in the reference.
    commands : tuple of str
        Its click commands, as ``"module:attribute"`` (loaded by the command line only).
    extras : Mapping of str to str
        Modules beyond ``PARTS``, each with why it is there.
    documented_apart : tuple of str
        Names the reference documents from their own modules (``"module.name"`` under
        the package): a name its package shares with one of its modules.

    Examples
    --------
    >>> Application("slipgrid", "The partly random robot").package
    'qlearn.apps.slipgrid'
    """

    name: str
    title: str
    commands: tuple[str, ...] = ()
    extras: Mapping[str, str] = field(default_factory=dict)
    documented_apart: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise UserError(f"an application's name is its package's, got {self.name!r}")
        clash = set(self.extras) & set(PARTS)
        if clash:
            raise UserError(f"{self.name}: {sorted(clash)} are parts, not extras")
        object.__setattr__(self, "extras", MappingProxyType(dict(self.extras)))

    @property
    def package(self) -> str:
        """The package's import name."""
        return f"qlearn.apps.{self.name}"

    def load_commands(self) -> list[Any]:
        """The click commands, imported.

        Returns
        -------
        list of click.Command

        Examples
        --------
        >>> import qlearn.apps
        >>> [c.name for c in application("traffic").load_commands()]
        ['traffic', 'corridor']
        """
        loaded = []
        for ref in self.commands:
            module, _, attribute = ref.partition(":")
            loaded.append(getattr(importlib.import_module(module), attribute))
        return loaded


_REGISTRY: dict[str, Application] = {}


def declare(app: Application) -> Application:
    """Add ``app`` to the registry (once; its package's ``__init__.py`` calls this).

    Parameters
    ----------
    app : Application

    Returns
    -------
    Application
        ``app``.

    Raises
    ------
    UserError
        Another application of that name is declared.

    Examples
    --------
    >>> import qlearn.apps
    >>> declare(application("news")).name
    'news'
    """
    known = _REGISTRY.get(app.name)
    if known is not None and known != app:
        raise UserError(f"the application {app.name!r} is declared twice")
    _REGISTRY[app.name] = app
    return app


def applications() -> tuple[Application, ...]:
    """Every declared application, by name (``import qlearn`` declares them).

    Returns
    -------
    tuple of Application

    Examples
    --------
    >>> import qlearn
    >>> [a.name for a in applications()]
    ['factory', 'news', 'slipgrid', 'tictactoe', 'traffic', 'webconfig']
    """
    return tuple(_REGISTRY[name] for name in sorted(_REGISTRY))


def application(name: str) -> Application:
    """The application called ``name``.

    Parameters
    ----------
    name : str

    Returns
    -------
    Application

    Raises
    ------
    UserError
        No such application.

    Examples
    --------
    >>> import qlearn
    >>> application("tictactoe").title
    'Tic-tac-toe'
    """
    if name not in _REGISTRY:
        raise UserError(f"unknown application {name!r}; valid: {', '.join(sorted(_REGISTRY))}")
    return _REGISTRY[name]
