"""One DQN fit, in the steps of Stable-Baselines3's ``learn``: setup (the networks, the
replay buffer, the selection env, a checkpoint resumed), collect (one environment
step, epsilon-greedy), train (gradient steps on minibatches of the buffer), select
(the greedy policy evaluated on its own env, the best weights kept) and the end of
an episode (its curves, the log, a checkpoint, the callback). ``DQN.fit`` runs them.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray

from qlearn.agents.config import RunResult
from qlearn.agents.dqn.checkpoint import RunParts, load_checkpoint, save_checkpoint
from qlearn.agents.dqn.learner import Learner
from qlearn.agents.dqn.logger import RunLog
from qlearn.agents.dqn.network import observation_shape
from qlearn.agents.dqn.replay import ReplayBuffer
from qlearn.agents.dqn.selection import BestWeights, selection_seed
from qlearn.errors import affordable
from qlearn.seeding import streams, uniform_pick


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
    """What the Q-network's shape depends on: the observations and the actions."""
    shape, dtype, n_inputs, one_hot = observation_shape(env.observation_space)
    return {
        "shape": shape,
        "dtype": np.dtype(dtype).name,
        "n_inputs": n_inputs,
        "one_hot": one_hot,
        "n_actions": int(env.action_space.n),
    }


class Training:
    """The state one fit's steps share: the agent, its env and streams, the learner
    (networks and Adam), the buffer, the selection, the log, and where the run is."""

    def __init__(
        self,
        agent: Any,
        env: Any,
        *,
        steps: int,
        seed: int | None,
        progress: bool | None = None,
        metrics: str | os.PathLike[str] | None = None,
        tensorboard: str | os.PathLike[str] | None = None,
        resume_from: str | os.PathLike[str] | None = None,
    ) -> None:
        """Setup: the networks from the agent's stream, the buffer, the selection env
        made from the training env's spec, and, with ``resume_from``, the checkpoint's
        state (the same numbers as a run never stopped). ``progress``, ``metrics`` and
        ``tensorboard`` are the log's (``DQN.fit``'s)."""
        c, self.agent, self.env, self.steps = agent.config, agent, env, steps
        spec = network_spec(env)
        self.rs = streams(seed)
        self.rng = self.rs.agent_rng
        gen = torch.Generator().manual_seed(int(self.rng.integers(2**63)))
        masks = np.ones((spec["n_inputs"], spec["n_actions"]), bool) if spec["one_hot"] else None
        agent.adopt(agent.build_network(spec, gen), spec, seed=self.rs.seed, mask_table=masks)
        assert agent.online is not None
        self.learner = Learner(
            agent.online,
            agent.build_network(spec, None),
            lr=c.lr,
            double_dqn=c.double_dqn,
            max_grad_norm=c.max_grad_norm,
            tau=c.tau,
            target_update_interval=c.target_update_interval,
            device=agent.device,
        )
        self.buffer = self._buffer(spec)
        self.curves: dict[str, list[float]] = {k: [] for k in ("returns", "lengths")}
        self.curves.update(end_steps=[], losses=[])
        self.best = self._selection()
        self.parts = RunParts(agent, self.learner, self.buffer, self.rng, env, self.best)
        self.step, elapsed = 0, 0.0
        self.obs, self.info = env.reset(seed=self.rs.env_seed)
        if resume_from is not None and Path(resume_from).is_file():
            self.step, elapsed, self.curves = load_checkpoint(resume_from, self.parts)
            self.obs, self.info = env.reset()
        show = progress if progress is not None else (steps - self.step) > 2_000
        self.log = RunLog(
            total_steps=steps,
            start_step=self.step,
            csv_path=metrics,
            tensorboard=tensorboard,
            progress=show,
        )
        self.t0 = time.perf_counter() - elapsed
        self.G, self.length = 0.0, 0  # the episode so far, and its losses
        self.losses: list[float] = []
        self.epsilon, self.episode_over = 1.0, False
        self.last_checkpoint = self.step

    def _buffer(self, spec: dict[str, Any]) -> ReplayBuffer:
        c = self.agent.config
        shape, dtype, A = spec["shape"], np.dtype(spec["dtype"]), spec["n_actions"]
        per_step = 2 * int(np.prod(shape, dtype=np.int64)) * dtype.itemsize + 16 + A
        per_step += 32 * c.prioritized_replay  # its sum tree: two float64 nodes a leaf, x2
        affordable(c.buffer_size * per_step, f"a replay buffer of {c.buffer_size:,} transitions")
        return ReplayBuffer(
            c.buffer_size, shape, dtype, A, gamma=c.gamma, n_step=c.n_step,
            prioritized=c.prioritized_replay,
        )  # fmt: skip

    def _selection(self) -> BestWeights | None:
        """Selection plays on a second env made from the first one's spec (an env
        without a spec has no recipe for one: its run keeps the last weights)."""
        c, env_spec = self.agent.config, getattr(self.env, "spec", None)
        if not c.select_every or env_spec is None:
            return None
        return BestWeights(
            gym.make(env_spec),
            episodes=c.select_episodes,
            seed=selection_seed(self.rs.seed),
            threshold=env_spec.reward_threshold if c.stop_at_threshold else None,
        )

    @property
    def solved(self) -> bool:
        """Whether an evaluation reached the env's reward threshold (training stops)."""
        return self.best is not None and self.best.reached

    def collect(self) -> None:
        """One environment step: epsilon-greedy (random before learning starts), the
        transition into the buffer."""
        c, agent = self.agent.config, self.agent
        self.epsilon = c.epsilon_at(self.step, self.steps)
        mask = self.info.get("action_mask") if c.use_action_mask else None
        mask = None if mask is None else np.asarray(mask, bool)
        if mask is not None:
            agent.note_mask(self.obs, mask)
        u, v = self.rng.random(), self.rng.random()  # two draws every step, used or not
        if self.step < c.learning_starts or u < self.epsilon:
            allowed = (
                np.flatnonzero(mask) if mask is not None else np.arange(agent.spec["n_actions"])
            )
            a = uniform_pick(allowed, v)
        else:
            a = agent.act(self.obs, mask)
        next_obs, r, terminated, truncated, self.info = self.env.step(a)
        self.step += 1
        self.G, self.length = self.G + float(r), self.length + 1
        next_mask = self.info.get("action_mask") if c.use_action_mask else None
        self.buffer.push(
            self.obs, a, float(r), next_obs, next_mask,
            terminated=bool(terminated), truncated=bool(truncated),
        )  # fmt: skip
        self.obs = next_obs
        self.episode_over = bool(terminated or truncated)

    def train(self) -> None:
        """Every train_freq steps once learning has started: gradient_steps steps."""
        c = self.agent.config
        if self.step > c.learning_starts and self.step % c.train_freq == 0:
            lr = c.lr_at(self.step, self.steps)
            for _ in range(c.gradient_steps):
                if c.prioritized_replay:
                    self._prioritized_step(lr)
                    continue
                idx = self.buffer.sample(self.rng, c.batch_size)
                batch = self.buffer.batch(idx, self.learner.device)
                self.losses.append(float(self.learner.step(batch, lr)))

    def _prioritized_step(self, lr: float) -> None:
        """A gradient step on a prioritized minibatch, weighted by its importance
        weights; the drawn transitions' new priorities from their TD errors."""
        c, device = self.agent.config, self.learner.device
        beta = c.beta_at(self.step, self.steps)
        idx, w = self.buffer.sample_prioritized(self.rng, c.batch_size, beta)
        batch = self.buffer.batch(idx, device)
        loss = self.learner.step(batch, lr, torch.from_numpy(w).to(device))
        assert self.learner.td_error is not None
        self.buffer.update_priorities(idx, self.learner.td_error)
        self.losses.append(float(loss))

    def select(self) -> None:
        """Every select_every steps and at the last: the greedy policy's evaluation."""
        c = self.agent.config
        if self.best is not None and (self.step % c.select_every == 0 or self.step == self.steps):
            self.best.evaluate(self.agent, self.step)

    def end_episode(
        self,
        checkpoint: str | os.PathLike[str] | None,
        checkpoint_every: int,
        callback: Callable[[int, DQNResult], None] | None,
    ) -> None:
        """The episode's curves and log line, a checkpoint when one is due, the
        callback, and the next episode's reset."""
        loss = float(np.mean(self.losses)) if self.losses else float("nan")
        for k, x in (("returns", self.G), ("lengths", self.length)):
            self.curves[k].append(x)
        self.curves["end_steps"].append(self.step)
        self.curves["losses"].append(loss)
        lr = self.agent.config.lr_at(self.step, self.steps)
        episodes = len(self.curves["returns"])
        self.log.episode(self.step, episodes, self.G, self.length, self.epsilon, lr, loss)
        self.G, self.length, self.losses = 0.0, 0, []
        if checkpoint is not None and self.step - self.last_checkpoint >= checkpoint_every:
            self.log.flush()
            self.save(checkpoint)
            self.last_checkpoint = self.step
        if callback is not None:
            callback(self.step, self.result())
        self.obs, self.info = self.env.reset()
        self.episode_over = False

    def save(self, checkpoint: str | os.PathLike[str]) -> None:
        """The whole state of the run, atomically (``checkpoint.save_checkpoint``)."""
        elapsed = time.perf_counter() - self.t0
        save_checkpoint(checkpoint, self.parts, self.step, elapsed, self.curves)

    def finish(self, checkpoint: str | os.PathLike[str] | None) -> None:
        """The last checkpoint, and the best evaluation's weights put back."""
        if checkpoint is not None:
            self.save(checkpoint)
        if self.best is not None:
            self.best.restore(self.agent)

    def close(self) -> None:
        """The log closed and the selection env with it."""
        self.log.close()
        if self.best is not None:
            self.best.env.close()

    def result(self) -> DQNResult:
        """What the run has done so far."""
        best, curves = self.best, self.curves
        return DQNResult(
            steps=self.step,
            episodes=len(curves["returns"]),
            seconds=time.perf_counter() - self.t0,
            seed=self.rs.seed,
            returns=np.array(curves["returns"], np.float64),
            lengths=np.array(curves["lengths"], np.int64),
            end_steps=np.array(curves["end_steps"], np.int64),
            losses=np.array(curves["losses"], np.float64),
            eval_steps=np.array(best.steps if best else [], np.int64),
            eval_returns=np.array(best.returns if best else [], np.float64),
            eval_episodes=best.episodes_played if best else 0,
            eval_env_steps=best.env_steps if best else 0,
            best_step=best.best_step if best and best.best_state is not None else None,
            reached_threshold=bool(best and best.reached),
        )
