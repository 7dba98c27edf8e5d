"""A corridor of signalised intersections on one arterial: a generative environment
(no P table: its states are too many to list), trained by the DQN, with max pressure
and fixed time as its baselines."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from qlearn.agents import dqn  # its DQN loads torch (the dqn extra) when first used
from qlearn.apps.traffic.model import EAST_WEST, Intersection
from qlearn.errors import UserError, positive_int

CORRIDOR_ID = "qlearn/TrafficCorridor-v0"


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

    Example:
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
        if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 6:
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
        and whether it may switch (past the minimum green)."""
        x = self.signal
        return self.elapsed < x.max_intervals, self.elapsed >= x.min_intervals  # keep, switch

    def action_mask(self) -> NDArray[np.int8]:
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
        super().reset(seed=seed)
        self.q_ew[:] = 0
        self.q_ns[:] = 0
        self.phase[:] = EAST_WEST
        self.elapsed[:] = 1
        self.waited, self.admitted, self.turned_away = 0.0, 0, 0
        return self._obs(), {"action_mask": self.action_mask()}

    def step(self, action: int) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        a = int(action)
        if not 0 <= a < 2**self.n:
            raise UserError(f"action {action!r} is out of range 0..{2**self.n - 1}")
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


# ---------------------------------------------------------------- controllers
def max_pressure_action(env: TrafficCorridorEnv) -> int:
    """Max pressure (Varaiya 2013) at every intersection: serve the phase of larger
    pressure, saturation flow x (queue - the queue it feeds), the arterial's feeding
    the next intersection's (0 after the last), a cross street's feeding nothing;
    within the minimum and maximum green."""
    keep, may_switch = env.allowed_bits()
    downstream = np.append(env.q_ew[1:], 0)
    pressure_ew, pressure_ns = env.q_ew - downstream, env.q_ns
    green_ew = env.phase == EAST_WEST
    green, red = (
        np.where(green_ew, pressure_ew, pressure_ns),
        np.where(green_ew, pressure_ns, pressure_ew),
    )
    switch = ~keep | (may_switch & (red > green))
    return int((switch.astype(np.int64) << np.arange(env.n)).sum())


def fixed_time_action(env: TrafficCorridorEnv, cycle: float = 60.0) -> int:
    """Equal splits of a fixed cycle at every intersection (switch after cycle / 2)."""
    x = env.signal
    d = min(max(int(round(cycle / 2 / x.step_seconds)), x.min_intervals), x.max_intervals)
    switch = env.elapsed >= d
    return int((switch.astype(np.int64) << np.arange(env.n)).sum())


@dataclass(frozen=True)
class CorridorScore:
    """A controller's delay per vehicle over seeded episodes, with a 95% interval."""

    delay_per_vehicle: float
    low: float
    high: float
    turned_away_per_hour: float
    episodes: int

    def to_json(self) -> dict[str, Any]:
        return {
            "delay_per_vehicle": self.delay_per_vehicle,
            "low": self.low,
            "high": self.high,
            "turned_away": self.turned_away_per_hour,
            "episodes": self.episodes,
        }


def score_corridor(
    act: Any, *, n: int = 2, episodes: int = 20, steps: int = 360, seed: int = 1000, **kw: Any
) -> CorridorScore:
    """Run ``act(env, obs, info) -> action`` for ``episodes`` seeded episodes of ``steps``
    decisions; the delay per vehicle (waiting per admitted vehicle) of each episode,
    their mean and a 95% interval over episodes."""
    episodes, steps = positive_int("episodes", episodes), positive_int("steps", steps)
    env = TrafficCorridorEnv(n, **kw)
    delays, turned = [], 0
    for e in range(episodes):
        obs, info = env.reset(seed=seed + e)
        for _ in range(steps):
            obs, _, _, _, info = env.step(act(env, obs, info))
        delays.append(env.waited / max(env.admitted, 1))
        turned += env.turned_away
    d = np.array(delays)
    half = 1.96 * float(d.std(ddof=1)) / np.sqrt(len(d)) if len(d) > 1 else float("nan")
    hours = episodes * steps * env.signal.step_seconds / 3600.0
    return CorridorScore(
        float(d.mean()), float(d.mean()) - half, float(d.mean()) + half, turned / hours, episodes
    )


DQN_STEPS = 50_000


def compare_corridor(
    n: int = 2, *, steps: int = DQN_STEPS, seed: int = 0, episodes: int = 20
) -> dict[str, Any]:
    """Train the DQN on the corridor (rewards scaled by 0.01, gamma 0.95) and score it,
    max pressure and fixed time on the same seeded episodes (from seed 1000 on, which
    training never saw).

    Example:
        >>> r = compare_corridor(steps=500, episodes=2)
        >>> sorted(r)
        ['dqn', 'fixed_time', 'intersections', 'max_pressure', 'seed', 'steps']
    """
    env = gym.wrappers.TimeLimit(TrafficCorridorEnv(n, reward_scale=0.01), 360)
    agent = dqn.DQN(gamma=0.95)
    agent.fit(env, steps=positive_int("steps", steps), seed=seed, progress=False)

    def greedy(e: TrafficCorridorEnv, obs: Any, info: dict[str, Any]) -> int:
        return int(agent.act(obs, info["action_mask"]))

    scores = {
        "dqn": score_corridor(greedy, n=n, episodes=episodes),
        "max_pressure": score_corridor(
            lambda e, o, i: max_pressure_action(e), n=n, episodes=episodes
        ),
        "fixed_time": score_corridor(lambda e, o, i: fixed_time_action(e), n=n, episodes=episodes),
    }
    return {
        **{k: v.to_json() for k, v in scores.items()},
        "intersections": n,
        "steps": steps,
        "seed": seed,
    }
