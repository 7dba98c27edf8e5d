"""``qlearn corridor``: a corridor of intersections, the DQN against max pressure."""

from __future__ import annotations

import click

from qlearn.apps.traffic.corridor import DQN_STEPS, compare_corridor
from qlearn.console import json_option, option, positive_int_option, print_json, seed_option


@click.command("corridor")
@option(
    "--intersections",
    type=click.IntRange(2, 6),
    default=2,
    show_default=True,
    help="signals along the arterial, 2 to 6",
)
@positive_int_option(
    "--steps", section="Options", default=DQN_STEPS, maximum=10_000_000, help="DQN training steps"
)
@positive_int_option(
    "--episodes", section="Options", default=20, maximum=10_000, help="half-hours each is scored on"
)
@seed_option(section="Options")
@json_option()
def corridor(intersections: int, steps: int, episodes: int, seed: int, as_json: bool) -> None:
    """Traffic corridor (no model): the DQN against max pressure and fixed time."""
    data = compare_corridor(intersections, steps=steps, seed=seed, episodes=episodes)
    if as_json:
        print_json(data)
        return
    click.echo(
        f"A corridor of {intersections} intersections; the DQN trained on {steps:,} decisions "
        f"(seed {seed}); scored on {episodes} half-hours it never saw"
    )
    for name, label in (
        ("dqn", "DQN (greedy)"),
        ("max_pressure", "max pressure"),
        ("fixed_time", "fixed time"),
    ):
        d = data[name]
        click.echo(
            f"  {label:<14} delay {d['delay_per_vehicle']:6.2f} s a vehicle  "
            f"95% [{d['low']:.2f}, {d['high']:.2f}]  turned away {d['turned_away']:.2f}/h"
        )
