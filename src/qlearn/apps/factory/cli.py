"""``qlearn route START END``: the factory robot's best route and its Q-table."""

from __future__ import annotations

import click

from qlearn.apps.factory.plots import route_figure
from qlearn.apps.factory.report import RouteResult, optimal_route
from qlearn.console import (
    json_option,
    option,
    plot_option,
    positive_int_option,
    run_report,
    seed_option,
)


@click.command("route")
@click.argument("start")
@click.argument("end")
@option(
    "--layout",
    type=click.Path(dir_okay=False),
    help="CSV or JSON file of corridors or a reward matrix (default: the seminar's)",
)
@option(
    "--gamma", type=float, default=0.75, show_default=True, help="discount factor gamma, in [0, 1]"
)
@option("--alpha", type=float, default=0.9, show_default=True, help="step size alpha, in (0, 1]")
@positive_int_option(
    "--iterations",
    section="Options",
    default=1000,
    help="training iterations (one random move each)",
)
@seed_option(section="Options")
@json_option(section="Options")
@plot_option("draw the layout, the route and Q on each corridor to this PNG")
def route(
    start: str,
    end: str,
    layout: str | None,
    gamma: float,
    alpha: float,
    iterations: int,
    seed: int,
    as_json: bool,
    plot: str | None,
) -> None:
    """The factory robot: the best route from START to END (locations L1..L9)."""
    run_report(
        lambda: optimal_route(
            start, end, layout=layout, gamma=gamma, alpha=alpha, iterations=iterations, seed=seed
        ),
        route_lines,
        as_json=as_json,
        plot=plot,
        draw=route_figure,
    )


def route_lines(result: RouteResult) -> list[str]:
    """The route and its Q-table as ``qlearn route`` prints them."""
    width = max(9, max(len(x) for x in result.locations) + 1)
    lines = [
        "Optimal route: " + " -> ".join(result.route),
        "Q-table (rows: from, columns: to):",
        " " * 4 + "".join(f"{x:>{width}}" for x in result.locations),
    ]
    for name, row in zip(result.locations, result.q, strict=True):
        cells = "".join(f"{v:>{width}.2f}" if v else f"{'.':>{width}}" for v in row)
        lines.append(f"{name:<4}{cells}")
    return lines
