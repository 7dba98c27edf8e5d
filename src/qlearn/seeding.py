"""One seed, every stream: the environment's, the agent's (ARCHITECTURE.md, Randomness);
and the one way qlearn turns a uniform draw into a choice."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from qlearn.errors import UserError, is_integer


@dataclass(frozen=True)
class Streams:
    """The random streams of one run, all derived from one seed.

    ``env_seed`` is the integer a Gymnasium environment is reset with; ``env_rng``
    is the generator Gymnasium builds from it (``gymnasium.utils.seeding.np_random``),
    so the kernel samples the table exactly as ``env.step`` would.
    """

    seed: int
    env_seed: int
    env_rng: np.random.Generator
    agent_rng: np.random.Generator


def streams(seed: int | None) -> Streams:
    """Derive the streams of a run; ``seed=None`` draws fresh entropy (and records it).

    Examples
    --------
    >>> a, b = streams(7), streams(7)
    >>> a.agent_rng.random() == b.agent_rng.random(), a.env_seed == b.env_seed
    (True, True)
    """
    if seed is not None and (not is_integer(seed) or seed < 0):
        raise UserError(f"seed must be a non-negative integer, got {seed!r}")
    root = np.random.SeedSequence(seed)
    entropy = int(root.entropy)  # type: ignore[arg-type]
    env_seed = int(root.generate_state(1, np.uint32)[0])
    env_rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(env_seed)))
    agent_rng = np.random.Generator(np.random.PCG64(root.spawn(1)[0]))
    return Streams(entropy, env_seed, env_rng, agent_rng)


def uniform_pick(candidates: Sequence[Any] | np.ndarray, u: float) -> int:
    """The ``int(u * n)``-th of ``n`` candidates: a uniform choice for ``u`` ~ U[0, 1).

    The kernels choose the same way, so a Python loop that draws ``u`` from the
    same stream makes the same choice.

    Examples
    --------
    >>> uniform_pick([4, 7, 9], 0.5)
    7
    """
    return int(candidates[int(u * len(candidates))])
