"""Environment ids: short aliases, old version numbers, and our own environments."""

from __future__ import annotations

import re
from typing import Any

ALIASES: dict[str, str] = {
    "taxi": "Taxi",
    "frozenlake": "FrozenLake-v1",
    "frozenlake8x8": "FrozenLake8x8-v1",
    "cliffwalking": "CliffWalking-v1",
    "slipgrid": "qlearn/SlipGrid-v0",
    "tictactoe": "qlearn/TicTacToe-v0",
}

_VERSIONED = re.compile(r"^(?P<family>.+)-v(?P<version>\d+)$")


def _register_own() -> None:
    import gymnasium as gym

    if "qlearn/SlipGrid-v0" not in gym.registry:
        gym.register(
            "qlearn/SlipGrid-v0",
            entry_point="qlearn.envs.slipgrid:SlipGridEnv",
            max_episode_steps=100,
        )
    if "qlearn/TicTacToe-v0" not in gym.registry:
        gym.register("qlearn/TicTacToe-v0", entry_point="qlearn.envs.tictactoe.env:TicTacToeEnv")


def _latest(family: str) -> str | None:
    """The newest registered id of an environment family (case-insensitive)."""
    import gymnasium as gym

    best: tuple[int, str] | None = None
    for env_id in gym.registry:
        m = _VERSIONED.match(env_id)
        if m and m["family"].lower() == family.lower():
            v = int(m["version"])
            if best is None or v > best[0]:
                best = (v, env_id)
    return best[1] if best else None


def resolve(name: str) -> str:
    """Map a user's environment name to a registered Gymnasium id.

    ``taxi`` and old ids such as ``Taxi-v3`` map to the installed Taxi (Taxi-v4
    on Gymnasium 1.3 and later).

    Example:
        >>> resolve("frozenlake")
        'FrozenLake-v1'
    """
    import gymnasium as gym

    _register_own()
    target = ALIASES.get(name.lower(), name)
    if target in gym.registry:
        return target
    m = _VERSIONED.match(target)
    latest = _latest(m["family"] if m else target)
    if latest is not None:
        return latest
    valid = ", ".join(sorted(ALIASES))
    raise ValueError(
        f"unknown environment {name!r}; valid: {valid}, or any registered Gymnasium id"
    )


def make(name: str, **kwargs: Any) -> tuple[Any, str]:
    """``gymnasium.make`` on a resolved id; returns the env and the id used.

    Example:
        >>> env, env_id = make("taxi")
        >>> env_id.startswith("Taxi-v")
        True
    """
    import gymnasium as gym

    env_id = resolve(name)
    try:
        return gym.make(env_id, **kwargs), env_id
    except TypeError as e:  # an unknown keyword argument
        raise ValueError(f"{env_id}: {e}") from None
