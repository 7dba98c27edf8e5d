"""The traffic environments: one intersection, its model as arrays (``finite_mdp()``)
shown in ``P`` as Gymnasium's toy-text environments show theirs; and a corridor of
intersections on one arterial, generative (no P table: its states are too many to
list), for the DQN."""

from __future__ import annotations

from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from qlearn.apps.traffic.model import EAST_WEST, PHASES, Intersection
from qlearn.envs.modelenv import ModelEnv
from qlearn.errors import UserError, discrete_action, is_integer
from qlearn.mdp import FiniteMDP

ENV_ID = "qlearn/Traffic-v0"
"""The intersection env's Gymnasium id (also known as ``traffic``)."""
CORRIDOR_ID = "qlearn/TrafficCorridor-v0"
"""The corridor env's Gymnasium id (a DQN's: no model, too many states)."""


class TrafficSignalEnv(ModelEnv):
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
    actions the minimum and maximum green allow. A disallowed action is overridden,
    as a real controller ignores a request: a switch during the minimum green keeps
    the phase, a keep at the maximum green switches it (``info["overridden"]`` is
    True then; ``P`` and ``finite_mdp()`` hold the same effect).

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

    Parameters
    ----------
    render_mode : {"ansi", None}, optional
        Text frames, or none.
    **settings
        Intersection's fields.

    Examples
    --------
    >>> env = TrafficSignalEnv(queue_cap=5)
    >>> s, info = env.reset(seed=0)
    >>> int(env.observation_space.n), info["action_mask"].dtype.name
    (864, 'int8')
    """

    def __init__(self, render_mode: str | None = None, **settings: Any) -> None:
        if "arrival_rates" in settings:
            settings["arrival_rates"] = tuple(settings["arrival_rates"])
        try:
            self.intersection = Intersection(**settings)
        except TypeError as e:
            raise UserError(f"{ENV_ID}: {e}") from None
        super().__init__(render_mode, self.intersection.n_states, 2)
        self._overridden = False

    @cached_property
    def model(self) -> FiniteMDP:  # type: ignore[override]
        """The model as arrays, built when first used (its rows of a disallowed
        action are the other action's)."""
        return self.intersection.mdp(max_steps=None)

    def start_state(self) -> int:
        """A moment of ongoing traffic: every state equally likely (and no decision
        overridden yet).

        Returns
        -------
        int

        Examples
        --------
        >>> env = TrafficSignalEnv(queue_cap=4)
        >>> _ = env.reset(seed=0)
        >>> 0 <= env.start_state() < int(env.observation_space.n)
        True
        """
        self._overridden = False
        return int(self.np_random.integers(self.intersection.n_states))

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """One decision (Gymnasium's step); a disallowed one is overridden.

        Parameters
        ----------
        action : int
            0 keep the green, 1 switch it.

        Returns
        -------
        tuple
            (int observation, reward, terminated, truncated, info);
            ``info["overridden"]`` says whether the other action was taken.

        Examples
        --------
        >>> env = TrafficSignalEnv(render_mode="ansi", queue_cap=4)
        >>> _ = env.reset(seed=0)
        >>> env.step(0)[-1]["overridden"]
        False
        """
        a = discrete_action(action, 2, " (0 keep, 1 switch)")
        self._overridden = not self.intersection.allowed[self.s, a]
        out = super().step(a)
        if self._overridden:
            self.lastaction = 1 - a
        return out

    def extra_info(self) -> dict[str, Any]:
        """Whether the last decision was overridden (False at a reset).

        Returns
        -------
        dict

        Examples
        --------
        >>> TrafficSignalEnv(queue_cap=4).extra_info()
        {'overridden': False}
        """
        return {"overridden": self._overridden}

    def frame(self) -> str:
        """The queues and the green as text.

        Returns
        -------
        str

        Examples
        --------
        >>> env = TrafficSignalEnv(queue_cap=4)
        >>> _ = env.reset(seed=0)
        >>> env.frame().startswith("north-south queue")
        True
        """
        q_ns, q_ew, phase, elapsed = self.intersection.states[self.s]
        return (
            f"north-south queue {q_ns:>3} | east-west queue {q_ew:>3} | "
            f"{PHASES[phase]} green for {elapsed * self.intersection.step_seconds:g} s\n"
        )


class TrafficCorridorEnv(gym.Env):
    """Signals at ``n`` intersections along an eastbound arterial, one decision every 5 s.

    ## Description
    Vehicles enter the arterial at its west end (``main_rate`` vehicles/s) and queue
    at each intersection's east-west approach; those let through at intersection i
    join the queue at i + 1 (leaving the corridor after the last) if it has room, and
    wait where they are if it has none (spillback). Each intersection also has a
    cross street (``side_rate``), whose vehicles leave once through. Each
    intersection has the single intersection's rules (``Intersection``): saturation
    flow, 4 s lost on a switch, greens of 10 to 60 s, queues capped (more are turned
    away at the entries).

    ## Action Space
    ``Discrete(2 ** n)``: bit i switches intersection i. ``info["action_mask"]`` marks
    the actions every intersection's minimum and maximum green allow. A bit that breaks
    one is overridden, as a signal controller's own timing rules would: no switch
    before the minimum green, a switch at the maximum (``info["overridden"]`` counts
    them).

    ## Observation Space
    ``Box(0, 1, (4 n,))``: per intersection its east-west and cross queue (over the
    cap), whether east-west is green, and the phase's age (over the maximum green).

    ## Rewards
    Minus the vehicle-seconds of waiting in every queue, minus ``turned_away_penalty``
    for each vehicle turned away, times ``reward_scale`` (1; the DQN trains with 0.01:
    rewards of hundreds of vehicle-seconds upset a network's loss, measured: 28.9 s of
    delay a vehicle unscaled against 15.4 s scaled, 50,000 steps).

    ## Episode End
    Never terminated; truncated after ``max_episode_steps`` (360 decisions, half an
    hour, when made with ``gymnasium.make("qlearn/TrafficCorridor-v0")``). Episodes
    start with empty queues and every arterial approach green.

    Parameters
    ----------
    n : int
        Intersections, 2 to 6.
    main_rate, side_rate : float
        Vehicles per second entering the arterial and each cross street.
    queue_cap : int
        Vehicles a queue holds.
    reward_scale : float
        The rewards' factor.
    **settings
        Intersection's other fields.

    Examples
    --------
    >>> env = TrafficCorridorEnv(n=2)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, int(env.action_space.n), info["action_mask"].tolist()
    ((8,), 4, [1, 0, 0, 0])
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        n: int = 2,
        *,
        main_rate: float = 0.15,
        side_rate: float = 0.1,
        queue_cap: int = 20,
        reward_scale: float = 1.0,
        **settings: Any,
    ) -> None:
        if not is_integer(n) or not 2 <= n <= 6:
            raise UserError(f"a corridor has 2 to 6 intersections, got {n!r}")
        self.n = n
        self.signal = Intersection(
            arrival_rates=(side_rate, main_rate), queue_cap=queue_cap, **settings
        )
        self.main_rate, self.side_rate = float(main_rate), float(side_rate)
        if not (isinstance(reward_scale, (int, float)) and reward_scale > 0):
            raise UserError(f"reward_scale must be a positive number, got {reward_scale!r}")
        self.reward_scale = float(reward_scale)
        self.observation_space = spaces.Box(0.0, 1.0, (4 * n,), np.float32)
        self.action_space = spaces.Discrete(2**n)
        x = self.signal
        self._capacity = (x.saturation_flow / 3600.0) * np.array(
            [x.step_seconds, x.step_seconds - x.lost_time]
        )  # vehicles a green lets through in an interval: kept, just switched
        self.q_ew = np.zeros(n, np.int64)
        self.q_ns = np.zeros(n, np.int64)
        self.phase = np.full(n, EAST_WEST)
        self.elapsed = np.ones(n, np.int64)
        self.waited = 0.0  # vehicle-seconds, since reset
        self.admitted = 0  # vehicles, since reset
        self.turned_away = 0

    # ------------------------------------------------------------------ rules
    def allowed_bits(self) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Per intersection: whether its phase may be kept (below the maximum green)
        and whether it may switch (past the minimum green).

        Returns
        -------
        tuple of ndarray of bool
            (may keep, may switch), one entry per intersection.

        Examples
        --------
        >>> env = TrafficCorridorEnv(2)
        >>> _ = env.reset(seed=0)
        >>> [b.tolist() for b in env.allowed_bits()]
        [[True, True], [False, False]]
        """
        x = self.signal
        return self.elapsed < x.max_intervals, self.elapsed >= x.min_intervals  # keep, switch

    def action_mask(self) -> NDArray[np.int8]:
        """Which of the 2^n actions every intersection's minimum and maximum green allow.

        Returns
        -------
        ndarray of int8, shape (2^n,)

        Examples
        --------
        >>> env = TrafficCorridorEnv(2)
        >>> _ = env.reset(seed=0)
        >>> env.action_mask().tolist()
        [1, 0, 0, 0]
        """
        keep, switch = self.allowed_bits()
        bits = (np.arange(2**self.n)[:, None] >> np.arange(self.n)[None, :]) & 1
        ok = np.where(bits == 1, switch[None, :], keep[None, :]).all(axis=1)
        return np.asarray(ok, dtype=np.int8)

    def _obs(self) -> NDArray[np.float32]:
        x = self.signal
        cols = [
            self.q_ew / x.queue_cap,
            self.q_ns / x.queue_cap,
            (self.phase == EAST_WEST).astype(np.float64),
            self.elapsed / x.max_intervals,
        ]
        return np.stack(cols, axis=1).ravel().astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode (Gymnasium's reset).

        Parameters
        ----------
        seed : int, optional
            Seeds the env's generator.
        options : dict, optional
            Unused.

        Returns
        -------
        tuple
            (float32 array observation, info).

        Examples
        --------
        >>> env = TrafficCorridorEnv(2)
        >>> obs, info = env.reset(seed=0)
        """
        super().reset(seed=seed)
        self.q_ew[:] = 0
        self.q_ns[:] = 0
        self.phase[:] = EAST_WEST
        self.elapsed[:] = 1
        self.waited, self.admitted, self.turned_away = 0.0, 0, 0
        return self._obs(), {"action_mask": self.action_mask()}

    def step(self, action: int) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """One step (Gymnasium's step).

        Parameters
        ----------
        action : int
            An element of the action space.

        Returns
        -------
        tuple
            (float32 array observation, reward, terminated, truncated, info).

        Examples
        --------
        >>> env = TrafficCorridorEnv(2)
        >>> _ = env.reset(seed=0)
        >>> len(env.step(0))
        5
        """
        a = discrete_action(action, 2**self.n, " (bit i: switch signal i)")
        x, rng, cap = self.signal, self.np_random, self.signal.queue_cap
        asked = ((a >> np.arange(self.n)) & 1).astype(bool)
        keep_ok, switch_ok = self.allowed_bits()
        switch = np.where(asked, switch_ok, ~keep_ok)
        overridden = int((switch != asked).sum())
        self.phase = np.where(switch, 1 - self.phase, self.phase)
        self.elapsed = np.where(switch, 1, np.minimum(self.elapsed + 1, x.max_intervals))
        capacity = self._capacity[switch.astype(np.int64)]
        through = np.floor(capacity + rng.random(self.n)).astype(np.int64)  # rounded at random
        before = int(self.q_ew.sum() + self.q_ns.sum())
        ew_green = self.phase == EAST_WEST
        moved = np.zeros(self.n, np.int64)
        for i in range(self.n - 1, -1, -1):  # downstream first: its room is known
            if ew_green[i]:
                room = cap - self.q_ew[i + 1] if i + 1 < self.n else cap
                moved[i] = min(self.q_ew[i], through[i], max(room, 0))
                self.q_ew[i] -= moved[i]
                if i + 1 < self.n:
                    self.q_ew[i + 1] += moved[i]
            else:
                self.q_ns[i] -= min(self.q_ns[i], through[i])
        dt = x.step_seconds
        main = int(rng.poisson(self.main_rate * dt))
        side = rng.poisson(self.side_rate * dt, self.n)
        entered_main = min(main, cap - int(self.q_ew[0]))
        entered_side = np.minimum(side, cap - self.q_ns)
        self.q_ew[0] += entered_main
        self.q_ns += entered_side
        turned = (main - entered_main) + int((side - entered_side).sum())
        after = int(self.q_ew.sum() + self.q_ns.sum())
        waited = dt * (before + after) / 2.0
        self.waited += waited
        self.admitted += entered_main + int(entered_side.sum())
        self.turned_away += turned
        reward = self.reward_scale * (-waited - x.turned_away_penalty * turned)
        info = {"action_mask": self.action_mask(), "turned_away": turned, "overridden": overridden}
        return self._obs(), float(reward), False, False, info
