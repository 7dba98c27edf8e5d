"""One DQN training step, to read against Mnih et al. (2015) and van Hasselt et al. (2016).

    y = R + d * Q_target(s', argmax_a' Q_online(s', a'))     Double DQN
    y = R + d * max_a' Q_target(s', a')                      DQN
    loss = Huber(Q_online(s, a) - y)

R is the n-step return and d its discount on s' (gamma^n, 0 at termination), as
the replay buffer stores them. Actions that s' does not allow are masked out of
both the argmax and the max. One ``Learner`` trains N >= 1 stacked networks
(``QNetwork``, one per seed): each seed's loss is the mean over its own minibatch,
its gradient is clipped by its own norm, and the N losses are summed, so no seed's
gradient depends on another's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from qlearn.agents.dqn.network import QNetwork


def td_target(
    reward: torch.Tensor,
    discount: torch.Tensor,
    q_next_target: torch.Tensor,
    q_next_online: torch.Tensor | None,
    next_mask: torch.Tensor,
) -> torch.Tensor:
    """The target y = R + d V(s'), over the last axis of actions (any leading axes).

    V(s') is the target net's value of the online net's argmax (Double DQN) where
    ``q_next_online`` is given, else the target net's max; actions ``next_mask``
    forbids are out of both, and a terminal s' (d = 0) that allows none is worth 0.

    Parameters
    ----------
    reward, discount : Tensor
        R and d of each transition, shape (..., ).
    q_next_target : Tensor
        Q_target(s', .), shape (..., A).
    q_next_online : Tensor or None
        Q_online(s', .) for Double DQN; None for DQN's max.
    next_mask : Tensor of bool
        The actions s' allows, shape (..., A).

    Returns
    -------
    Tensor
        y, shape (..., ).

    Examples
    --------
    >>> q_target = torch.tensor([[1.0, 5.0], [2.0, 3.0]])
    >>> q_online = torch.tensor([[9.0, 0.0], [0.0, 9.0]])
    >>> allow = torch.ones(2, 2, dtype=torch.bool)
    >>> td_target(torch.ones(2), torch.tensor([0.5, 0.0]), q_target, q_online, allow)
    tensor([1.5000, 1.0000])
    >>> td_target(torch.ones(2), torch.tensor([0.5, 0.0]), q_target, None, allow)
    tensor([3.5000, 1.0000])
    """
    masked = not bool(next_mask.all())
    if masked:
        q_next_target = q_next_target.masked_fill(~next_mask, -torch.inf)
    if q_next_online is not None:
        if masked:
            q_next_online = q_next_online.masked_fill(~next_mask, -torch.inf)
        pick = q_next_online.argmax(dim=-1, keepdim=True)
        v_next = q_next_target.gather(-1, pick).squeeze(-1)
    else:
        v_next = q_next_target.max(dim=-1).values
    if masked:  # a terminal s' may allow nothing: its value is never used
        v_next = torch.where(discount > 0, v_next, torch.zeros_like(v_next))
    return reward + discount * v_next


def clip_per_network(grads: list[torch.Tensor], max_norm: float) -> None:
    """Scale each stacked network's gradient (the first axis) to an L2 norm of at most
    ``max_norm``, as ``clip_grad_norm_`` does one network's.

    Examples
    --------
    >>> g = [torch.tensor([[3.0, 4.0], [0.3, 0.4]])]
    >>> clip_per_network(g, 1.0); g[0]
    tensor([[0.6000, 0.8000],
            [0.3000, 0.4000]])
    """
    squares = torch.stack([g.pow(2).flatten(1).sum(1) for g in grads]).sum(0)
    scale = (max_norm / (squares.sqrt() + 1e-6)).clamp(max=1.0)
    for g in grads:
        g.mul_(scale.view(-1, *([1] * (g.dim() - 1))))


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
        self.td_error: np.ndarray | None = None  # the last weighted step's Q(s, a) - y

    def step(
        self, batch: tuple[torch.Tensor, ...], lr: float, weights: torch.Tensor | None = None
    ) -> torch.Tensor:
        """One gradient step on a minibatch (``ReplayBuffer.batch``'s tensors, with a
        first axis of seeds); returns the loss of each seed, detached. With prioritized
        replay's importance ``weights`` (the minibatch's shape), each transition's loss
        is weighted by its own; ``td_error`` keeps the minibatch's TD errors, Q(s, a) -
        y, for its new priorities."""
        s, a, R, s_next, discount, mask_next = batch
        q_sa = self.online(s).gather(-1, a.unsqueeze(-1)).squeeze(-1)
        with torch.no_grad():
            q_next_online = self.online(s_next) if self.double_dqn else None
            y = td_target(R, discount, self.target(s_next), q_next_online, mask_next)
        each = nn.functional.smooth_l1_loss(q_sa, y, reduction="none")
        if weights is not None:  # prioritized: each transition's loss by its weight
            self.td_error = (q_sa.detach() - y).cpu().numpy()
            each = weights * each
        loss = each.mean(dim=-1)  # each seed's mean over its own minibatch
        if lr != self._lr:
            for group in self.optimizer.param_groups:
                group["lr"] = lr
            self._lr = lr
        self.optimizer.zero_grad(set_to_none=True)
        loss.sum().backward()
        # each seed's own norm, computed alike for every N: a seed's numbers do not
        # depend on its batch
        clip_per_network([p.grad for p in self.params if p.grad is not None], self.max_grad_norm)
        self.optimizer.step()
        self.gradient_steps += 1
        self._update_target()
        return loss.detach()

    def keep(self, rows: torch.Tensor) -> None:
        """Keep only the seeds at ``rows``, their Adam moments with them (the seeds that
        stopped cost nothing from here on)."""
        self.online.keep(rows)
        self.target.keep(rows)
        for p in self.params:
            state = self.optimizer.state.get(p, {})
            for k in ("exp_avg", "exp_avg_sq"):
                if k in state:
                    state[k] = state[k][rows].contiguous()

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

    def load_state_arrays(self, arrays: dict[str, Any], *, gradient_steps: int) -> None:
        """Everything ``state_arrays`` wrote, back, and the gradient steps made so far."""
        self.gradient_steps = gradient_steps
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
