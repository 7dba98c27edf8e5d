"""The whole state of a DQN run in one .safetensors file, so a crash loses little.

Taken at an episode's end (nothing is pending in the n-step window, the env is
about to restart), it holds the networks, Adam's moments, the replay buffer, the
curves and evaluations so far, the blocks of draws not yet used, the agent's and
the replay's random streams and the env's, so a resumed run gives the same numbers
as one never stopped.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from qlearn.agents.dqn.config import DQNConfig
from qlearn.errors import ModelFileError, UserError
from qlearn.io import load_safetensors, save_safetensors


def save_checkpoint(path: str | os.PathLike[str], run: Any) -> None:
    """Write the whole state of a run of one seed (``training.Training.state``) with
    what the file says of itself, atomically."""
    arrays, state = run.state()
    agent = run.agents[0]
    meta = {"kind": "dqn-checkpoint", "config": agent.config.to_json(),
            "env_id": agent.env_id, **state}  # fmt: skip
    save_safetensors(path, arrays, meta)


def load_checkpoint(path: str | os.PathLike[str], run: Any) -> float:
    """Restore a run of one seed in place from ``path`` (``training.Training.restore``),
    after checking that it is a checkpoint of this run's hyperparameters, env and
    tensors; returns the seconds the run had taken."""
    agent = run.agents[0]
    arrays, meta = load_safetensors(path, kind="dqn-checkpoint")
    if _config_of(path, meta) != agent.config.to_json():
        raise ModelFileError(f"{path}: the checkpoint was written with other hyperparameters")
    if meta.get("env_id") != agent.env_id:
        raise ModelFileError(
            f"{path}: the checkpoint is of {meta.get('env_id')}, not {agent.env_id}"
        )
    missing = [k for k in (*run.learner.state_arrays(), "draws") if k not in arrays]
    if missing:  # the single-seed loop's checkpoints, before the one loop, held others
        raise ModelFileError(
            f"{path}: a checkpoint of another layout ({missing[0]} missing): written by "
            "an older qlearn or another kind of run, it cannot resume this one; start "
            "the run again without resume"
        )
    _check_tensors(path, arrays, run.learner)
    try:
        return float(run.restore(arrays, meta))
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise ModelFileError(f"{path}: corrupt qlearn checkpoint ({e})") from None


def _check_tensors(path: str | os.PathLike[str], arrays: dict[str, Any], learner: Any) -> None:
    """Every network and Adam tensor of the checkpoint has the run's dtype and shape
    (torch's ``load_state_dict`` would cast an int32 weight in silently): a
    ModelFileError naming the first that does not."""
    want = {k: (v.dtype, v.shape) for k, v in learner.state_arrays().items()}
    for i, p in enumerate(learner.online.parameters()):
        for moment in ("exp_avg", "exp_avg_sq"):
            want[f"adam.{i}.{moment}"] = (np.dtype(np.float32), tuple(p.shape))
    for key, (dtype, shape) in want.items():
        if key in arrays:
            got = np.asarray(arrays[key])
            if got.dtype != dtype or tuple(got.shape) != tuple(shape):
                raise ModelFileError(
                    f"{path}: corrupt qlearn checkpoint ({key} is {got.dtype} "
                    f"{tuple(got.shape)}, the run's is {dtype} {tuple(shape)})"
                )


def _config_of(path: str | os.PathLike[str], meta: dict[str, Any]) -> dict[str, Any]:
    """The checkpoint's hyperparameters in today's names (an older file's
    ``target_update`` as ``tau`` and ``target_update_interval``)."""
    try:
        return DQNConfig.from_json(meta.get("config")).to_json()
    except UserError as e:
        raise ModelFileError(f"{path}: corrupt checkpoint ({e})") from None
