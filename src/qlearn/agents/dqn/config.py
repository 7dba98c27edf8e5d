"""DQN's hyperparameters: one frozen dataclass whose field docs are the CLI's help."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from qlearn.agents.config import known_fields
from qlearn.errors import UserError


@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters of a Deep Q-Network (defaults: tuned for CartPole-v1 in 50,000 steps)."""

    hidden: tuple[int, ...] = field(
        default=(64, 64), metadata={"help": "hidden layer sizes of the Q-network"}
    )
    lr: float = field(default=2.5e-3, metadata={"help": "Adam learning rate"})
    lr_final: float | None = field(
        default=None,
        metadata={"help": "learning rate at the end, reached linearly; None: constant"},
    )
    gamma: float = field(default=0.99, metadata={"help": "discount factor gamma, in [0, 1]"})
    batch_size: int = field(default=128, metadata={"help": "transitions per gradient step"})
    buffer_size: int = field(default=50_000, metadata={"help": "replay buffer capacity"})
    learning_starts: int = field(
        default=1_000, metadata={"help": "steps of random play before learning starts"}
    )
    train_freq: int = field(default=4, metadata={"help": "environment steps per training round"})
    gradient_steps: int = field(default=1, metadata={"help": "gradient steps per training round"})
    target_update: float = field(
        default=0.01,
        metadata={
            "help": "target network: a number below 1 is the soft-update rate tau per "
            "gradient step; 1 or more, a hard copy every that many gradient steps"
        },
    )
    double_dqn: bool = field(
        default=True, metadata={"help": "Double DQN: the online net picks a', the target rates it"}
    )
    n_step: int = field(default=3, metadata={"help": "n-step returns (1: one-step TD)"})
    max_grad_norm: float = field(default=10.0, metadata={"help": "gradient clipping (L2 norm)"})
    epsilon_start: float = field(default=1.0, metadata={"help": "exploration rate at the start"})
    epsilon_end: float = field(default=0.02, metadata={"help": "exploration rate at the end"})
    exploration_fraction: float = field(
        default=0.2, metadata={"help": "share of the steps over which epsilon falls linearly"}
    )
    use_action_mask: bool = field(
        default=True, metadata={"help": "respect info['action_mask'] where the env gives one"}
    )
    device: str = field(
        default="auto", metadata={"help": "cpu, cuda, or auto (cuda if there is one)"}
    )
    threads: int = field(
        default=1, metadata={"help": "torch threads (small networks run fastest on one)"}
    )

    def __post_init__(self) -> None:
        hidden = tuple(int(h) for h in self.hidden)
        object.__setattr__(self, "hidden", hidden)
        if not hidden or any(h <= 0 for h in hidden):
            raise UserError(f"hidden must be positive layer sizes, got {self.hidden}")
        for name in ("lr", "lr_final"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise UserError(f"{name} must be positive, got {v}")
        if not 0.0 <= self.gamma <= 1.0:
            raise UserError(f"gamma must be in [0, 1], got {self.gamma}")
        for name in (
            "batch_size",
            "buffer_size",
            "train_freq",
            "gradient_steps",
            "n_step",
            "threads",
        ):
            if int(getattr(self, name)) <= 0:
                raise UserError(f"{name} must be a positive integer, got {getattr(self, name)}")
        if self.learning_starts < 0:
            raise UserError(f"learning_starts must be >= 0, got {self.learning_starts}")
        if not self.target_update > 0:
            raise UserError(f"target_update must be positive, got {self.target_update}")
        for name in ("epsilon_start", "epsilon_end", "exploration_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise UserError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not self.max_grad_norm > 0:
            raise UserError(f"max_grad_norm must be positive, got {self.max_grad_norm}")
        if self.device not in ("auto", "cpu", "cuda") and not self.device.startswith("cuda:"):
            raise UserError(f"unknown device {self.device!r}; valid: auto, cpu, cuda, cuda:N")

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> DQNConfig:
        kw = known_fields(cls, d, "DQN hyperparameters")
        return cls(**{**kw, "hidden": tuple(kw.get("hidden", (64, 64)))})

    def epsilon_at(self, step: int, total: int) -> float:
        """Linear decay from epsilon_start to epsilon_end over exploration_fraction of total."""
        span = max(1.0, self.exploration_fraction * total)
        frac = min(1.0, step / span)
        return self.epsilon_start + frac * (self.epsilon_end - self.epsilon_start)

    def lr_at(self, step: int, total: int) -> float:
        """Linear decay from lr to lr_final over the run (constant without lr_final)."""
        if self.lr_final is None:
            return self.lr
        frac = min(1.0, step / max(1, total))
        return self.lr + frac * (self.lr_final - self.lr)
