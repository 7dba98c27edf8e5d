"""Keeping the best network each seed of a run passed through, judged by greedy play on
its own seeds.

A DQN's greedy return swings from one evaluation to the next (on CartPole, 500 at
one step and 150 a few thousand steps later), so the network a run happens to end
with is a draw from those swings. Every ``select_every`` steps, and once at the end,
the greedy policy plays ``select_episodes`` episodes on copies of the env of its own,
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

from qlearn.agents.dqn.vector import play_greedy


def selection_seed(run_seed: int) -> int:
    """The seed the evaluation episodes of a run are reset from: derived from the run's
    seed, apart from its environment and agent streams.

    Examples
    --------
    >>> selection_seed(0) == selection_seed(0) != selection_seed(1)
    True
    """
    return int(np.random.SeedSequence([run_seed, 3]).generate_state(1, np.uint32)[0])


class Selection:
    """Each seed's periodic greedy evaluation and the best weights it has seen: its
    ``E`` episodes all played at once on one vector env of N x E copies, copy (i, k)
    reset from seed k of seed i's own (``selection_seed``), the same episodes each
    time.

    Parameters
    ----------
    make_env : callable
        ``make_env(k)``: a vector env of k copies (``vector.vector_env``'s).
    run_seeds : sequence of int
        The runs' seeds, one a seed of the batch.
    episodes : int
        Episodes an evaluation, E.
    threshold : float or None
        A seed stops where every episode of one evaluation returns at least this
        (the env spec's reward_threshold).

    Examples
    --------
    >>> from qlearn.agents.dqn.vector import vector_env
    >>> sel = Selection(lambda k: vector_env("CartPole-v1", {}, k), [0, 1], 2, None)
    >>> left = lambda obs, mask: np.zeros(obs.shape[:2], np.int64)
    >>> sel.evaluate(np.array([0, 1]), 100, left, None), len(sel.returns[1])
    ([], 1)
    """

    def __init__(
        self,
        make_env: Any,
        run_seeds: Any,
        episodes: int,
        threshold: float | None,
    ) -> None:
        n = self.n = len(run_seeds)
        self.env, self.episodes_each, self.threshold = make_env(n * episodes), episodes, threshold
        self.seeds = [
            int(np.random.SeedSequence([selection_seed(s), k]).generate_state(1)[0])
            for s in run_seeds
            for k in range(episodes)
        ]
        self.steps: list[list[int]] = [[] for _ in range(n)]  # each evaluation's step
        self.returns: list[list[float]] = [[] for _ in range(n)]  # its mean greedy return
        self.episodes = np.zeros(n, np.int64)  # evaluation episodes played
        self.env_steps = np.zeros(n, np.int64)  # the steps they took, apart from training's
        self.best_return, self.best_step = np.full(n, -np.inf), np.full(n, -1)
        self.best: list[dict[str, torch.Tensor] | None] = [None] * n
        self.reached = np.zeros(n, bool)

    def evaluate(self, rows: NDArray[np.int64], step: int, greedy: Any, online: Any) -> list[int]:
        """Play the seeds at ``rows`` (the stacks' order) with ``greedy(obs, mask)``;
        keep each one's weights (``online.state_of``) where its mean is its best so far
        (among equal means the later); returns the stacks' positions that reached the
        threshold."""
        G, T = play_greedy(self.env, self.seeds, rows, self.n, greedy)
        stopping = []
        for j, i in enumerate(rows):
            mean = float(G[j].mean())
            self.steps[i].append(step)
            self.returns[i].append(mean)
            self.episodes[i] += G.shape[1]
            self.env_steps[i] += int(T[j].sum())
            if mean >= self.best_return[i]:
                self.best_return[i], self.best_step[i] = mean, step
                self.best[i] = online.state_of(j) if online is not None else None
            if self.threshold is not None and float(G[j].min()) >= self.threshold:
                self.reached[i] = True
                stopping.append(j)
        return stopping

    def close(self) -> None:
        """The evaluation env closed."""
        self.env.close()

    # ------------------------------------------------------------ checkpoint
    def arrays(self) -> dict[str, NDArray[Any]]:
        """Seed 0's evaluations and best weights, for a checkpoint of one seed's run."""
        out: dict[str, NDArray[Any]] = {
            "selection.steps": np.asarray(self.steps[0], np.int64),
            "selection.returns": np.asarray(self.returns[0], np.float64),
        }
        if self.best[0] is not None:
            out |= {f"best.{k}": v.cpu().numpy() for k, v in self.best[0].items()}
        return out

    def meta(self) -> dict[str, Any]:
        """Seed 0's counts and best, for a checkpoint."""
        return {
            "episodes_played": int(self.episodes[0]),
            "env_steps": int(self.env_steps[0]),
            "best_return": None if self.best[0] is None else float(self.best_return[0]),
            "best_step": int(self.best_step[0]),
            "reached": bool(self.reached[0]),
        }

    def restore_state(self, arrays: dict[str, Any], meta: dict[str, Any]) -> None:
        """What ``arrays`` and ``meta`` wrote, back into seed 0."""
        self.steps[0] = [int(x) for x in arrays["selection.steps"]]
        self.returns[0] = [float(x) for x in arrays["selection.returns"]]
        self.episodes[0] = int(meta["episodes_played"])
        self.env_steps[0] = int(meta["env_steps"])
        self.best_step[0] = int(meta["best_step"])
        self.reached[0] = bool(meta["reached"])
        best = {k[len("best.") :]: v for k, v in arrays.items() if k.startswith("best.")}
        if meta["best_return"] is None or not best:
            self.best_return[0], self.best[0] = -np.inf, None
        else:
            self.best_return[0] = float(meta["best_return"])
            self.best[0] = {k: torch.from_numpy(np.array(v)) for k, v in best.items()}
