"""One seed, every stream: the environment's, the agent's (DESIGN.md, Randomness)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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

    Example:
        >>> a, b = streams(7), streams(7)
        >>> a.agent_rng.random() == b.agent_rng.random(), a.env_seed == b.env_seed
        (True, True)
    """
    if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    root = np.random.SeedSequence(seed)
    entropy = int(root.entropy)  # type: ignore[arg-type]
    env_seed = int(root.generate_state(1, np.uint32)[0])
    env_rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(env_seed)))
    agent_rng = np.random.Generator(np.random.PCG64(root.spawn(1)[0]))
    return Streams(entropy, env_seed, env_rng, agent_rng)
