"""``qlearn sweep SPEC``: a grid of settings over seeds, on this machine or a Ray cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from qlearn.console import json_option, option, print_json, writable_folder
from qlearn.sweep import load_spec
from qlearn.sweep import sweep as run_sweep
from qlearn.sweep.run import METRICS
from qlearn.sweep.spec import SweepSpec


@click.command("sweep")
@click.argument("spec", type=click.Path(dir_okay=False))
@option(
    "--out", type=click.Path(file_okay=False), help="the sweep's folder (default: sweeps/SPEC-NAME)"
)
@option("--dry-run", is_flag=True, help="list the trials and stop")
@option("--resume", is_flag=True, help="run only the trials the folder's table lacks")
@option(
    "--backend",
    type=click.Choice(["local", "ray"]),
    default="local",
    show_default=True,
    help="local: this machine's cores; ray: a Ray cluster (the ray extra)",
)
@option("--address", help="a Ray cluster's address (HEAD:6379); default: a local one")
@option(
    "--workers", type=click.IntRange(min=1, max=1024), help="cores to use locally (default: all)"
)
@json_option()
def sweep(
    spec: str,
    out: str | None,
    dry_run: bool,
    resume: bool,
    backend: str,
    address: str | None,
    workers: int | None,
    as_json: bool,
) -> None:
    """Run SPEC (a TOML file): every setting of its grid, for every seed."""
    s = load_spec(spec)
    if dry_run:
        _dry_run(s, as_json)
        return
    folder = Path(out) if out else Path("sweeps") / Path(spec).stem
    writable_folder(folder, "--out")
    result = run_sweep(
        s, out=folder, backend=backend, address=address, resume=resume, workers=workers
    )
    summary = result.summary()
    if as_json:
        print_json(
            {
                "folder": str(folder),
                "trials": len(result.rows),
                "ran": result.ran,
                "summary": summary,
            }
        )
        return
    click.echo(
        f"{len(result.rows):,} trials ({result.ran:,} run now) -> {folder / 'results.csv'}, "
        f"{folder / 'summary.csv'}"
    )
    for line in _summary_lines(s, summary):
        click.echo(line)


def _dry_run(s: SweepSpec, as_json: bool) -> None:
    """What the sweep would run: its trials (optuna's are chosen as results come)."""
    if s.search == "optuna":
        o = s.optuna
        click.echo(
            f"search = optuna: {o['trials']} settings of {', '.join(s.random)}, chosen "
            f"{o['batch']} at a time as results come ({o['direction']} {o['metric']}), each "
            f"for {len(s.seeds)} seeds: {o['trials'] * len(s.seeds):,} trials"
        )
        return
    trials = s.trials()
    if as_json:
        print_json({"trials": [{**t.settings, "seed": t.seed} for t in trials]})
        return
    for t in trials:
        shown = ", ".join(f"{k}={v}" for k, v in t.settings.items())
        click.echo(f"{t.index:>6}  {shown}{', ' if shown else ''}seed={t.seed}")
    click.echo(f"{len(trials):,} trials")


def _summary_lines(s: SweepSpec, summary: list[dict[str, Any]]) -> list[str]:
    """A line per setting: its figures with their intervals, the best one starred."""
    metrics = [
        m for m in ("optimality_gap", "policy_agreement", "eval_mean_return") if m in METRICS
    ]
    lines = []
    for row in summary:
        setting = ", ".join(f"{k}={row[k]}" for k in s.varied) or "(one setting)"
        figures = "  ".join(
            f"{m} {row[m]:.4g} [{row[m + '_low']:.4g}, {row[m + '_high']:.4g}]"
            for m in metrics
            if row[m] is not None
        )
        lines.append(f"{'* ' if row['best'] else '  '}{setting}: {figures}")
    return lines
