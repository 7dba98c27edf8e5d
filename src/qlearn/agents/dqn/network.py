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


def initial_layers(
    sizes: tuple[int, ...], generator: torch.Generator | None
) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """One network's first (weights (out, in), biases) for layers of ``sizes``, drawn as
    PyTorch's ``nn.Linear`` draws them (Kaiming-uniform weights, uniform biases) but
    from an explicit generator (None: a fresh one of torch's default seed, where the
    weights are overwritten anyway, as a target network's), so no global random state
    is touched.

    Examples
    --------
    >>> [tuple(w.shape) for w, _ in initial_layers((4, 8, 2), torch.Generator().manual_seed(0))]
    [(8, 4), (2, 8)]
    """
    generator = generator if generator is not None else torch.Generator()
    out = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        weight, bias = torch.empty(b, a), torch.empty(b)
        nn.init.kaiming_uniform_(weight, a=math.sqrt(5), generator=generator)
        bound = 1.0 / math.sqrt(a)
        nn.init.uniform_(bias, -bound, bound, generator=generator)
        out.append((weight, bias))
    return out


def observation_shape(space: Any) -> tuple[tuple[int, ...], Any, int, bool]:
    """(shape stored per observation, its dtype, network inputs, one-hot?) of a space."""
    if isinstance(space, gym.spaces.Discrete):
        return (), np.int64, int(space.n), True
    if isinstance(space, gym.spaces.Box):
        return tuple(space.shape), np.float32, int(np.prod(space.shape)), False
    raise UserError(f"DQN takes Box or Discrete observations, got {type(space).__name__}")


class QNetwork(nn.Module):
    """N >= 1 Q-networks of one shape as one module (one per seed of a batch; a trained
    agent holds N = 1): MLPs with ReLU hidden layers, Discrete observations one-hot
    encoded. Each layer's weights are stacked over a first axis of seeds, so one
    batched matrix product runs that layer for all N. With ``dueling``, the last
    layer has one output more, V(s), beside the advantages, and the network gives
    ``dueling_q`` of them.

    A layer's weights are kept as (N, inputs, outputs), the transpose of
    ``nn.Linear``'s, so ``x @ W`` needs no transposed copy; its biases as (N, 1,
    outputs). Network ``i`` computes what an MLP of the layers ``state_of(i)`` computes
    (up to the order of the floating-point sums inside a batched product).

    Parameters
    ----------
    n_inputs, n_actions : int
    hidden : tuple of int
        The hidden layers' widths.
    one_hot : bool, default False
        Discrete observations: the input is a state index.
    dueling : bool, default False
    generators : sequence of torch.Generator or None, default (None,)
        One a network: where its first weights are drawn from (``initial_layers``).

    Examples
    --------
    >>> g = torch.Generator().manual_seed(0)
    >>> net = QNetwork(4, 2, (8,), generators=[g, g, g])
    >>> net(torch.zeros(3, 5, 4)).shape, net.seeds
    (torch.Size([3, 5, 2]), 3)
    """

    def __init__(
        self,
        n_inputs: int,
        n_actions: int,
        hidden: tuple[int, ...],
        *,
        one_hot: bool = False,
        dueling: bool = False,
        generators: Any = (None,),
    ) -> None:
        super().__init__()
        self.n_inputs, self.one_hot, self.dueling = n_inputs, one_hot, dueling
        self.hidden, self.n_actions = tuple(hidden), n_actions
        sizes = (n_inputs, *hidden, n_actions + int(dueling))
        nets = [initial_layers(sizes, g) for g in generators]
        self.weights = nn.ParameterList(
            nn.Parameter(torch.stack([n[k][0].T for n in nets]).contiguous())
            for k in range(len(sizes) - 1)
        )
        self.biases = nn.ParameterList(
            nn.Parameter(torch.stack([n[k][1][None] for n in nets])) for k in range(len(sizes) - 1)
        )
        self._layers: list[tuple[torch.Tensor, torch.Tensor]] | None = None
        self._numpy: list[tuple[np.ndarray, np.ndarray]] | None = None

    @classmethod
    def from_states(
        cls, states: list[dict[str, torch.Tensor]], *, one_hot: bool, dueling: bool
    ) -> QNetwork:
        """The networks whose layers are ``states`` (each as ``state_of`` gives it),
        stacked in that order.

        Parameters
        ----------
        states : list of dict
            ``body.{2k}.weight`` (out, in) and ``body.{2k}.bias`` (out,) per layer k.
        one_hot, dueling : bool

        Returns
        -------
        QNetwork

        Examples
        --------
        >>> net = QNetwork(3, 2, (4,), generators=[torch.Generator().manual_seed(0)] * 2)
        >>> back = QNetwork.from_states([net.state_of(1)], one_hot=False, dueling=False)
        >>> bool(torch.equal(back.weights[0][0], net.weights[0][1])), back.seeds
        (True, 1)
        """
        first = states[0]
        k = len(first) // 2
        shapes = [tuple(first[f"body.{2 * j}.weight"].shape) for j in range(k)]
        n_inputs, n_out = shapes[0][1], shapes[-1][0]
        net = cls(n_inputs, n_out - int(dueling), tuple(s[0] for s in shapes[:-1]),
                  one_hot=one_hot, dueling=dueling, generators=[None])  # fmt: skip
        with torch.no_grad():
            for j in range(k):
                w = torch.stack([st[f"body.{2 * j}.weight"].T for st in states]).contiguous()
                b = torch.stack([st[f"body.{2 * j}.bias"][None] for st in states])
                net.weights[j] = nn.Parameter(w.to(torch.float32))
                net.biases[j] = nn.Parameter(b.to(torch.float32))
        net._layers = net._numpy = None
        return net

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
                x = torch.relu_(x)  # in place: the product's backward needs not its output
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
        >>> net = QNetwork(3, 2, (4,), one_hot=True, generators=[g, g])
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
        """Network ``row``'s layers as the ``state_dict`` of an ``nn.Sequential`` MLP
        (``body.{2k}.weight`` (out, in), ``body.{2k}.bias``): what a saved model holds.

        Examples
        --------
        >>> net = QNetwork(3, 2, (4,))
        >>> {k: tuple(v.shape) for k, v in net.state_of(0).items()}
        {'body.0.weight': (4, 3), 'body.0.bias': (4,), 'body.2.weight': (2, 4), 'body.2.bias': (2,)}
        """
        out: dict[str, torch.Tensor] = {}
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            out[f"body.{2 * k}.weight"] = w.detach()[row].T.clone()
            out[f"body.{2 * k}.bias"] = b.detach()[row, 0].clone()
        return out

    def plain_layers(self, row: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
        """Network ``row``'s layers as (weights (out, in), biases) NumPy copies on the
        CPU, a dueling head folded into a plain last layer (``folded_dueling``): the
        layers of an MLP that computes the same Q, for export."""
        state = self.state_of(row)
        names = [(f"body.{2 * k}.weight", f"body.{2 * k}.bias") for k in range(len(self.weights))]
        layers = [(state[w].cpu().numpy(), state[b].cpu().numpy()) for w, b in names]
        if self.dueling:
            layers[-1] = folded_dueling(*layers[-1])
        return layers
