"""``qlearn webconfig``: a web server's settings under a changing load, scored exactly."""

from __future__ import annotations

import click

from qlearn.apps.webconfig.plots import webconfig_figure
from qlearn.apps.webconfig.report import CHUNK, CHUNKS, WebConfigReport, webconfig_report
from qlearn.console import json_option, plot_option, positive_int_option, run_report, seed_option


@click.command("webconfig")
@positive_int_option(
    "--chunks",
    section="Options",
    default=CHUNKS,
    maximum=100_000,
    help=f"stretches of {CHUNK} x 200 decisions Q-learning learns, each scored exactly",
)
@seed_option(section="Options")
@json_option()
@plot_option("write the learning curve and the optimum's settings per load to this PNG")
def webconfig(chunks: int, seed: int, as_json: bool, plot: str | None) -> None:
    """Web server configuration: the optimum, Q-learning online, static and hill climbing."""
    run_report(
        lambda: webconfig_report(chunks=chunks, seed=seed),
        report_lines,
        as_json=as_json,
        plot=plot,
        draw=webconfig_figure,
    )


def report_lines(r: WebConfigReport) -> list[str]:
    """The report as the command prints it."""
    c = r.controllers
    best, q, h = c["optimal"].value, c["q_learning"].value, c["hill_climbing"]
    workers, keep = r.static_setting
    reach = "never" if r.decisions_to_reach is None else f"{r.decisions_to_reach:,}"
    stay = "not by the end" if r.decisions_to_stay is None else f"from {r.decisions_to_stay:,}"
    return [
        "Long-run reward per period (SLA 0.2 s minus response time, memory penalty):",
        f"  optimal (value iteration)  {best:.4f}",
        f"  Q-learning (greedy)        {q:.4f}  ({100 * (best - q) / abs(best):.1f}% below), "
        f"after {int(r.curve[-1, 0]):,} decisions",
        f"  best static setting        {c['best_static'].value:.4f}  "
        f"({workers} workers, keep-alive {keep:g} s)",
        f"  hill climbing (simulated)  {h.value:.4f}  95% [{h.low:.4f}, {h.high:.4f}]",
        f"Q-learning within 5% of the optimum: first after {reach} decisions; stays {stay}",
    ]
