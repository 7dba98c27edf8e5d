"""The Q-network: an MLP from an encoded observation to one value per action."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from qlearn.errors import UserError


class QNetwork(nn.Module):
    """MLP with ReLU hidden layers; Discrete observations are one-hot encoded.

    Parameters are initialised as PyTorch's ``nn.Linear`` does, but from an explicit
    generator, so no global random state is touched.

    Example:
        >>> net = QNetwork(4, 2, (64, 64), generator=torch.Generator().manual_seed(0))
        >>> net(torch.zeros(3, 4)).shape
        torch.Size([3, 2])
    """

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        hidden: tuple[int, ...],
        *,
        one_hot: bool = False,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        self.n_inputs, self.one_hot = n_inputs, one_hot
        sizes = (n_inputs, *hidden, n_actions)
        layers: list[nn.Module] = []
        for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
            linear = nn.Linear(a, b)
            nn.init.kaiming_uniform_(linear.weight, a=math.sqrt(5), generator=generator)
            bound = 1.0 / math.sqrt(a)
            nn.init.uniform_(linear.bias, -bound, bound, generator=generator)
            layers.append(linear)
            if i < len(sizes) - 2:
                layers.append(nn.ReLU())
        self.body = nn.Sequential(*layers)

        self.linears = [m for m in self.body if isinstance(m, nn.Linear)]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Q-values of a batch; layers called directly (nn.Module's call costs more
        than these small matrix products)."""
        if self.one_hot:
            x = nn.functional.one_hot(x.long().reshape(-1), self.n_inputs).float()
        elif x.dim() > 2:
            x = x.reshape(x.shape[0], -1)
        last = len(self.linears) - 1
        for i, layer in enumerate(self.linears):
            x = nn.functional.linear(x, layer.weight, layer.bias)
            if i < last:
                x = torch.relu(x)
        return x


def observation_shape(space: Any) -> tuple[tuple[int, ...], Any, int, bool]:
    """(shape stored per observation, its dtype, network inputs, one-hot?) of a space."""
    if isinstance(space, gym.spaces.Discrete):
        return (), np.int64, int(space.n), True
    if isinstance(space, gym.spaces.Box):
        return tuple(space.shape), np.float32, int(np.prod(space.shape)), False
    raise UserError(f"DQN takes Box or Discrete observations, got {type(space).__name__}")
