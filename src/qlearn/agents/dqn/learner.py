"""One DQN training step, to read against Mnih et al. (2015) and van Hasselt et al. (2016).

    y = R + d * Q_target(s', argmax_a' Q_online(s', a'))     Double DQN
    y = R + d * max_a' Q_target(s', a')                      DQN
    loss = Huber(Q_online(s, a) - y)

R is the n-step return and d its discount on s' (gamma^n, 0 at termination), as
the replay buffer stores them. Actions that s' does not allow are masked out of
both the argmax and the max.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from qlearn.agents.dqn.network import QNetwork
from qlearn.agents.dqn.replay import ReplayBuffer


class Learner:
    """The online and target networks, the optimizer, and the update between them."""

    def __init__(
        self,
        online: QNetwork,
        target: QNetwork,
        *,
        lr: float,
        double_dqn: bool,
        max_grad_norm: float,
        tau: float,
        target_update_interval: int,
        device: torch.device,
    ) -> None:
        self.online, self.target = online, target
        self.target.load_state_dict(online.state_dict())
        self.target.requires_grad_(False)
        self.params: list[torch.Tensor] = list(online.parameters())
        self.target_params: list[torch.Tensor] = list(target.parameters())
        fused = device.type == "cpu" or device.type == "cuda"
        self.optimizer = torch.optim.Adam(self.params, lr=lr, fused=fused)
        self.double_dqn, self.max_grad_norm = double_dqn, max_grad_norm
        self.tau, self.target_update_interval = tau, target_update_interval
        self.device = device
        self.gradient_steps = 0
        self._lr = lr

    def _batch(self, buffer: ReplayBuffer, idx: np.ndarray) -> tuple[torch.Tensor, ...]:
        d = self.device
        return (
            torch.from_numpy(buffer.obs[idx]).to(d),
            torch.from_numpy(buffer.action[idx]).to(d),
            torch.from_numpy(buffer.reward[idx]).to(d),
            torch.from_numpy(buffer.next_obs[idx]).to(d),
            torch.from_numpy(buffer.discount[idx]).to(d),
            torch.from_numpy(buffer.next_mask[idx]).to(d),
        )

    def step(self, buffer: ReplayBuffer, idx: np.ndarray, lr: float) -> float:
        """One gradient step on the minibatch ``idx``; returns the loss."""
        s, a, R, s_next, discount, mask_next = self._batch(buffer, idx)
        q_sa = self.online(s).gather(1, a.unsqueeze(1)).squeeze(1)
        with torch.no_grad():
            masked = not bool(mask_next.all())
            q_next_target = self.target(s_next)
            if masked:
                q_next_target = q_next_target.masked_fill(~mask_next, -torch.inf)
            if self.double_dqn:
                q_next_online = self.online(s_next)
                if masked:
                    q_next_online = q_next_online.masked_fill(~mask_next, -torch.inf)
                v_next = q_next_target.gather(1, q_next_online.argmax(dim=1, keepdim=True))
                v_next = v_next.squeeze(1)
            else:
                v_next = q_next_target.max(dim=1).values
            if masked:  # a terminal s' may allow nothing: its value is never used
                v_next = torch.where(discount > 0, v_next, torch.zeros_like(v_next))
            y = R + discount * v_next
        loss = nn.functional.smooth_l1_loss(q_sa, y)
        if lr != self._lr:
            for group in self.optimizer.param_groups:
                group["lr"] = lr
            self._lr = lr
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.params, self.max_grad_norm, foreach=True)
        self.optimizer.step()
        self.gradient_steps += 1
        self._update_target()
        return float(loss.detach())

    def _update_target(self) -> None:
        """Every target_update_interval gradient steps: theta' <- tau theta + (1 - tau)
        theta' (Polyak), or with tau 1 a hard copy (the DQN paper's every C steps)."""
        if self.gradient_steps % self.target_update_interval:
            return
        if self.tau < 1.0:
            with torch.no_grad():
                torch._foreach_lerp_(self.target_params, self.params, self.tau)
        else:
            self.target.load_state_dict(self.online.state_dict())

    # ---------------------------------------------------------------- state
    def state_arrays(self) -> dict[str, Any]:
        """Everything the learner holds, as numpy arrays (for a checkpoint)."""
        out: dict[str, Any] = {}
        for prefix, net in (("online.", self.online), ("target.", self.target)):
            for k, v in net.state_dict().items():
                out[prefix + k] = v.detach().cpu().numpy()
        for i, p in enumerate(self.online.parameters()):
            st = self.optimizer.state.get(p, {})
            for k in ("exp_avg", "exp_avg_sq"):
                if k in st:
                    out[f"adam.{i}.{k}"] = st[k].detach().cpu().numpy()
            if "step" in st:
                out[f"adam.{i}.step"] = np.array([float(st["step"])], np.float64)
        return out

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        for prefix, net in (("online.", self.online), ("target.", self.target)):
            net.load_state_dict(
                {
                    k[len(prefix) :]: torch.from_numpy(np.array(v))
                    for k, v in arrays.items()
                    if k.startswith(prefix)
                }
            )
        for i, p in enumerate(self.online.parameters()):
            if f"adam.{i}.step" in arrays:
                self.optimizer.state[p] = {
                    "step": torch.tensor(
                        float(np.asarray(arrays[f"adam.{i}.step"]).reshape(-1)[0])
                    ),
                    "exp_avg": torch.from_numpy(np.array(arrays[f"adam.{i}.exp_avg"])).to(p.device),
                    "exp_avg_sq": torch.from_numpy(np.array(arrays[f"adam.{i}.exp_avg_sq"])).to(
                        p.device
                    ),
                }
