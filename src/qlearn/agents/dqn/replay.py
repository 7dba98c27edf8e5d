"""Experience replay in preallocated arrays, with n-step returns folded in on the way."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray


class Transitions:
    """The arrays of stored transitions (s, a, R, s', d, mask') both buffers keep."""

    obs: NDArray[Any]
    next_obs: NDArray[Any]
    action: NDArray[np.int64]
    reward: NDArray[np.float32]
    discount: NDArray[np.float32]
    next_mask: NDArray[np.bool_]

    def allocate(
        self, lead: tuple[int, ...], obs_shape: tuple[int, ...], obs_dtype: Any, n_actions: int
    ) -> None:
        """The arrays, each with the leading axes ``lead``: (capacity,) for one buffer,
        (seeds, capacity) for stacked ones."""
        self.obs = np.zeros((*lead, *obs_shape), obs_dtype)
        self.next_obs = np.zeros((*lead, *obs_shape), obs_dtype)
        self.action = np.zeros(lead, np.int64)
        self.reward = np.zeros(lead, np.float32)
        self.discount = np.zeros(lead, np.float32)
        self.next_mask = np.ones((*lead, n_actions), bool)


class ReplayBuffer(Transitions):
    """A ring of transitions (s, a, R, s', discount, mask'), all preallocated.

    ``R`` is the n-step return r_0 + gamma r_1 + ... and ``discount`` the factor
    on the bootstrap value of s' (gamma^k, or 0 when the episode terminated), so
    the learner's target is simply R + discount * V(s').

    Examples
    --------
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
        self.allocate((capacity,), obs_shape, obs_dtype, n_actions)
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

    def batch(self, idx: NDArray[np.int64], device: torch.device) -> tuple[torch.Tensor, ...]:
        """The minibatch ``idx`` as tensors on ``device``: (s, a, R, s', d, mask')."""
        return tuple(
            torch.from_numpy(a[idx]).to(device)
            for a in (self.obs, self.action, self.reward, self.next_obs, self.discount,
                      self.next_mask)
        )  # fmt: skip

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


class StackedReplay(Transitions):
    """N replay buffers, one per seed, in one set of arrays with a first axis of seeds;
    each folds its own n-step window in as ``ReplayBuffer`` does.

    Examples
    --------
    >>> buf = StackedReplay(2, 10, (1,), np.float32, 2, gamma=0.5, n_step=2)
    >>> s = np.zeros((2, 1), np.float32)
    >>> both, no = np.ones(2, bool), np.zeros(2, bool)
    >>> buf.push(both, s, np.array([0, 1]), np.array([1.0, 2.0]), s, None, no, no)
    >>> buf.push(both, s, np.array([1, 0]), np.array([4.0, 4.0]), s, None, no, no)
    >>> buf.size.tolist(), buf.reward[:, 0].tolist(), buf.discount[:, 0].tolist()
    ([1, 1], [3.0, 4.0], [0.25, 0.25])
    """

    def __init__(
        self,
        seeds: int,
        capacity: int,
        obs_shape: tuple[int, ...],
        obs_dtype: Any,
        n_actions: int,
        *,
        gamma: float,
        n_step: int = 1,
    ) -> None:
        self.capacity, self.gamma, self.n_step = capacity, gamma, n_step
        self.allocate((seeds, capacity), obs_shape, obs_dtype, n_actions)
        self.pos = np.zeros(seeds, np.int64)
        self.size = np.zeros(seeds, np.int64)
        # The n-step windows, oldest first, and how full each is:
        self.window_obs = np.zeros((seeds, n_step, *obs_shape), obs_dtype)
        self.window_action = np.zeros((seeds, n_step), np.int64)
        self.window_reward = np.zeros((seeds, n_step), np.float64)
        self.window_len = np.zeros(seeds, np.int64)
        self.powers = gamma ** np.arange(n_step + 1, dtype=np.float64)

    def _store(self, rows: Any, obs: Any, a: Any, R: Any, next_obs: Any, d: Any, mask: Any) -> None:
        i = self.pos[rows]
        self.obs[rows, i], self.action[rows, i], self.reward[rows, i] = obs, a, R
        self.next_obs[rows, i], self.discount[rows, i] = next_obs, d
        self.next_mask[rows, i] = True if mask is None else mask
        self.pos[rows] = (i + 1) % self.capacity
        self.size[rows] = np.minimum(self.size[rows] + 1, self.capacity)

    def push(
        self,
        live: NDArray[np.bool_],
        obs: NDArray[Any],
        a: NDArray[np.int64],
        r: NDArray[Any],
        next_obs: NDArray[Any],
        next_mask: NDArray[np.bool_] | None,
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
    ) -> None:
        """One step of every seed where ``live`` (the others made no transition); each
        array has a first axis of seeds."""
        ended = terminated | truncated
        n = self.n_step
        if live.all() and not ended.any() and (self.window_len == n - 1).all():
            self._push_steady(obs, a, r, next_obs, next_mask)
            return
        rows = np.flatnonzero(live)
        k = self.window_len[rows]
        self.window_obs[rows, k], self.window_action[rows, k] = obs[rows], a[rows]
        self.window_reward[rows, k] = r[rows]
        self.window_len[rows] = k + 1
        full = np.flatnonzero(live & ~ended & (self.window_len == self.n_step))
        if full.size:
            R = self.window_reward[full] @ self.powers[: self.n_step]
            mask = None if next_mask is None else next_mask[full]
            g = self.powers[self.n_step]
            first = (full, 0)
            self._store(full, self.window_obs[first], self.window_action[first], R,
                        next_obs[full], g, mask)  # fmt: skip
            for w in (self.window_obs, self.window_action, self.window_reward):
                w[full, :-1] = w[full, 1:]
            self.window_len[full] -= 1
        for i in np.flatnonzero(live & ended):  # rare: the whole window, as ReplayBuffer
            self._flush(int(i), next_obs[i], None if next_mask is None else next_mask[i],
                        bool(terminated[i]))  # fmt: skip

    def _push_steady(
        self, obs: Any, a: Any, r: Any, next_obs: Any, next_mask: NDArray[np.bool_] | None
    ) -> None:
        """The usual step (every seed in mid-episode with a full window) on whole
        arrays: no fancy indexing but the stores."""
        n, last = self.n_step, self.n_step - 1
        self.window_obs[:, last], self.window_action[:, last] = obs, a
        self.window_reward[:, last] = r
        R = self.window_reward @ self.powers[:n]
        every = np.arange(len(self.pos))
        self._store(every, self.window_obs[:, 0], self.window_action[:, 0], R, next_obs,
                    self.powers[n], next_mask)  # fmt: skip
        if n > 1:
            for w in (self.window_obs, self.window_action, self.window_reward):
                w[:, :-1] = w[:, 1:]

    def _flush(self, i: int, next_obs: Any, next_mask: Any, terminated: bool) -> None:
        n = int(self.window_len[i])
        for j in range(n):
            R = self.window_reward[i, j:n] @ self.powers[: n - j]
            d = 0.0 if terminated else self.powers[n - j]
            self._store(i, self.window_obs[i, j], self.window_action[i, j], R, next_obs, d,
                        next_mask)  # fmt: skip
        self.window_len[i] = 0

    def sample(self, u: NDArray[np.float64]) -> NDArray[np.int64]:
        """Each seed's minibatch indices, from uniforms ``u`` of shape (N, B)."""
        return (u * self.size[:, None]).astype(np.int64)

    def batch(self, idx: NDArray[np.int64], device: torch.device) -> tuple[torch.Tensor, ...]:
        """The minibatches ``idx`` (N, B) as tensors on ``device``, each (N, B, ...)."""
        flat = torch.from_numpy((idx + self.capacity * np.arange(len(idx))[:, None]).ravel())
        out = []
        for a in self.fields():  # torch's gather over a flat view: one pass, threaded
            t = torch.from_numpy(a)
            rows = t.view(-1, *t.shape[2:]).index_select(0, flat)
            out.append(rows.view(*idx.shape, *t.shape[2:]).to(device))
        return tuple(out)

    def fields(self) -> tuple[NDArray[Any], ...]:
        """(s, a, R, s', d, mask'), each with a first axis of seeds."""
        return (self.obs, self.action, self.reward, self.next_obs, self.discount, self.next_mask)

    def keep(self, rows: NDArray[np.int64]) -> None:
        """Keep only the buffers at ``rows`` (the seeds still training)."""
        for name in (
            "obs",
            "next_obs",
            "action",
            "reward",
            "discount",
            "next_mask",
            "pos",
            "size",
            "window_obs",
            "window_action",
            "window_reward",
            "window_len",
        ):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[rows]))  # fmt: skip
