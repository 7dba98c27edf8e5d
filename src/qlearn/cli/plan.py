"""``qlearn plan ENV``: the exact optimum from the model (value, policy or modified
policy iteration)."""

from __future__ import annotations

import dataclasses
import time

import click
import numpy as np

from qlearn.agents.config import TabularConfig
from qlearn.console import json_option, option, print_json, tol_option
from qlearn.envs.adapters import from_gymnasium
from qlearn.envs.registry import recommended_gamma
from qlearn.planning import METHODS, evaluate_policy, load_kernels, solve

NAMES = {
    "vi": "value iteration",
    "pi": "policy iteration",
    "mpi": "modified policy iteration",
}
_GAMMA = next(f for f in dataclasses.fields(TabularConfig) if f.name == "gamma")


@click.command()
@click.argument("env")
@option(
    "--gamma",
    type=float,
    default=None,
    show_default=f"the env's, else {_GAMMA.default}",
    help=_GAMMA.metadata["help"] + " (as qlearn train: the env's recommended discount)",
)
@option(
    "--method",
    type=click.Choice(METHODS),
    default="vi",
    show_default=True,
    help="vi: value iteration, pi: policy iteration, mpi: modified policy iteration",
)
@tol_option("vi and mpi stop when V is this close to V* (relative to max |V|)")
@json_option(section="Options")
def plan(env: str, gamma: float | None, method: str, tol: float, as_json: bool) -> None:
    """Solve ENV exactly from its model (value, policy or modified policy iteration)."""
    mdp = from_gymnasium(env)
    if gamma is None:
        known = recommended_gamma(mdp.env_id)
        gamma = TabularConfig().gamma if known is None else known
    options = {} if method == "pi" else {"tol": tol}
    load_kernels(mdp.n_outcomes)  # time the solve alone
    t0 = time.perf_counter()
    result = solve(mdp, gamma, method=method, **options)
    seconds = time.perf_counter() - t0
    exact = evaluate_policy(mdp, result.policy)
    data = {
        "env": mdp.env_id,
        "method": method,
        "gamma": gamma,
        "iterations": result.iterations,
        "bound": None if np.isnan(result.bound) else result.bound,
        "seconds": seconds,
        "states": mdp.n_states,
        "actions": mdp.n_actions,
        "mean_return": exact.expected_return,
        "mean_steps": exact.expected_length,
        "start_value": float(mdp.initial @ result.V),
        "policy": result.policy.tolist(),
    }
    if as_json:
        print_json(data)
        return
    bound = "" if np.isnan(result.bound) else f"; V within {result.bound:.1e} of V*"
    click.echo(
        f"{NAMES[method]} on {mdp.env_id} ({mdp.n_states} states, {mdp.n_actions} actions), "
        f"gamma {gamma}: {result.iterations} iterations in {seconds * 1000:.1f} ms{bound}"
    )
    click.echo(
        f"Optimal policy: expected return {exact.expected_return:.4f}, expected episode "
        f"length {exact.expected_length:.4f} steps"
    )
