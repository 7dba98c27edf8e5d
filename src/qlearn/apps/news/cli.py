"""``qlearn news``: the news bandit and sessions, learned and checked exactly."""

from __future__ import annotations

import click

from qlearn.apps.news.plots import regret_figure
from qlearn.apps.news.report import ROUNDS, SESSION_EPISODES, NewsReport, news_report
from qlearn.console import json_option, plot_option, positive_int_option, run_report, seed_option


@click.command("news")
@positive_int_option(
    "--rounds",
    section="Options",
    default=ROUNDS,
    maximum=10_000_000,
    help="readers each bandit learner meets",
)
@positive_int_option(
    "--sessions",
    section="Options",
    default=SESSION_EPISODES,
    maximum=100_000_000,
    help="sessions Q-learning learns from",
)
@seed_option(section="Options")
@json_option()
@plot_option("write the bandit learners' regret curves (5 seeds, 95% band) to this PNG")
def news(rounds: int, sessions: int, seed: int, as_json: bool, plot: str | None) -> None:
    """News recommendation: bandit learners by exact regret, sessions, offline estimates."""
    run_report(
        lambda: news_report(rounds=rounds, session_episodes=sessions, seed=seed),
        lambda r: report_lines(r, rounds),
        as_json=as_json,
        plot=plot,
        draw=lambda r, path: regret_figure(path, rounds=rounds, seeds=range(seed, seed + 5)),
    )


def report_lines(r: NewsReport, rounds: int) -> list[str]:
    """The report as the command prints it."""
    s, b = r.sessions, r.bandit
    lines = [
        "Sessions (gamma 0.9), expected discounted clicks per session (exact):",
        f"  optimal (value iteration) {s['optimal'].value:.4f}",
        f"  Q-learning (greedy)       {s['q_learning'].value:.4f}  "
        f"({100 * (1 - s['q_learning'].value / s['optimal'].value):.2f}% below the optimum)",
        f"  greedy bandit             {s['greedy_bandit'].value:.4f}  "
        f"(Q-learning: {r.q_learning_over_greedy():+.1f}%)",
        f"Bandit, {rounds:,} readers (seed {r.seed}): exact regret, final clicks per reader",
    ]
    for name, label in (
        ("epsilon_greedy", "epsilon-greedy"),
        ("ucb1", "UCB1"),
        ("q_learning", "Q-learning"),
    ):
        e = b[name]
        assert e.regret is not None
        lines.append(
            f"  {label:<15} regret {e.regret[-1]:8.1f}   "
            f"{e.value:.4f} (optimum {b['optimal'].value:.4f})"
        )
    lines.append(
        f"Offline, from {r.ips.used:,} uniformly logged readers (exact {r.offline_value:.4f}):"
    )
    for name, est in (("IPS", r.ips), ("replay", r.replay)):
        lines.append(
            f"  {name:<7} {est.value:.4f}  95% [{est.low:.4f}, {est.high:.4f}]  "
            f"held the exact value in {r.coverage[name.lower()]} of 100 logs"
        )
    return lines
