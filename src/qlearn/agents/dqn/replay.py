"""Experience replay in preallocated arrays, with n-step returns folded in on the way."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from numpy.typing import NDArray


class ReplayBuffer:
    """A ring of transitions (s, a, R, s', discount, mask'), all preallocated.

    ``R`` is the n-step return r_0 + gamma r_1 + ... and ``discount`` the factor
    on the bootstrap value of s' (gamma^k, or 0 when the episode terminated), so
    the learner's target is simply R + discount * V(s').

    Example:
        >>> buf = ReplayBuffer(100, (4,), np.float32, 2, gamma=0.9, n_step=2)
        >>> s = np.zeros(4, np.float32)
        >>> buf.push(s, 0, 1.0, s, None, terminated=False, truncated=False)
        >>> buf.push(s, 1, 1.0, s, None, terminated=True, truncated=False)
        >>> buf.size, round(float(buf.reward[0]), 6), float(buf.discount[0]), float(buf.discount[1])
        (2, 1.9, 0.0, 0.0)
    """

    def __init__(
        self,
        capacity: int,
        obs_shape: tuple[int, ...],
        obs_dtype: Any,
        n_actions: int,
        *,
        gamma: float,
        n_step: int = 1,
    ) -> None:
        self.capacity, self.gamma, self.n_step = capacity, gamma, n_step
        self.obs = np.zeros((capacity, *obs_shape), obs_dtype)
        self.next_obs = np.zeros((capacity, *obs_shape), obs_dtype)
        self.action = np.zeros(capacity, np.int64)
        self.reward = np.zeros(capacity, np.float32)
        self.discount = np.zeros(capacity, np.float32)
        self.next_mask = np.ones((capacity, n_actions), bool)
        self.pos = 0
        self.size = 0
        self._pending: deque[tuple[Any, int, float]] = deque()

    def _store(self, obs: Any, a: int, R: float, next_obs: Any, discount: float, mask: Any) -> None:
        i = self.pos
        self.obs[i], self.action[i], self.reward[i] = obs, a, R
        self.next_obs[i], self.discount[i] = next_obs, discount
        self.next_mask[i] = True if mask is None else mask
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def push(
        self,
        obs: Any,
        a: int,
        r: float,
        next_obs: Any,
        next_mask: NDArray[np.bool_] | None,
        *,
        terminated: bool,
        truncated: bool,
    ) -> None:
        """Add one step; an n-step transition is stored once n steps (or the episode) are in."""
        self._pending.append((obs, a, r))
        if len(self._pending) == self.n_step and not (terminated or truncated):
            self._emit(next_obs, next_mask, terminated=False)
        if terminated or truncated:
            while self._pending:
                self._emit(next_obs, next_mask, terminated=terminated)

    def _emit(self, next_obs: Any, next_mask: Any, *, terminated: bool) -> None:
        R, g = 0.0, 1.0
        for _, _, r in self._pending:
            R += g * r
            g *= self.gamma
        obs, a, _ = self._pending.popleft()
        self._store(obs, a, R, next_obs, 0.0 if terminated else g, next_mask)

    def sample(self, rng: np.random.Generator, batch: int) -> NDArray[np.int64]:
        """Indices of a uniform minibatch."""
        return rng.integers(0, self.size, batch)

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The stored part, for a checkpoint (nothing is pending at an episode's end)."""
        n = self.size
        return {
            "obs": self.obs[:n],
            "next_obs": self.next_obs[:n],
            "action": self.action[:n],
            "reward": self.reward[:n],
            "discount": self.discount[:n],
            "next_mask": self.next_mask[:n],
        }

    def restore(self, arrays: dict[str, NDArray[Any]], pos: int) -> None:
        n = len(arrays["action"])
        for name, a in arrays.items():
            getattr(self, name)[:n] = a
        self.size, self.pos = n, pos
        self._pending.clear()
