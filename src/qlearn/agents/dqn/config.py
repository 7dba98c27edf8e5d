"""DQN's hyperparameters: one frozen dataclass whose field docs are the CLI's help."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

from qlearn.agents.config import document_fields, known_fields
from qlearn.errors import UserError, is_real, unit_interval, whole_number


def _is_real(v: Any) -> bool:
    return is_real(v)


PRIORITY_BETA = 0.4  # prioritized replay's importance exponent at the start (to 1)

RENAMED = {
    "target_update": "tau (the soft-update rate) and target_update_interval (the hard-copy period)",
}


def _linear(start: float, end: float, step: int, span: float) -> float:
    """From ``start`` to ``end`` over ``span`` steps, then ``end``: every schedule of
    a run (epsilon, the learning rate, prioritized replay's beta)."""
    return start + min(1.0, step / span) * (end - start)


def split_target_update(value: Any) -> dict[str, Any]:
    """The older ``target_update`` as the two fields that replace it: below 1 a soft
    rate applied every gradient step, at 1 or more a hard copy every that many.

    Examples
    --------
    >>> split_target_update(0.01), split_target_update(500)
    ({'tau': 0.01, 'target_update_interval': 1}, {'tau': 1.0, 'target_update_interval': 500})
    """
    if not (_is_real(value) and math.isfinite(value) and value > 0):
        raise UserError(f"target_update must be a positive number, got {value!r}")
    if value < 1:
        return {"tau": float(value), "target_update_interval": 1}
    if value % 1:
        raise UserError(f"target_update must be below 1 or a whole number, got {value}")
    return {"tau": 1.0, "target_update_interval": int(value)}


@document_fields
@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters of a Deep Q-Network. The defaults were chosen by measurement on
    CartPole-v1 seeds 0-39 (50,000 steps) and reported on seeds 1000-1019, which no
    choice looked at (benchmarks/bench_dqn_cartpole.py).

    Examples
    --------
    >>> DQNConfig(lr=1e-3).batch_size
    64
    >>> DQNConfig(tau=1.0, target_update_interval=500).tau
    1.0
    """

    renamed: ClassVar[dict[str, str]] = RENAMED  # older names a caller may still use

    hidden: tuple[int, ...] = field(
        default=(64, 64), metadata={"help": "hidden layer sizes of the Q-network"}
    )
    lr: float = field(default=2.5e-3, metadata={"help": "Adam learning rate"})
    lr_final: float | None = field(
        default=None,
        metadata={"help": "learning rate at the end, reached linearly; None: constant"},
    )
    gamma: float = field(default=0.99, metadata={"help": "discount factor gamma, in [0, 1]"})
    batch_size: int = field(
        default=64,
        metadata={
            "help": "transitions per gradient step (64: measured on CartPole's tuning seeds "
            "0-39, all solved, where 128 left one of 0-19 unsolved)"
        },
    )
    buffer_size: int = field(default=50_000, metadata={"help": "replay buffer capacity"})
    learning_starts: int = field(
        default=1_000, metadata={"help": "steps of random play before learning starts"}
    )
    train_freq: int = field(default=4, metadata={"help": "environment steps per training round"})
    gradient_steps: int = field(default=1, metadata={"help": "gradient steps per training round"})
    tau: float = field(
        default=0.01,
        metadata={
            "help": "target network: the soft-update rate, theta' <- tau theta + "
            "(1 - tau) theta', in (0, 1]; 1 is a hard copy"
        },
    )
    target_update_interval: int = field(
        default=1,
        metadata={
            "help": "gradient steps between target-network updates (with tau 1: the "
            "hard-copy period C of the DQN paper)"
        },
    )
    double_dqn: bool = field(
        default=True, metadata={"help": "Double DQN: the online net picks a', the target rates it"}
    )
    n_step: int = field(default=3, metadata={"help": "n-step returns (1: one-step TD)"})
    prioritized_replay: bool = field(
        default=False,
        metadata={
            "help": "prioritized experience replay (Schaul et al. 2016, proportional): "
            "transitions drawn in proportion to (|TD error| + 1e-6)^0.6, new ones at the "
            "highest priority, importance weights with beta from 0.4 to 1 over the run"
        },
    )
    dueling: bool = field(
        default=False,
        metadata={
            "help": "dueling heads (Wang et al. 2016): the last layer gives V(s) and "
            "A(s, .), and Q = V + A - mean A"
        },
    )
    max_grad_norm: float = field(default=10.0, metadata={"help": "gradient clipping (L2 norm)"})
    epsilon_start: float = field(default=1.0, metadata={"help": "exploration rate at the start"})
    epsilon_end: float = field(default=0.02, metadata={"help": "exploration rate at the end"})
    exploration_fraction: float = field(
        default=0.2, metadata={"help": "share of the steps over which epsilon falls linearly"}
    )
    select_every: int = field(
        default=5_000,
        metadata={
            "help": "every this many steps (and at the end) the greedy policy plays "
            "select_episodes episodes on a second env with seeds of its own, and the best "
            "weights are what fit leaves; 0: off, the last weights"
        },
    )
    select_episodes: int = field(
        default=10, metadata={"help": "episodes per evaluation during training"}
    )
    stop_at_threshold: bool = field(
        default=True,
        metadata={
            "help": "stop once every episode of an evaluation reaches the env's reward "
            "threshold (its spec's reward_threshold; CartPole-v1: 475), keeping those weights"
        },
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
        if isinstance(self.hidden, (str, bytes)) or not hasattr(self.hidden, "__iter__"):
            raise UserError(f"hidden must be layer sizes such as (64, 64), got {self.hidden!r}")
        hidden = tuple(self.hidden)
        if not hidden or not all(whole_number("hidden", h) for h in hidden):
            raise UserError(f"hidden must be positive layer sizes, got {self.hidden}")
        object.__setattr__(self, "hidden", tuple(int(h) for h in hidden))
        for name in ("lr", "lr_final"):
            v = getattr(self, name)
            if v is not None and not (_is_real(v) and math.isfinite(v) and v > 0):
                raise UserError(f"{name} must be a positive number, got {v}")
        unit_interval("gamma", self.gamma)
        for name in (
            "batch_size",
            "buffer_size",
            "train_freq",
            "gradient_steps",
            "n_step",
            "threads",
        ):
            whole_number(name, getattr(self, name))
        whole_number("learning_starts", self.learning_starts, minimum=0)
        whole_number("select_every", self.select_every, minimum=0)
        whole_number("select_episodes", self.select_episodes)
        if self.batch_size > self.buffer_size:
            raise UserError(
                f"batch_size {self.batch_size} is larger than buffer_size {self.buffer_size}: "
                "a minibatch is drawn from the buffer"
            )
        if not (_is_real(self.tau) and 0 < self.tau <= 1):
            raise UserError(f"tau must be a rate in (0, 1], got {self.tau}")
        whole_number("target_update_interval", self.target_update_interval)
        for name in ("epsilon_start", "epsilon_end", "exploration_fraction"):
            unit_interval(name, getattr(self, name))
        if not (_is_real(self.max_grad_norm) and self.max_grad_norm > 0):
            raise UserError(f"max_grad_norm must be positive, got {self.max_grad_norm}")
        if not isinstance(self.device, str) or (
            self.device not in ("auto", "cpu", "cuda") and not self.device.startswith("cuda:")
        ):
            raise UserError(f"unknown device {self.device!r}; valid: auto, cpu, cuda, cuda:N")
        for name in (
            "double_dqn",
            "use_action_mask",
            "stop_at_threshold",
            "prioritized_replay",
            "dueling",
        ):
            if not isinstance(getattr(self, name), bool):
                raise UserError(f"{name} must be True or False, got {getattr(self, name)!r}")

    def to_json(self) -> dict[str, Any]:
        """The config as JSON (what a saved model and a checkpoint hold).

        Returns
        -------
        dict

        Examples
        --------
        >>> DQNConfig().to_json()['hidden']
        [64, 64]
        """
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_json(cls, d: Any) -> DQNConfig:
        """The config a file holds; a file of the older format, with one
        ``target_update`` (a soft rate below 1, a hard-copy period at 1 or more), reads
        as the same updates in ``tau`` and ``target_update_interval``.

        Parameters
        ----------
        d : dict
            What ``to_json`` wrote (or an older file's config).

        Returns
        -------
        DQNConfig

        Raises
        ------
        UserError
            An unknown key or a bad value.

        Examples
        --------
        >>> DQNConfig.from_json({'target_update': 500}).target_update_interval
        500
        """
        if isinstance(d, dict) and "target_update" in d:
            rest = {k: v for k, v in d.items() if k != "target_update"}
            d = {**rest, **split_target_update(d["target_update"])}
        kw = known_fields(cls, d, "DQN hyperparameters")
        return cls(**{**kw, "hidden": tuple(kw.get("hidden", (64, 64)))})

    def epsilon_at(self, step: int, total: int) -> float:
        """Linear decay from epsilon_start to epsilon_end over exploration_fraction of total.

        Parameters
        ----------
        step, total : int
            The step, of a run of ``total``.

        Returns
        -------
        float

        Examples
        --------
        >>> DQNConfig().epsilon_at(0, 1000), round(DQNConfig().epsilon_at(1000, 1000), 6)
        (1.0, 0.02)
        """
        span = max(1.0, self.exploration_fraction * total)
        return _linear(self.epsilon_start, self.epsilon_end, step, span)

    def beta_at(self, step: int, total: int) -> float:
        """Prioritized replay's importance-sampling exponent: from 0.4 at the start to
        1 at the end of the run, linearly (Schaul et al. 2016).

        Parameters
        ----------
        step, total : int
            The step, of a run of ``total``.

        Returns
        -------
        float

        Examples
        --------
        >>> DQNConfig().beta_at(0, 1000), DQNConfig().beta_at(500, 1000)
        (0.4, 0.7)
        """
        return _linear(PRIORITY_BETA, 1.0, step, max(1, total))

    def lr_at(self, step: int, total: int) -> float:
        """Linear decay from lr to lr_final over the run (constant without lr_final).

        Parameters
        ----------
        step, total : int
            The step, of a run of ``total``.

        Returns
        -------
        float

        Examples
        --------
        >>> DQNConfig(lr=1e-3, lr_final=1e-4).lr_at(500, 1000)
        0.00055
        """
        if self.lr_final is None:
            return self.lr
        return _linear(self.lr, self.lr_final, step, max(1, total))
