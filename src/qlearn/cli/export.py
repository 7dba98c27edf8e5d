"""``qlearn export MODEL``: a saved agent in a form other programs read, a Q-table as
JSON, a DQN's greedy network as ONNX (also ``qlearn dqn export``)."""

from __future__ import annotations

import json
from typing import Any

import click

from qlearn.agents.tabular import TabularAgent
from qlearn.cli.evaluate import load_agent
from qlearn.console import distinct_outputs, force_option, option, writable_file
from qlearn.errors import UserError


@click.command("export")
@click.argument("model", type=click.Path(dir_okay=False))
@option("--json", "as_json", is_flag=True, help="the Q-table as JSON (a tabular .npz model)")
@option(
    "--onnx",
    type=click.Path(dir_okay=False),
    help="write the greedy network here as ONNX (a DQN .safetensors model)",
)
@option(
    "--out",
    type=click.Path(dir_okay=False),
    help="with --json: write the JSON here (atomic; - or none: print it)",
)
@force_option()
def export(model: str, as_json: bool, onnx: str | None, out: str | None) -> None:
    """Export MODEL: a tabular agent's Q-table as JSON (--json; io.load_q_table reads
    it back equal), a DQN's greedy network as ONNX (--onnx FILE; inputs and outputs
    in DQN.export_onnx's docs)."""
    if as_json == (onnx is not None):
        raise click.UsageError("give one of --json and --onnx")
    if out is not None and not as_json:
        raise click.UsageError("--out is where --json writes; --onnx names its own file")
    distinct_outputs({"MODEL": model, "--out": None if out == "-" else out, "--onnx": onnx})
    writable_file(out, "--out", stdout=True)
    writable_file(onnx, "--onnx")
    agent = load_agent(model)
    if onnx is not None:
        export_onnx(agent, model, onnx)
        return
    if not isinstance(agent, TabularAgent):
        hint = "use --onnx" if agent.algorithm == "dqn" else "it has no table to export"
        raise UserError(f"{model} holds a {agent.algorithm} agent, not a Q-table: {hint}")
    if out is None or out == "-":
        click.echo(json.dumps(agent.to_json(), allow_nan=False))
        return
    agent.export_json(out)
    click.echo(f"Wrote the Q-table of {model} ({agent.q.shape[0]} x {agent.q.shape[1]}) to {out}")


def export_onnx(agent: Any, model: str, path: str) -> None:
    """``agent.export_onnx(path)`` for a DQN, a one-line refusal for any other model."""
    if getattr(agent, "algorithm", None) != "dqn":
        raise UserError(
            f"{model} holds a {agent.algorithm} agent: --onnx is for a DQN (.safetensors); "
            "a Q-table exports with --json"
        )
    agent.export_onnx(path)
    click.echo(f"Wrote the greedy network of {model} to {path} (ONNX opset 17)")
