"""The whole state of a DQN run in one .safetensors file, so a crash loses little.

Taken at an episode's end (nothing is pending in the n-step window, the env is
about to reset), it holds the networks, Adam's moments, the replay buffer, the
curves so far, the agent's random stream and the env's, so a resumed run gives
the same numbers as one never stopped.
"""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np

from qlearn.agents.dqn.config import DQNConfig
from qlearn.errors import ModelFileError, UserError
from qlearn.io import load_safetensors, save_safetensors

CURVES = ("returns", "lengths", "end_steps", "losses")


class RunParts(NamedTuple):
    """What a checkpoint saves and restores: the agent (its config and mask table),
    the learner (networks and Adam), the replay buffer, the agent's stream, the env,
    and the evaluations so far with the best weights (``selection.BestWeights``)."""

    agent: Any
    learner: Any
    buffer: Any
    rng: np.random.Generator
    env: Any
    best: Any = None


def save_checkpoint(
    path: str | os.PathLike[str],
    parts: RunParts,
    step: int,
    elapsed: float,
    curves: dict[str, list[float]],
) -> None:
    """Write the whole state of a run at an episode's end, atomically."""
    agent, learner, buffer, rng, env, best = parts
    arrays = dict(learner.state_arrays())
    if best is not None:
        arrays.update(best.arrays())
    arrays.update({f"buffer.{k}": v for k, v in buffer.arrays().items()})
    arrays.update({f"curve.{k}": np.asarray(curves[k], np.float64) for k in CURVES})
    if agent.mask_table is not None:
        arrays["mask_table"] = agent.mask_table.astype(np.uint8)
    env_rng = getattr(env.unwrapped, "np_random", None)
    meta = {
        "kind": "dqn-checkpoint",
        "config": agent.config.to_json(),
        "env_id": agent.env_id,
        "step": step,
        "elapsed": elapsed,
        "buffer_pos": buffer.pos,
        "gradient_steps": learner.gradient_steps,
        "agent_rng": rng.bit_generator.state,
        "env_rng": env_rng.bit_generator.state if env_rng is not None else None,
        "selection": best.meta() if best is not None else None,
    }
    save_safetensors(path, arrays, meta)


def load_checkpoint(
    path: str | os.PathLike[str], parts: RunParts
) -> tuple[int, float, dict[str, list[float]]]:
    """Restore a run in place; returns (step, elapsed seconds, curves)."""
    agent, learner, buffer, rng, env, best = parts
    arrays, meta = load_safetensors(path, kind="dqn-checkpoint")
    if _config_of(path, meta) != agent.config.to_json():
        raise ModelFileError(f"{path}: the checkpoint was written with other hyperparameters")
    if meta.get("env_id") != agent.env_id:
        raise ModelFileError(
            f"{path}: the checkpoint is of {meta.get('env_id')}, not {agent.env_id}"
        )
    _check_tensors(path, arrays, learner)
    try:
        learner.load_state_arrays(arrays, gradient_steps=int(meta["gradient_steps"]))
        buffer.restore(
            {k[len("buffer.") :]: v for k, v in arrays.items() if k.startswith("buffer.")},
            int(meta["buffer_pos"]),
        )
        rng.bit_generator.state = meta["agent_rng"]
        if meta.get("env_rng") is not None:
            env.unwrapped.np_random.bit_generator.state = meta["env_rng"]
        if "mask_table" in arrays:
            agent.adopt(agent.online, agent.spec, mask_table=arrays["mask_table"].astype(bool))
        if best is not None and meta.get("selection") is not None:
            best.restore_state(arrays, meta["selection"])
        curves = {k: arrays[f"curve.{k}"].tolist() for k in CURVES}
        return int(meta["step"]), float(meta["elapsed"]), curves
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
