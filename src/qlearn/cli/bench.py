"""``qlearn bench taxi``: the seminar's plain-Python loop against the kernel, and many
seeds at once, side by side in one process."""

from __future__ import annotations

import click

from qlearn.bench.taxi import run_taxi_benchmark
from qlearn.console import json_option, positive_int_option, print_json, seed_option


@click.command()
@click.argument("env", type=click.Choice(["taxi"]))
@positive_int_option(
    "--episodes", section="Options", default=100_000, help="episodes for the kernel"
)
@positive_int_option(
    "--python-episodes",
    section="Options",
    default=2_000,
    maximum=1_000_000,
    help="episodes for the slow plain-Python loop",
)
@positive_int_option(
    "--seeds",
    section="Options",
    default=64,
    maximum=10_000,
    help="independent runs for serial versus parallel",
)
@seed_option(section="Options")
@json_option(section="Options")
def bench(
    env: str, episodes: int, python_episodes: int, seeds: int, seed: int, as_json: bool
) -> None:
    """Speed: the seminar's plain-Python loop against the kernel, and many seeds at once."""
    data = run_taxi_benchmark(
        episodes=episodes, python_episodes=python_episodes, seeds=seeds, seed=seed
    )
    if as_json:
        print_json(data)
        return
    py, k, m = data["python_loop"], data["kernel"], data["many_seeds"]
    click.echo(
        f"Plain-Python loop: {py['episodes']:,} episodes, {py['steps']:,} steps in "
        f"{py['seconds']:.2f} s: {py['steps_per_second']:,.0f} steps/s"
    )
    click.echo(
        f"qlearn kernel:     {k['episodes']:,} episodes, {k['steps']:,} steps in "
        f"{k['seconds'] * 1000:.1f} ms: {k['steps_per_second']:,.0f} steps/s "
        f"({k['ns_per_step']:.1f} ns/step)"
    )
    click.echo(f"Speed-up: {data['speedup']:,.0f}x steps per second")
    click.echo(
        f"{m['runs']} seeds x {m['episodes']:,} episodes: serial {m['serial_seconds']:.2f} s, "
        f"parallel on {m['workers']} cores {m['parallel_seconds']:.2f} s: "
        f"{m['parallel_speedup']:.2f}x"
    )
