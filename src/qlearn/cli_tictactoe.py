"""The tic-tac-toe commands: train (``qlearn train tictactoe``), verify and play."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

if TYPE_CHECKING:
    from qlearn.agents.tictactoe import TicTacToeTraining

GAMES = ("tictactoe",)


def train_tictactoe(
    config: TicTacToeTraining, side: str, out_dir: str | None, as_json: bool
) -> dict[str, Any]:
    """Train the side(s), save them, verify them; print and return the summary."""
    from qlearn.agents.tictactoe import MODELS, train_tictactoe, verify
    from qlearn.envs.tictactoe.opponents import parse_opponent

    if config.opponent != "self":
        parse_opponent(config.opponent)  # a bad spec fails before any work
    folder = Path(out_dir) if out_dir else MODELS
    folder.mkdir(parents=True, exist_ok=True)
    sides = ["x", "o"] if side == "both" else [side]
    if config.opponent == "self":
        sides = ["self"]
    data: dict[str, Any] = {"opponent": config.opponent, "episodes": config.episodes, "runs": []}
    t0 = time.perf_counter()
    for s in sides:
        agent, result = train_tictactoe("x" if s == "self" else s, config)
        path = folder / f"{s}.npz"
        agent.save(path)
        reports = verify(agent, games=1_000, perfect_games=100, seed=config.seed)
        data["runs"].append({
            "side": s, "saved": str(path), "train_seconds": result.seconds,
            "steps": result.steps, "flaws": {r.side: len(r.flaws) for r in reports},
        })  # fmt: skip
    data["total_seconds"] = time.perf_counter() - t0
    if as_json:
        return data
    for run in data["runs"]:
        flaws = ", ".join(f"{k.upper()} {v}" for k, v in run["flaws"].items())
        click.echo(f"{run['side'].upper()}: {config.episodes:,} games against "
                   f"{config.opponent} in {run['train_seconds']:.2f} s ({run['steps']:,} "
                   f"moves); flawed moves: {flaws}; saved to {run['saved']}")  # fmt: skip
    click.echo(f"Total {data['total_seconds']:.2f} s. Check one with: qlearn verify tictactoe FILE")
    return data


@click.command()
@click.argument("game", type=click.Choice(GAMES))
@click.argument("model", required=False, type=click.Path(dir_okay=False))
@click.option("--games", type=click.IntRange(min=1), default=10_000, show_default=True,
              help="games against the random opponent, per side")  # fmt: skip
@click.option("--perfect-games", type=click.IntRange(min=1), default=1_000, show_default=True,
              help="games against the perfect (minimax) opponent, per side")  # fmt: skip
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="seed for every random stream")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="print the result as JSON")
def verify(
    game: str, model: str | None, games: int, perfect_games: int, seed: int, as_json: bool
) -> None:
    """Check a tic-tac-toe MODEL against minimax (default: the shipped ones).

    Every reachable position where the agent is to move is checked: a move that
    turns a win into a draw or a draw into a loss is a flaw. Then it plays games
    against the random and the perfect opponent. Exit code 1 if anything failed.
    """
    from qlearn.agents.tictactoe import SHIPPED, load_model
    from qlearn.agents.tictactoe import verify as run_verify
    from qlearn.cli import _print_json

    targets = [(model, None)] if model else [(str(SHIPPED[s]), s) for s in ("x", "o")]
    out, failed = [], False
    for path, side in targets:
        agent = load_model(path)
        for r in run_verify(agent, games=games, perfect_games=perfect_games, seed=seed,
                            sides=[side] if side else None):  # fmt: skip
            bad = (
                len(r.flaws) > 0
                or r.games["random"]["losses"] > 0
                or (r.games["perfect"]["draws"] != perfect_games)
            )
            failed |= bad
            out.append({"model": path, **r.to_dict(), "passed": not bad})
    if as_json:
        _print_json({"reports": out, "passed": not failed})
    else:
        for d in out:
            g, ex = d["games"], d["exact"]
            click.echo(f"{d['model']} as {d['side'].upper()}: {d['flaws']} flawed moves in "
                       f"{d['positions']:,} positions")  # fmt: skip
            for name in ("random", "perfect"):
                c = g[name]
                click.echo(f"  vs {name:7}: {c['wins']:,} wins, {c['draws']:,} draws, "
                           f"{c['losses']:,} losses in {sum(c.values()):,} games")  # fmt: skip
            click.echo(f"  exact vs random: agent wins {ex['agent']['win']:.2%} "
                       f"(loses {ex['agent']['loss']:.2%}); the perfect player wins "
                       f"{ex['perfect']['win']:.2%}")  # fmt: skip
            for f in d["flaw_examples"]:
                board = f["board"].replace("\n", "\n    ")
                click.echo(f"  flaw: cell {f['move']} takes value {f['value']} to "
                           f"{f['value_after']} on\n    {board}")  # fmt: skip
        click.echo("PASSED" if not failed else "FAILED")
    if failed:
        raise SystemExit(1)


@click.command()
@click.argument("game", type=click.Choice(GAMES))
@click.option("--side", type=click.Choice(["x", "o"], case_sensitive=False),
              help="your side (X moves first); asked before each game if not given")  # fmt: skip
@click.option("--model", type=click.Path(dir_okay=False),
              help="the agent's model (default: the shipped ones)")  # fmt: skip
@click.option("--show-q", is_flag=True, help="show the agent's Q-values before each of its moves")
@click.option("--cells", is_flag=True, help="answer with one cell number 1-9 instead of row, col")
@click.option("--seed", type=click.IntRange(min=0), default=None,
              help="seed of the agent's tie-breaking (default: fresh)")  # fmt: skip
def play(
    game: str, side: str | None, model: str | None, show_q: bool, cells: bool, seed: int | None
) -> None:
    """Play tic-tac-toe against the trained agent at the terminal.

    Answer `Input your action row:` and `Input your action col:` with 0-2 (at the
    row question a cell number 3-9 also works; --cells asks for one cell 1-9).
    End of input or Ctrl-C ends the session.
    """
    from qlearn.agents.tictactoe import load_model, sides_of
    from qlearn.envs.tictactoe.game import O, X
    from qlearn.play import play as run_play
    from qlearn.seeding import streams

    agents: dict[int, Any] = {}
    if model:
        agent = load_model(model)
        for s in sides_of(agent):
            agents[X if s == "x" else O] = agent
        human = {"x": X, "o": O}.get(side.lower()) if side else None
        if human is not None and (O if human == X else X) not in agents:
            raise click.BadParameter(f"{model} plays only {sides_of(agent)[0].upper()}: "
                                     f"you take the other side", param_hint="--side")  # fmt: skip
        if human is None and len(agents) == 1:
            human = O if X in agents else X
    else:
        agents = {X: load_model(side="x"), O: load_model(side="o")}
        human = {"x": X, "o": O}.get(side.lower()) if side else None
    run_play(agents, side=human, show_q=show_q, cells=cells, rng=streams(seed).agent_rng)
