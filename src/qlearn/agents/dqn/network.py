"""The Q-network: an MLP from an encoded observation to one value per action."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from qlearn.errors import UserError


def dueling_q(out: Any) -> Any:
    """Q from a dueling head's output (Wang et al. 2016, eq. 9): the last axis is
    (V(s), A(s, 1..A)), and Q(s, a) = V(s) + A(s, a) - mean_a' A(s, a'). One
    function for torch tensors and NumPy arrays.

    Examples
    --------
    >>> dueling_q(np.array([[10.0, 1.0, 2.0, 6.0]]))   # V 10, A (1, 2, 6): mean 3
    array([[ 8.,  9., 13.]])
    """
    value, advantage = out[..., :1], out[..., 1:]
    if isinstance(out, torch.Tensor):
        return value + advantage - advantage.mean(dim=-1, keepdim=True)
    return value + advantage - advantage.mean(axis=-1, keepdims=True)


def folded_dueling(weight: np.ndarray, bias: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A dueling head's last layer ((A + 1, in) weights, (A + 1,) biases) with the
    aggregation folded in: Q = M (W x + b) with M = [1 | I - 1/A], so one plain
    layer (A, in) computes the same Q (what ONNX export writes).

    Examples
    --------
    >>> w, b = np.arange(8.0).reshape(4, 2), np.array([10.0, 1.0, 2.0, 6.0])
    >>> fw, fb = folded_dueling(w, b)
    >>> bool(np.allclose(fw @ [1.0, 1.0] + fb, dueling_q(w @ [1.0, 1.0] + b)))
    True
    """
    A = weight.shape[0] - 1
    M = np.hstack([np.ones((A, 1)), np.eye(A) - 1.0 / A])
    dtype = weight.dtype
    return (M @ weight.astype(np.float64)).astype(dtype), (M @ bias.astype(np.float64)).astype(
        dtype
    )


class QNetwork(nn.Module):
    """MLP with ReLU hidden layers; Discrete observations are one-hot encoded. With
    ``dueling``, the last layer has one output more, V(s), beside the advantages,
    and the network gives ``dueling_q`` of them.

    Parameters are initialised as PyTorch's ``nn.Linear`` does, but from an explicit
    generator, so no global random state is touched.

    Examples
    --------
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
        dueling: bool = False,
    ) -> None:
        super().__init__()
        self.n_inputs, self.one_hot, self.dueling = n_inputs, one_hot, dueling
        sizes = (n_inputs, *hidden, n_actions + int(dueling))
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
        return dueling_q(x) if self.dueling else x

    def plain_layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each layer's (weights (out, in), biases) as NumPy copies on the CPU, a
        dueling head folded into a plain last layer (``folded_dueling``): the layers
        of an MLP that computes the same Q, for export."""
        layers = [(m.weight.detach().cpu().numpy(), m.bias.detach().cpu().numpy())
                  for m in self.linears]  # fmt: skip
        if self.dueling:
            layers[-1] = folded_dueling(*layers[-1])
        return layers


def observation_shape(space: Any) -> tuple[tuple[int, ...], Any, int, bool]:
    """(shape stored per observation, its dtype, network inputs, one-hot?) of a space."""
    if isinstance(space, gym.spaces.Discrete):
        return (), np.int64, int(space.n), True
    if isinstance(space, gym.spaces.Box):
        return tuple(space.shape), np.float32, int(np.prod(space.shape)), False
    raise UserError(f"DQN takes Box or Discrete observations, got {type(space).__name__}")


class StackedQNetwork(nn.Module):
    """N Q-networks of one shape as one module: each layer's weights stacked over a
    first axis of seeds, so one batched matrix product runs that layer for all N.

    A layer's weights are kept as (N, inputs, outputs), the transpose of
    ``nn.Linear``'s, so ``x @ W`` needs no transposed copy; its biases as (N, 1, outputs).
    Seed ``i``'s slice computes what ``nets[i]`` computes (up to the order of the
    floating-point sums inside a batched product).

    Examples
    --------
    >>> g = torch.Generator().manual_seed(0)
    >>> nets = [QNetwork(4, 2, (8,), generator=g) for _ in range(3)]
    >>> stacked = StackedQNetwork(nets)
    >>> x = torch.randn(3, 5, 4, generator=g)
    >>> bool(torch.allclose(stacked(x)[1], nets[1](x[1]), atol=1e-6))
    True
    """

    def __init__(self, nets: list[QNetwork]) -> None:
        super().__init__()
        first = nets[0]
        self.n_inputs, self.one_hot, self.dueling = first.n_inputs, first.one_hot, first.dueling
        self.hidden = tuple(m.out_features for m in first.linears[:-1])
        self.n_actions = first.linears[-1].out_features - int(first.dueling)
        self.weights = nn.ParameterList(
            nn.Parameter(torch.stack([n.linears[k].weight.detach().T for n in nets]).contiguous())
            for k in range(len(first.linears))
        )
        self.biases = nn.ParameterList(
            nn.Parameter(torch.stack([n.linears[k].bias.detach()[None] for n in nets]))
            for k in range(len(first.linears))
        )
        self._layers: list[tuple[torch.Tensor, torch.Tensor]] | None = None
        self._numpy: list[tuple[np.ndarray, np.ndarray]] | None = None

    @property
    def seeds(self) -> int:
        """How many networks are stacked."""
        return int(self.weights[0].shape[0])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Q-values of a batch per network: (N, B, *observation) to (N, B, A)."""
        if self.one_hot:
            x = nn.functional.one_hot(x.long().reshape(x.shape[0], -1), self.n_inputs).float()
        elif x.dim() > 3:
            x = x.reshape(x.shape[0], x.shape[1], -1)
        layers = self.layers
        last = len(layers) - 1
        for k, (w, b) in enumerate(layers):
            x = torch.baddbmm(b, x, w)
            if k < last:
                x = torch.relu_(x)  # in place: baddbmm's backward needs not its output
        return dueling_q(x) if self.dueling else x

    @property
    def layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Each layer's (weights, biases), without ParameterList's lookups per call."""
        if self._layers is None:
            self._layers = list(zip(self.weights, self.biases, strict=True))
        return self._layers

    def numpy_layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """On the CPU: NumPy views of each layer's (weights, biases), current as the
        optimizer writes in place (acting on a few observations is a few microseconds
        in NumPy, ten times torch's dispatch)."""
        if self._numpy is None:
            self._numpy = [(w.detach().numpy(), b.detach().numpy()) for w, b in self.layers]
        return self._numpy

    def q_numpy(self, x: np.ndarray) -> np.ndarray:
        """On the CPU: the Q-values of (N, B, ...) observations, shape (N, B, A),
        computed with ``numpy_layers``.

        Examples
        --------
        >>> g = torch.Generator().manual_seed(0)
        >>> net = StackedQNetwork([QNetwork(3, 2, (4,), one_hot=True, generator=g)] * 2)
        >>> x = np.array([[0, 2], [1, 1]])
        >>> bool(np.allclose(net.q_numpy(x), net(torch.as_tensor(x)).detach().numpy()))
        True
        """
        layers = self.numpy_layers()
        last = len(layers) - 1
        for k, (w, b) in enumerate(layers):
            if k == 0 and self.one_hot:  # a one-hot input picks one row of the weights
                h = w[np.arange(len(w))[:, None], np.asarray(x, np.int64).reshape(len(w), -1)]
                h = h + b
            else:
                if k == 0:
                    h = np.asarray(x, np.float32).reshape(x.shape[0], x.shape[1], -1)
                h = np.matmul(h, w)
                h += b
            if k < last:
                np.maximum(h, 0.0, out=h)
        return dueling_q(h) if self.dueling else h

    def keep(self, rows: torch.Tensor) -> None:
        """Keep only the networks at ``rows`` (the seeds still training); the
        parameters stay the same objects, so an optimizer's state can follow them."""
        with torch.no_grad():
            for p in self.parameters():
                p.data = p.data[rows].contiguous()
                p.grad = None
        self._numpy = None  # views of the old tensors

    def state_of(self, row: int) -> dict[str, torch.Tensor]:
        """Network ``row`` as the ``state_dict`` of a ``QNetwork`` of the same layers."""
        out: dict[str, torch.Tensor] = {}
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            out[f"body.{2 * k}.weight"] = w.detach()[row].T.clone()
            out[f"body.{2 * k}.bias"] = b.detach()[row, 0].clone()
        return out
