"""``qlearn traffic``: every controller of one intersection, scored exactly; and
``qlearn corridor``: a corridor of intersections, the DQN against max pressure."""

from __future__ import annotations

import click

from qlearn.apps.traffic.model import MIN_ARRIVAL_RATE, Intersection
from qlearn.apps.traffic.plots import traffic_figure
from qlearn.apps.traffic.report import (
    CONTROLLERS,
    DQN_STEPS,
    EPISODES,
    CorridorReport,
    TrafficReport,
    compare_controllers,
    compare_corridor,
)
from qlearn.console import (
    FiniteFloatRange,
    int_range_option,
    json_option,
    option,
    plot_option,
    positive_int_option,
    run_report,
    seed_option,
)

_NAMES = {
    "fixed_time": "fixed time (60 s, equal splits)",
    "webster": "Webster",
    "longest_queue": "longest queue first",
    "max_pressure": "max pressure",
    "optimal": "optimal (value iteration)",
    "q_learning": "Q-learning (greedy)",
}


# The command's practical bound: 40 solves in about a minute (60 took over 7 minutes).
QUEUE_CAP_MOST = 40


@click.command("traffic")
@option(
    "--arrival-rate",
    type=FiniteFloatRange(min=MIN_ARRIVAL_RATE, max=0.5, max_open=True),
    default=0.15,
    show_default=True,
    help=f"vehicles per second on each approach, in [{MIN_ARRIVAL_RATE}, 0.5)",
)
@positive_int_option(
    "--queue-cap",
    section="Options",
    default=20,
    maximum=QUEUE_CAP_MOST,
    help=f"vehicles an approach holds (up to {QUEUE_CAP_MOST}: 40,344 states, about a minute)",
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
    x = Intersection(arrival_rates=(arrival_rate, arrival_rate), queue_cap=queue_cap)
    run_report(
        lambda: compare_controllers(x, episodes=episodes, seed=seed),
        traffic_lines,
        as_json=as_json,
        plot=plot,
        draw=lambda r, path: traffic_figure(r, path, seed=seed),
    )


def traffic_lines(report: TrafficReport) -> list[str]:
    """The intersection's report as ``qlearn traffic`` prints it."""
    x = report.intersection
    lines = [
        f"One intersection, {x.arrival_rates[0]:g} vehicles/s on each approach, "
        f"{x.n_states:,} states; Webster's cycle {report.webster_cycle:.1f} s; "
        f"Q-learning trained on {report.q_learning_steps:,} decisions (seed {report.seed})",
        f"{'controller':<28}{'delay/vehicle':>15}{'mean queue':>12}{'turned away/h':>15}",
    ]
    for name in CONTROLLERS:
        s = report.scores[name]
        lines.append(
            f"{_NAMES[name]:<28}{s.delay_per_vehicle:>13.2f} s{s.mean_queue:>12.2f}"
            f"{s.turned_away:>15.3f}"
        )
    for of in ("optimal", "q_learning"):
        lines.append(
            f"{_NAMES[of]}: {report.improvement('fixed_time', of):.1f}% less delay than fixed "
            f"time, {report.improvement('webster', of):.1f}% less than Webster"
        )
    return lines


@click.command("corridor")
@int_range_option("--intersections", low=2, high=6, default=2, help="signals along the arterial")
@positive_int_option(
    "--steps", section="Options", default=DQN_STEPS, maximum=10_000_000, help="DQN training steps"
)
@int_range_option("--episodes", low=2, high=10_000, default=20, help="half-hours each is scored on")
@seed_option(section="Options")
@json_option()
def corridor(intersections: int, steps: int, episodes: int, seed: int, as_json: bool) -> None:
    """Traffic corridor (no model): the DQN against max pressure and fixed time."""
    run_report(
        lambda: compare_corridor(intersections, steps=steps, seed=seed, episodes=episodes),
        lambda r: corridor_lines(r, episodes),
        as_json=as_json,
    )


def corridor_lines(r: CorridorReport, episodes: int) -> list[str]:
    """The corridor's report as ``qlearn corridor`` prints it."""
    lines = [
        f"A corridor of {r.intersections} intersections; the DQN trained on {r.steps:,} "
        f"decisions (seed {r.seed}); scored on {episodes} half-hours it never saw"
    ]
    for name, label in (
        ("dqn", "DQN (greedy)"),
        ("max_pressure", "max pressure"),
        ("fixed_time", "fixed time"),
    ):
        d = r.scores[name]
        lines.append(
            f"  {label:<14} delay {d.value:6.2f} s a vehicle  "
            f"95% [{d.low:.2f}, {d.high:.2f}]  turned away {d.turned_away:.2f}/h"
        )
    return lines
