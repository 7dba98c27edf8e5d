"""``qlearn eval MODEL``: a saved agent (tabular or linear .npz, DQN .safetensors) on
its env."""

from __future__ import annotations

from typing import Any

import click

from qlearn.agents import dqn as dqn_extra
from qlearn.agents.linear import LinearAgent
from qlearn.agents.tabular import TabularAgent
from qlearn.console import (
    json_option,
    positive_int_option,
    print_json,
    seed_option,
    success_text,
)
from qlearn.envs.adapters import as_problem
from qlearn.errors import UserError
from qlearn.io import load_npz


@click.command("eval")
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--env", "env_name", help="evaluate on this env instead of the one it was trained on")
@positive_int_option("--episodes", section="Options", default=100, help="evaluation episodes")
@seed_option(section="Options")
@json_option(section="Options")
def eval_(model: str, env_name: str | None, episodes: int, seed: int, as_json: bool) -> None:
    """Evaluate a saved agent (MODEL, written by `qlearn train --out` or
    `qlearn dqn train`: a tabular or linear .npz, or a DQN .safetensors)."""
    agent = load_agent(model)
    name = env_name or agent.env_id
    if not name:
        raise UserError(f"{model} does not say which env it was trained on: give --env")
    problem = as_problem(name, **({} if env_name else agent.env_kwargs))
    report = agent.evaluate(problem, episodes=episodes, seed=seed)
    if as_json:
        print_json({"model": model, "env": name, "algo": agent.algorithm, **report.to_dict()})
        return
    click.echo(f"{model}: {agent!r} on {name}")
    click.echo(
        f"{episodes} episodes: mean return {report.mean_return:.2f} (std {report.std_return:.2f}), "
        f"{report.mean_steps:.2f} steps, {report.mean_penalties:.2f} penalties, "
        f"{success_text(report.success_rate)}truncated {report.truncation_rate:.0%}"
    )
    opt = report.optimality
    if opt is not None:
        click.echo(
            f"Exact: optimality gap {opt.gap:.4g}, mean steps {opt.policy_mean_steps:.2f} "
            f"(optimum {opt.optimal_mean_steps:.2f}), optimal action in {opt.agreement:.2%} of "
            f"{opt.states_checked} states"
        )


def load_agent(model: str) -> Any:
    """The agent a file holds, by its kind: DQN weights, a linear learner, a table."""
    if model.endswith(".safetensors"):
        return dqn_extra.DQN.load(model)
    _, meta = load_npz(model)
    return LinearAgent.load(model) if meta.get("kind") == "linear" else TabularAgent.load(model)
