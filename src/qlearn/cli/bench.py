"""``qlearn bench taxi``: the seminar's plain-Python loop against the kernel, and many
seeds at once; ``qlearn bench planning``: exact planning against QuantEcon;
``qlearn bench scale``: the TD kernel on big models, the layout before the packed
table against it; ``qlearn bench dyna``: Dyna's kernel against the book's companion
code's loop; ``qlearn bench traces``: tile-coded SARSA and Sarsa(lambda) on Mountain
Car against the companion code's. Each side by side in one process."""

from __future__ import annotations

from typing import Any

import click

from qlearn.bench.dyna import run_dyna_benchmark
from qlearn.bench.planning import run_planning_benchmark
from qlearn.bench.scale import RULES, run_scale_benchmark
from qlearn.bench.taxi import run_taxi_benchmark
from qlearn.bench.traces import run_traces_benchmark
from qlearn.console import (
    SizesType,
    int_range_option,
    json_option,
    option,
    positive_int_option,
    print_json,
    seed_option,
    tol_option,
)
from qlearn.errors import RANDOM_STATE_SEEDS, shown


def _check_sizes(sizes: list[int]) -> None:
    if not sizes or min(sizes) < 2 or max(sizes) > 10_000_000:
        raise click.BadParameter(
            f"{','.join(map(str, sizes)) or 'nothing'}: give state counts from 2 to 10000000",
            param_hint="'--sizes'",
        )


@click.group()
def bench() -> None:
    """Speed, measured side by side in one process."""


@bench.command("taxi")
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
@positive_int_option(
    "--repeats",
    section="Options",
    default=3,
    maximum=100,
    help="runs of each side, taken in turn; each side's fastest is kept",
)
@seed_option(section="Options")
@json_option(section="Options")
def taxi(
    episodes: int, python_episodes: int, seeds: int, repeats: int, seed: int, as_json: bool
) -> None:
    """Speed: the seminar's plain-Python loop against the kernel, and many seeds at once."""
    data = run_taxi_benchmark(
        episodes=episodes, python_episodes=python_episodes, seeds=seeds, seed=seed, repeats=repeats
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
    runs = ", ".join(f"{x:,.0f}x" for x in data["speedups"])
    click.echo(
        f"Speed-up: {data['speedup']:,.0f}x steps per second "
        f"(fastest of {data['repeats']} runs a side; run by run {runs})"
    )
    click.echo(
        f"{m['runs']} seeds x {m['episodes']:,} episodes: serial {m['serial_seconds']:.2f} s, "
        f"parallel on {m['workers']} cores {m['parallel_seconds']:.2f} s: "
        f"{m['parallel_speedup']:.2f}x"
    )


@bench.command("planning")
@option(
    "--sizes",
    type=SizesType("state counts like 1000,10000"),
    default="1000,10000,100000,1000000",
    show_default=True,
    help="states of the random MDPs, comma-separated",
)
@int_range_option(
    "--frozen-lake",
    low=2,
    high=2_000,
    default=500,
    help="side of the generated FrozenLake map (two at least: start and goal apart)",
)
@tol_option("the guarantee both solvers stop at, relative to max |V|")
@seed_option(section="Options")
@json_option(section="Options")
def planning(sizes: list[int], frozen_lake: int, tol: float, seed: int, as_json: bool) -> None:
    """Value iteration and modified policy iteration against QuantEcon's DiscreteDP."""

    def line(row: dict[str, Any]) -> None:
        if as_json:
            return
        vi, qvi = row["qlearn_vi"], row["quantecon_vi"]
        mpi, qmpi = row["qlearn_mpi"], row["quantecon_mpi"]
        click.echo(
            f"{row['case']}: VI {vi['per_sweep'] * 1e3:.3f} ms/sweep x {vi['sweeps']} = "
            f"{vi['seconds']:.2f} s (QuantEcon {qvi['per_sweep'] * 1e3:.3f} x {qvi['sweeps']} = "
            f"{qvi['seconds']:.2f} s: {row['vi_per_sweep_ratio']:.1f}x per sweep); "
            f"MPI {mpi['seconds']:.3f} s (QuantEcon {qmpi['seconds']:.3f} s: "
            f"{row['mpi_ratio']:.1f}x); largest difference in V "
            f"{row['max_relative_difference']:.1e} (relative)"
        )

    _check_sizes(sizes)
    rows = run_planning_benchmark(
        sizes=sizes, frozen_lake_size=frozen_lake, tol=tol, seed=seed, report=line
    )
    if as_json:
        print_json({"cases": rows})


@bench.command("scale")
@option(
    "--sizes",
    type=SizesType("state counts like 500,100000"),
    default="500,10000,100000,1000000",
    show_default=True,
    help="states of the random MDPs (4 actions), comma-separated",
)
@positive_int_option(
    "--outcomes",
    section="Options",
    default=2,
    maximum=16,
    help="outcomes an action; 1: float32 rewards, so fit reads the 8-byte step table",
)
@option(
    "--rules",
    type=click.STRING,
    default=",".join(RULES),
    show_default=True,
    section="Options",
    help=f"TD rules, comma-separated: {', '.join(RULES)}",
)
@positive_int_option(
    "--episodes", section="Options", default=20_000, maximum=10_000_000, help="episodes a run"
)
@positive_int_option(
    "--repeats", section="Options", default=3, maximum=100, help="runs a side; the fastest counts"
)
@option(
    "--taxi/--no-taxi",
    default=True,
    show_default=True,
    section="Options",
    help="also Taxi under Q-learning",
)
@seed_option(section="Options")
@json_option(section="Options")
def scale(
    sizes: list[int],
    outcomes: int,
    rules: str,
    episodes: int,
    repeats: int,
    taxi: bool,
    seed: int,
    as_json: bool,
) -> None:
    """The TD kernel as the model grows: four separate arrays against the packed table,
    and each against the memory's floor: a walk through the same packed table that
    draws an action and an outcome, follows s' and reads and writes s''s Q row, each
    step waiting on the last, learning nothing (the kernel's ratio to it is printed)."""

    def line(row: dict[str, Any]) -> None:
        if as_json:
            return
        floor = row["floor_ns_per_step"]
        floor = (
            "no floor: one outcome"
            if floor is None
            else f"memory floor {floor:.1f} ns/step, kernel {row['kernel_to_floor']:.2f}x it"
        )
        click.echo(
            f"{row['case']:>9} {row['rule']:<15} {row['separate_ns_per_step']:7.1f} ns/step -> "
            f"{row['packed_ns_per_step']:7.1f} ns/step ({row['speedup']:.2f}x, reading the "
            f"{row['packed_reads']}), same table "
            f"({floor}); "
            f"model {row['model_mb_separate']:.1f} MB -> {row['model_mb_packed']:.1f} MB, "
            f"peak building {row['peak_build_mb']:.0f} MB, fitting {row['peak_fit_mb']:.0f} MB"
        )

    _check_sizes(sizes)
    names = [r.strip() for r in rules.split(",")]
    unknown = [r for r in names if r not in RULES]  # an empty one too: 'q,,' names none twice
    if unknown:
        raise click.BadParameter(
            f"{shown(unknown[0])}: give TD rules from {', '.join(RULES)}",
            param_hint="'--rules'",
        )
    rows = run_scale_benchmark(
        sizes=sizes,
        rules=names,
        outcomes=outcomes,
        episodes=episodes,
        repeats=repeats,
        taxi=taxi,
        seed=seed,
        report=line,
    )
    if as_json:
        print_json({"cases": rows})


def side_by_side_options(episodes: int, most: int) -> Any:
    """The options of a benchmark against a port of the book's code: --episodes (a run,
    from scratch), --repeats (each side's fastest kept), --seed, --json."""

    def decorate(command: Any) -> Any:
        for decorator in reversed(
            (
                positive_int_option("--episodes", section="Options", default=episodes,
                                    maximum=most, help="episodes a run, from scratch"),
                positive_int_option("--repeats", section="Options", default=3, maximum=100,
                                    help="runs of each side, taken in turn; each side's "
                                    "fastest is kept"),
                seed_option(section="Options", maximum=RANDOM_STATE_SEEDS),
                json_option(section="Options"),
            )
        ):  # fmt: skip
            command = decorator(command)
        return command

    return decorate


@bench.command("dyna")
@side_by_side_options(10, 10_000)
def dyna(episodes: int, repeats: int, seed: int, as_json: bool) -> None:
    """Speed: Dyna-Q (n = 50) and prioritized sweeping (n = 5) on the Dyna maze, the
    book's companion code's plain-Python loop (chapter08/maze.py, ported operation for
    operation) against qlearn's kernel, in updates per second."""
    data = run_dyna_benchmark(episodes=episodes, seed=seed, repeats=repeats)
    if as_json:
        print_json(data)
        return
    for name, label in (("dyna_q", "Dyna-Q"), ("prioritized_sweeping", "Prioritized sweeping")):
        d = data[name]
        click.echo(
            f"{label} (n = {d['planning_steps']}), {episodes} episodes a run: book-style loop "
            f"{d['book_style']['updates_per_second']:,.0f} updates/s, qlearn "
            f"{d['qlearn']['updates_per_second']:,.0f} updates/s: {d['ratio']:,.0f}x"
        )


@bench.command("traces")
@side_by_side_options(5, 1_000)
def traces(episodes: int, repeats: int, seed: int, as_json: bool) -> None:
    """Speed: semi-gradient SARSA with tile coding and Sarsa(lambda = 0.9) with replacing
    traces on the book's Mountain Car (8 tilings, alpha 0.5/8), the book's companion
    code's plain-Python loop (chapter10/ and chapter12/mountain_car.py, ported operation
    for operation) against qlearn's kernel, in steps per second."""
    data = run_traces_benchmark(episodes=episodes, seed=seed, repeats=repeats)
    if as_json:
        print_json(data)
        return
    for name, label in (
        ("semi_gradient_sarsa", "Semi-gradient SARSA"),
        ("sarsa_lambda", "Sarsa(lambda)"),
    ):
        d = data[name]
        click.echo(
            f"{label} (lambda = {d['lam']:g}), {episodes} episodes a run: book-style loop "
            f"{d['book_style']['steps_per_second']:,.0f} steps/s, qlearn "
            f"{d['qlearn']['steps_per_second']:,.0f} steps/s: {d['ratio']:,.0f}x"
        )
