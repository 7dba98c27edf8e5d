"""The intersection as a Gymnasium environment, its model in ``P`` as Gymnasium's toy
text environments keep theirs."""

from __future__ import annotations

from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.toy_text.utils import categorical_sample

from qlearn.apps.traffic.model import PHASES, Intersection
from qlearn.errors import UserError
from qlearn.mdp import FiniteMDP

ENV_ID = "qlearn/Traffic-v0"


class TrafficSignalEnv(gym.Env):
    """A signal controller at one intersection of two roads, one decision every 5 s.

    ## Description
    Vehicles arrive on the north-south and the east-west approach (Poisson, at
    ``arrival_rates`` vehicles per second) and queue at the red. The green phase
    discharges its queue at the saturation flow (1,800 vehicles per hour of green).
    Every ``step_seconds`` the controller keeps the green or switches it; a switch
    costs ``lost_time`` seconds (yellow and all-red) in which no one moves. A phase
    lasts between ``min_green`` and ``max_green`` seconds. The model is
    ``qlearn.apps.traffic.model`` (its docstring has the equations).

    ## Action Space
    ``Discrete(2)``: 0 keep the green, 1 switch it. ``info["action_mask"]`` marks the
    actions the minimum and maximum green allow; a disallowed action is refused.

    ## Observation Space
    ``Discrete(n)``: the state (queue north-south, queue east-west, green phase,
    intervals the phase has lasted), as ``Intersection.state`` numbers them.

    ## Rewards
    Minus the vehicle-seconds spent waiting in the interval, and minus
    ``turned_away_penalty`` (120) for each vehicle that finds its queue full.

    ## Episode End
    Never terminated (traffic goes on); truncated after ``max_episode_steps``
    decisions (720, one hour, when made with ``gymnasium.make("qlearn/Traffic-v0")``).
    Each episode starts at a random state: a moment of ongoing traffic.

    The dynamics are in ``P[s][a]`` as ``(probability, next_state, reward,
    terminated)`` lists (built when first read), and, as arrays, in ``finite_mdp()``.

    Example:
        >>> env = TrafficSignalEnv(queue_cap=5)
        >>> s, info = env.reset(seed=0)
        >>> int(env.observation_space.n), info["action_mask"].dtype.name
        (864, 'int8')
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, **settings: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise UserError(f"render_mode {render_mode!r} is not one of ['ansi']")
        if "arrival_rates" in settings:
            settings["arrival_rates"] = tuple(settings["arrival_rates"])
        try:
            self.intersection = Intersection(**settings)
        except TypeError as e:
            raise UserError(f"{ENV_ID}: {e}") from None
        self.render_mode = render_mode
        x = self.intersection
        self.observation_space = spaces.Discrete(x.n_states)
        self.action_space = spaces.Discrete(2)
        self.s = 0
        self.lastaction: int | None = None

    @cached_property
    def _model(self) -> FiniteMDP:
        return self.intersection.mdp(max_steps=None)

    def finite_mdp(self) -> FiniteMDP:
        """The model as arrays (what ``qlearn.from_gymnasium`` reads, without P)."""
        return self._model

    @cached_property
    def P(self) -> dict[int, dict[int, list[tuple[float, int, float, bool]]]]:  # noqa: N802
        m = self._model
        table: dict[int, dict[int, list[tuple[float, int, float, bool]]]] = {}
        for s in range(m.n_states):
            table[s] = {}
            for a in range(2):
                live = np.flatnonzero(m.prob[s, a] > 0)
                table[s][a] = [
                    (
                        float(m.prob[s, a, k]),
                        int(m.next_state[s, a, k]),
                        float(m.reward[s, a, k]),
                        False,
                    )
                    for k in live
                ]
        return table

    def _mask(self) -> np.ndarray:
        return self.intersection.allowed[self.s].astype(np.int8)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        self.s = int(self.np_random.integers(self.intersection.n_states))
        self.lastaction = None
        return self.s, {"prob": 1.0 / self.intersection.n_states, "action_mask": self._mask()}

    def step(self, a: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        a = int(a)
        if not self.intersection.allowed[self.s, a]:
            phase, elapsed = self.intersection.states[self.s, 2:]
            raise UserError(
                f"action {a} is not allowed after {elapsed * self.intersection.step_seconds:g} s "
                f"of {PHASES[phase]} green (see info['action_mask'])"
            )
        m = self._model
        k = int(categorical_sample(m.prob[self.s, a], self.np_random))  # as toy text does
        reward = float(m.reward[self.s, a, k])
        self.s, self.lastaction = int(m.next_state[self.s, a, k]), a
        return self.s, reward, False, False, {"action_mask": self._mask()}

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        q_ns, q_ew, phase, elapsed = self.intersection.states[self.s]
        return (
            f"north-south queue {q_ns:>3} | east-west queue {q_ew:>3} | "
            f"{PHASES[phase]} green for {elapsed * self.intersection.step_seconds:g} s\n"
        )
