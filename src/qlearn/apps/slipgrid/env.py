"""The seminar's partly random robot: a grid where moves sometimes slip sideways."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.toy_text.utils import categorical_sample

from qlearn.errors import UserError

LEFT, DOWN, RIGHT, UP = 0, 1, 2, 3
_MOVES = {LEFT: (0, -1), DOWN: (1, 0), RIGHT: (0, 1), UP: (-1, 0)}
_SIDES = {LEFT: (DOWN, UP), DOWN: (RIGHT, LEFT), RIGHT: (UP, DOWN), UP: (LEFT, RIGHT)}

CLASSIC = ("...G", ".#.P", "S...")


class SlipGridEnv(gym.Env):
    """A robot on a grid whose moves are partly random, partly under its control.

    ## Description
    The robot starts on ``S`` and wants the goal ``G`` without falling into the
    pit ``P``; ``#`` is a wall. The intended move succeeds with probability
    ``success_prob`` (0.8) and otherwise slips to each side with half of the rest
    (0.1 each). Bumping into a wall or the edge leaves the robot where it is. The
    default layout is the classic 4x3 grid of Russell and Norvig.

    ## Action Space
    ``Discrete(4)``: 0 left, 1 down, 2 right, 3 up (FrozenLake's order).

    ## Observation Space
    ``Discrete(rows * cols)``: the cell ``row * cols + col``.

    ## Rewards
    ``goal_reward`` (+1) on reaching G, ``pit_reward`` (-1) on falling into P,
    ``step_reward`` (-0.04) for every other move.

    ## Episode End
    Terminated on G or P; truncated after ``max_episode_steps`` (100 when made
    with ``gymnasium.make("qlearn/SlipGrid-v0")``).

    The dynamics are in ``P[s][a]`` as ``(probability, next_state, reward,
    terminated)`` lists, so ``FiniteMDP.from_gymnasium`` and value iteration apply.

    Example:
        >>> env = SlipGridEnv()
        >>> s, info = env.reset(seed=0)
        >>> s, int(env.observation_space.n)
        (8, 12)
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        layout: tuple[str, ...] | list[str] = CLASSIC,
        success_prob: float = 0.8,
        step_reward: float = -0.04,
        goal_reward: float = 1.0,
        pit_reward: float = -1.0,
    ) -> None:
        if not 0.0 <= success_prob <= 1.0:
            raise UserError(f"success_prob must be in [0, 1], got {success_prob}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise UserError(f"render_mode {render_mode!r} is not one of ['ansi']")
        rows = [str(r) for r in layout]
        if not rows or len({len(r) for r in rows}) != 1:
            raise UserError("layout must be a non-empty list of equally long rows")
        bad = {c for r in rows for c in r} - set("SGP#.")
        if bad:
            raise UserError(f"layout has unknown cells {sorted(bad)}; valid: S G P # .")
        if sum(r.count("S") for r in rows) != 1:
            raise UserError("layout needs exactly one start cell S")
        self.desc = np.array([list(r) for r in rows])
        self.nrow, self.ncol = self.desc.shape
        self.render_mode = render_mode
        nS = self.nrow * self.ncol
        self.observation_space = spaces.Discrete(nS)
        self.action_space = spaces.Discrete(4)
        self.initial_state_distrib = (self.desc == "S").astype(np.float64).ravel()
        slip = (1.0 - success_prob) / 2.0
        self.P: dict[int, dict[int, list[tuple[float, int, float, bool]]]] = {}
        for s in range(nS):
            r, c = divmod(s, self.ncol)
            self.P[s] = {}
            for a in range(4):
                if self.desc[r, c] in "GP#":  # never left; kept well-formed for the table
                    self.P[s][a] = [(1.0, s, 0.0, True)]
                    continue
                outcomes = []
                for move, p in ((a, success_prob), (_SIDES[a][0], slip), (_SIDES[a][1], slip)):
                    if p > 0:
                        s_next = self._move(r, c, move)
                        cell = self.desc.flat[s_next]
                        reward = (
                            goal_reward
                            if cell == "G"
                            else pit_reward
                            if cell == "P"
                            else step_reward
                        )
                        outcomes.append((p, s_next, float(reward), bool(cell in "GP")))
                self.P[s][a] = outcomes
        self.s = int(np.argmax(self.initial_state_distrib))
        self.lastaction: int | None = None

    def _move(self, r: int, c: int, a: int) -> int:
        dr, dc = _MOVES[a]
        r2, c2 = r + dr, c + dc
        if not (0 <= r2 < self.nrow and 0 <= c2 < self.ncol) or self.desc[r2, c2] == "#":
            r2, c2 = r, c
        return r2 * self.ncol + c2

    def step(self, a: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        transitions = self.P[self.s][int(a)]
        i = int(categorical_sample([t[0] for t in transitions], self.np_random))
        p, s, r, t = transitions[i]
        self.s, self.lastaction = s, int(a)
        return int(s), r, t, False, {"prob": p}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self.s = int(categorical_sample(self.initial_state_distrib, self.np_random))
        self.lastaction = None
        return int(self.s), {"prob": 1.0}

    def render(self) -> str | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; use render_mode='ansi'")
            return None
        grid = self.desc.copy()
        r, c = divmod(self.s, self.ncol)
        grid[r, c] = "R"
        return "\n".join("".join(row) for row in grid) + "\n"
