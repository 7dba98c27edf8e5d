"""``qlearn traffic``: every controller of one intersection, scored exactly."""

from __future__ import annotations

import click

from qlearn.apps.traffic.model import Intersection
from qlearn.apps.traffic.plots import traffic_figure
from qlearn.apps.traffic.report import CONTROLLERS, EPISODES, compare_controllers
from qlearn.console import (
    json_option,
    option,
    plot_option,
    positive_int_option,
    print_report_json,
    seed_option,
    writable_file,
)

_NAMES = {
    "fixed_time": "fixed time (60 s, equal splits)",
    "webster": "Webster",
    "longest_queue": "longest queue first",
    "max_pressure": "max pressure",
    "optimal": "optimal (value iteration)",
    "q_learning": "Q-learning (greedy)",
}


@click.command("traffic")
@option(
    "--arrival-rate",
    type=click.FloatRange(min=0.0, min_open=True, max=0.5, max_open=True),
    default=0.15,
    show_default=True,
    help="vehicles per second on each approach, in (0, 0.5)",
)
@positive_int_option(
    "--queue-cap", section="Options", default=20, maximum=60, help="vehicles an approach holds"
)
@positive_int_option(
    "--episodes",
    section="Options",
    default=EPISODES,
    maximum=10_000_000,
    help="hours of traffic Q-learning trains on",
)
@seed_option(section="Options")
@json_option()
@plot_option("write the optimal policy's map and the queues over time to this PNG")
def traffic(
    arrival_rate: float,
    queue_cap: int,
    episodes: int,
    seed: int,
    as_json: bool,
    plot: str | None,
) -> None:
    """Traffic signal control: the baselines, the optimum and Q-learning, scored exactly."""
    writable_file(plot, "--plot")
    x = Intersection(arrival_rates=(arrival_rate, arrival_rate), queue_cap=queue_cap)
    report = compare_controllers(x, episodes=episodes, seed=seed)
    if plot:
        traffic_figure(report, plot, seed=seed)
    if as_json:
        print_report_json(report.to_json(), plot)
        return
    click.echo(
        f"One intersection, {arrival_rate:g} vehicles/s on each approach, "
        f"{x.n_states:,} states; Webster's cycle {report.webster_cycle:.1f} s; "
        f"Q-learning trained on {report.q_learning_steps:,} decisions (seed {seed})"
    )
    click.echo(f"{'controller':<28}{'delay/vehicle':>15}{'mean queue':>12}{'turned away/h':>15}")
    for name in CONTROLLERS:
        s = report.scores[name]
        click.echo(
            f"{_NAMES[name]:<28}{s.delay_per_vehicle:>13.2f} s{s.mean_queue:>12.2f}"
            f"{s.turned_away:>15.3f}"
        )
    for of in ("optimal", "q_learning"):
        click.echo(
            f"{_NAMES[of]}: {report.improvement('fixed_time', of):.1f}% less delay than fixed "
            f"time, {report.improvement('webster', of):.1f}% less than Webster"
        )
    if plot:
        click.echo(f"Plot: {plot}")
