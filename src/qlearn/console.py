"""What every qlearn command shares (click): JSON output, the --seed and --json
options, help grouped into sections, the one sequence of an application command
(``run_report``), and options generated from a config dataclass
whose field docs become their help (CleanRL's way). ``qlearn.cli`` and the
applications' command groups both build on it."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import typing
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Protocol, TypeVar

import click

from qlearn.errors import UserError, shown
from qlearn.evaluate import EvalReport
from qlearn.io import check_writable, replacing_models
from qlearn.schedules import Schedule

F = TypeVar("F", bound=Callable[..., Any])


def json_safe(x: Any) -> Any:
    """``x`` with inf and nan spelled as JSON can carry them ("inf", "-inf", null)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x


def print_report_json(data: dict[str, Any], plot: str | None) -> None:
    """A command's report as JSON, naming the plot it wrote (if any)."""
    print_json({**data, "plot": plot} if plot else data)


class Report(Protocol):
    """What an application's report offers its command: its figures as JSON."""

    def to_json(self) -> dict[str, Any]: ...


R = TypeVar("R", bound=Report)


def run_report(
    make: Callable[[], R],
    lines: Callable[[R], Iterable[str]],
    *,
    as_json: bool,
    plot: str | None = None,
    draw: Callable[[R, str], object] | None = None,
) -> R:
    """Every application command's one sequence: check the plot's path before any
    work, ``make`` the report (solve, score), ``draw`` its figure to ``plot``, then
    print it as JSON (naming the plot) or as ``lines`` of text (and the plot's path).

    Examples
    --------
    >>> class Half:
    ...     def to_json(self): return {"value": 0.5}
    >>> _ = run_report(Half, lambda r: ["value 0.5"], as_json=False)
    value 0.5
    >>> _ = run_report(Half, lambda r: [], as_json=True)
    {
      "value": 0.5
    }
    """
    writable_file(plot, "--plot")
    report = make()
    if plot and draw is not None:
        draw(report, plot)
    if as_json:
        print_report_json(report.to_json(), plot)
        return report
    for line in lines(report):
        click.echo(line)
    if plot:
        click.echo(f"Plot: {plot}")
    return report


def print_json(obj: dict[str, Any]) -> None:
    """Print ``obj`` as one indented JSON object."""
    click.echo(json.dumps(json_safe(obj), indent=2))


class SectionOption(click.Option):
    """An option that says which section of the help it belongs to."""

    def __init__(self, *args: Any, section: str = "Options", **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.section = section


class SectionedCommand(click.Command):
    """A command whose --help lists its options section by section."""

    def format_options(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        sections: dict[str, list[tuple[str, str]]] = {}
        for param in self.get_params(ctx):
            if not isinstance(param, click.Option):  # arguments are in the usage line
                continue
            record = param.get_help_record(ctx)
            if record is not None:
                section = getattr(param, "section", "Options")
                sections.setdefault(section, []).append(record)
        for name, records in sections.items():
            with formatter.section(name):
                formatter.write_dl(records)


def option(*names: str, section: str = "Options", **kwargs: Any) -> Callable[[F], F]:
    """``click.option`` in a help section."""
    return click.option(*names, cls=SectionOption, section=section, **kwargs)


def seed_option(
    default: int | None = 0, section: str = "Run", maximum: int | None = None
) -> Callable[[F], F]:
    """--seed: 0 or more (at most ``maximum`` where the seeded code has a bound)."""
    return option(
        "--seed",
        type=click.IntRange(min=0, max=maximum),
        default=default,
        section=section,
        show_default=default is not None,
        help="seed for every random stream",
    )


def json_option(section: str = "Output") -> Callable[[F], F]:
    return option(
        "--json",
        "as_json",
        is_flag=True,
        section=section,
        help="print the result as one JSON object",
    )


def tol_option(help: str, section: str = "Options") -> Callable[[F], F]:
    """--tol: the distance to V* a planner stops at, relative to max |V|."""
    return option(
        "--tol",
        type=FiniteFloatRange(min=1e-15, max=1e-2),
        default=1e-10,
        show_default=True,
        section=section,
        help=help,
    )


def int_range_option(
    *names: str, low: int, high: int, default: int, help: str, section: str = "Options"
) -> Callable[[F], F]:
    """A whole-number option in low..high, its range in its help."""
    return option(
        *names,
        type=click.IntRange(low, high),
        default=default,
        show_default=True,
        section=section,
        help=f"{help}, {low:,} to {high:,}",
    )


def positive_int_option(
    *names: str, section: str, default: int, help: str, maximum: int | None = None
) -> Callable[[F], F]:
    return option(
        *names,
        type=click.IntRange(min=1, max=maximum),
        default=default,
        show_default=True,
        section=section,
        help=help,
    )


_PACKAGE = Path(__file__).resolve().parent  # the installed qlearn


def writable_file(
    path: str | None, what: str, *, model: str | None = None, stdout: bool = False
) -> None:
    """A UserError now, before any work, if ``path`` cannot be written later: the one
    rule of every output (``qlearn.io.check_writable``: not a folder, a device, a FIFO
    or a socket; a symlink is written through; a qlearn model file is replaced only by
    a model of its kind, or with ``--force``; its folder must exist and take a file),
    and never inside the installed package. ``-`` is standard output where the
    command offers it (``stdout``), refused elsewhere.

    Examples
    --------
    >>> writable_file("no/such/x.png", "--plot")
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: --plot no/such/x.png: the folder no/such does not exist
    """
    if path is None:
        return
    if path == "-":
        if stdout:
            return
        raise UserError(f"{what} -: this output cannot go to standard output; give a file name")
    check_writable(path, model=model, what=what)
    _outside_the_package(Path(path), what)


def force_option(section: str = "Output") -> Callable[[F], F]:
    """--force: the command may replace a qlearn model file named as one of its outputs
    of another kind (``qlearn.io.replacing_models`` for the rest of the command)."""

    def enter(ctx: click.Context, param: click.Parameter, value: bool) -> None:
        if value:
            ctx.with_resource(replacing_models())

    return option(
        "--force",
        is_flag=True,
        expose_value=False,
        callback=enter,
        section=section,
        help="replace a qlearn model file named as an output of another kind (a plot, "
        "ONNX, JSON, a model of another kind); without it such a file is kept",
    )


def writable_folder(path: str | os.PathLike[str], what: str) -> None:
    """A UserError now if the folder ``path`` cannot be made or written later: it is a
    file, the nearest folder that exists above it is not writable, or it lies inside
    the installed package. Nothing is made here (a refused command leaves no folder)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"{what} {path} is not a folder")
    existing = p
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise UserError(f"{what} {path}: the folder {existing} is not writable")
    _outside_the_package(p, what)


def _outside_the_package(p: Path, what: str) -> None:
    if Path(os.path.realpath(p)).is_relative_to(_PACKAGE):  # (a loop of links: as given)
        raise UserError(f"{what} {p}: inside the installed qlearn package; write elsewhere")


def distinct_outputs(outputs: dict[str, str | None]) -> None:
    """A UserError if two of a command's outputs (option -> path) are one file: one
    would overwrite the other.

    Examples
    --------
    >>> distinct_outputs({"--out": "a.npz", "--plot": "./a.npz"})
    Traceback (most recent call last):
    ...
    qlearn.errors.UserError: --out and --plot are the same file (./a.npz); give each its own
    """
    seen: dict[Path, str] = {}
    for what, path in outputs.items():
        if path is None:
            continue
        key = Path(os.path.realpath(path))
        if key in seen:
            raise UserError(f"{seen[key]} and {what} are the same file ({path}); give each its own")
        seen[key] = what


def success_text(rate: float | None) -> str:
    """The words "success 100%, " where the env defines success, else nothing."""
    return "" if rate is None else f"success {rate:.0%}, "


def plot_option(help: str = "write the learning curve to this PNG") -> Callable[[F], F]:
    """--plot FILE, and --force (``force_option``): a command that draws may be told to
    replace a model file with its picture."""
    plot = option("--plot", type=click.Path(dir_okay=False), section="Output", help=help)
    force = force_option()
    return lambda f: plot(force(f))


def report_fields(report: EvalReport) -> dict[str, Any]:
    """A trained agent's evaluation as a command prints it in JSON: ``eval`` (without
    the certificate) and, on a model, the certificate's figures at the top level."""
    data: dict[str, Any] = {"eval": report.to_dict()}
    data["eval"].pop("optimality")
    data["eval"].pop("model_optimality", None)  # (a Dyna command reports it on its own)
    opt = report.optimality
    if opt is not None:
        data["optimal"] = {"mean_steps": opt.optimal_mean_steps, "mean_return": opt.optimal_return}
        data["optimality_gap"] = opt.gap
        data["policy_agreement"] = opt.agreement
    return data


class ScheduleType(click.ParamType):
    """A number, or a schedule written kind:start:end:param."""

    name = "NUMBER|SCHEDULE"

    def convert(self, value: Any, param: Any, ctx: Any) -> float | Schedule:
        if isinstance(value, (int, float, Schedule)):
            return value
        try:
            return float(value)
        except ValueError:
            return Schedule.parse(str(value))


class SizesType(click.ParamType):
    """Whole numbers written 64,64: layer sizes, or (``example``) state counts."""

    name = "N,N,..."

    def __init__(self, example: str = "layer sizes like 64,64") -> None:
        self.example = example

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[int, ...]:
        if isinstance(value, tuple):
            return value
        try:
            return tuple(int(x) for x in str(value).split(",") if x.strip())
        except ValueError:
            self.fail(f"{shown(value)}: give {self.example}", param, ctx)


_ASCII_DIGITS = re.compile(r"[0-9]+")  # str.isdigit takes '²', which int() refuses


class SeedsType(click.ParamType):
    """Distinct seeds written as ranges and single seeds: 0-19, or 0,3,7, or 0-4,10."""

    name = "SEEDS"
    most = 100_000

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[int, ...]:
        if isinstance(value, tuple):
            return value
        seeds: list[int] = []
        for piece in str(value).split(","):
            lo, _, hi = piece.strip().partition("-")
            if not (_ASCII_DIGITS.fullmatch(lo) and (_ASCII_DIGITS.fullmatch(hi) or not _)):
                self.fail(f"{shown(value)}: give seeds like 0-19, 0,3,7 or 0-4,10", param, ctx)
            first, last = int(lo), int(hi) if _ else int(lo)
            if last < first:
                self.fail(f"{shown(piece)}: a range runs up, such as 0-19", param, ctx)
            if len(seeds) + last - first + 1 > self.most:
                self.fail(f"{shown(value)}: at most {self.most:,} seeds", param, ctx)
            seeds.extend(range(first, last + 1))
        seen: set[int] = set()
        for s in seeds:
            if s in seen:
                self.fail(f"{shown(value)}: seed {s} is given twice", param, ctx)
            seen.add(s)
        return tuple(seeds)


class FiniteFloatRange(click.FloatRange):
    """click's FloatRange, refusing NaN too (its comparisons let NaN through)."""

    def convert(self, value: Any, param: Any, ctx: Any) -> Any:
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{rv} is not in the range {self._describe_range()}.", param, ctx)
        return rv


def _click_type(hint: Any) -> Any:
    """The click type of a config field's annotation."""
    args = set(typing.get_args(hint)) - {type(None)}
    if Schedule in args:
        return ScheduleType()
    if typing.get_origin(hint) is tuple:
        return SizesType()
    base = args.pop() if len(args) == 1 else hint
    return {float: click.FLOAT, int: click.INT, str: click.STRING}.get(base, click.STRING)


def config_options(
    cls: type,
    *,
    section: str,
    skip: tuple[str, ...] = (),
    per_env: tuple[str, ...] = (),
    unset: tuple[str, ...] = (),
) -> Callable[[F], F]:
    """One option per field of the config dataclass ``cls``: ``--field-name``, its
    default the field's, its help the field's ``metadata["help"]``. The fields in
    ``per_env`` default to None: the command fills in the env's recommended value;
    those in ``unset`` to None too (shown with the field's default), so a command can
    tell an option given from one left out."""
    hints = typing.get_type_hints(cls)

    def decorate(command: F) -> F:
        for f in reversed(dataclasses.fields(cls)):
            if f.name in skip:
                continue
            name = "--" + f.name.replace("_", "-")
            help_text = f.metadata.get("help", "")
            default = f.default
            if hints[f.name] is bool:
                decl = option(
                    f"{name}/--no-{name[2:]}",
                    f.name,
                    default=default,
                    section=section,
                    show_default=True,
                    help=help_text,
                )
            else:
                shown: bool | str = True
                if f.name in per_env:
                    shown, default = f"the env's, else {default}", None
                elif f.name in unset:
                    shown, default = str(default), None
                choices = f.metadata.get("choices")
                decl = option(
                    name,
                    f.name,
                    type=click.Choice(choices) if choices else _click_type(hints[f.name]),
                    default=default,
                    show_default=shown,
                    section=section,
                    help=help_text,
                )
            command = decl(command)
        return command

    return decorate


def config_from(cls: type[Any], params: dict[str, Any]) -> Any:
    """The config dataclass ``cls`` of the options ``config_options`` made."""
    return cls(**{f.name: params[f.name] for f in dataclasses.fields(cls) if f.name in params})
