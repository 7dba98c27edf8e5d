"""The mazes of Sutton and Barto's chapter 8 (2nd edition): the Dyna maze of Figure
8.2 (and its larger versions of Example 8.4), the blocking maze of Figure 8.4 and the
shortcut maze of Figure 8.5, as models (``maze_mdp``) and as Gymnasium envs
(``qlearn/DynaMaze-v0``, ``qlearn/BlockingMaze-v0``, ``qlearn/ShortcutMaze-v0``).

The layouts are the book's companion code's (chapter08/maze.py): 6 rows of 9 cells,
walls where it puts its obstacles, the start and the goal where it puts them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from qlearn.envs.grids import Grid, register_grid
from qlearn.envs.modelenv import ModelEnv
from qlearn.envs.registry import register
from qlearn.envs.toytext import grid_frame
from qlearn.errors import UserError, is_integer
from qlearn.mdp import FiniteMDP

# The book's action order (chapter08/maze.py): up, down, left, right.
UP_DOWN_LEFT_RIGHT = ((-1, 0), (1, 0), (0, -1), (0, 1))

# Figure 8.2: start (2, 0), goal (0, 8), 7 wall cells; the shortest path is 14 steps.
DYNA_MAZE = (
    ".......#G",
    "..#....#.",
    "S.#....#.",
    "..#......",
    ".....#...",
    ".........",
)
# Figure 8.4: the wall's gap moves from the right end to the left end.
_OPEN_RIGHT = ("........G", ".........", ".........", "########.", ".........", "...S.....")
_OPEN_LEFT = _OPEN_RIGHT[:3] + (".########",) + _OPEN_RIGHT[4:]
# Figure 8.5: a second gap opens at the right end, a shorter way.
_OPEN_BOTH = _OPEN_RIGHT[:3] + (".#######.",) + _OPEN_RIGHT[4:]

# name -> (layout, layout after the change, steps before the change: the book's)
MAZES: dict[str, tuple[tuple[str, ...], tuple[str, ...] | None, int | None]] = {
    "dyna": (DYNA_MAZE, None, None),
    "blocking": (_OPEN_RIGHT, _OPEN_LEFT, 1_000),
    "shortcut": (_OPEN_LEFT, _OPEN_BOTH, 3_000),
}


# The most cells a maze may have: its model is built cell by cell in Python (a
# million in about ten seconds), and the book's largest maze has 3,456.
MOST_CELLS = 1_000_000


def scaled(layout: Sequence[str], scale: int) -> tuple[str, ...]:
    """The layout at ``scale`` times the resolution, as the book's Example 8.4 makes
    its larger mazes (chapter08/maze.py ``extend_maze``): each cell a scale x scale
    block, a wall a block of walls; the start and the goal the first cell of their
    blocks, the rest of those blocks floor.

    Parameters
    ----------
    layout : sequence of str
        Rows of S (start), G (goal), # (wall) and . (floor).
    scale : int
        The resolution multiplied: at least 1.

    Returns
    -------
    tuple of str
        The rows of the larger maze, ``scale`` times as many and as long.

    Raises
    ------
    UserError
        A scale that is not a whole number of at least 1.

    Examples
    --------
    >>> scaled(("S#", ".G"), 2)
    ('S.##', '..##', '..G.', '....')
    """
    if not is_integer(scale) or scale < 1:
        raise UserError(f"scale must be a whole number of at least 1, got {scale!r}")
    cells = len(layout) * max((len(r) for r in layout), default=0) * int(scale) ** 2
    if cells > MOST_CELLS:
        raise UserError(
            f"scale {scale} makes a maze of {cells:,} cells; at most {MOST_CELLS:,} "
            "(Example 8.4's largest has 3,456)"
        )

    def fill(c: str) -> str:
        return "#" if c == "#" else "."

    out: list[str] = []
    for row in layout:
        out.append("".join((c if c in "SG" else fill(c)) + fill(c) * (scale - 1) for c in row))
        out.extend(["".join(fill(c) * scale for c in row)] * (scale - 1))
    return tuple(out)


def _checked(layout: Sequence[str]) -> tuple[str, ...]:
    rows = tuple(str(r) for r in layout)
    if not rows or len({len(r) for r in rows}) != 1 or not rows[0]:
        raise UserError("a maze is a non-empty list of equally long rows")
    bad = {c for r in rows for c in r} - set("SG#.")
    if bad:
        raise UserError(f"a maze has unknown cells {sorted(bad)}; valid: S G # .")
    for letter in "SG":
        if sum(r.count(letter) for r in rows) != 1:
            raise UserError(f"a maze needs exactly one {letter}")
    return rows


def maze_mdp(layout: Sequence[str] = DYNA_MAZE, *, scale: int = 1) -> FiniteMDP:
    """A maze as a FiniteMDP, as the book's chapter 8 has it: four moves (up, down,
    left, right); a move into a wall or off the edge stays; reward 1 on reaching the
    goal, which ends the episode, and 0 for every other move; no time limit.

    Every cell is a state (``row * cols + col``), walls included: a wall cell is
    never entered, and leaving it moves as from floor (so an agent a moved wall
    lands on, as in Figure 8.4, can walk out). The goal's row is one terminating
    self-loop, never used.

    Parameters
    ----------
    layout : sequence of str
        Rows of S (start), G (goal), # (wall) and . (floor).
    scale : int
        The resolution multiplied (``scaled``): Example 8.4's larger mazes.

    Returns
    -------
    FiniteMDP
        Deterministic (one outcome a move).

    Raises
    ------
    UserError
        A bad layout or scale.

    Examples
    --------
    >>> mdp = maze_mdp()
    >>> mdp.n_states, mdp.n_actions, mdp.n_outcomes
    (54, 4, 1)
    >>> int(mdp.next_state[18, 3, 0]), int(mdp.next_state[18, 2, 0])   # right, left from S
    (19, 18)
    """
    rows = _checked(scaled(_checked(layout), scale))
    n_rows, n_cols = len(rows), len(rows[0])
    S, A = n_rows * n_cols, len(UP_DOWN_LEFT_RIGHT)
    cell = np.array([list(r) for r in rows])
    next_state = np.empty((S, A, 1), np.int64)
    for s in range(S):
        r, c = divmod(s, n_cols)
        for a, (dr, dc) in enumerate(UP_DOWN_LEFT_RIGHT):
            r2, c2 = r + dr, c + dc
            inside = 0 <= r2 < n_rows and 0 <= c2 < n_cols
            next_state[s, a, 0] = r2 * n_cols + c2 if inside and cell[r2, c2] != "#" else s
    goal = int(np.flatnonzero(cell.ravel() == "G")[0])
    reaches = next_state == goal
    next_state[goal], reaches[goal] = goal, True  # never acted in: ends, pays nothing
    reward = (next_state == goal).astype(np.float64)
    reward[goal] = 0.0
    return FiniteMDP(
        prob=np.ones((S, A, 1)),
        next_state=next_state,
        reward=reward,
        terminated=reaches,
        allowed=np.ones((S, A), bool),
        initial=(cell == "S").astype(np.float64).ravel(),
    )


class MazeEnv(ModelEnv):
    """A maze of Sutton and Barto's chapter 8, where the walls may move.

    ## Description
    The agent starts on ``S`` and looks for the goal ``G``; ``#`` is a wall. Moves
    are deterministic. ``maze="dyna"`` is Figure 8.2's maze (``scale`` times its
    resolution for Example 8.4's larger ones). ``"blocking"`` (Figure 8.4) and
    ``"shortcut"`` (Figure 8.5) change their wall after ``change_at`` steps (the
    book's 1,000 and 3,000), counted over every episode since the env was made:
    a world that changes under a learner. ``reset`` starts an episode, not the
    world; a new env starts the world again.

    ## Action Space
    ``Discrete(4)``: 0 up, 1 down, 2 left, 3 right (the book's order).

    ## Observation Space
    ``Discrete(rows * cols)``: the cell ``row * cols + col``.

    ## Rewards
    1 on reaching G, 0 for every other move.

    ## Episode End
    Terminated on G. No time limit, as in the book.

    The model is ``maze_mdp`` of the walls in force now (``finite_mdp()``, what
    ``qlearn.from_gymnasium`` reads); ``models`` holds both walls' models, and
    ``P[s][a]`` shows the one in force as Gymnasium's lists.

    Parameters
    ----------
    render_mode : {"ansi", None}, optional
        Text frames, or none.
    maze : {"dyna", "blocking", "shortcut"}
        Which of the book's mazes.
    scale : int
        The resolution multiplied (Example 8.4).
    change_at : int, optional
        Steps before the wall moves (a changing maze only; default the book's).

    Examples
    --------
    >>> env = MazeEnv(maze="blocking")
    >>> s, info = env.reset(seed=0)
    >>> s, int(env.observation_space.n), env.change_at
    (48, 54, 1000)
    """

    action_help = " (0 up, 1 down, 2 left, 3 right)"

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        maze: str = "dyna",
        scale: int = 1,
        change_at: int | None = None,
    ) -> None:
        if maze not in MAZES:
            raise UserError(f"unknown maze {maze!r}; valid: {', '.join(MAZES)}")
        layout, changed, book_change = MAZES[maze]
        if changed is None and change_at is not None:
            raise UserError(f"the {maze} maze does not change: give no change_at")
        if change_at is not None and (
            isinstance(change_at, bool)
            or not isinstance(change_at, (int, np.integer))
            or change_at < 1
        ):
            raise UserError(f"change_at must be a whole number of steps >= 1, got {change_at!r}")
        self.maze = maze
        self.layouts = tuple(scaled(_checked(x), scale) for x in (layout, changed) if x is not None)
        self.models = tuple(maze_mdp(x) for x in self.layouts)
        super().__init__(render_mode, self.models[0].n_states, 4)
        self.change_at = None if changed is None else int(change_at or book_change or 0)
        self._steps_taken = 0  # over every episode: the world's clock
        self.s = self.start_state()

    @property
    def steps_taken(self) -> int:
        """Steps taken in this world, over every episode (its clock)."""
        return self._steps_taken

    def advance_clock(self, steps: int) -> None:
        """Count ``steps`` taken elsewhere in this world: a kernel that ran this maze's
        model for them (``moving_walls``) moves its clock on.

        Parameters
        ----------
        steps : int
            Steps taken, >= 0.

        Examples
        --------
        >>> env = MazeEnv(maze="blocking")
        >>> env.advance_clock(1000)
        >>> env.changed
        True
        """
        if steps < 0:
            raise UserError(f"a clock moves forward: steps must be >= 0, got {steps}")
        self._steps_taken += int(steps)

    @property
    def changed(self) -> bool:
        """Whether the wall has moved (``change_at`` steps taken)."""
        return self.change_at is not None and self._steps_taken >= self.change_at

    @property
    def model(self) -> FiniteMDP:  # type: ignore[override]
        """The model of the walls in force now."""
        return self.models[int(self.changed)]

    def start_state(self) -> int:
        """S: the maze draws nothing.

        Returns
        -------
        int

        Examples
        --------
        >>> MazeEnv().start_state()
        18
        """
        return int(np.argmax(self.model.initial))

    def after_move(self) -> None:
        """The world's clock advances a step."""
        self._steps_taken += 1

    def extra_info(self) -> dict[str, Any]:
        """Whether the wall has moved.

        Returns
        -------
        dict

        Examples
        --------
        >>> MazeEnv(maze="blocking").extra_info()
        {'changed': False}
        """
        return {"changed": self.changed}

    def frame(self) -> str:
        """The maze as text with the agent as ``A``.

        Returns
        -------
        str

        Examples
        --------
        >>> env = MazeEnv()
        >>> _ = env.reset(seed=0)
        >>> print(env.frame().splitlines()[2])
        A.#....#.
        """
        return grid_frame("ansi", self.layouts[int(self.changed)], self.s, "A") or ""


def moving_walls(problem: Any) -> tuple[FiniteMDP, FiniteMDP, int] | None:
    """A maze whose wall is still to move, as a kernel runs it: its model now, its
    model after the change, and the steps until it; one that has moved: its last
    model twice, and no change; None for anything else.

    Parameters
    ----------
    problem : Any
        An env (or a model, or anything).

    Returns
    -------
    tuple of (FiniteMDP, FiniteMDP, int) or None

    Examples
    --------
    >>> before, after, steps = moving_walls(MazeEnv(maze="blocking"))
    >>> steps, moving_walls(MazeEnv()) is None
    (1000, True)
    """
    u = getattr(problem, "unwrapped", None)
    if not isinstance(u, MazeEnv) or u.change_at is None:
        return None
    if u.changed:
        return u.models[-1], u.models[-1], int(np.iinfo(np.int64).max)
    return u.models[0], u.models[1], u.change_at - u.steps_taken


def _grid_of(name: str) -> Callable[[dict[str, Any]], Grid]:
    """The pictures' view of a maze: its first walls at its scale."""

    def grid(kwargs: dict[str, Any]) -> Grid:
        layout = MAZES[kwargs.get("maze", name)][0]
        return Grid(scaled(layout, kwargs.get("scale", 1)), UP_DOWN_LEFT_RIGHT)

    return grid


# The book's settings for Figure 8.2 (its Dyna-Q runs): alpha 0.1, gamma 0.95,
# epsilon 0.1.
_BOOK = {"alpha": 0.1, "gamma": 0.95, "epsilon": 0.1}
for _name, _id in (
    ("dyna", "DynaMaze"),
    ("blocking", "BlockingMaze"),
    ("shortcut", "ShortcutMaze"),
):
    register(
        f"qlearn/{_id}-v0",
        "qlearn.envs.mazes:MazeEnv",
        kwargs={"maze": _name},
        hyperparameters=_BOOK,
    )
    register_grid(f"qlearn/{_id}-v0", _grid_of(_name))
