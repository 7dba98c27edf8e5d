"""Environment names: short aliases, old version numbers, qlearn's own environments,
and the discount each is usually posed with."""

from __future__ import annotations

import re
from typing import Any

import gymnasium as gym

from qlearn.errors import UserError, shown
from qlearn.schedules import Schedule, linear

ALIASES: dict[str, str] = {
    "taxi": "Taxi",
    "frozenlake": "FrozenLake-v1",
    "frozenlake8x8": "FrozenLake8x8-v1",
    "cliffwalking": "CliffWalking-v1",
}
NAMESPACE = "qlearn"  # our own environments: qlearn/Name-vN, also known as "name"

# Recommended tabular hyperparameters per environment family (rl-baselines3-zoo keeps
# its own per env the same way): what `qlearn train ENV` uses where the user gives
# none, and the discount a bare policy is certified with. Taxi keeps the seminar's.
_RECOMMENDED: dict[str, dict[str, Any]] = {
    "Taxi": {"alpha": 0.1, "gamma": 0.6, "epsilon": 0.1},
    "FrozenLake": {
        "alpha": linear(0.5, 0.01, episodes=80_000),
        "gamma": 0.99,
        "epsilon": linear(1.0, 0.05, episodes=50_000),
    },
    "FrozenLake8x8": {
        "alpha": linear(0.5, 0.01, episodes=80_000),
        "gamma": 0.99,
        "epsilon": linear(1.0, 0.05, episodes=50_000),
    },
    "CliffWalking": {"alpha": 0.5, "gamma": 0.99, "epsilon": 0.1},
}

_VERSIONED = re.compile(r"^(?P<family>.+)-v(?P<version>\d+)$")


def register(
    env_id: str, entry_point: str, *, hyperparameters: dict[str, Any], **kwargs: Any
) -> None:
    """Register one of qlearn's environments with Gymnasium (once), with the tabular
    hyperparameters recommended for it.

    ``env_id`` is ``qlearn/Name-vN``; ``kwargs`` go to ``gymnasium.register``.
    """
    if env_id not in gym.registry:
        gym.register(env_id, entry_point=entry_point, **kwargs)
    _RECOMMENDED[family(env_id)] = dict(hyperparameters)


def family(env_id: str) -> str:
    """An id without its version: the name its versions share.

    Examples
    --------
    >>> family("Taxi-v3"), family("qlearn/SlipGrid-v0"), family("custom")
    ('Taxi', 'qlearn/SlipGrid', 'custom')
    """
    m = _VERSIONED.match(env_id)
    return m["family"] if m else env_id


def _latest(family: str) -> str | None:
    """The newest registered id of an environment family (case-insensitive)."""
    best: tuple[int, str] | None = None
    for env_id in gym.registry:
        m = _VERSIONED.match(env_id)
        if m and m["family"].lower() == family.lower():
            v = int(m["version"])
            if best is None or v > best[0]:
                best = (v, env_id)
    return best[1] if best else None


def own_names() -> list[str]:
    """The short names of qlearn's own registered environments ("slipgrid", ...)."""
    prefix = NAMESPACE + "/"
    return sorted({family(i)[len(prefix) :].lower() for i in gym.registry if i.startswith(prefix)})


def resolve(name: str) -> str:
    """Map a user's environment name to a registered Gymnasium id.

    ``taxi`` and old ids such as ``Taxi-v3`` map to the installed Taxi (Taxi-v4
    on Gymnasium 1.3 and later); a bare name finds qlearn's own ``qlearn/Name-vN``.

    Examples
    --------
    >>> resolve("frozenlake")
    'FrozenLake-v1'
    """
    target = ALIASES.get(name.lower(), name)
    if target in gym.registry:
        return target
    m = _VERSIONED.match(target)
    latest = _latest(m["family"] if m else target)
    if latest is None and "/" not in target:
        latest = _latest(f"{NAMESPACE}/{target}")
    if latest is not None:
        return latest
    valid = ", ".join(sorted([*ALIASES, *own_names()]))
    raise UserError(
        f"unknown environment {shown(name)}; valid: {valid}, or any registered Gymnasium id"
    )


def make(name: str, **kwargs: Any) -> tuple[Any, str]:
    """``gymnasium.make`` on a resolved id; returns the env and the id used.

    Examples
    --------
    >>> env, env_id = make("taxi")
    >>> env_id.startswith("Taxi-v")
    True
    """
    env_id = resolve(name)
    try:
        return gym.make(env_id, **kwargs), env_id
    except TypeError as e:  # an unknown keyword argument
        raise UserError(f"{env_id}: {e}") from None
    except gym.error.DependencyNotInstalled as e:
        raise UserError(f"{env_id} needs a package that is not installed: {e}") from None
    except gym.error.Error as e:  # Gymnasium's own refusals: a bad id, version, mode
        raise UserError(f"{env_id}: {e}") from None


def recommended(env_id: str | None) -> dict[str, Any]:
    """The tabular hyperparameters recommended for ``env_id`` (empty if qlearn knows none).

    Examples
    --------
    >>> recommended("Taxi-v3")
    {'alpha': 0.1, 'gamma': 0.6, 'epsilon': 0.1}
    """
    return dict(_RECOMMENDED.get(family(env_id), {})) if env_id else {}


def recommended_gamma(env_id: str | None) -> float | None:
    """The discount ``env_id``'s problem is usually posed with, if qlearn knows one.

    Examples
    --------
    >>> recommended_gamma("Taxi-v3"), recommended_gamma("CartPole-v1")
    (0.6, None)
    """
    gamma = recommended(env_id).get("gamma")
    return None if gamma is None else float(gamma)


def recommended_table() -> str:
    """The recommended hyperparameters as lines of text, for --help."""
    lines = []
    for family, hp in sorted(_RECOMMENDED.items()):
        if not hp:  # an env registered without tabular settings (a DQN's)
            continue
        shown = ", ".join(f"{k} {_spell(v)}" for k, v in hp.items())
        lines.append(f"{family}: {shown}")
    return "\n".join(lines)


def _spell(v: Any) -> str:
    return v.spec() if isinstance(v, Schedule) else str(v)
