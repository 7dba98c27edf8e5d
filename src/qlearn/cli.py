"""The qlearn command: a thin shell over the public API. No algorithm code lives here."""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import fields
from typing import Any

import click

from qlearn.agents.tabular import TabularConfig
from qlearn.cli_dqn import dqn_options

ALGOS = ("q", "sarsa", "expected-sarsa", "double-q", "dqn")
_HELP = {f.name: f.metadata["help"] for f in fields(TabularConfig)}


class _Group(click.Group):
    """Every user mistake: one line on stderr and exit code 2, never a traceback."""

    def main(self, *args: Any, **kwargs: Any) -> Any:  # noqa: D102
        from qlearn.io import ModelFileError

        try:
            return super().main(*args, standalone_mode=False, **kwargs)  # type: ignore[call-overload]
        except click.exceptions.Exit as e:
            sys.exit(e.exit_code)
        except click.exceptions.Abort:
            click.echo("qlearn: interrupted", err=True)
            sys.exit(130)
        except click.UsageError as e:
            hint = f" (try '{e.ctx.command_path} --help')" if e.ctx else ""
            click.echo(f"qlearn: error: {e.format_message()}{hint}", err=True)
            sys.exit(2)
        except click.ClickException as e:
            click.echo(f"qlearn: error: {e.format_message()}", err=True)
            sys.exit(2)
        except (ValueError, ModelFileError, OSError) as e:
            click.echo(f"qlearn: error: {e}", err=True)
            sys.exit(2)


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    return x


def _print_json(obj: dict[str, Any]) -> None:
    click.echo(json.dumps(_json_safe(obj), indent=2))


def _agent(algo: str, alpha: float, gamma: float, epsilon: float, penalty: float) -> Any:
    from qlearn.agents.tabular import ALGORITHMS

    return ALGORITHMS[algo](alpha=alpha, gamma=gamma, epsilon=epsilon, penalty_threshold=penalty)


def _positive(ctx: click.Context, param: click.Parameter, value: int) -> int:
    if value is not None and value <= 0:
        raise click.BadParameter(f"must be a positive integer, got {value}")
    return value


seed_option = click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
                           help="seed for every random stream")  # fmt: skip
json_option = click.option("--json", "as_json", is_flag=True, help="print the result as JSON")


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="qlearn")
def main() -> None:
    """Q-learning at native speed, checked against the exact optimum."""


@main.command()
@click.argument("env")
@click.option("--algo", type=click.Choice(ALGOS), default="q", show_default=True,
              help="the TD rule")  # fmt: skip
@click.option("--alpha", type=float, default=0.1, show_default=True, help=_HELP["alpha"])
@click.option("--gamma", type=float, default=0.6, show_default=True, help=_HELP["gamma"])
@click.option("--epsilon", type=float, default=0.1, show_default=True, help=_HELP["epsilon"])
@click.option("--episodes", type=int, default=100_000, show_default=True, callback=_positive,
              help="training episodes")  # fmt: skip
@click.option("--eval-episodes", type=int, default=100, show_default=True, callback=_positive,
              help="episodes to evaluate the trained agent on")  # fmt: skip
@click.option("--penalty", type=float, default=-10.0, show_default=True,
              help=_HELP["penalty_threshold"])  # fmt: skip
@click.option("--out", type=click.Path(), help="save the trained agent here (tictactoe: a folder)")
@click.option("--opponent", help="tictactoe only: perfect (default), random, mixed:P, or self")
@click.option("--side", type=click.Choice(["x", "o", "both"]), default="both", show_default=True,
              help="tictactoe only: the side(s) to train")  # fmt: skip
@dqn_options
@seed_option
@json_option
@click.pass_context
def train(
    ctx: click.Context, env: str, algo: str, alpha: float, gamma: float, epsilon: float,
    episodes: int, eval_episodes: int, penalty: float, out: str | None, opponent: str | None,
    side: str, seed: int, as_json: bool, **dqn: Any,
) -> None:  # fmt: skip
    """Train a tabular agent on ENV (taxi, frozenlake, cliffwalking, slipgrid, or a
    Gymnasium id) and report how it does, beside a random agent and the optimum.

    `qlearn train tictactoe` remakes the shipped tic-tac-toe agents (X and O,
    Q-learning against the perfect opponent from every position) and verifies
    them; options left out take tic-tac-toe's own defaults."""
    from qlearn.evaluate import evaluate
    from qlearn.mdp import FiniteMDP, as_problem

    if env.lower() == "tictactoe":
        _train_tictactoe(ctx, opponent, side, out, as_json)
        return
    plot = dqn.pop("plot")
    default = click.core.ParameterSource.DEFAULT
    given = {k for k in dqn if ctx.get_parameter_source(k) is not default}  # typed by the user
    if algo == "dqn":
        from qlearn.cli_dqn import dqn_config, print_dqn, train_dqn

        explicit = ctx.get_parameter_source("gamma") is not default
        config = dqn_config(dqn, gamma if explicit else None)
        run = {**dqn, "seed": seed, "out": out, "plot": plot, "eval_episodes": eval_episodes}
        summary = train_dqn(env, config, run)
        _print_json(summary) if as_json else print_dqn(summary)
        return
    if given:
        names = ", ".join("--" + k.replace("_", "-") for k in sorted(given))
        raise click.BadParameter(f"{names}: DQN options; give --algo dqn", param_hint="--algo")
    if opponent is not None:
        raise click.BadParameter("applies to tictactoe only", param_hint="--opponent")
    agent = _agent(algo, alpha, gamma, epsilon, penalty)
    problem = as_problem(env)
    result = agent.fit(problem, episodes=episodes, seed=seed)
    if out:
        agent.save(out)
    if plot:
        from qlearn.plots import learning_curve

        learning_curve(result, plot, title=f"{algo} on {env}, seed {seed}")
    report = evaluate(agent, problem, episodes=eval_episodes, seed=seed + 1)
    data: dict[str, Any] = {
        "env": getattr(problem, "env_id", None) or env,
        "algo": algo,
        "episodes": result.episodes,
        "steps": result.steps,
        "train_seconds": result.seconds,
        "steps_per_second": result.steps_per_second,
        "eval": report.to_dict(),
    }
    if isinstance(problem, FiniteMDP):
        rnd = evaluate("random", problem, episodes=eval_episodes, seed=seed + 2, time_limit=False,
                       penalty_threshold=penalty)  # fmt: skip
        data["random"] = rnd.to_dict()
    opt = report.optimality
    if opt is not None:
        data["optimal"] = {"mean_steps": opt.optimal_mean_steps, "mean_return": opt.optimal_return}
        data["optimality_gap"] = opt.gap
        data["policy_agreement"] = opt.agreement
    data["eval"].pop("optimality", None)
    if out:
        data["saved"] = out
    if plot:
        data["plot"] = plot
    if as_json:
        _print_json(data)
        return
    ev = data["eval"]
    click.echo(f"Training finished: {data['env']}, {algo}, {episodes:,} episodes, "
               f"{result.steps:,} steps in {result.seconds:.3f} s "
               f"({result.steps_per_second:,.0f} steps/s)")  # fmt: skip
    if "random" in data:
        r = data["random"]
        click.echo(f"Random agent:  {r['mean_steps']:.1f} timesteps and "
                   f"{r['mean_penalties']:.1f} penalties per episode")  # fmt: skip
    click.echo(f"Trained agent, {eval_episodes} episodes: {ev['mean_steps']:.2f} timesteps and "
               f"{ev['mean_penalties']:.2f} penalties per episode, success "
               f"{ev['success_rate']:.0%}, mean return {ev['mean_return']:.2f}")  # fmt: skip
    if opt is not None:
        click.echo(f"Exact: the greedy policy takes {opt.policy_mean_steps:.2f} steps on "
                   f"average (optimum {opt.optimal_mean_steps:.2f}), optimality gap "
                   f"{opt.gap:.4g}, optimal action in {opt.agreement:.2%} of "
                   f"{opt.states_checked} states")  # fmt: skip
    if out:
        click.echo(f"Saved to {out}")


def _train_tictactoe(
    ctx: click.Context, opponent: str | None, side: str, out: str | None, as_json: bool
) -> None:
    from click.core import ParameterSource

    from qlearn.agents.tictactoe import TicTacToeTraining
    from qlearn.cli_tictactoe import train_tictactoe

    given = {
        name: ctx.params[name]
        for name in ("alpha", "gamma", "epsilon", "episodes", "seed")
        if ctx.get_parameter_source(name) is not ParameterSource.DEFAULT
    }
    if (
        ctx.get_parameter_source("algo") is not ParameterSource.DEFAULT
        and ctx.params["algo"] != "q"
    ):
        raise click.BadParameter("tictactoe trains with Q-learning", param_hint="--algo")
    if opponent is not None:
        given["opponent"] = opponent
    config = TicTacToeTraining(**given)
    data = train_tictactoe(config, side, out, as_json)
    if as_json:
        _print_json(data)


@main.command("eval")
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--env", "env_name", help="evaluate on this env instead of the one it was trained on")
@click.option("--episodes", type=int, default=100, show_default=True, callback=_positive,
              help="evaluation episodes")  # fmt: skip
@seed_option
@json_option
def eval_(model: str, env_name: str | None, episodes: int, seed: int, as_json: bool) -> None:
    """Evaluate a saved agent (MODEL, written by `qlearn train --out`: a tabular .npz
    or a DQN .safetensors)."""
    from qlearn.agents.tabular import TabularAgent
    from qlearn.evaluate import evaluate
    from qlearn.mdp import as_problem

    if model.endswith(".safetensors"):
        from qlearn.agents.dqn import DQN

        agent: Any = DQN.load(model)
    else:
        agent = TabularAgent.load(model)
    name = env_name or agent.env_id
    if not name:
        raise ValueError(f"{model} does not say which env it was trained on: give --env")
    problem = as_problem(name, **({} if env_name else agent.env_kwargs))
    report = evaluate(agent, problem, episodes=episodes, seed=seed)
    if as_json:
        _print_json({"model": model, "env": name, "algo": agent.algorithm, **report.to_dict()})
        return
    click.echo(f"{model}: {agent!r} on {name}")
    click.echo(f"{episodes} episodes: mean return {report.mean_return:.2f} "
               f"(std {report.std_return:.2f}), {report.mean_steps:.2f} steps, "
               f"{report.mean_penalties:.2f} penalties, success {report.success_rate:.0%}, "
               f"truncated {report.truncation_rate:.0%}")  # fmt: skip
    opt = report.optimality
    if opt is not None:
        click.echo(f"Exact: optimality gap {opt.gap:.4g}, mean steps {opt.policy_mean_steps:.2f} "
                   f"(optimum {opt.optimal_mean_steps:.2f}), optimal action in "
                   f"{opt.agreement:.2%} of {opt.states_checked} states")  # fmt: skip


@main.command()
@click.argument("env")
@click.option("--gamma", type=float, default=0.6, show_default=True, help=_HELP["gamma"])
@click.option("--method", type=click.Choice(["value", "policy"]), default="value",
              show_default=True, help="value iteration or policy iteration")  # fmt: skip
@json_option
def plan(env: str, gamma: float, method: str, as_json: bool) -> None:
    """Solve ENV exactly from its model (value or policy iteration)."""
    from qlearn.mdp import FiniteMDP
    from qlearn.planning import evaluate_policy, policy_iteration, value_iteration

    mdp = FiniteMDP.from_gymnasium(env)
    solve = value_iteration if method == "value" else policy_iteration
    t0 = time.perf_counter()
    result = solve(mdp, gamma)
    seconds = time.perf_counter() - t0
    exact = evaluate_policy(mdp, result.policy)
    data = {
        "env": mdp.env_id, "method": method, "gamma": gamma, "iterations": result.iterations,
        "seconds": seconds, "states": mdp.n_states, "actions": mdp.n_actions,
        "mean_return": exact.expected_return, "mean_steps": exact.expected_length,
        "start_value": float(mdp.initial @ result.V), "policy": result.policy.tolist(),
    }  # fmt: skip
    if as_json:
        _print_json(data)
        return
    click.echo(f"{method} iteration on {mdp.env_id} ({mdp.n_states} states, {mdp.n_actions} "
               f"actions), gamma {gamma}: {result.iterations} iterations in "
               f"{seconds * 1000:.1f} ms")  # fmt: skip
    click.echo(f"Optimal policy: expected return {exact.expected_return:.4f}, expected episode "
               f"length {exact.expected_length:.4f} steps")  # fmt: skip


@main.command()
@click.argument("start")
@click.argument("end")
@click.option(
    "--layout",
    type=click.Path(dir_okay=False),
    help="CSV or JSON file of corridors or a reward matrix (default: the seminar's)",
)
@click.option("--gamma", type=float, default=0.75, show_default=True, help=_HELP["gamma"])
@click.option("--alpha", type=float, default=0.9, show_default=True, help=_HELP["alpha"])
@click.option("--iterations", type=int, default=1000, show_default=True, callback=_positive,
              help="training iterations (one random move each)")  # fmt: skip
@seed_option
@json_option
def route(
    start: str, end: str, layout: str | None, gamma: float, alpha: float, iterations: int,
    seed: int, as_json: bool,
) -> None:  # fmt: skip
    """The factory robot: the best route from START to END (locations L1..L9)."""
    from qlearn.agents.routes import optimal_route

    result = optimal_route(start, end, layout=layout, gamma=gamma, alpha=alpha,
                           iterations=iterations, seed=seed)  # fmt: skip
    if as_json:
        _print_json({"route": result.route, "locations": list(result.locations),
                     "q": result.q.tolist()})  # fmt: skip
        return
    click.echo("Optimal route: " + " -> ".join(result.route))
    click.echo("Q-table (rows: from, columns: to):")
    width = max(9, max(len(x) for x in result.locations) + 1)
    click.echo(" " * 4 + "".join(f"{x:>{width}}" for x in result.locations))
    for name, row in zip(result.locations, result.q, strict=True):
        cells = "".join(f"{v:>{width}.2f}" if v else f"{'.':>{width}}" for v in row)
        click.echo(f"{name:<4}{cells}")


@main.command()
@click.argument("env", type=click.Choice(["taxi"]))
@click.option("--episodes", type=int, default=100_000, show_default=True, callback=_positive,
              help="episodes for the kernel")  # fmt: skip
@click.option("--python-episodes", type=int, default=2_000, show_default=True,
              callback=_positive, help="episodes for the slow plain-Python loop")  # fmt: skip
@click.option("--seeds", type=int, default=64, show_default=True, callback=_positive,
              help="independent runs for serial versus parallel")  # fmt: skip
@seed_option
@json_option
def bench(env: str, episodes: int, python_episodes: int, seeds: int, seed: int,
          as_json: bool) -> None:  # fmt: skip
    """Speed: the seminar's plain-Python loop against the kernel, and many seeds at once."""
    from qlearn.bench import run_taxi_benchmark

    data = run_taxi_benchmark(episodes=episodes, python_episodes=python_episodes,
                              seeds=seeds, seed=seed)  # fmt: skip
    if as_json:
        _print_json(data)
        return
    py, k, m = data["python_loop"], data["kernel"], data["many_seeds"]
    click.echo(f"Plain-Python loop: {py['episodes']:,} episodes, {py['steps']:,} steps in "
               f"{py['seconds']:.2f} s: {py['steps_per_second']:,.0f} steps/s")  # fmt: skip
    click.echo(f"qlearn kernel:     {k['episodes']:,} episodes, {k['steps']:,} steps in "
               f"{k['seconds'] * 1000:.1f} ms: {k['steps_per_second']:,.0f} steps/s "
               f"({k['ns_per_step']:.1f} ns/step)")  # fmt: skip
    click.echo(f"Speed-up: {data['speedup']:,.0f}x steps per second")
    click.echo(f"{m['runs']} seeds x {m['episodes']:,} episodes: serial "
               f"{m['serial_seconds']:.2f} s, "
               f"parallel on {m['workers']} cores {m['parallel_seconds']:.2f} s: "
               f"{m['parallel_speedup']:.2f}x")  # fmt: skip


def _add_game_commands() -> None:
    from qlearn.cli_tictactoe import play, verify

    main.add_command(verify)
    main.add_command(play)


_add_game_commands()

if __name__ == "__main__":  # pragma: no cover
    main()
