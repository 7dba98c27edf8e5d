"""DQN with the verbs of every qlearn agent: fit, act, evaluate, save, load."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray

from qlearn.agents.config import RunResult, make_config
from qlearn.agents.dqn.checkpoint import RunParts, load_checkpoint, save_checkpoint
from qlearn.agents.dqn.config import DQNConfig
from qlearn.agents.dqn.learner import Learner
from qlearn.agents.dqn.logger import RunLog
from qlearn.agents.dqn.network import QNetwork, observation_shape
from qlearn.agents.dqn.replay import ReplayBuffer
from qlearn.agents.dqn.selection import BestWeights, selection_seed
from qlearn.envs.registry import make
from qlearn.errors import ModelFileError, UserError, affordable, positive_int
from qlearn.evaluate import EvalReport, evaluate
from qlearn.io import load_safetensors, save_safetensors
from qlearn.protocol import TableAgent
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


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise UserError(f"device {name!r}: CUDA is not available here; use cpu or auto")
    return torch.device(name)


class DQN:
    """Deep Q-Network (Mnih et al. 2015), Double DQN by default, n-step returns.

    Example:
        >>> agent = DQN(hidden=(32,), learning_starts=100)
        >>> result = agent.fit("CartPole-v1", steps=500, seed=0, progress=False)
        >>> result.steps, agent.act(np.zeros(4, np.float32)) in (0, 1)
        (500, True)
    """

    algorithm = "dqn"

    def __init__(self, config: DQNConfig | None = None, **hyperparameters: Any) -> None:
        self.config = make_config(DQNConfig, config, hyperparameters)
        self.online: QNetwork | None = None
        self.env_id: str | None = None
        self.env_kwargs: dict[str, Any] = {}
        self.seed: int | None = None
        self.spec: dict[str, Any] = {}
        self.mask_table: NDArray[np.bool_] | None = None  # Discrete obs: masks seen per state
        self._q1: Callable[[Any], NDArray[np.float32]] | None = None
        self._q1_net: QNetwork | None = None

    def __repr__(self) -> str:
        c = self.config
        return f"DQN(hidden={c.hidden}, lr={c.lr}, gamma={c.gamma}, n_step={c.n_step})"

    # ------------------------------------------------------------- networks
    def _build(self, spec: dict[str, Any], generator: torch.Generator | None) -> QNetwork:
        sizes = (int(spec["n_inputs"]), *self.config.hidden, int(spec["n_actions"]))
        params = sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:], strict=True))
        # weights, gradients, Adam's two moments, and the target network: 5 copies
        affordable(5 * 4 * params, f"a Q-network of layers {sizes}")
        net = QNetwork(
            spec["n_inputs"],
            spec["n_actions"],
            self.config.hidden,
            one_hot=spec["one_hot"],
            generator=generator,
        )
        return net.to(self._device)

    @property
    def _device(self) -> torch.device:
        return _device(self.config.device)

    def _net(self) -> QNetwork:
        if self.online is None:
            raise UserError("DQN has not been trained: call fit() first")
        return self.online

    # ----------------------------------------------------------------- acting
    def q_values(self, obs: Any) -> NDArray[np.float32]:
        """Q(obs, .) for one observation (or a batch of them)."""
        net = self._net()
        x = torch.as_tensor(np.asarray(obs, dtype=self.spec["dtype"]), device=self._device)
        single = x.dim() == len(self.spec["shape"])
        with torch.inference_mode():
            q = net(x.unsqueeze(0) if single else x)
        out = q.cpu().numpy()
        return out[0] if single else out

    def _fast_q(self) -> Callable[[Any], NDArray[np.float32]] | None:
        """Q of one observation in NumPy, on views of the CPU network's weights
        (always current, no copy): a few microseconds instead of torch's ~100."""
        net = self._net()
        if self._device.type != "cpu":
            return None
        layers = [(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in net.linears]
        one_hot = self.spec["one_hot"]

        def q(obs: Any) -> NDArray[np.float32]:
            for i, (w, b) in enumerate(layers):
                if i == 0 and one_hot:  # a one-hot input picks one column
                    x = w[:, int(obs)] + b
                else:
                    x = w @ (x if i else np.asarray(obs, dtype=np.float32).reshape(-1)) + b
                if i < len(layers) - 1:
                    np.maximum(x, 0.0, out=x)
            return x

        return q

    def act(self, obs: Any, action_mask: Any = None) -> int:
        """The greedy action for ``obs`` (among ``action_mask``'s, if given)."""
        self._net()  # trained?
        if np.shape(obs) != self.spec.get("shape"):
            raise UserError(
                f"this DQN was trained on {self.env_id or 'an env'} with observations of shape "
                f"{self.spec.get('shape')}; it got one of shape {np.shape(obs)}"
            )
        if self._q1 is None or self._q1_net is not self.online:
            self._q1, self._q1_net = self._fast_q(), self.online
        q = self._q1(obs) if self._q1 is not None else self.q_values(obs)
        if action_mask is not None and self.config.use_action_mask:
            q = np.where(np.asarray(action_mask, bool), q, -np.inf)
        return int(np.argmax(q))

    @property
    def q(self) -> NDArray[np.float32]:
        """For a Discrete observation space: the (S, A) table the network stands for."""
        if not self.spec.get("one_hot"):
            raise UserError("q and policy() need a Discrete observation space")
        return self.q_values(np.arange(self.spec["n_inputs"]))

    def policy(self) -> NDArray[np.int64]:
        """For a Discrete observation space: the greedy action in every state (masks
        seen in training respected)."""
        q = self.q
        if self.mask_table is not None and self.config.use_action_mask:
            q = np.where(self.mask_table, q, -np.inf)
        return np.argmax(q, axis=1).astype(np.int64)

    def evaluate(self, env: Any, *, episodes: int = 100, seed: int | None = 0) -> EvalReport:
        """``qlearn.evaluate`` of the greedy policy (with the certificate on a model)."""
        return evaluate(self, env, episodes=episodes, seed=seed)

    # --------------------------------------------------------------------- fit
    def fit(
        self,
        env: Any,
        *,
        steps: int,
        seed: int | None = None,
        progress: bool | None = None,
        metrics: str | os.PathLike[str] | None = None,
        tensorboard: str | os.PathLike[str] | None = None,
        checkpoint: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10_000,
        resume: bool = False,
        callback: Callable[[int, DQNResult], None] | None = None,
    ) -> DQNResult:
        """Learn from ``steps`` environment steps of ``env`` (a Gymnasium id or env).

        ``metrics`` writes one CSV row per episode; ``checkpoint`` saves the whole
        training state at the first episode end after every ``checkpoint_every``
        steps, and ``resume=True`` continues from it (the same numbers as a run
        never stopped). ``callback(step, partial_result)`` runs after each episode.
        """
        steps = positive_int("steps", steps)
        if resume and checkpoint is None:
            raise UserError("resume needs a checkpoint path")
        made = isinstance(env, str)
        if isinstance(env, str):
            env, self.env_id = make(env)
            self.env_kwargs = {}
        else:
            spec = getattr(env, "spec", None)
            self.env_id = spec.id if spec is not None else None
            self.env_kwargs = dict(spec.kwargs) if spec is not None else {}
        if not isinstance(env.action_space, gym.spaces.Discrete):
            raise UserError(
                f"DQN needs a Discrete action space, got {type(env.action_space).__name__}"
            )
        shape, dtype, n_inputs, one_hot = observation_shape(env.observation_space)
        A = int(env.action_space.n)
        self.spec = {
            "shape": shape,
            "dtype": np.dtype(dtype).name,
            "n_inputs": n_inputs,
            "one_hot": one_hot,
            "n_actions": A,
        }
        c = self.config
        rs = streams(seed)
        rng = rs.agent_rng
        gen = torch.Generator().manual_seed(int(rng.integers(2**63)))
        self.online = self._build(self.spec, gen)
        learner = Learner(
            self.online,
            self._build(self.spec, None),
            lr=c.lr,
            double_dqn=c.double_dqn,
            max_grad_norm=c.max_grad_norm,
            tau=c.tau,
            target_update_interval=c.target_update_interval,
            device=self._device,
        )
        per_step = 2 * int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize + 16 + A
        affordable(c.buffer_size * per_step, f"a replay buffer of {c.buffer_size:,} transitions")
        buffer = ReplayBuffer(c.buffer_size, shape, dtype, A, gamma=c.gamma, n_step=c.n_step)
        self.mask_table = np.ones((n_inputs, A), bool) if one_hot else None
        curves: dict[str, list[float]] = {
            "returns": [],
            "lengths": [],
            "end_steps": [],
            "losses": [],
        }
        step, elapsed = 0, 0.0
        # Selection plays on a second env made from the first one's spec (an env without a
        # spec has no recipe for one: its run keeps the last weights).
        best = None
        env_spec = getattr(env, "spec", None)
        if c.select_every and env_spec is not None:
            best = BestWeights(
                gym.make(env_spec),
                episodes=c.select_episodes,
                seed=selection_seed(rs.seed),
                threshold=env_spec.reward_threshold if c.stop_at_threshold else None,
            )
        parts = RunParts(self, learner, buffer, rng, env, best)
        obs, info = env.reset(seed=rs.env_seed)
        if resume and checkpoint is not None and Path(checkpoint).is_file():
            step, elapsed, curves = load_checkpoint(checkpoint, parts)
            obs, info = env.reset()
        self.seed = rs.seed
        show = progress if progress is not None else (steps - step) > 2_000
        log = RunLog(
            total_steps=steps,
            start_step=step,
            csv_path=metrics,
            tensorboard=tensorboard,
            progress=show,
        )
        t0 = time.perf_counter() - elapsed
        G, length, losses = 0.0, 0, []
        last_checkpoint = step
        threads = torch.get_num_threads()
        torch.set_num_threads(c.threads)  # put back when the run ends
        try:
            while step < steps and not (best is not None and best.reached):
                epsilon = c.epsilon_at(step, steps)
                mask = info.get("action_mask") if c.use_action_mask else None
                mask = None if mask is None else np.asarray(mask, bool)
                if one_hot and mask is not None:
                    self.mask_table[int(obs)] = mask  # type: ignore[index]
                u, v = rng.random(), rng.random()  # two draws every step, used or not
                if step < c.learning_starts or u < epsilon:
                    allowed = np.flatnonzero(mask) if mask is not None else np.arange(A)
                    a = uniform_pick(allowed, v)
                else:
                    a = self.act(obs, mask)
                next_obs, r, terminated, truncated, info = env.step(a)
                step += 1
                G, length = G + float(r), length + 1
                next_mask = info.get("action_mask") if c.use_action_mask else None
                buffer.push(
                    obs,
                    a,
                    float(r),
                    next_obs,
                    next_mask,
                    terminated=bool(terminated),
                    truncated=bool(truncated),
                )
                obs = next_obs
                if step > c.learning_starts and step % c.train_freq == 0:
                    lr = c.lr_at(step, steps)
                    for _ in range(c.gradient_steps):
                        losses.append(learner.step(buffer, buffer.sample(rng, c.batch_size), lr))
                if best is not None and (step % c.select_every == 0 or step == steps):
                    best.evaluate(self, step)
                    if best.reached:  # as good as the env asks: more training can only lose it
                        break
                if step % 1000 == 0:
                    log.tick(step)
                if terminated or truncated:
                    loss = float(np.mean(losses)) if losses else float("nan")
                    for k, x in (
                        ("returns", G),
                        ("lengths", length),
                        ("end_steps", step),
                        ("losses", loss),
                    ):
                        curves[k].append(x)
                    log.episode(
                        step, len(curves["returns"]), G, length, epsilon, c.lr_at(step, steps), loss
                    )
                    G, length, losses = 0.0, 0, []
                    if checkpoint is not None and step - last_checkpoint >= checkpoint_every:
                        log.flush()
                        save_checkpoint(checkpoint, parts, step, time.perf_counter() - t0, curves)
                        last_checkpoint = step
                    if callback is not None:
                        callback(step, self._result(step, t0, rs.seed, curves, best))
                    obs, info = env.reset()
            if checkpoint is not None:
                save_checkpoint(checkpoint, parts, step, time.perf_counter() - t0, curves)
            if best is not None:
                best.restore(self)
        finally:
            log.close()
            torch.set_num_threads(threads)
            if made:
                env.close()
            if best is not None:
                best.env.close()
        return self._result(step, t0, rs.seed, curves, best)

    def _result(
        self,
        step: int,
        t0: float,
        seed: int,
        curves: dict[str, list[float]],
        best: BestWeights | None = None,
    ) -> DQNResult:
        return DQNResult(
            steps=step,
            episodes=len(curves["returns"]),
            seconds=time.perf_counter() - t0,
            seed=seed,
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

    # ------------------------------------------------------------- save, load
    def metadata(self) -> dict[str, Any]:
        return {
            "kind": "dqn",
            "algorithm": self.algorithm,
            "config": self.config.to_json(),
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "seed": self.seed,
            "spec": {**self.spec, "shape": list(self.spec.get("shape", ()))},
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the network and metadata as one .safetensors file (atomic, no pickle)."""
        net = self._net()
        arrays = {f"online.{k}": v.detach().cpu().numpy() for k, v in net.state_dict().items()}
        if self.mask_table is not None:
            arrays["mask_table"] = self.mask_table.astype(np.uint8)
        save_safetensors(path, arrays, self.metadata())

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, device: str = "auto") -> DQN:
        """Read an agent written by ``save``; corrupt or foreign files are refused."""
        _device(DQNConfig(device=device).device)  # a bad device is the caller's, not the file's
        arrays, meta = load_safetensors(path, kind="dqn")
        try:
            agent = cls(replace(DQNConfig.from_json(meta["config"]), device=device))
            spec = dict(meta["spec"])
            spec["shape"] = tuple(spec["shape"])
            agent.spec = spec
            agent.env_id, agent.env_kwargs = meta.get("env_id"), dict(meta.get("env_kwargs") or {})
            agent.seed = meta.get("seed")
            net = agent._build(spec, None)
            state = {
                k[len("online.") :]: torch.from_numpy(np.array(v))
                for k, v in arrays.items()
                if k.startswith("online.")
            }
            net.load_state_dict(state)
        except (KeyError, TypeError, ValueError, RuntimeError) as e:
            raise ModelFileError(f"{path}: corrupt qlearn DQN file ({e})") from None
        if not all(bool(torch.isfinite(v).all()) for v in net.state_dict().values()):
            raise ModelFileError(f"{path}: corrupt qlearn DQN file (weights hold NaN or inf)")
        agent.online = net
        if "mask_table" in arrays:
            agent.mask_table = arrays["mask_table"].astype(bool)
        return agent


if TYPE_CHECKING:  # mypy checks the contract: DQN is a TableAgent (policy() on Discrete obs)

    def _contract(agent: DQN) -> TableAgent:
        return agent
