"""``qlearn dqn train ENV``: a Deep Q-Network run, its files and its report.

A run keeps its files in one folder (``--run-dir``, by default
runs/ENV-dqn-sSEED, as CleanRL does): metrics.csv, checkpoint.safetensors (the
whole training state, for ``--resume``), model.safetensors, TensorBoard events
when tensorboard is installed, and the learning curve with ``--plot``. torch is
loaded only when a run starts, so ``--help`` is quick.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click
import gymnasium as gym
import numpy as np

from qlearn.agents import dqn as dqn_extra
from qlearn.agents.dqn.config import DQNConfig
from qlearn.agents.dqn.logger import tensorboard_installed
from qlearn.cli.export import export_onnx
from qlearn.console import (
    SectionedCommand,
    SeedsType,
    config_from,
    config_options,
    distinct_outputs,
    force_option,
    json_option,
    option,
    plot_option,
    positive_int_option,
    print_json,
    report_fields,
    seed_option,
    writable_file,
    writable_folder,
)
from qlearn.envs.registry import make
from qlearn.evaluate import EvalReport
from qlearn.io import folder_lock
from qlearn.plots import learning_curve


@click.group()
def dqn() -> None:
    """The Deep Q-Network, for states too many to list (the dqn extra: PyTorch)."""


@dqn.command("train", cls=SectionedCommand)
@click.argument("env")
@config_options(DQNConfig, section="Agent (DQNConfig)")
@positive_int_option("--steps", section="Run", default=50_000, help="environment steps")
@positive_int_option(
    "--eval-episodes",
    section="Run",
    default=100,
    help="greedy episodes to evaluate the trained agent on",
)
@seed_option()
@option(
    "--seeds",
    type=SeedsType(),
    section="Run",
    help="train many seeds at once, as one batch (such as 0-19): a table of the seeds "
    "and a summary; each model saved in the run folder",
)
@option(
    "--run-dir",
    type=click.Path(file_okay=False),
    section="Run",
    help="the run's folder [default: runs/ENV-dqn-sSEED]",
)
@positive_int_option(
    "--checkpoint-every", section="Run", default=10_000, help="steps between checkpoints"
)
@option("--resume", is_flag=True, section="Run", help="continue from the run's checkpoint")
@option(
    "--out",
    type=click.Path(dir_okay=False),
    section="Output",
    help="save the trained agent here [default: RUN_DIR/model.safetensors]",
)
@plot_option()
@option(
    "--tensorboard/--no-tensorboard",
    default=None,
    section="Output",
    help="TensorBoard events in the run folder [default: if tensorboard is installed]",
)
@json_option()
def train(
    env: str,
    steps: int,
    eval_episodes: int,
    seed: int,
    seeds: tuple[int, ...] | None,
    run_dir: str | None,
    checkpoint_every: int,
    resume: bool,
    out: str | None,
    plot: str | None,
    tensorboard: bool | None,
    as_json: bool,
    **hyperparameters: Any,
) -> None:
    """Train a DQN on ENV (CartPole-v1, taxi, or any Gymnasium id with a Discrete
    action space), save it, and report its greedy return (and, on a model, the
    exact certificate)."""
    config = config_from(DQNConfig, hyperparameters)
    if seeds is not None:
        _refuse_with_seeds(resume=resume, out=out, plot=plot, tensorboard=tensorboard)
        _train_batch(env, config, seeds, steps, eval_episodes, run_dir, as_json)
        return
    writable_file(out, "--out", model="dqn")
    writable_file(plot, "--plot")
    distinct_outputs({"--out": out, "--plot": plot})
    gym_env, env_id = make(env)
    folder = Path(run_dir or Path("runs") / f"{env_id.replace('/', '_')}-dqn-s{seed}")
    writable_folder(folder, "--run-dir")
    with folder_lock(folder):  # a second run into the same folder is refused
        checkpoint = folder / "checkpoint.safetensors"
        if resume and not checkpoint.is_file():
            click.echo(f"No checkpoint at {checkpoint} yet: starting from the beginning", err=True)
        if tensorboard is None:
            tensorboard = tensorboard_installed()
        agent = dqn_extra.DQN(config)
        result = agent.fit(
            gym_env,
            steps=steps,
            seed=seed,
            metrics=folder / "metrics.csv",
            tensorboard=folder if tensorboard else None,
            checkpoint=checkpoint,
            checkpoint_every=checkpoint_every,
            resume=resume,
        )
        saved = Path(out) if out else folder / "model.safetensors"
        agent.save(saved)
        if plot:
            learning_curve(result, plot, title=f"DQN on {env_id}, seed {seed}")
        report = agent.evaluate(env_id, episodes=eval_episodes, seed=seed + 1)
        files = {"run_dir": folder, "saved": saved, "metrics": folder / "metrics.csv"}
        data = _run_data(env_id, result, report, {**files, "checkpoint": checkpoint})
        if plot:
            data["plot"] = plot
    if as_json:
        print_json(data)
    else:
        _print_run(data)


@dqn.command("export")
@click.argument("model", type=click.Path(dir_okay=False))
@option(
    "--onnx",
    type=click.Path(dir_okay=False),
    required=True,
    help="write the greedy network here as ONNX",
)
@force_option()
def export(model: str, onnx: str) -> None:
    """Export a trained DQN (MODEL, a .safetensors file) as ONNX: input observation,
    outputs q_values and action (the export extra: onnx)."""
    distinct_outputs({"MODEL": model, "--onnx": onnx})
    writable_file(onnx, "--onnx")
    export_onnx(dqn_extra.DQN.load(model), model, onnx)


def _run_data(
    env_id: str, result: Any, report: EvalReport, files: dict[str, Path]
) -> dict[str, Any]:
    """What ``qlearn dqn train`` reports, as its --json prints it."""
    return {
        "env": env_id,
        "algo": "dqn",
        "steps": result.steps,
        "episodes": result.episodes,
        "train_seconds": result.seconds,
        "steps_per_second": result.steps_per_second,
        "final_returns": [float(x) for x in result.returns[-10:]],
        "selection": {  # greedy evaluation during training, apart from the steps above
            "evaluations": len(result.eval_steps),
            "episodes": result.eval_episodes,
            "env_steps": result.eval_env_steps,
            "best_step": result.best_step,
            "reached_threshold": result.reached_threshold,
        },
        **report_fields(report),
        **{k: str(v) for k, v in files.items()},
    }


def _print_run(data: dict[str, Any]) -> None:
    ev = data["eval"]
    click.echo(
        f"Training finished: {data['env']}, dqn, {data['steps']:,} steps, {data['episodes']:,} "
        f"episodes in {data['train_seconds']:.1f} s ({data['steps_per_second']:,.0f} steps/s)"
    )
    click.echo(
        f"Greedy policy, {ev['episodes']} episodes: mean return {ev['mean_return']:.2f} "
        f"(std {ev['std_return']:.2f}), {ev['mean_steps']:.1f} steps"
    )
    sel = data["selection"]
    if sel["evaluations"]:
        reached = sel["reached_threshold"]
        stop = ", stopped: the env's reward threshold was reached" if reached else ""
        click.echo(
            f"Kept the weights of step {sel['best_step']:,}, the best of {sel['evaluations']} "
            f"greedy evaluations during training ({sel['episodes']:,} episodes, "
            f"{sel['env_steps']:,} env steps, not counted above){stop}"
        )
    if "policy_agreement" in data:
        click.echo(
            f"Exact: optimal action in {data['policy_agreement']:.2%} of reachable states, "
            f"optimality gap {data['optimality_gap']:.4g}"
        )
    click.echo(
        f"Run folder {data['run_dir']}: metrics.csv, checkpoint.safetensors; model saved to "
        f"{data['saved']}"
    )


def _refuse_with_seeds(**given: Any) -> None:
    """The options of one run that a batch does not take, given with ``--seeds``."""
    ctx = click.get_current_context()
    named = [f"--{k}" for k, v in given.items() if v]
    for name in ("checkpoint_every", "seed"):  # given on the command line, not defaults
        if ctx.get_parameter_source(name) != click.core.ParameterSource.DEFAULT:
            named.insert(0, "--" + name.replace("_", "-"))
    if named:
        raise click.UsageError(
            f"{', '.join(named)} with --seeds: a batch takes --steps, --eval-episodes, "
            "--run-dir, --json and the agent's options"
        )


def _train_batch(
    env: str,
    config: DQNConfig,
    seeds: tuple[int, ...],
    steps: int,
    eval_episodes: int,
    run_dir: str | None,
    as_json: bool,
) -> None:
    """``--seeds``: one batch of seeds, each model saved, each seed's greedy episodes."""
    env_id, env_kwargs = dqn_extra.vector_source(env)
    threshold = gym.spec(env_id).reward_threshold
    label = f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else f"{seeds[0]}"
    folder = Path(run_dir or Path("runs") / f"{env_id.replace('/', '_')}-dqn-seeds{label}")
    writable_folder(folder, "--run-dir")
    with folder_lock(folder):
        agents, results = dqn_extra.DQN(config).fit_many(env_id, seeds=seeds, steps=steps)
        returns = dqn_extra.evaluate_batch(
            agents, env_id, env_kwargs, episodes=eval_episodes, seed=seeds[0] + 1
        )
        runs = []
        for agent, result, G in zip(agents, results, returns, strict=True):
            saved = folder / f"model-s{result.seed}.safetensors"
            agent.save(saved)
            mean = float(G.mean())
            runs.append({
                "seed": result.seed, "solved": None if threshold is None else mean >= threshold,
                "final_mean_return": mean, "steps": result.steps, "episodes": result.episodes,
                "reached_threshold": result.reached_threshold, "best_step": result.best_step,
                "saved": str(saved),
            })  # fmt: skip
    finals = np.array([r["final_mean_return"] for r in runs])
    data = {
        "env": env_id, "algo": "dqn", "seeds": list(seeds), "steps": steps,
        "eval_episodes": eval_episodes, "threshold": threshold,
        "train_seconds": max(r.seconds for r in results), "run_dir": str(folder), "runs": runs,
        "summary": {
            "seeds": len(runs),
            "solved": None if threshold is None else sum(bool(r["solved"]) for r in runs),
            "median": float(np.median(finals)), "min": float(finals.min()),
            "mean_steps": float(np.mean([r["steps"] for r in runs])),
        },
    }  # fmt: skip
    if as_json:
        print_json(data)
    else:
        _print_batch(data)


def _print_batch(data: dict[str, Any]) -> None:
    click.echo(f"{'seed':>6}  {'solved':>6}  {'final mean return':>17}  {'steps':>8}")
    for r in data["runs"]:
        solved = "-" if r["solved"] is None else ("yes" if r["solved"] else "no")
        click.echo(
            f"{r['seed']:>6}  {solved:>6}  {r['final_mean_return']:>17.1f}  {r['steps']:>8,}"
        )
    s, n = data["summary"], len(data["runs"])
    solved = (
        f"solved {s['solved']} of {n} (mean return >= {data['threshold']:g} over "
        f"{data['eval_episodes']} greedy episodes); "
        if s["solved"] is not None
        else ""
    )
    click.echo(
        f"{data['env']}, {n} seeds in one batch, {data['train_seconds']:.1f} s: {solved}"
        f"final mean return median {s['median']:.1f}, min {s['min']:.1f}; "
        f"{s['mean_steps']:,.0f} steps a seed on average"
    )
    click.echo(f"Run folder {data['run_dir']}: model-sSEED.safetensors for each seed")
