"""One DQN training run of N >= 1 seeds, in the steps of Stable-Baselines3's ``learn``:
setup (the stacked networks, the buffers, the selection envs, a checkpoint resumed),
collect (one environment step of every seed, epsilon-greedy), train (gradient steps
on each seed's minibatch), select (each seed's greedy policy on its own episodes, its
best weights kept, its early stop) and the end of an episode (its curves, the log, a
checkpoint, the callback). ``DQN.fit`` is this run with N = 1 on the env it is given;
``DQN.fit_many`` (``batched.fit_batch``) with N seeds on one vector env.

A small network's step costs the framework's dispatch more than its arithmetic, so
one step of N seeds costs little more than one seed's (PureJaxRL's idea, on a CPU).
The seeds move in lockstep: every seed still training is at the same step, with the
same schedules. What is a seed's own: its first weights, its streams of exploration
and minibatch draws, its buffer, its gradient clipping, its evaluations, its best
weights, its curves and its early stop; a seed that stops is dropped from the stacks
and costs nothing more. One seed takes fast paths (its step's bookkeeping in
scalars, plain indexing into its buffer, its env stepped directly) that run it at
the speed of a loop written for one network; its products, loss and clipping are the
batch's, so on separate env copies (``vectorization="sync"``) a seed's numbers do not
depend on how many train beside it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from qlearn.agents.config import RunResult
from qlearn.agents.dqn.checkpoint import load_checkpoint, save_checkpoint
from qlearn.agents.dqn.learner import Learner
from qlearn.agents.dqn.logger import RunLog
from qlearn.agents.dqn.network import QNetwork, observation_shape
from qlearn.agents.dqn.replay import ReplayBuffer
from qlearn.agents.dqn.selection import Selection
from qlearn.agents.dqn.vector import action_mask, copies_of, random_actions, reset_vector
from qlearn.errors import affordable
from qlearn.seeding import streams, uniform_pick

DRAW_BLOCK = 1024  # steps of exploration draws (two a step) each seed draws at once
SAMPLE_BLOCK = 64  # minibatches of uniforms each seed draws at once
PER_SEED_BYTES = 64 * 1024  # a seed's env copy, streams and logs (about 49 KB on CartPole)


@dataclass(frozen=True)
class DQNResult(RunResult):
    """What one DQN fit did; also when each episode ended and its mean loss."""

    end_steps: NDArray[np.int64]  # the step at which each episode ended
    losses: NDArray[np.float64]  # mean loss of each episode (NaN before learning starts)
    # Greedy evaluation during training (config.select_every), apart from the steps above:
    eval_steps: NDArray[np.int64]  # the training step of each evaluation
    eval_returns: NDArray[np.float64]  # its mean greedy return
    eval_episodes: int  # evaluation episodes played in all
    eval_env_steps: int  # the environment steps they took
    best_step: int | None  # the evaluation whose weights fit kept (None: the last weights)
    reached_threshold: bool  # stopped early: an evaluation reached the env's reward threshold


def network_spec(env: Any) -> dict[str, Any]:
    """What the Q-network's shape depends on: the observations and the actions.

    Examples
    --------
    >>> import gymnasium as gym
    >>> network_spec(gym.make("CartPole-v1"))["n_inputs"]
    4
    """
    shape, dtype, n_inputs, one_hot = observation_shape(env.observation_space)
    return {
        "shape": shape,
        "dtype": np.dtype(dtype).name,
        "n_inputs": n_inputs,
        "one_hot": one_hot,
        "n_actions": int(env.action_space.n),
    }


class OneEnv:
    """The env a run of one seed steps directly (``Training._collect_one``), with a
    vector env's spaces and reset: an ended episode restarts within the step that
    ends it (``restart``), so every step is a transition, as in a loop written for one
    env. ``pre_reset`` is the env's stream as it was before that restart (a
    checkpoint taken at the episode's end restarts from it).

    Examples
    --------
    >>> import gymnasium as gym
    >>> one = OneEnv(gym.make("CartPole-v1"))
    >>> obs, _ = one.reset(seed=[0])
    >>> again, _ = one.restart_from(None)
    >>> obs.shape, int(one.single_action_space.n)
    ((1, 4), 2)
    """

    def __init__(self, env: Any) -> None:
        self.env, self.num_envs = env, 1
        self.single_observation_space = env.observation_space
        self.single_action_space = env.action_space
        self.pre_reset: dict[str, Any] | None = None

    def reset(self, seed: Sequence[int] | None = None) -> tuple[NDArray[Any], dict[str, Any]]:
        """Reset the env (from ``seed[0]``, or its stream as it goes on)."""
        obs, info = self.env.reset(seed=None if seed is None else int(seed[0]))
        return np.asarray(obs)[None], info

    def restart(self) -> tuple[Any, dict[str, Any]]:
        """A new episode from the env's stream as it goes on (``pre_reset`` keeps the
        stream as it was before); returns the env's own (obs, info)."""
        rng = getattr(self.env.unwrapped, "np_random", None)
        self.pre_reset = None if rng is None else rng.bit_generator.state
        return self.env.reset()

    def stream(self, *, restarted: bool) -> dict[str, Any] | None:
        """The env's stream for a checkpoint: as it was before the restart that the
        last step made (``restarted``), else as it is (None: the env has none)."""
        if restarted and self.pre_reset is not None:
            return self.pre_reset
        rng = getattr(self.env.unwrapped, "np_random", None)
        return None if rng is None else rng.bit_generator.state

    def restart_from(self, state: dict[str, Any] | None) -> tuple[NDArray[Any], dict[str, Any]]:
        """A new episode from the stream ``stream`` gave (None: as the stream goes on)."""
        if state is not None:
            self.env.unwrapped.np_random.bit_generator.state = state
        return self.reset()


class Training:
    """The state the seeds of one run share and hold apart (see the module's doc).

    Arrays of per-seed state have a first axis of all N seeds (in ``seeds``' order);
    the stacks (networks, Adam, buffers) hold only the seeds still training, in the
    order ``rows`` lists them.
    """

    def __init__(
        self,
        agents: Sequence[Any],
        env: Any,
        seeds: tuple[int | None, ...],
        *,
        steps: int,
        eval_env: Callable[[int], Any] | None,
        threshold: float | None,
        log: dict[str, Any],
        resume_from: str | os.PathLike[str] | None = None,
    ) -> None:
        """Setup. ``seeds``: one a seed (None: a fresh one, as ``streams`` draws it).
        ``env`` is a vector env of N copies (``vector.vector_env``) or, for
        one seed, a ``OneEnv``; ``eval_env(k)`` makes the k copies the seeds'
        evaluations play on (None: no selection, the last weights are kept), and a
        seed stops where every episode of an evaluation reaches ``threshold``; ``log``
        is ``RunLog``'s keywords but the steps; ``resume_from`` a checkpoint of one
        seed's run (``checkpoint.load_checkpoint``: the same numbers as a run never
        stopped)."""
        c = self.config = agents[0].config
        self.agents, self.steps, self.n = list(agents), steps, len(seeds)
        self.env, self.alone = env, isinstance(env, OneEnv)
        self.spec = spec = network_spec(_Spaces(env))  # the spaces of one copy
        self._check_memory(spec)
        self.rs = [streams(s) for s in seeds]
        self.device = agents[0].device
        gens = [torch.Generator().manual_seed(int(r.agent_rng.integers(2**63))) for r in self.rs]
        online = agents[0].build_network(spec, gens)
        target = agents[0].build_network(spec, [None] * self.n)
        self.learner = Learner(
            online, target, lr=c.lr, double_dqn=c.double_dqn, max_grad_norm=c.max_grad_norm,
            tau=c.tau, target_update_interval=c.target_update_interval, device=self.device,
        )  # fmt: skip
        self.replay_rngs = [np.random.default_rng(r.agent_rng.integers(2**63)) for r in self.rs]
        self.buffer = ReplayBuffer(
            self.n, c.buffer_size, spec["shape"], np.dtype(spec["dtype"]), spec["n_actions"],
            gamma=c.gamma, n_step=c.n_step, prioritized=c.prioritized_replay,
        )  # fmt: skip
        self.rows = np.arange(self.n)  # the seeds still training, in the stacks' order
        self.step = 0
        env_seeds = [r.env_seed for r in self.rs]  # one env alone starts as it would alone
        self.obs: NDArray[Any]
        self.obs, info = env.reset(env_seeds) if self.alone else reset_vector(env, env_seeds)
        self.mask = self.allowed_in(info)  # the actions each copy allows now (None: all)
        self._setup_per_seed()
        self.selection = None
        if eval_env is not None and c.select_every:
            self.selection = Selection(eval_env, [r.seed for r in self.rs], c.select_episodes,
                                       threshold)  # fmt: skip
        if self.n == 1:  # the agent acts with the training network while it trains
            masks = None if self.mask_table is None else self.mask_table[0]
            self.agents[0].adopt(online, dict(spec), seed=self.rs[0].seed, mask_table=masks)
        elapsed = 0.0
        if resume_from is not None:
            elapsed = load_checkpoint(resume_from, self)
        self.log = RunLog(total_steps=steps, start_step=self.step, **log)
        self.t0 = time.perf_counter() - elapsed
        self.ended: list[int] = []  # the seeds whose episode ended this step

    def _check_memory(self, spec: dict[str, Any]) -> None:
        """Every seed's buffer and networks, checked before anything is allocated."""
        c, A = self.config, spec["n_actions"]
        obs_bytes = int(np.prod(spec["shape"], dtype=np.int64)) * np.dtype(spec["dtype"]).itemsize
        per_transition = 2 * obs_bytes + 16 + A + 32 * c.prioritized_replay  # + its tree's
        sizes = (int(spec["n_inputs"]), *c.hidden, int(A) + c.dueling)
        params = sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:], strict=True))
        # window and buffer per seed; weights, gradients, Adam's two moments, the target;
        # and what each seed costs besides (its env copy, streams, logs: 49 KB measured)
        total = self.n * (c.buffer_size * per_transition + 5 * 4 * params + PER_SEED_BYTES)
        what = (f"{self.n:,} seeds of {c.buffer_size:,}-transition buffers" if self.n > 1
                else f"a replay buffer of {c.buffer_size:,} transitions")  # fmt: skip
        affordable(total, f"{what} and layers {sizes}")

    def _setup_per_seed(self) -> None:
        c, n, spec = self.config, self.n, self.spec
        self.stop_step = np.zeros(n, np.int64)
        self.stop_seconds = np.zeros(n)
        self.restarting = np.zeros(n, bool)  # the env restarts this step (no transition)
        self.G, self.length = np.zeros(n), np.zeros(n, np.int64)
        self.loss_sum, self.loss_count = np.zeros(n), np.zeros(n, np.int64)
        self.curves: list[dict[str, list[float]]] = [
            {k: [] for k in ("returns", "lengths", "end_steps", "losses")} for _ in range(n)
        ]
        self.draws = np.zeros((n, DRAW_BLOCK, 2))
        self.uniforms = np.zeros((n, SAMPLE_BLOCK, c.batch_size, c.gradient_steps))
        self.samples = 0  # minibatches drawn so far
        self.mask_table = (
            np.ones((n, spec["n_inputs"], spec["n_actions"]), bool) if spec["one_hot"] else None
        )
        self.final: list[dict[str, torch.Tensor] | None] = [None] * n

    @property
    def online(self) -> QNetwork:
        """The stacked online networks of the seeds still training."""
        return self.learner.online

    # ---------------------------------------------------------------- acting
    def greedy(self, x: NDArray[Any], mask: NDArray[np.bool_] | None) -> NDArray[np.int64]:
        """The greedy actions of the training seeds for (len(rows), B, ...) observations."""
        if not self.config.use_action_mask:
            mask = None
        return stacked_greedy(self.online, x, mask, self.device)

    def _explore_draws(self) -> NDArray[np.float64]:
        """This step's two uniforms of each seed, from its own stream."""
        k = self.step % DRAW_BLOCK
        if k == 0:
            for i in self.rows:
                self.draws[i] = self.rs[i].agent_rng.random((DRAW_BLOCK, 2))
        return self.draws[:, k]

    def collect(self) -> None:
        """One step of every env: epsilon-greedy actions of the training seeds (random
        before learning starts), their transitions into their buffers."""
        if self.alone:
            self._collect_one()
            return
        c, rows, n_actions = self.config, self.rows, self.spec["n_actions"]
        epsilon = c.epsilon_at(self.step, self.steps)
        mask = self.mask
        if self.mask_table is not None and mask is not None:
            self.mask_table[rows, self.obs[rows]] = mask[rows]
        uv = self._explore_draws()
        actions = random_actions(uv[:, 1], mask, n_actions)
        if self.step >= c.learning_starts:
            exploit = uv[rows, 0] >= epsilon
            if exploit.any():  # the stacks run every training seed at once
                m = None if mask is None else mask[rows][:, None]
                chosen = self.greedy(self.obs[rows][:, None], m)[:, 0]
                actions[rows[exploit]] = chosen[exploit]
        next_obs, r, terminated, truncated, info = self.env.step(actions)
        self.step += 1
        ended = terminated | truncated
        next_mask = self.allowed_in(info)
        live = ~self.restarting[rows]
        self.buffer.push(
            live, self.obs[rows], actions[rows], r[rows], next_obs[rows],
            None if next_mask is None else next_mask[rows], terminated[rows], truncated[rows],
        )  # fmt: skip
        moved = rows[live]
        self.G[moved] += r[moved]
        self.length[moved] += 1
        self.ended = [int(i) for i in moved[ended[moved]]]
        for i in self.ended:
            self._end_episode(i, epsilon)
        self.restarting = ended
        self.obs, self.mask = next_obs, next_mask

    def _collect_one(self) -> None:
        """``collect`` for one seed on its own env: the same choice from the same draws
        (``random_actions``' pick, the network's argmax), in scalars, and the env
        stepped directly (a third of the batch's bookkeeping)."""
        c, agent = self.config, self.agents[0]
        epsilon = c.epsilon_at(self.step, self.steps)
        obs = self.obs[0]
        mask = None if self.mask is None else self.mask[0]
        if self.mask_table is not None and mask is not None:
            self.mask_table[0, int(obs)] = mask
        u, v = self._explore_draws()[0]
        if self.step < c.learning_starts or u < epsilon:
            allowed = np.flatnonzero(mask) if mask is not None else range(self.spec["n_actions"])
            a = uniform_pick(allowed, v)
        else:
            a = agent.act(obs, mask)
        env = self.env.env
        next_obs, r, terminated, truncated, info = env.step(a)
        self.step += 1
        next_mask = self.allowed_in(info)  # (1, A), or None
        row_mask = None if next_mask is None else next_mask[0]
        self.buffer.push_one(obs, a, float(r), next_obs, row_mask, bool(terminated),
                             bool(truncated))  # fmt: skip
        self.G[0] += float(r)
        self.length[0] += 1
        self.ended = []
        if terminated or truncated:
            self.ended = [0]
            self._end_episode(0, epsilon)
            next_obs, info = self.env.restart()
            next_mask = self.allowed_in(info)
        self.obs[0] = next_obs
        self.mask = next_mask

    def allowed_in(self, info: dict[str, Any]) -> NDArray[np.bool_] | None:
        """The (N, A) actions a vector env's ``info`` allows, where masks are used."""
        if not self.config.use_action_mask:
            return None
        return action_mask(info, self.n, self.spec["n_actions"])

    def _end_episode(self, i: int, epsilon: float) -> None:
        n_loss = self.loss_count[i]
        loss = float(self.loss_sum[i] / n_loss) if n_loss else float("nan")
        curves = self.curves[i]
        curves["returns"].append(float(self.G[i]))
        curves["lengths"].append(int(self.length[i]))
        curves["end_steps"].append(self.step)
        curves["losses"].append(loss)
        lr = self.config.lr_at(self.step, self.steps)
        self.log.episode(self.step, len(curves["returns"]), self.G[i], self.length[i], epsilon,
                         lr, loss)  # fmt: skip
        self.G[i], self.length[i], self.loss_sum[i], self.loss_count[i] = 0.0, 0, 0.0, 0

    # ---------------------------------------------------------------- training
    def train(self) -> None:
        """Every train_freq steps once learning has started: gradient_steps steps of
        every training seed, each on a minibatch of its own buffer."""
        c = self.config
        if not (self.step > c.learning_starts and self.step % c.train_freq == 0):
            return
        if self.buffer.size.min() == 0:  # nothing stored yet (a long n-step window)
            return
        lr = c.lr_at(self.step, self.steps)
        k = self.samples % SAMPLE_BLOCK
        if k == 0:
            for i in self.rows:
                self.uniforms[i] = self.replay_rngs[i].random(self.uniforms.shape[1:])
        self.samples += 1
        beta = c.beta_at(self.step, self.steps)
        for g in range(c.gradient_steps):
            u = self.uniforms[self.rows, k, :, g]
            batch, weights, ids = self.buffer.draw(u, beta, self.device)
            loss = self.learner.step(batch, lr, weights)
            if weights is not None:  # prioritized: the drawn ones' new priorities
                assert self.learner.td_error is not None
                self.buffer.update_priorities(ids, self.learner.td_error)
            if self.n == 1:  # (scalars: fancy indexing costs more than the sums)
                self.loss_sum[0] += float(loss[0])
                self.loss_count[0] += 1
            else:
                self.loss_sum[self.rows] += loss.cpu().numpy()
                self.loss_count[self.rows] += 1

    def select(self) -> None:
        """Every select_every steps and at the last: each training seed's greedy
        episodes, its best weights kept; seeds at the reward threshold stop."""
        c, sel = self.config, self.selection
        if sel is None or not (self.step % c.select_every == 0 or self.step == self.steps):
            return
        stopping = sel.evaluate(self.rows, self.step, self.greedy, self.online)
        self.stop(np.array(stopping, np.int64))

    def stop(self, positions: NDArray[np.int64]) -> None:
        """Seeds at ``positions`` of the stacks are done: their last weights kept,
        dropped from the stacks (and so from every later step's cost)."""
        if positions.size == 0:
            return
        for j in positions:
            i = self.rows[j]
            self.final[i] = self.online.state_of(int(j))
            self.stop_step[i] = self.step
            self.stop_seconds[i] = time.perf_counter() - self.t0
        keep = np.setdiff1d(np.arange(len(self.rows)), positions)
        self.rows = self.rows[keep]
        if self.rows.size:
            self.learner.keep(torch.as_tensor(keep, device=self.device))
            self.buffer.keep(keep)

    # ---------------------------------------------------------------- the loop
    def run(
        self,
        end_of_episode: Callable[[], None] | None = None,
    ) -> list[DQNResult]:
        """Collect, train and select until every seed has stopped (at the threshold,
        or at the step budget), ``end_of_episode()`` after a step that ended one (a
        checkpoint, a callback); each agent given its kept weights."""
        while self.rows.size and self.step < self.steps:
            self.collect()
            self.train()
            self.select()
            if self.step % 1000 == 0:
                self.log.tick(self.step)
            if self.ended and self.rows.size and end_of_episode is not None:
                end_of_episode()
        self.stop(np.arange(len(self.rows)))
        return self.finish()

    def close(self) -> None:
        """The log and the selection's envs closed (the training env is the caller's)."""
        self.log.close()
        if self.selection is not None:
            self.selection.close()

    def finish(self) -> list[DQNResult]:
        """Each seed's agent given its kept weights (its best evaluation's, else its
        last), and each seed's result."""
        results = []
        for i, agent in enumerate(self.agents):
            best = None if self.selection is None else self.selection.best[i]
            state = best if best is not None else self.final[i]
            assert state is not None
            net = QNetwork.from_states([state], one_hot=self.spec["one_hot"],
                                       dueling=self.config.dueling).to(self.device)  # fmt: skip
            masks = None if self.mask_table is None else self.mask_table[i].copy()
            agent.adopt(net, dict(self.spec), seed=self.rs[i].seed, mask_table=masks)
            results.append(self.result(i))
        return results

    def result(self, i: int) -> DQNResult:
        """What seed ``i`` has done: its own curves, evaluations and stop (where it is
        still training, up to now)."""
        curves, sel = self.curves[i], self.selection
        stopped = self.stop_step[i] > 0
        return DQNResult(
            steps=int(self.stop_step[i]) if stopped else self.step,
            episodes=len(curves["returns"]),
            seconds=float(self.stop_seconds[i]) if stopped else time.perf_counter() - self.t0,
            seed=self.rs[i].seed,
            returns=np.array(curves["returns"], np.float64),
            lengths=np.array(curves["lengths"], np.int64),
            end_steps=np.array(curves["end_steps"], np.int64),
            losses=np.array(curves["losses"], np.float64),
            eval_steps=np.array(sel.steps[i] if sel else [], np.int64),
            eval_returns=np.array(sel.returns[i] if sel else [], np.float64),
            eval_episodes=int(sel.episodes[i]) if sel else 0,
            eval_env_steps=int(sel.env_steps[i]) if sel else 0,
            best_step=int(sel.best_step[i]) if sel and sel.best[i] is not None else None,
            reached_threshold=bool(sel and sel.reached[i]),
        )

    # ------------------------------------------------------------ checkpoint
    def state(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """Everything a run of one seed holds, as (arrays, JSON) for a checkpoint: the
        learner, the buffer, the curves and evaluations, the unused blocks of draws,
        the streams and where the run is. Taken after a step that ended an episode,
        the env's stream is the one before its restart, so a resume restarts the same
        episode."""
        arrays = dict(self.learner.state_arrays())
        if self.selection is not None:
            arrays.update(self.selection.arrays())
        arrays.update({f"buffer.{k}": v for k, v in self.buffer.arrays().items()})
        arrays.update({f"curve.{k}": np.asarray(v, np.float64) for k, v in self.curves[0].items()})
        arrays.update(draws=self.draws, uniforms=self.uniforms)
        if self.mask_table is not None:
            arrays["mask_table"] = self.mask_table[0].astype(np.uint8)
        meta = {
            "step": self.step,
            "elapsed": time.perf_counter() - self.t0,
            "gradient_steps": self.learner.gradient_steps,
            "samples": self.samples,
            # the next episode's losses so far: the step that ended one trained after it
            "loss_sum": float(self.loss_sum[0]),
            "loss_count": int(self.loss_count[0]),
            "agent_rng": self.rs[0].agent_rng.bit_generator.state,
            "replay_rng": self.replay_rngs[0].bit_generator.state,
            "env_rng": self.env.stream(restarted=bool(self.ended)),
            "selection": self.selection.meta() if self.selection is not None else None,
        }
        return arrays, meta

    def restore(self, arrays: dict[str, Any], meta: dict[str, Any]) -> float:
        """What ``state`` gave, back (a window of an unfinished episode is not carried
        on); the env restarted from its stream. Returns the seconds the run had run."""
        self.learner.load_state_arrays(arrays, gradient_steps=int(meta["gradient_steps"]))
        prefix = "buffer."
        self.buffer.restore(
            {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}
        )
        self.buffer.window_len[:] = 0
        self.draws[...] = arrays["draws"]
        self.uniforms[...] = arrays["uniforms"]
        self.samples = int(meta["samples"])
        self.loss_sum[0], self.loss_count[0] = float(meta["loss_sum"]), int(meta["loss_count"])
        self.rs[0].agent_rng.bit_generator.state = meta["agent_rng"]
        self.replay_rngs[0].bit_generator.state = meta["replay_rng"]
        if "mask_table" in arrays and self.mask_table is not None:
            self.mask_table[0] = arrays["mask_table"].astype(bool)
        if self.selection is not None and meta.get("selection") is not None:
            self.selection.restore_state(arrays, meta["selection"])
        self.curves[0] = {k: arrays[f"curve.{k}"].tolist() for k in self.curves[0]}
        self.step = int(meta["step"])
        self.obs, info = self.env.restart_from(meta.get("env_rng"))
        self.mask = self.allowed_in(info)
        return float(meta["elapsed"])


def fit_alone(
    agent: Any,
    env: Any,
    seed: int | None,
    *,
    steps: int,
    log: dict[str, Any],
    checkpoint: str | os.PathLike[str] | None,
    checkpoint_every: int,
    resume: bool,
    callback: Callable[[int, DQNResult], None] | None,
) -> DQNResult:
    """``DQN.fit``'s run: one seed on ``env`` itself (``OneEnv``), its evaluations on
    copies made from the env's spec (none without one), a checkpoint at the first
    episode's end past every ``checkpoint_every`` steps and at the end, resumed from
    where ``resume`` asks and the file is there, ``callback(step, result)`` after each
    episode; the agent left with its kept weights.

    Examples
    --------
    >>> import gymnasium as gym
    >>> from qlearn.agents.dqn import DQN
    >>> r = fit_alone(DQN(hidden=(8,), learning_starts=50), gym.make("CartPole-v1"), 0,
    ...               steps=200, log={"progress": False}, checkpoint=None,
    ...               checkpoint_every=1, resume=False, callback=None)
    >>> r.steps
    200
    """
    spec = getattr(env, "spec", None)
    threshold = spec.reward_threshold if spec and agent.config.stop_at_threshold else None
    resume_from = checkpoint if resume and Path(str(checkpoint)).is_file() else None
    run = Training(
        [agent], OneEnv(env), (seed,), steps=steps, threshold=threshold, log=log,
        eval_env=None if spec is None else lambda k: copies_of(spec, k),
        resume_from=resume_from,
    )  # fmt: skip
    last = run.step

    def end_of_episode() -> None:  # a checkpoint where one is due, then the callback
        nonlocal last
        if checkpoint is not None and run.step - last >= checkpoint_every:
            run.log.flush()
            save_checkpoint(checkpoint, run)
            last = run.step
        if callback is not None:
            callback(run.step, run.result(0))

    try:
        result = run.run(end_of_episode)[0]
        if checkpoint is not None:
            save_checkpoint(checkpoint, run)
    finally:
        run.close()
    return result


class _Spaces:
    """A vector env's spaces of one copy, as ``network_spec`` reads an env's."""

    def __init__(self, venv: Any) -> None:
        self.observation_space = venv.single_observation_space
        self.action_space = venv.single_action_space


def stacked_greedy(
    net: QNetwork, x: NDArray[Any], mask: NDArray[np.bool_] | None, device: torch.device
) -> NDArray[np.int64]:
    """Each stacked network's greedy actions for (N, B, ...) observations (among
    ``mask``'s, if given), in NumPy on the CPU (a tenth of torch's dispatch), shape (N, B).

    Examples
    --------
    >>> g = torch.Generator().manual_seed(0)
    >>> net = QNetwork(2, 3, (4,), generators=[g, g])
    >>> x = np.zeros((2, 1, 2), np.float32)
    >>> only_1 = np.array([[[False, True, False]]] * 2)
    >>> stacked_greedy(net, x, only_1, torch.device("cpu")).tolist()
    [[1], [1]]
    """
    if device.type == "cpu":
        q_np = net.q_numpy(x)
        if mask is not None:
            q_np = np.where(mask, q_np, -np.inf)
        return q_np.argmax(axis=-1)
    with torch.inference_mode():
        q = net(torch.as_tensor(x, device=device))
        if mask is not None:
            q = q.masked_fill(~torch.as_tensor(mask, device=device), -torch.inf)
        return q.argmax(dim=-1).cpu().numpy()


def progress_of(progress: bool | None, steps: int, n: int) -> bool:
    """The bar's default: on past 2,000 steps of one seed or 20,000 seed-steps of a batch.

    Examples
    --------
    >>> progress_of(None, 5_000, 1), progress_of(None, 5_000, 2), progress_of(False, 10**6, 1)
    (True, False, False)
    """
    if progress is not None:
        return progress
    return steps > 2_000 if n == 1 else steps * n > 20_000


def run_log(progress: bool, **paths: str | os.PathLike[str] | None) -> dict[str, Any]:
    """``Training``'s ``log`` keywords: the bar and, for one seed, the CSV and events."""
    return {"progress": progress, **{k: v for k, v in paths.items() if v is not None}}
