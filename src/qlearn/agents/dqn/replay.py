"""Experience replay in preallocated arrays, with n-step returns folded in on the way."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray


class ReplayBuffer:
    """N >= 1 replay buffers, one per seed, in one set of preallocated arrays with a
    first axis of seeds: each a ring of transitions (s, a, R, s', discount, mask').

    ``R`` is the n-step return r_0 + gamma r_1 + ... and ``discount`` the factor on the
    bootstrap value of s' (gamma^k, or 0 when the episode terminated), so the learner's
    target is simply R + discount * V(s'). Each buffer folds its own n-step window in.

    Examples
    --------
    >>> buf = ReplayBuffer(2, 10, (1,), np.float32, 2, gamma=0.5, n_step=2)
    >>> s = np.zeros((2, 1), np.float32)
    >>> both, no = np.ones(2, bool), np.zeros(2, bool)
    >>> buf.push(both, s, np.array([0, 1]), np.array([1.0, 2.0]), s, None, no, no)
    >>> buf.push(both, s, np.array([1, 0]), np.array([4.0, 4.0]), s, None, no, no)
    >>> buf.size.tolist(), buf.reward[:, 0].tolist(), buf.discount[:, 0].tolist()
    ([1, 1], [3.0, 4.0], [0.25, 0.25])
    """

    FIELDS = ("obs", "action", "reward", "next_obs", "discount", "next_mask")
    WINDOW = ("window_obs", "window_action", "window_reward", "window_len")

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
        prioritized: bool = False,
    ) -> None:
        self.capacity, self.gamma, self.n_step = capacity, gamma, n_step
        lead = (seeds, capacity)
        self.obs = np.zeros((*lead, *obs_shape), obs_dtype)
        self.next_obs = np.zeros((*lead, *obs_shape), obs_dtype)
        self.action = np.zeros(lead, np.int64)
        self.reward = np.zeros(lead, np.float32)
        self.discount = np.zeros(lead, np.float32)
        self.next_mask = np.ones((*lead, n_actions), bool)
        self.priorities = Priorities(seeds, capacity) if prioritized else None
        self.pos = np.zeros(seeds, np.int64)
        self.size = np.zeros(seeds, np.int64)
        # The n-step windows, oldest first, and how full each is:
        self.window_obs = np.zeros((seeds, n_step, *obs_shape), obs_dtype)
        self.window_action = np.zeros((seeds, n_step), np.int64)
        self.window_reward = np.zeros((seeds, n_step), np.float64)
        self.window_len = np.zeros(seeds, np.int64)
        self.powers = gamma ** np.arange(n_step + 1, dtype=np.float64)

    def _store_one(
        self, row: int, obs: Any, a: Any, R: Any, next_obs: Any, d: Any, mask: Any
    ) -> None:
        """``_store`` of one buffer's one transition: plain indexing, a fifth of fancy
        indexing's cost."""
        i = int(self.pos[row])
        self.obs[row, i], self.action[row, i], self.reward[row, i] = obs, a, R
        self.next_obs[row, i], self.discount[row, i] = next_obs, d
        self.next_mask[row, i] = True if mask is None else mask
        if self.priorities is not None:
            self.priorities.added_one(row, i)
        self.pos[row] = (i + 1) % self.capacity
        self.size[row] = min(int(self.size[row]) + 1, self.capacity)

    def _store(self, rows: Any, obs: Any, a: Any, R: Any, next_obs: Any, d: Any, mask: Any) -> None:
        i = self.pos[rows]
        self.obs[rows, i], self.action[rows, i], self.reward[rows, i] = obs, a, R
        self.next_obs[rows, i], self.discount[rows, i] = next_obs, d
        self.next_mask[rows, i] = True if mask is None else mask
        if self.priorities is not None:
            self.priorities.added(rows, i)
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
        for i in np.flatnonzero(live & ended):  # rare: the whole window
            self._flush(int(i), next_obs[i], None if next_mask is None else next_mask[i],
                        bool(terminated[i]))  # fmt: skip

    def push_one(
        self,
        obs: Any,
        a: int,
        r: float,
        next_obs: Any,
        next_mask: NDArray[np.bool_] | None,
        terminated: bool,
        truncated: bool,
    ) -> None:
        """``push`` for one buffer (N = 1) and one step, in scalars: the same windows
        and the same stores."""
        k = int(self.window_len[0])
        self.window_obs[0, k], self.window_action[0, k], self.window_reward[0, k] = obs, a, r
        k += 1
        self.window_len[0] = k
        if terminated or truncated:
            self._flush(0, next_obs, next_mask, terminated)
            return
        if k == self.n_step:
            R = self.window_reward[0] @ self.powers[:k]
            self._store_one(0, self.window_obs[0, 0], self.window_action[0, 0], R, next_obs,
                            self.powers[k], next_mask)  # fmt: skip
            if k > 1:
                for w in (self.window_obs, self.window_action, self.window_reward):
                    w[0, :-1] = w[0, 1:]
            self.window_len[0] = k - 1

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
            self._store_one(i, self.window_obs[i, j], self.window_action[i, j], R, next_obs, d,
                            next_mask)  # fmt: skip
        self.window_len[i] = 0

    def sample(self, u: NDArray[np.float64]) -> NDArray[np.int64]:
        """Each seed's minibatch indices, from uniforms ``u`` of shape (N, B)."""
        return (u * self.size[:, None]).astype(np.int64)

    def sample_prioritized(
        self, u: NDArray[np.float64], beta: float
    ) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
        """Each seed's prioritized minibatch from uniforms ``u`` (N, B), and its
        importance weights (``Priorities``)."""
        assert self.priorities is not None
        return self.priorities.sample(u, self.size, beta=beta)

    def draw(
        self, u: NDArray[np.float64], beta: float, device: torch.device
    ) -> tuple[tuple[torch.Tensor, ...], torch.Tensor | None, NDArray[np.int64]]:
        """Each seed's minibatch from uniforms ``u`` (N, B): its tensors on ``device``
        (``batch``), its importance weights at ``beta`` (None where the replay is
        uniform) and its ids (for ``update_priorities``). The one call a training step
        makes of the replay, uniform or prioritized.

        Examples
        --------
        >>> buf = ReplayBuffer(1, 4, (), np.int64, 2, gamma=0.9, prioritized=True)
        >>> for t in range(4):
        ...     buf.push_one(t, 0, 1.0, t + 1, None, False, False)
        >>> batch, w, ids = buf.draw(np.array([[0.1, 0.9]]), 0.4, torch.device("cpu"))
        >>> batch[0].tolist(), w.tolist(), ids.tolist()   # one draw in each half of the total
        ([[0, 3]], [[1.0, 1.0]], [[0, 3]])
        """
        if self.priorities is None:
            ids, weights = self.sample(u), None
        else:  # the same uniforms, stratified over the priorities
            ids, w = self.sample_prioritized(u, beta)
            weights = torch.from_numpy(w).to(device)
        return self.batch(ids, device), weights, ids

    def update_priorities(self, idx: NDArray[np.int64], td_error: NDArray[Any]) -> None:
        """Each seed's drawn transitions' TD errors (N, B), their new priorities."""
        assert self.priorities is not None
        self.priorities.update(idx, td_error)

    def batch(self, idx: NDArray[np.int64], device: torch.device) -> tuple[torch.Tensor, ...]:
        """The minibatches ``idx`` (N, B) as tensors on ``device``, each (N, B, ...)."""
        if len(idx) == 1:  # one buffer: NumPy's take of each field's rows
            return tuple(torch.from_numpy(a[0][idx[0]])[None].to(device) for a in self.fields())
        flat = torch.from_numpy((idx + self.capacity * np.arange(len(idx))[:, None]).ravel())
        out = []
        for a in self.fields():  # torch's gather over a flat view: one pass, threaded
            t = torch.from_numpy(a)
            rows = t.view(-1, *t.shape[2:]).index_select(0, flat)
            out.append(rows.view(*idx.shape, *t.shape[2:]).to(device))
        return tuple(out)

    def fields(self) -> tuple[NDArray[Any], ...]:
        """(s, a, R, s', d, mask'), each with a first axis of seeds."""
        return tuple(getattr(self, name) for name in self.FIELDS)

    def arrays(self) -> dict[str, NDArray[Any]]:
        """Everything the buffers hold, for a checkpoint: each one's stored part (the
        first ``size`` slots, as many in each where N > 1 only once all are full), its
        n-step window, its place in the ring, and its priorities."""
        n = int(self.size.max(initial=0))
        out = {name: getattr(self, name)[:, :n] for name in self.FIELDS}
        out |= {name: getattr(self, name) for name in (*self.WINDOW, "pos", "size")}
        if self.priorities is not None:
            out.update(self.priorities.arrays(self.size))
        return out

    def restore(self, arrays: dict[str, NDArray[Any]]) -> None:
        """What ``arrays`` wrote, back (a ValueError where it is of another kind)."""
        if (self.priorities is not None) != ("priority" in arrays):
            raise ValueError("the checkpoint's replay is not of this run's kind (prioritized)")
        for name in (*self.WINDOW, "pos", "size"):
            getattr(self, name)[...] = arrays[name]
        for name in self.FIELDS:
            n = arrays[name].shape[1]
            getattr(self, name)[:, :n] = arrays[name]
        if self.priorities is not None:
            self.priorities.restore(arrays)

    def keep(self, rows: NDArray[np.int64]) -> None:
        """Keep only the buffers at ``rows`` (the seeds still training)."""
        for name in (*self.FIELDS, *self.WINDOW, "pos", "size"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[rows]))
        if self.priorities is not None:
            self.priorities.keep(rows)


class SumTree:
    """N sum trees, one per seed, over ``capacity`` leaves each, in one array: a
    node holds the sum of its two children, so the root is the total and a point in
    [0, total) descends to the leaf whose running sum covers it in log2(capacity)
    steps. Every update sets the leaves and recomputes each parent from its two
    children (never adds a difference), so the sums carry no drift and a tree
    rebuilt from its leaves is the same tree, bit for bit.

    Examples
    --------
    >>> tree = SumTree(1, 4)
    >>> tree.set(np.array([0, 0]), np.array([1, 3]), np.array([1.0, 3.0]))
    >>> float(tree.total[0]), tree.find(np.array([[0.5, 1.5, 3.9]])).tolist()
    (4.0, [[1, 3, 3]])
    """

    def __init__(self, trees: int, capacity: int) -> None:
        self.leaves = 1 << max(0, int(capacity - 1).bit_length())  # a power of two
        self.capacity = capacity
        self.nodes = np.zeros((trees, 2 * self.leaves), np.float64)

    @property
    def total(self) -> NDArray[np.float64]:
        """Each tree's sum of leaves, (N,)."""
        return self.nodes[:, 1]

    def leaf_values(self) -> NDArray[np.float64]:
        """(N, capacity): every tree's leaves."""
        return self.nodes[:, self.leaves : self.leaves + self.capacity]

    def set(self, rows: NDArray[np.int64], slots: NDArray[np.int64], values: Any) -> None:
        """Leaf ``slots[j]`` of tree ``rows[j]`` <- ``values[j]``, the sums above them
        made again (where one leaf is given twice, the last value stands)."""
        rows, node = np.asarray(rows, np.int64), np.asarray(slots, np.int64) + self.leaves
        self.nodes[rows, node] = values
        while node.size and node[0] > 1:
            node = node >> 1
            self.nodes[rows, node] = self.nodes[rows, 2 * node] + self.nodes[rows, 2 * node + 1]

    def set_one(self, row: int, slot: int, value: float) -> None:
        """``set`` of one leaf, in plain Python (a step stores one transition: a few
        microseconds where NumPy's indexing costs ten times as much)."""
        tree = self.nodes[row]
        node = slot + self.leaves
        tree[node] = value
        while node > 1:
            node >>= 1
            tree[node] = tree[2 * node] + tree[2 * node + 1]

    def rebuild(self) -> None:
        """Every sum made again from the leaves (after a restore)."""
        half = self.leaves
        while half > 1:
            parents = np.arange(half // 2, half)
            self.nodes[:, parents] = self.nodes[:, 2 * parents] + self.nodes[:, 2 * parents + 1]
            half //= 2

    def find(self, points: NDArray[np.float64]) -> NDArray[np.int64]:
        """The leaf each point of (N, B) ``points`` falls in (its tree's running sums),
        at most capacity - 1 (a point at the total, in floating point, takes the last
        leaf with a value)."""
        rows = np.arange(len(points))[:, None]
        node = np.ones(points.shape, np.int64)
        rest = np.array(points, np.float64)
        for _ in range(self.leaves.bit_length() - 1):  # one level down a pass
            left = 2 * node
            on_left = self.nodes[rows, left]
            right = rest >= on_left
            rest = np.where(right, rest - on_left, rest)
            node = left + right
        return np.minimum(node - self.leaves, self.capacity - 1)

    def keep(self, rows: NDArray[np.int64]) -> None:
        """Keep only the trees at ``rows``."""
        self.nodes = np.ascontiguousarray(self.nodes[rows])


PRIORITY_ALPHA = 0.6  # Schaul et al. (2016), proportional: p = (|delta| + eps)^alpha
PRIORITY_EPS = 1e-6  # keeps a transition with a zero TD error drawable


class Priorities:
    """Proportional prioritized replay (Schaul et al. 2016) for N buffers of
    ``capacity``: transition i is drawn with probability p_i / sum p, p_i = (|delta_i|
    + eps)^alpha; a new transition enters at the highest priority so far (1 at
    first), so each is replayed at least once soon; a minibatch is stratified (one
    draw in each of B equal slices of the total); its importance weights are
    w_i = (size P(i))^-beta over their largest in the minibatch.

    Examples
    --------
    >>> pr = Priorities(1, 4)
    >>> pr.added(np.array([0]), np.array([0])); pr.added(np.array([0]), np.array([1]))
    >>> pr.update(np.array([[0, 1]]), np.array([[3.0, 1.0]]))  # p = 3^0.6 and 1
    >>> idx, w = pr.sample(np.array([[0.5, 0.5]]), np.array([2]), beta=1.0)
    >>> idx.tolist(), [round(float(x), 4) for x in w[0]]   # w: 1 / (2 P), over the largest
    ([[0, 1]], [0.5173, 1.0])
    """

    def __init__(self, seeds: int, capacity: int, *, alpha: float = PRIORITY_ALPHA) -> None:
        self.tree = SumTree(seeds, capacity)
        self.alpha = alpha
        self.most = np.ones(seeds, np.float64)  # the highest p so far, each buffer

    def added(self, rows: NDArray[np.int64], slots: NDArray[np.int64]) -> None:
        """New transitions at ``slots`` of buffers ``rows``: at the highest priority."""
        rows = np.atleast_1d(np.asarray(rows, np.int64))
        slots = np.broadcast_to(np.asarray(slots, np.int64), rows.shape)
        self.tree.set(rows, slots, self.most[rows])

    def added_one(self, row: int, slot: int) -> None:
        """``added`` of one transition."""
        self.tree.set_one(row, slot, float(self.most[row]))

    def sample(
        self, u: NDArray[np.float64], size: NDArray[np.int64], *, beta: float
    ) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
        """Each buffer's minibatch from uniforms ``u`` (N, B) and its importance weights
        at ``beta``, both (N, B)."""
        B = u.shape[1]
        total = self.tree.total[:, None]
        points = (np.arange(B) + u) / B * total
        idx = np.minimum(self.tree.find(points), np.asarray(size)[:, None] - 1)
        rows = np.arange(len(u))[:, None]
        prob = self.tree.nodes[rows, idx + self.tree.leaves] / total
        w = (np.asarray(size)[:, None] * prob) ** -beta
        return idx, (w / w.max(axis=1, keepdims=True)).astype(np.float32)

    def update(self, idx: NDArray[np.int64], td_error: NDArray[Any]) -> None:
        """The drawn transitions' new priorities, from their TD errors (N, B)."""
        p = (np.abs(np.asarray(td_error, np.float64)) + PRIORITY_EPS) ** self.alpha
        rows = np.repeat(np.arange(len(idx)), idx.shape[1])
        self.tree.set(rows, idx.ravel(), p.ravel())
        self.most = np.maximum(self.most, p.max(axis=1))

    def arrays(self, sizes: NDArray[np.int64]) -> dict[str, NDArray[Any]]:
        """The leaves of the stored part and the highest priorities, for a checkpoint."""
        n = int(np.max(sizes)) if len(sizes) else 0
        return {"priority": self.tree.leaf_values()[:, :n].copy(), "priority_most": self.most}

    def restore(self, arrays: dict[str, NDArray[Any]]) -> None:
        leaves = np.asarray(arrays["priority"], np.float64)
        self.tree.nodes[:] = 0.0
        self.tree.nodes[:, self.tree.leaves : self.tree.leaves + leaves.shape[1]] = leaves
        self.tree.rebuild()
        self.most = np.array(arrays["priority_most"], np.float64)

    def keep(self, rows: NDArray[np.int64]) -> None:
        """Keep only the buffers at ``rows``."""
        self.tree.keep(rows)
        self.most = self.most[rows]
