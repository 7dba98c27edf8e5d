"""What qlearn's own environments share, in Gymnasium's toy-text style: the one
check of ``render_mode``, Gymnasium's ``P`` table derived from the model's arrays,
and a grid world's text frame.

Every env of qlearn's with a model builds it as arrays (a ``FiniteMDP``) and hands
it over with ``finite_mdp()``; where an env shows ``P`` as toy-text envs do, it is
``p_table`` of those arrays, so the model is written once.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from qlearn.errors import UserError
from qlearn.mdp import FiniteMDP
from qlearn.scores import categorical

PTable = dict[int, dict[int, list[tuple[float, int, float, bool]]]]


def check_render_mode(render_mode: str | None, metadata: Mapping[str, Any]) -> str | None:
    """``render_mode`` if the env's ``metadata["render_modes"]`` lists it (or it is
    None), else a UserError naming the valid ones.

    Examples
    --------
    >>> check_render_mode("ansi", {"render_modes": ["ansi"]})
    'ansi'
    >>> check_render_mode("rgb_array", {"render_modes": ["ansi"]})
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: unknown render_mode 'rgb_array'; valid: ansi, None
    """
    modes: Sequence[str] = metadata.get("render_modes", [])
    if render_mode is not None and render_mode not in modes:
        valid = ", ".join([*modes, "None"])
        raise UserError(f"unknown render_mode {render_mode!r}; valid: {valid}")
    return render_mode


def p_table(mdp: FiniteMDP) -> PTable:
    """Gymnasium's ``P[s][a]``: the (probability, next state, reward, terminated) of
    each outcome that can happen (probability > 0), in the model's order.

    Examples
    --------
    >>> P = np.array([[[0.25, 0.75]], [[0.0, 1.0]]])      # (S=2, A=1, S'=2)
    >>> mdp = FiniteMDP.from_arrays(P, np.array([[1.0], [0.0]]), terminal=[1])
    >>> p_table(mdp)[0][0]
    [(0.25, 0, 1.0, False), (0.75, 1, 1.0, True)]
    """
    prob = mdp.prob.tolist()
    nxt, rew, term = mdp.next_state.tolist(), mdp.reward.tolist(), mdp.terminated.tolist()
    table: PTable = {}
    for s in range(mdp.n_states):
        row: dict[int, list[tuple[float, int, float, bool]]] = {}
        for a in range(mdp.n_actions):
            p, n, r, t = prob[s][a], nxt[s][a], rew[s][a], term[s][a]
            row[a] = [(p[k], n[k], r[k], t[k]) for k in range(len(p)) if p[k] > 0]
        table[s] = row
    return table


def sample_outcome(mdp: FiniteMDP, s: int, a: int, rng: np.random.Generator) -> int:
    """The outcome k of (s, a) that one draw of ``rng`` picks, as Gymnasium's toy-text
    envs draw it (``categorical_sample``: the first whose cumulative probability
    exceeds the draw; ``scores.categorical``).

    Examples
    --------
    >>> mdp = FiniteMDP.from_arrays(np.array([[[0.5, 0.5]], [[0.0, 1.0]]]), np.zeros((2, 1)))
    >>> sample_outcome(mdp, 0, 0, np.random.default_rng(0)) in (0, 1)
    True
    """
    return int(categorical(np.cumsum(mdp.prob[s, a]), rng.random()))


def grid_frame(
    render_mode: str | None, rows: Iterable[Iterable[str]], s: int, mark: str
) -> str | None:
    """A grid world's "ansi" frame: its rows of cells with ``mark`` on cell ``s``
    (``row * cols + col``); without a render mode, None and Gymnasium's warning, as
    its toy-text envs do.

    Examples
    --------
    >>> print(grid_frame("ansi", ["S.", ".G"], 1, "R"), end="")
    SR
    .G
    """
    if render_mode is None:
        gym.logger.warn("render() called without a render_mode; use render_mode='ansi'")
        return None
    cells = [list(row) for row in rows]
    r, c = divmod(s, len(cells[0]))
    cells[r][c] = mark
    return "\n".join("".join(row) for row in cells) + "\n"
