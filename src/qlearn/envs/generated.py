"""Big models built from arrays, with no Python loop over states: random MDPs, and
FrozenLake from its map (the same model Gymnasium's P table holds, built in
milliseconds where ``gymnasium.make`` with a 500 x 500 map takes seconds)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError, positive_int
from qlearn.mdp import FiniteMDP, outcome_table

# FrozenLake's actions, as Gymnasium numbers them.
LEFT, DOWN, RIGHT, UP = 0, 1, 2, 3
FROZEN_LAKE_ENTRY_POINT = "gymnasium.envs.toy_text.frozen_lake:FrozenLakeEnv"


def random_mdp(
    n_states: int,
    n_actions: int,
    n_outcomes: int,
    *,
    seed: int,
    terminal_probability: float = 0.0,
    float32_rewards: bool = False,
) -> FiniteMDP:
    """A random MDP: each (s, a) has ``n_outcomes`` next states drawn uniformly, with
    probabilities from normalised uniform draws and rewards uniform on [0, 1); each
    outcome ends the episode with ``terminal_probability``. The start is uniform.
    ``float32_rewards``: the rewards are drawn as float32 (held as float64, exactly),
    as a map's few round rewards are: with one outcome an action, the TD kernels then
    read the model's 8-byte step table (``kernels.model.step_table``).

    Examples
    --------
    >>> mdp = random_mdp(1000, 4, 3, seed=0)
    >>> mdp.prob.shape, bool(abs(mdp.prob.sum(axis=2) - 1).max() < 1e-12)
    ((1000, 4, 3), True)
    """
    S, A, K = (
        positive_int(n, v)
        for n, v in (("n_states", n_states), ("n_actions", n_actions), ("n_outcomes", n_outcomes))
    )
    if not 0.0 <= terminal_probability <= 1.0:
        raise UserError(f"terminal_probability must be in [0, 1], got {terminal_probability!r}")
    rng = np.random.default_rng(seed)
    # Drawn field by field into the model's own table: one temporary at a time.
    table = outcome_table(S, A, K)
    prob = rng.random((S, A, K))
    prob /= prob.sum(axis=2, keepdims=True)
    table["prob"] = prob
    del prob
    table["next_state"] = rng.integers(0, S, (S, A, K))
    table["reward"] = rng.random((S, A, K), np.float32 if float32_rewards else np.float64)
    if terminal_probability > 0:
        table["terminated"] = rng.random((S, A, K)) < terminal_probability
    return FiniteMDP(
        table["prob"],
        table["next_state"],
        table["reward"],
        table["terminated"],
        np.ones((S, A), bool),
        np.full(S, 1.0 / S),
    )


def _lake_map(desc: Sequence[str] | np.ndarray) -> NDArray[np.bytes_]:
    """The map as a (rows, cols) array of cells, checked: S, F, H, G, a start."""
    grid = np.asarray(desc, dtype="c")
    if grid.ndim != 2 or grid.size == 0:
        raise UserError(f"a FrozenLake map is a list of equal rows, got shape {grid.shape}")
    bad = ~np.isin(grid, [b"S", b"F", b"H", b"G"])
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise UserError(f"map cell ({r}, {c}) is {grid[r, c].decode()!r}; valid: S, F, H, G")
    if not (grid == b"S").any():
        raise UserError("a FrozenLake map needs a start cell S")
    return grid


def _moves(shape: tuple[int, ...]) -> NDArray[np.int64]:
    """(S, 4): the cell each action leads to from each cell (the edge stops a move)."""
    rows, cols = shape
    r, c = np.divmod(np.arange(rows * cols), cols)
    moved = np.empty((rows * cols, 4), np.int64)
    moved[:, LEFT] = r * cols + np.maximum(c - 1, 0)
    moved[:, DOWN] = np.minimum(r + 1, rows - 1) * cols + c
    moved[:, RIGHT] = r * cols + np.minimum(c + 1, cols - 1)
    moved[:, UP] = np.maximum(r - 1, 0) * cols + c
    return moved


def _stay_where_ended(table: NDArray[np.void], ends: NDArray[np.bool_]) -> None:
    """In G and H an episode has ended: Gymnasium lists one outcome, stay, reward 0."""
    prob, next_state, reward, terminated = (
        table[name] for name in ("prob", "next_state", "reward", "terminated")
    )
    prob[ends] = 0.0
    prob[ends, :, 0] = 1.0
    next_state[ends] = np.flatnonzero(ends)[:, None, None]
    reward[ends] = 0.0
    terminated[ends] = False
    terminated[ends, :, 0] = True


def frozen_lake(
    desc: Sequence[str] | np.ndarray,
    *,
    is_slippery: bool = True,
    success_rate: float = 1.0 / 3.0,
    reward_schedule: tuple[float, float, float] = (1, 0, 0),
    max_steps: int | None = None,
    env_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> FiniteMDP:
    """FrozenLake on the map ``desc`` (rows of S, F, H, G), as arrays: the FiniteMDP
    that ``from_gymnasium`` makes of Gymnasium's FrozenLakeEnv, outcome for outcome
    (a slip goes to the left or the right of the intended move, in Gymnasium's order).
    ``reward_schedule`` pays entering G, H and F.

    Examples
    --------
    >>> mdp = frozen_lake(["SF", "HG"], is_slippery=False)
    >>> int(mdp.next_state[0, RIGHT, 0]), bool(mdp.terminated[1, DOWN, 0])
    (1, True)
    """
    if not 0.0 <= success_rate <= 1.0:
        raise UserError(f"success_rate must be in [0, 1], got {success_rate!r}")
    if len(reward_schedule) != 3:
        raise UserError(f"reward_schedule must be 3 rewards (G, H, F), got {reward_schedule!r}")
    grid = _lake_map(desc)
    S, letters = grid.size, grid.ravel()
    pays = np.select([letters == b"G", letters == b"H"], reward_schedule[:2], reward_schedule[2])
    pays = pays.astype(np.float64)  # what entering each cell pays
    ends = (letters == b"G") | (letters == b"H")
    actions = np.arange(4)
    if is_slippery:
        tried = np.stack([(actions - 1) % 4, actions, (actions + 1) % 4], axis=1)  # (A, K)
        fail = (1.0 - success_rate) / 2.0
        p = np.array([fail, success_rate, fail])
    else:
        tried, p = actions[:, None], np.ones(1)
    table = outcome_table(S, 4, tried.shape[1])  # filled in place: no second copy
    prob, next_state, reward, terminated = (
        table[name] for name in ("prob", "next_state", "reward", "terminated")
    )
    next_state[...] = _moves(grid.shape)[:, tried]
    prob[...] = p
    reward[...] = pays[next_state]
    terminated[...] = ends[next_state]
    _stay_where_ended(table, ends)
    initial = (letters == b"S").astype(np.float64)
    return FiniteMDP(
        prob,
        next_state,
        reward,
        terminated,
        np.ones((S, 4), bool),
        initial / initial.sum(),
        max_steps=max_steps,
        env_id=env_id,
        env_kwargs=dict(env_kwargs or {}),
    )
