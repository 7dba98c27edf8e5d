"""The tic-tac-toe commands: ``qlearn tictactoe train|verify|play``, and
``qlearn play tictactoe``, the seminar's demo."""

from __future__ import annotations

import io
import signal
import sys
import time
from pathlib import Path
from typing import Any

import click

from qlearn.apps.tictactoe.game import O, X
from qlearn.apps.tictactoe.opponents import parse_opponent
from qlearn.apps.tictactoe.play import play as play_game
from qlearn.apps.tictactoe.training import (
    SHIPPED,
    TicTacToeTraining,
    load_model,
    sides_of,
    train_tictactoe,
)
from qlearn.apps.tictactoe.verify import verify as verify_agent
from qlearn.console import (
    SectionedCommand,
    config_from,
    config_options,
    json_option,
    option,
    positive_int_option,
    print_json,
    seed_option,
)
from qlearn.seeding import streams


@click.group("tictactoe")
def group() -> None:
    """Tic-tac-toe: train the agents, verify them against minimax, play them."""


@group.command("train", cls=SectionedCommand)
@config_options(TicTacToeTraining, section="Training (TicTacToeTraining)")
@option(
    "--side",
    type=click.Choice(["x", "o", "both"]),
    default="both",
    show_default=True,
    section="Run",
    help="the side(s) to train (self-play trains one table for both)",
)
@option(
    "--out",
    type=click.Path(file_okay=False),
    default=".",
    show_default=True,
    section="Output",
    help="folder for x.npz and o.npz (self-play: self.npz); the shipped ones stay as they are",
)
@json_option()
def train(side: str, out: str, as_json: bool, **params: Any) -> None:
    """Remake the shipped tic-tac-toe agents (Q-learning against the perfect
    opponent from every position), save them and verify them."""
    config = config_from(TicTacToeTraining, params)
    if config.opponent != "self":
        parse_opponent(config.opponent)  # a bad spec fails before any work
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    sides = ["self"] if config.opponent == "self" else ["x", "o"] if side == "both" else [side]
    data: dict[str, Any] = {"opponent": config.opponent, "episodes": config.episodes, "runs": []}
    t0 = time.perf_counter()
    for s in sides:
        agent, result = train_tictactoe("x" if s == "self" else s, config)
        path = folder / f"{s}.npz"
        agent.save(path)
        reports = verify_agent(agent, games=1_000, perfect_games=100, seed=config.seed)
        data["runs"].append(
            {
                "side": s,
                "saved": str(path),
                "train_seconds": result.seconds,
                "steps": result.steps,
                "flaws": {r.side: len(r.flaws) for r in reports},
            }
        )
    data["total_seconds"] = time.perf_counter() - t0
    if as_json:
        print_json(data)
        return
    for run in data["runs"]:
        flaws = ", ".join(f"{k.upper()} {v}" for k, v in run["flaws"].items())
        click.echo(
            f"{run['side'].upper()}: {config.episodes:,} games against {config.opponent} in "
            f"{run['train_seconds']:.2f} s ({run['steps']:,} moves); flawed moves: {flaws}; "
            f"saved to {run['saved']}"
        )
    click.echo(f"Total {data['total_seconds']:.2f} s. Check one with: qlearn tictactoe verify FILE")


@group.command("verify")
@click.argument("model", required=False, type=click.Path(dir_okay=False))
@positive_int_option(
    "--games",
    section="Options",
    default=10_000,
    help="games against the random opponent, per side",
)
@positive_int_option(
    "--perfect-games",
    section="Options",
    default=1_000,
    help="games against the perfect (minimax) opponent, per side",
)
@seed_option(section="Options")
@json_option(section="Options")
def verify(model: str | None, games: int, perfect_games: int, seed: int, as_json: bool) -> None:
    """Check a tic-tac-toe MODEL against minimax (default: the shipped ones).

    Every reachable position where the agent is to move is checked: a move that
    turns a win into a draw or a draw into a loss is a flaw. Then it plays games
    against the random and the perfect opponent. Exit code 1 if anything failed.
    """
    targets = [(model, None)] if model else [(str(SHIPPED[s]), s) for s in ("x", "o")]
    out, failed = [], False
    for path, side in targets:
        agent = load_model(path)
        sides = [side] if side else None
        for r in verify_agent(
            agent, games=games, perfect_games=perfect_games, seed=seed, sides=sides
        ):
            bad = (
                len(r.flaws) > 0
                or r.games["random"]["losses"] > 0
                or r.games["perfect"]["draws"] != perfect_games
            )
            failed |= bad
            out.append({"model": path, **r.to_dict(), "passed": not bad})
    if as_json:
        print_json({"reports": out, "passed": not failed})
    else:
        for d in out:
            _print_report(d)
        click.echo("PASSED" if not failed else "FAILED")
    if failed:
        raise SystemExit(1)


def _print_report(d: dict[str, Any]) -> None:
    g, ex = d["games"], d["exact"]
    click.echo(
        f"{d['model']} as {d['side'].upper()}: {d['flaws']} flawed moves in "
        f"{d['positions']:,} positions"
    )
    for name in ("random", "perfect"):
        c = g[name]
        click.echo(
            f"  vs {name:7}: {c['wins']:,} wins, {c['draws']:,} draws, "
            f"{c['losses']:,} losses in {sum(c.values()):,} games"
        )
    click.echo(
        f"  exact vs random: agent wins {ex['agent']['win']:.2%} (loses "
        f"{ex['agent']['loss']:.2%}); the perfect player wins {ex['perfect']['win']:.2%}"
    )
    for f in d["flaw_examples"]:
        board = f["board"].replace("\n", "\n    ")
        click.echo(
            f"  flaw: cell {f['move']} takes value {f['value']} to {f['value_after']} on\n"
            f"    {board}"
        )


@group.command("play")
@option(
    "--side",
    type=click.Choice(["x", "o"], case_sensitive=False),
    help="your side (X moves first); asked before each game if not given",
)
@option(
    "--model", type=click.Path(dir_okay=False), help="the agent's model (default: the shipped ones)"
)
@option("--show-q", is_flag=True, help="show the agent's Q-values before each of its moves")
@option("--cells", is_flag=True, help="answer with one cell number 1-9 instead of row, col")
@seed_option(default=None, section="Options")
def play(side: str | None, model: str | None, show_q: bool, cells: bool, seed: int | None) -> None:
    """Play tic-tac-toe against the trained agent at the terminal.

    Answer `Input your action row:` and `Input your action col:` with 0-2 (at the
    row question a cell number 3-9 also works; --cells asks for one cell 1-9).
    End of input or Ctrl-C ends the session.
    """
    # The game leaves on Ctrl-C with a goodbye (exit 0), as on end of input: Python's
    # own handler raises KeyboardInterrupt, which every question catches.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    if isinstance(sys.stdin, io.TextIOWrapper):  # a byte that is not UTF-8 is a bad answer
        sys.stdin.reconfigure(errors="replace")
    human = {"x": X, "o": O}.get(side.lower()) if side else None
    agents: dict[int, Any] = {}
    if model:
        agent = load_model(model)
        for s in sides_of(agent):
            agents[X if s == "x" else O] = agent
        if human is not None and (O if human == X else X) not in agents:
            raise click.BadParameter(
                f"{model} plays only {sides_of(agent)[0].upper()}: you take the other side",
                param_hint="--side",
            )
        if human is None and len(agents) == 1:
            human = O if X in agents else X
    else:
        agents = {X: load_model(side="x"), O: load_model(side="o")}
    click.echo(f"The agent's model: {model or ', '.join(str(p) for p in SHIPPED.values())}")
    play_game(agents, side=human, show_q=show_q, cells=cells, rng=streams(seed).agent_rng)


@click.group("play")
def play_group() -> None:
    """Play a game against a trained agent (the seminar's demo)."""


play_group.add_command(play, "tictactoe")
