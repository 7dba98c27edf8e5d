"""The partly random robot's model: a grid where moves sometimes slip sideways, as
arrays (``slipgrid_mdp``), read by the env and by every solver alike."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError
from qlearn.mdp import FiniteMDP

LEFT, DOWN, RIGHT, UP = 0, 1, 2, 3
MOVES = {LEFT: (0, -1), DOWN: (1, 0), RIGHT: (0, 1), UP: (-1, 0)}
SIDES = {LEFT: (DOWN, UP), DOWN: (RIGHT, LEFT), RIGHT: (UP, DOWN), UP: (LEFT, RIGHT)}

CLASSIC = ("...G", ".#.P", "S...")
"""Russell and Norvig's 4x3 grid, row by row: S start, G goal, P pit, # wall."""


def parse_layout(layout: Sequence[str]) -> NDArray[np.str_]:
    """The layout as a (rows, cols) array of cells, checked: S start, G goal, P pit,
    # wall, . floor.

    Examples
    --------
    >>> parse_layout(CLASSIC).shape
    (3, 4)
    """
    rows = [str(r) for r in layout]
    if not rows or len({len(r) for r in rows}) != 1:
        raise UserError("layout must be a non-empty list of equally long rows")
    bad = {c for r in rows for c in r} - set("SGP#.")
    if bad:
        raise UserError(f"layout has unknown cells {sorted(bad)}; valid: S G P # .")
    if sum(r.count("S") for r in rows) != 1:
        raise UserError("layout needs exactly one start cell S")
    return np.array([list(r) for r in rows])


def _move(desc: NDArray[np.str_], r: int, c: int, a: int) -> int:
    """The cell move a leads to from (r, c): the same cell against a wall or the edge."""
    nrow, ncol = desc.shape
    dr, dc = MOVES[a]
    r2, c2 = r + dr, c + dc
    if not (0 <= r2 < nrow and 0 <= c2 < ncol) or desc[r2, c2] == "#":
        r2, c2 = r, c
    return r2 * ncol + c2


def slipgrid_mdp(
    layout: Sequence[str] = CLASSIC,
    *,
    success_prob: float = 0.8,
    step_reward: float = -0.04,
    goal_reward: float = 1.0,
    pit_reward: float = -1.0,
) -> FiniteMDP:
    """The slip grid as a FiniteMDP: the intended move with probability
    ``success_prob``, each side with half of the rest; G and P end the episode (their
    own rows are never left, and kept well formed as one terminating self-loop).

    Parameters
    ----------
    layout : sequence of str
        Rows of S (start), G (goal), P (pit), # (wall) and . (floor).
    success_prob : float
        The intended move's probability.
    step_reward, goal_reward, pit_reward : float
        What a move pays, onto the floor, G or P.

    Returns
    -------
    FiniteMDP

    Raises
    ------
    UserError
        A bad layout or probability.

    Examples
    --------
    >>> mdp = slipgrid_mdp()
    >>> mdp.n_states, mdp.n_actions, mdp.n_outcomes
    (12, 4, 3)
    >>> mdp.prob[8, 2].round(6).tolist(), mdp.next_state[8, 2].tolist()   # right from S
    ([0.8, 0.1, 0.1], [9, 4, 8])
    """
    if not 0.0 <= success_prob <= 1.0:
        raise UserError(f"success_prob must be in [0, 1], got {success_prob}")
    desc = parse_layout(layout)
    S, ncol = desc.size, desc.shape[1]
    slip = (1.0 - success_prob) / 2.0
    K = 3 if slip > 0 else 1
    prob, nxt = np.zeros((S, 4, K)), np.zeros((S, 4, K), np.int64)
    rew, term = np.zeros((S, 4, K)), np.zeros((S, 4, K), bool)
    cell_reward = {"G": goal_reward, "P": pit_reward}
    for s in range(S):
        r, c = divmod(s, ncol)
        for a in range(4):
            if desc[r, c] in "GP#":
                prob[s, a, 0], nxt[s, a], term[s, a, 0] = 1.0, s, True
                continue
            live = [
                (m, p)
                for m, p in ((a, success_prob), (SIDES[a][0], slip), (SIDES[a][1], slip))
                if p > 0
            ]
            for k, (move, p) in enumerate(live):
                s_next = _move(desc, r, c, move)
                cell = desc.flat[s_next]
                prob[s, a, k], nxt[s, a, k] = p, s_next
                rew[s, a, k] = float(cell_reward.get(cell, step_reward))
                term[s, a, k] = cell in "GP"
            nxt[s, a, len(live) :] = nxt[s, a, 0]
    return FiniteMDP(
        prob=prob,
        next_state=nxt,
        reward=rew,
        terminated=term,
        allowed=np.ones((S, 4), bool),
        initial=(desc == "S").astype(np.float64).ravel(),
    )
