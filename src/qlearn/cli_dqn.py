"""`qlearn train ENV --algo dqn`: the DQN run, its files and its report.

A run keeps its files in one folder (``--run-dir``, by default
runs/ENV-dqn-sSEED, as CleanRL does): metrics.csv, checkpoint.safetensors (the
whole training state, for ``--resume``), model.safetensors, TensorBoard events
when tensorboard is installed, and the learning curve with ``--plot``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import click

from qlearn.agents.dqn.config import DQNConfig

_SKIP = {"gamma"}  # shared with the tabular agents' option of the same name


def _option_for(f: dataclasses.Field[Any]) -> Any:
    name = "--" + f.name.replace("_", "-")
    help_text = f"DQN: {f.metadata['help']} [default: {f.default}]"
    if f.type in ("bool", bool):
        return click.option(f"{name}/--no-{name[2:]}", f.name, default=None, help=help_text)
    if f.name == "hidden":
        return click.option(name, f.name, default=None, metavar="N,N,...", help=help_text)
    kind = {"int": int, "float": float, "str": str}.get(str(f.type), float)
    if f.name == "lr_final":
        kind = float
    return click.option(name, f.name, type=kind, default=None, help=help_text)


def dqn_options(command: Any) -> Any:
    """Add one option per DQNConfig field: its docs are the help (CleanRL's way)."""
    for f in reversed(dataclasses.fields(DQNConfig)):
        if f.name not in _SKIP:
            command = _option_for(f)(command)
    run = [
        click.option("--steps", type=click.IntRange(min=1), default=None,
                     help="DQN: environment steps [default: 50000]"),
        click.option("--run-dir", type=click.Path(file_okay=False),
                     help="DQN: the run's folder [default: runs/ENV-dqn-sSEED]"),
        click.option("--checkpoint-every", type=click.IntRange(min=1), default=10_000,
                     show_default=True, help="DQN: steps between checkpoints"),
        click.option("--resume", is_flag=True, help="DQN: continue from the run's checkpoint"),
        click.option("--plot", type=click.Path(dir_okay=False),
                     help="write the learning curve to this PNG"),
        click.option("--tensorboard/--no-tensorboard", default=None,
                     help="DQN: TensorBoard events in the run folder [default: if installed]"),
    ]  # fmt: skip
    for opt in reversed(run):
        command = opt(command)
    return command


def dqn_config(params: dict[str, Any], gamma: float | None) -> DQNConfig:
    """The DQNConfig of the options that were given (the rest keep their defaults)."""
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(DQNConfig):
        v = params.get(f.name)
        if v is None:
            continue
        if f.name == "hidden":
            try:
                v = tuple(int(x) for x in str(v).split(",") if x.strip())
            except ValueError:
                raise click.BadParameter(
                    f"{v!r}: give sizes like 64,64", param_hint="--hidden"
                ) from None
        kw[f.name] = v
    if gamma is not None:
        kw["gamma"] = gamma
    return DQNConfig(**kw)


def train_dqn(env_name: str, config: DQNConfig, params: dict[str, Any]) -> dict[str, Any]:
    """Train, save, evaluate; return the report (the caller prints it)."""
    from qlearn.agents.dqn import DQN
    from qlearn.envs.registry import make

    env, env_id = make(env_name)
    seed = params["seed"]
    run_dir = Path(params["run_dir"] or Path("runs") / f"{env_id.replace('/', '_')}-dqn-s{seed}")
    run_dir.mkdir(parents=True, exist_ok=True)
    checkpoint = run_dir / "checkpoint.safetensors"
    if params["resume"] and not checkpoint.is_file():
        click.echo(f"No checkpoint at {checkpoint} yet: starting from the beginning", err=True)
    tensorboard = params["tensorboard"]
    if tensorboard is None:
        try:
            import tensorboard as _  # noqa: F401

            tensorboard = True
        except ImportError:
            tensorboard = False
    agent = DQN(config)
    steps = params["steps"] or 50_000
    result = agent.fit(env, steps=steps, seed=seed, metrics=run_dir / "metrics.csv",
                       tensorboard=run_dir if tensorboard else None, checkpoint=checkpoint,
                       checkpoint_every=params["checkpoint_every"],
                       resume=params["resume"])  # fmt: skip
    out = Path(params["out"]) if params["out"] else run_dir / "model.safetensors"
    agent.save(out)
    if params["plot"]:
        from qlearn.plots import learning_curve

        learning_curve(result, params["plot"], title=f"DQN on {env_id}, seed {seed}")
    report = agent.evaluate(env_id, episodes=params["eval_episodes"], seed=seed + 1)
    data: dict[str, Any] = {
        "env": env_id, "algo": "dqn", "steps": result.steps, "episodes": result.episodes,
        "train_seconds": result.seconds, "steps_per_second": result.steps_per_second,
        "final_returns": [float(x) for x in result.returns[-10:]],
        "eval": report.to_dict(), "run_dir": str(run_dir), "saved": str(out),
        "metrics": str(run_dir / "metrics.csv"), "checkpoint": str(checkpoint),
    }  # fmt: skip
    opt = report.optimality
    if opt is not None:
        data["policy_agreement"] = opt.agreement
        data["optimality_gap"] = opt.gap
    data["eval"].pop("optimality", None)
    if params["plot"]:
        data["plot"] = params["plot"]
    return data


def print_dqn(data: dict[str, Any]) -> None:
    ev = data["eval"]
    click.echo(f"Training finished: {data['env']}, dqn, {data['steps']:,} steps, "
               f"{data['episodes']:,} episodes in {data['train_seconds']:.1f} s "
               f"({data['steps_per_second']:,.0f} steps/s)")  # fmt: skip
    click.echo(f"Greedy policy, {ev['episodes']} episodes: mean return {ev['mean_return']:.2f} "
               f"(std {ev['std_return']:.2f}), {ev['mean_steps']:.1f} steps")  # fmt: skip
    if "policy_agreement" in data:
        click.echo(f"Exact: optimal action in {data['policy_agreement']:.2%} of reachable "
                   f"states, optimality gap {data['optimality_gap']:.4g}")  # fmt: skip
    click.echo(f"Run folder {data['run_dir']}: metrics.csv, checkpoint.safetensors; "
               f"model saved to {data['saved']}")  # fmt: skip
