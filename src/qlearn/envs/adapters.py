"""Gymnasium to qlearn: an env's ``P`` table as a FiniteMDP, and an env's spaces."""

from __future__ import annotations

import dataclasses
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium.envs.toy_text.frozen_lake import MAPS

from qlearn.envs.generated import FROZEN_LAKE_ENTRY_POINT, frozen_lake
from qlearn.envs.registry import make, resolve
from qlearn.errors import UserError
from qlearn.mdp import FiniteMDP


def spaces_of(env: Any) -> tuple[int, int]:
    """(S, A) of an env with Discrete observation and action spaces.

    Parameters
    ----------
    env : gymnasium.Env
        An env with Discrete observation and action spaces.

    Returns
    -------
    tuple of int
        (S, A).

    Raises
    ------
    UserError
        Another kind of space (a DQN takes those).

    Examples
    --------
    >>> spaces_of(gym.make("FrozenLake-v1"))
    (16, 4)
    """
    obs, act = env.observation_space, env.action_space
    if not isinstance(obs, gym.spaces.Discrete) or not isinstance(act, gym.spaces.Discrete):
        raise UserError(
            f"a Q-table needs Discrete observation and action spaces, got "
            f"{type(obs).__name__} and {type(act).__name__} (over Box observations: "
            "LinearSarsa, LinearQ or DQN)"
        )
    return int(obs.n), int(act.n)


@runtime_checkable
class KnowsItsModel(Protocol):
    """An env that hands over its model as arrays (``finite_mdp()``), so that reading it
    needs no Python loop over a P table of millions of outcomes (qlearn's traffic
    env). Its start distribution is the FiniteMDP's; the time limit comes from the
    env's spec, as for a P table."""

    def finite_mdp(self) -> FiniteMDP: ...


def _has_table(env: Any) -> bool:
    u = env.unwrapped
    if getattr(u, "change_at", None) is not None:  # a maze whose wall moves: no one model
        return False
    return isinstance(u, KnowsItsModel) or isinstance(getattr(u, "P", None), dict)


def from_gymnasium(env_or_id: Any, **kwargs: Any) -> FiniteMDP:
    """A FiniteMDP of a Gymnasium environment whose ``unwrapped.P`` holds its dynamics.

    ``env_or_id`` is an environment or an id (``"taxi"``, ``"Taxi-v3"`` and the
    like resolve to the installed Taxi); ``kwargs`` go to ``gymnasium.make``.
    The start distribution and ``max_episode_steps`` come from the environment,
    and the action mask from ``unwrapped.action_mask_table`` (S, A) where the
    env has one (all actions allowed otherwise).

    Parameters
    ----------
    env_or_id : gymnasium.Env or str
        The env, or an id (made with ``kwargs``).
    **kwargs
        For ``gymnasium.make``.

    Returns
    -------
    FiniteMDP
        The env's dynamics as arrays.

    Raises
    ------
    UserError
        Neither an id nor an env, an env without a table of its dynamics, or
        dynamics outside it.

    Examples
    --------
    >>> mdp = from_gymnasium("FrozenLake-v1", is_slippery=False)
    >>> mdp.n_states, mdp.n_actions, mdp.max_steps
    (16, 4, 100)
    """
    if not isinstance(env_or_id, (str, gym.Env)):
        raise UserError(
            f"from_gymnasium takes an env id (a str such as 'taxi') or a gymnasium.Env, "
            f"got {type(env_or_id).__name__}"
        )
    if isinstance(env_or_id, gym.Env):
        spec = env_or_id.spec
        return _table(env_or_id, spec.id if spec else None, dict(spec.kwargs) if spec else {})
    built = _built_from_arrays(env_or_id, kwargs)
    if built is not None:
        return built
    env, env_id = make(env_or_id, **kwargs)
    try:
        return _table(env, env_id, kwargs)
    finally:
        env.close()


_FROZEN_LAKE_KWARGS = {"desc", "map_name", "is_slippery", "success_rate", "reward_schedule"}


def _built_from_arrays(name: str, kwargs: dict[str, Any]) -> FiniteMDP | None:
    """FrozenLake straight from its map, without the env's Python loop over cells
    (seconds on a 500 x 500 map); None where the env is another, or is asked for
    something this builder does not know (then the env itself is made)."""
    env_id = resolve(name)
    spec = gym.spec(env_id)
    if spec.entry_point != FROZEN_LAKE_ENTRY_POINT:
        return None
    options = {**spec.kwargs, **kwargs}
    max_steps = options.pop("max_episode_steps", spec.max_episode_steps)
    options.pop("render_mode", None)
    if not set(options) <= _FROZEN_LAKE_KWARGS:
        return None
    desc = options.pop("desc", None)
    map_name = options.pop("map_name", "4x4")
    if desc is None:
        if map_name not in MAPS:
            return None  # Gymnasium's own error, or its unseeded random map
        desc = MAPS[map_name]
    return frozen_lake(desc, **options, max_steps=max_steps, env_id=env_id, env_kwargs=kwargs)


Problem = FiniteMDP | gym.Env  # what an agent learns on: a model, else a live env


def as_problem(x: Any, **kwargs: Any) -> Problem:
    """A FiniteMDP where the dynamics are known, else the Gymnasium env itself: the one
    place that decides, so a caller branches once, on ``isinstance(p, FiniteMDP)``.

    ``x`` is a FiniteMDP, a Gymnasium env, or an id (made with ``kwargs``).

    Parameters
    ----------
    x : FiniteMDP, gymnasium.Env or str
        A model, an env, or an id (made with ``kwargs``).
    **kwargs
        For ``gymnasium.make``.

    Returns
    -------
    FiniteMDP or gymnasium.Env
        The model where the dynamics are known, else the live env.

    Raises
    ------
    UserError
        Anything else.

    Examples
    --------
    >>> type(as_problem("taxi")).__name__
    'FiniteMDP'
    """
    if isinstance(x, FiniteMDP):
        return x
    if isinstance(x, str):
        built = _built_from_arrays(x, kwargs)
        if built is not None:
            return built
        env, env_id = make(x, **kwargs)
        if not _has_table(env):
            return env
        try:
            return _table(env, env_id, kwargs)
        finally:
            env.close()
    if isinstance(x, gym.Env):
        return from_gymnasium(x) if _has_table(x) else x
    raise UserError(
        f"expected a FiniteMDP, a Gymnasium env or an environment id, got {type(x).__name__}"
    )


def origin(problem: Problem) -> tuple[str | None, dict[str, Any]]:
    """Where a problem comes from: its environment id and keyword arguments (None and
    {} for a model built by hand, or an env made without the registry).

    Parameters
    ----------
    problem : FiniteMDP or gymnasium.Env
        What ``as_problem`` gave.

    Returns
    -------
    tuple
        (environment id or None, its keyword arguments).

    Examples
    --------
    >>> origin(as_problem("FrozenLake-v1", is_slippery=False))
    ('FrozenLake-v1', {'is_slippery': False})
    """
    if isinstance(problem, FiniteMDP):
        return problem.env_id, dict(problem.env_kwargs)
    spec = problem.spec
    return (spec.id, dict(spec.kwargs)) if spec is not None else (None, {})


def _table(env: Any, env_id: str | None, kwargs: dict[str, Any]) -> FiniteMDP:
    u = env.unwrapped
    name = env_id or type(u).__name__
    max_steps = env.spec.max_episode_steps if env.spec is not None else None
    if isinstance(u, KnowsItsModel):
        return dataclasses.replace(
            u.finite_mdp(), max_steps=max_steps, env_id=env_id, env_kwargs=dict(kwargs)
        )
    if getattr(u, "fickle_passenger", False):
        raise UserError(
            f"{name} with fickle_passenger=True is refused: the passenger's change of "
            "destination happens in step(), outside the P table, so a FiniteMDP "
            "would model it wrong"
        )
    P = getattr(u, "P", None)
    if not isinstance(P, dict):
        raise UserError(f"{name} has no P table (unwrapped.P); its dynamics are not known")
    if not isinstance(env.observation_space, gym.spaces.Discrete) or not isinstance(
        env.action_space, gym.spaces.Discrete
    ):
        raise UserError(f"{name} needs Discrete observation and action spaces")
    S, A = int(env.observation_space.n), int(env.action_space.n)
    init = getattr(u, "initial_state_distrib", None)
    if init is None:
        init = getattr(u, "isd", None)
    if init is None:
        raise UserError(f"{name} has no initial_state_distrib; its start distribution is unknown")
    # An env whose legal actions depend on the state may list them, (S, A).
    mask = getattr(u, "action_mask_table", None)
    try:
        mdp = FiniteMDP.from_function(
            S, A, lambda s, a: P[s][a], initial=np.asarray(init, dtype=np.float64),
            allowed=mask, max_steps=max_steps,
        )  # fmt: skip
    except UserError as e:  # outcomes(s, a) is P[s][a] here
        raise UserError(f"{name}'s P table (P[s][a] read as outcomes(s, a)): {e}") from None
    return dataclasses.replace(mdp, env_id=env_id, env_kwargs=dict(kwargs))
