"""Keeping the best network a run passed through, judged by greedy play on its own seeds.

A DQN's greedy return swings from one evaluation to the next (on CartPole, 500 at
one step and 150 a few thousand steps later), so the network a run happens to end
with is a draw from those swings. Every ``select_every`` steps, and once at the end,
the greedy policy plays ``select_episodes`` episodes on a second copy of the env,
reset from seeds of its own (the same episodes each time, so evaluations compare
like with like, and none of the training streams is touched); the weights with the
highest mean return are kept and are what ``fit`` leaves in the agent (Stable-
Baselines3's EvalCallback with ``best_model``, rl-zoo's practice). Among equal
means the later one wins: it has trained longer on the same evidence.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from qlearn.evaluate import evaluate_live


def selection_seed(run_seed: int) -> int:
    """The seed the evaluation episodes of a run are reset from: derived from the run's
    seed, apart from its environment and agent streams.

    Examples
    --------
    >>> selection_seed(0) == selection_seed(0) != selection_seed(1)
    True
    """
    return int(np.random.SeedSequence([run_seed, 3]).generate_state(1, np.uint32)[0])


class BestWeights:
    """Periodic greedy evaluation of a run, and the best weights it has seen."""

    def __init__(
        self, env: Any, *, episodes: int, seed: int, threshold: float | None = None
    ) -> None:
        self.env, self.episodes, self.seed = env, episodes, seed
        # Reached when every episode of one evaluation returns at least this much
        # (the env spec's reward_threshold): then training stops (``reached``).
        self.threshold = threshold
        self.reached = False
        self.steps: list[int] = []  # the training step of each evaluation
        self.returns: list[float] = []  # its mean greedy return
        self.episodes_played = 0
        self.env_steps = 0  # steps the evaluation episodes took, apart from training's
        self.best_return = -np.inf
        self.best_step = -1
        self.best_state: dict[str, torch.Tensor] | None = None

    def evaluate(self, agent: Any, step: int) -> float:
        """Play the greedy policy now; keep the weights if they are the best so far."""
        report = evaluate_live(
            lambda obs, info: agent.act(obs, info.get("action_mask")),
            self.env,
            episodes=self.episodes,
            seed=self.seed,
        )
        mean = float(report.mean_return)
        self.steps.append(step)
        self.returns.append(mean)
        self.episodes_played += self.episodes
        self.env_steps += round(report.mean_steps * report.episodes)
        if mean >= self.best_return:
            self.best_return, self.best_step = mean, step
            self.best_state = {k: v.detach().clone() for k, v in agent.online.state_dict().items()}
        assert report.returns is not None
        if self.threshold is not None and float(report.returns.min()) >= self.threshold:
            self.reached = True
        return mean

    def restore(self, agent: Any) -> None:
        """Put the best weights into the agent's network (nothing if none was kept)."""
        if self.best_state is not None:
            agent.online.load_state_dict(self.best_state)

    # ------------------------------------------------------------ checkpoint
    def arrays(self) -> dict[str, NDArray[Any]]:
        out: dict[str, NDArray[Any]] = {
            "selection.steps": np.asarray(self.steps, np.int64),
            "selection.returns": np.asarray(self.returns, np.float64),
        }
        if self.best_state is not None:
            out |= {f"best.{k}": v.cpu().numpy() for k, v in self.best_state.items()}
        return out

    def meta(self) -> dict[str, Any]:
        return {
            "episodes_played": self.episodes_played,
            "env_steps": self.env_steps,
            "best_return": None if self.best_state is None else self.best_return,
            "best_step": self.best_step,
            "reached": self.reached,
        }

    def restore_state(self, arrays: dict[str, Any], meta: dict[str, Any]) -> None:
        self.steps = [int(x) for x in arrays["selection.steps"]]
        self.returns = [float(x) for x in arrays["selection.returns"]]
        self.episodes_played = int(meta["episodes_played"])
        self.env_steps = int(meta["env_steps"])
        self.best_step = int(meta["best_step"])
        self.reached = bool(meta["reached"])
        best = {k[len("best.") :]: v for k, v in arrays.items() if k.startswith("best.")}
        if meta["best_return"] is None or not best:
            self.best_return, self.best_state = -np.inf, None
        else:
            self.best_return = float(meta["best_return"])
            self.best_state = {k: torch.from_numpy(np.array(v)) for k, v in best.items()}
