"""The envs of a batch of DQN seeds: Gymnasium's vector version of an env (``make_vec``:
a NumPy vector env where Gymnasium has one, such as CartPole's; a synchronous vector
of copies of any other), its resets, and the seeds' greedy episodes played at once.

Gymnasium's vector envs restart a finished episode on the step after it ends (their
``NEXT_STEP`` autoreset): that step ignores the action and returns the new start, so
the batch stores no transition for that env then.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from qlearn.errors import UserError
from qlearn.evaluate import space_loop_limit


def vector_env(env_id: str, env_kwargs: dict[str, Any], n: int, mode: str | None = None) -> Any:
    """``n`` copies of ``env_id`` as one Gymnasium vector env.

    Parameters
    ----------
    env_id : str
        A registered Gymnasium id.
    env_kwargs : dict
        Its keyword arguments.
    n : int
        How many copies.
    mode : str or None
        ``make_vec``'s ``vectorization_mode``: None for the NumPy vector env where
        there is one, "sync" for separate copies (each with a stream of its own).

    Returns
    -------
    gymnasium.vector.VectorEnv
        One that restarts an ended episode on its next step.

    Raises
    ------
    UserError
        No vector version of ``env_id`` (an unknown id, a missing dependency, a bad
        keyword), or one that resets otherwise.

    Examples
    --------
    >>> type(vector_env("CartPole-v1", {}, 3)).__name__
    'CartPoleVectorEnv'
    >>> vector_env("NoSuchEnv-v0", {}, 2)
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: NoSuchEnv-v0 has no vector version: Environment `NoSuchEnv` ...
    """
    try:
        venv = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, **env_kwargs)
    except (gym.error.Error, TypeError, ValueError) as e:
        raise UserError(
            f"{env_id} has no vector version: {e} (give a Gymnasium id that gym.make_vec "
            "takes, such as CartPole-v1)"
        ) from None
    mode = venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
    if mode != AutoresetMode.NEXT_STEP:
        venv.close()
        raise UserError(
            f"{env_id}'s vector env resets with {mode}; a batch of seeds needs next-step "
            "autoreset (Gymnasium's default)"
        )
    if not isinstance(venv.single_action_space, gym.spaces.Discrete):
        venv.close()
        raise UserError(
            f"DQN needs a Discrete action space, got {type(venv.single_action_space).__name__}"
        )
    return venv


def copies_of(spec: Any, n: int) -> Any:
    """``n`` separate copies of the env a Gymnasium ``spec`` makes (its wrappers with
    it) as one synchronous vector env: where one env trains alone, its evaluations
    play on these.

    Parameters
    ----------
    spec : gymnasium.envs.registration.EnvSpec
        An env's ``spec``.
    n : int
        How many copies.

    Returns
    -------
    gymnasium.vector.SyncVectorEnv

    Examples
    --------
    >>> copies_of(gym.spec("CartPole-v1"), 3).num_envs
    3
    """
    return gym.vector.SyncVectorEnv([lambda: gym.make(spec) for _ in range(n)])


def reset_vector(venv: Any, seeds: Sequence[int]) -> tuple[NDArray[Any], dict[str, Any]]:
    """Reset every copy: a vector of separate envs gives copy ``i`` seed ``seeds[i]``
    (its own stream, as the env alone would have); a NumPy vector env, which draws
    for all its copies from one stream, gets one seed derived from all of them.

    Parameters
    ----------
    venv : gymnasium.vector.VectorEnv
        ``vector_env``'s.
    seeds : sequence of int
        One a copy.

    Returns
    -------
    tuple
        The observations and the infos.

    Examples
    --------
    >>> venv = vector_env("CartPole-v1", {}, 2)
    >>> a, _ = reset_vector(venv, [1, 2]); b, _ = reset_vector(venv, [1, 2])
    >>> bool((a == b).all())
    True
    """
    if isinstance(venv, (gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv)):
        return venv.reset(seed=[int(s) for s in seeds])
    joint = np.random.SeedSequence([int(s) for s in seeds]).generate_state(1, np.uint32)[0]
    return venv.reset(seed=int(joint))


def action_mask(info: dict[str, Any], n: int, n_actions: int) -> NDArray[np.bool_] | None:
    """The (n, A) actions allowed in a vector env's ``info`` (None where it gives none).

    Examples
    --------
    >>> action_mask({"action_mask": [[1, 0]], "_action_mask": [True]}, 1, 2).tolist()
    [[True, False]]
    """
    if "action_mask" not in info:
        return None
    mask = np.asarray(info["action_mask"], bool).reshape(n, n_actions).copy()
    present = np.asarray(info.get("_action_mask", np.ones(n, bool)), bool)
    mask[~present] = True  # a copy that gave no mask allows everything
    return mask


def random_actions(
    u: NDArray[np.float64], mask: NDArray[np.bool_] | None, n_actions: int
) -> NDArray[np.int64]:
    """Uniform choices: the ``int(u * k)``-th of the ``k`` allowed actions of each row,
    as ``seeding.uniform_pick`` chooses one.

    Examples
    --------
    >>> random_actions(np.array([0.1, 0.9]), None, 4).tolist()
    [0, 3]
    >>> random_actions(np.array([0.9]), np.array([[True, False, True, False]]), 4).tolist()
    [2]
    """
    if mask is None:
        return (u * n_actions).astype(np.int64)
    k = (u * mask.sum(axis=1)).astype(np.int64)
    return np.argmax(mask.cumsum(axis=1) > k[:, None], axis=1).astype(np.int64)


def play_greedy(
    venv: Any,
    seeds: Sequence[int],
    active: NDArray[np.int64],
    groups: int,
    act: Callable[[NDArray[Any], NDArray[np.bool_] | None], NDArray[np.int64]],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """One episode on every copy of ``venv`` (``groups`` groups of ``E`` copies, one
    group a seed): the copies of the seeds at ``active`` play ``act``'s actions, the
    rest sit out. ``act(obs, mask)`` takes (len(active), E, ...) observations.

    Parameters
    ----------
    venv : gymnasium.vector.VectorEnv
        ``groups * E`` copies.
    seeds : sequence of int
        Each copy's reset seed (the same each call: the same episodes).
    active : ndarray of int
        The groups that play.
    groups : int
        How many groups ``venv`` holds.
    act : callable
        The greedy actions of each playing group, shape (len(active), E).

    Returns
    -------
    tuple of ndarray
        Each playing copy's return and length, shape (len(active), E).

    Examples
    --------
    >>> venv = vector_env("CartPole-v1", {}, 4)
    >>> push_left = lambda obs, mask: np.zeros(obs.shape[:2], np.int64)
    >>> G, T = play_greedy(venv, range(4), np.array([1]), 2, push_left)
    >>> G.shape, bool((G == T).all())
    ((1, 2), True)
    """
    obs, info = reset_vector(venv, seeds)
    n = venv.num_envs
    per, n_actions = n // groups, int(venv.single_action_space.n)
    playing = np.zeros((groups, per), bool)
    playing[active] = True
    done = ~playing.reshape(-1)
    G, T = np.zeros(n), np.zeros(n, np.int64)
    actions = np.zeros(n, np.int64)
    limited = venv.spec is not None and venv.spec.max_episode_steps is not None
    cut = None if limited else space_loop_limit(venv.single_observation_space)
    while not done.all():
        mask = action_mask(info, n, n_actions)
        x = obs.reshape(groups, per, *obs.shape[1:])[active]
        m = None if mask is None else mask.reshape(groups, per, -1)[active]
        actions.reshape(groups, per)[active] = act(x, m)
        obs, r, terminated, truncated, info = venv.step(actions)
        going = ~done
        G[going] += r[going]
        T[going] += 1
        done |= terminated | truncated
        if cut is not None:  # no time limit (the mazes): a greedy loop is cut, not endless
            done |= T >= cut
    return G.reshape(groups, per)[active], T.reshape(groups, per)[active]
