"""The whole state of a DQN run in one .safetensors file, so a crash loses little.

Taken at an episode's end (nothing is pending in the n-step window, the env is
about to restart), it holds the networks, Adam's moments, the replay buffer, the
curves and evaluations so far, the blocks of draws not yet used, the agent's and
the replay's random streams and the env's, so a resumed run gives the same numbers
as one never stopped.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from qlearn.agents.dqn.config import DQNConfig
from qlearn.errors import ModelFileError, UserError
from qlearn.io import load_safetensors, save_safetensors

CURVES = ("returns", "lengths", "end_steps", "losses")


def save_checkpoint(path: str | os.PathLike[str], run: Any) -> None:
    """Write the whole state of a run of one seed (``training.Training``), atomically.

    Taken after a step that ended an episode, where the env has just restarted: the
    env's stream is kept as it was before that restart (``OneEnv.pre_reset``), so a
    resume restarts the same episode.
    """
    learner, buffer, sel = run.learner, run.buffer, run.selection
    arrays = dict(learner.state_arrays())
    if sel is not None:
        arrays.update(sel.arrays())
    arrays.update({f"buffer.{k}": v for k, v in buffer.arrays().items()})
    arrays.update({f"curve.{k}": np.asarray(run.curves[0][k], np.float64) for k in CURVES})
    arrays.update(draws=run.draws, uniforms=run.uniforms)
    if run.mask_table is not None:
        arrays["mask_table"] = run.mask_table[0].astype(np.uint8)
    env_rng = getattr(run.env.env.unwrapped, "np_random", None)
    env_state = run.env.pre_reset if run.ended else None
    if env_state is None and env_rng is not None:
        env_state = env_rng.bit_generator.state
    agent = run.agents[0]
    meta = {
        "kind": "dqn-checkpoint",
        "config": agent.config.to_json(),
        "env_id": agent.env_id,
        "step": run.step,
        "elapsed": time.perf_counter() - run.t0,
        "gradient_steps": learner.gradient_steps,
        "samples": run.samples,
        # the next episode's losses so far: the step that ended one trained after it
        "loss_sum": float(run.loss_sum[0]),
        "loss_count": int(run.loss_count[0]),
        "agent_rng": run.rs[0].agent_rng.bit_generator.state,
        "replay_rng": run.replay_rngs[0].bit_generator.state,
        "env_rng": env_state,
        "selection": sel.meta() if sel is not None else None,
    }
    save_safetensors(path, arrays, meta)


def load_checkpoint(path: str | os.PathLike[str], run: Any) -> float:
    """Restore a run of one seed in place, its env restarted as it was at the save;
    returns the seconds it had run."""
    agent, learner, buffer, sel = run.agents[0], run.learner, run.buffer, run.selection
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
        prefix = "buffer."
        buffer.restore({k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)})
        buffer.window_len[:] = 0  # a window of an unfinished episode is not carried on
        run.draws[...] = arrays["draws"]
        run.uniforms[...] = arrays["uniforms"]
        run.samples = int(meta["samples"])
        run.loss_sum[0], run.loss_count[0] = float(meta["loss_sum"]), int(meta["loss_count"])
        run.rs[0].agent_rng.bit_generator.state = meta["agent_rng"]
        run.replay_rngs[0].bit_generator.state = meta["replay_rng"]
        if meta.get("env_rng") is not None:
            run.env.env.unwrapped.np_random.bit_generator.state = meta["env_rng"]
        if "mask_table" in arrays and run.mask_table is not None:
            run.mask_table[0] = arrays["mask_table"].astype(bool)
        if sel is not None and meta.get("selection") is not None:
            sel.restore_state(arrays, meta["selection"])
        run.curves[0] = {k: arrays[f"curve.{k}"].tolist() for k in CURVES}
        run.step = int(meta["step"])
        elapsed = float(meta["elapsed"])
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise ModelFileError(f"{path}: corrupt qlearn checkpoint ({e})") from None
    run.obs, info = run.env.reset()
    run.mask = run.allowed_in(info)
    return elapsed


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
