"""The qlearn command: a thin shell over the public API, one module per command group.

The root registers every group: ``train`` (tabular), ``dqn``, ``eval``, ``plan``,
``bench``, and the applications' own (``route``, ``tictactoe``, ``play``). No
algorithm code lives here.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import click

from qlearn.apps.factory.cli import route
from qlearn.apps.news.cli import news
from qlearn.apps.tictactoe.cli import group as tictactoe_group
from qlearn.apps.tictactoe.cli import play_group
from qlearn.apps.traffic.cli import corridor, traffic
from qlearn.apps.webconfig.cli import webconfig
from qlearn.cli.bench import bench
from qlearn.cli.dqn import dqn
from qlearn.cli.evaluate import eval_
from qlearn.cli.plan import plan
from qlearn.cli.serve import serve
from qlearn.cli.sweep import sweep
from qlearn.cli.train import train
from qlearn.errors import UserError


class _Root(click.Group):
    """A user's mistake: one line on stderr and exit code 2. A bug: a traceback."""

    def main(self, *args: Any, **kwargs: Any) -> Any:  # noqa: D102
        try:
            return super().main(*args, standalone_mode=False, **kwargs)  # type: ignore[call-overload]
        except click.exceptions.Exit as e:
            sys.exit(e.exit_code)
        except (click.exceptions.Abort, KeyboardInterrupt):
            click.echo("qlearn: interrupted", err=True)
            sys.exit(130)
        except click.exceptions.NoArgsIsHelpError as e:  # a group without its command
            click.echo(e.ctx.get_help() if e.ctx else "")
            click.echo("qlearn: error: give a command (listed above)", err=True)
            sys.exit(2)
        except click.UsageError as e:
            hint = f" (try '{e.ctx.command_path} --help')" if e.ctx else ""
            message = " ".join(e.format_message().split())  # one line, always
            click.echo(f"qlearn: error: {message}{hint}", err=True)
            sys.exit(2)
        except click.ClickException as e:
            click.echo(f"qlearn: error: {e.format_message()}", err=True)
            sys.exit(2)
        except UserError as e:
            click.echo(f"qlearn: error: {e}", err=True)
            sys.exit(2)
        except MemoryError:
            click.echo(
                "qlearn: error: out of memory: ask for less (fewer episodes, smaller "
                "tables or networks)",
                err=True,
            )
            sys.exit(2)
        except OSError as e:
            if e.filename is None:  # not about a path the user gave: a bug, or worse
                raise
            click.echo(f"qlearn: error: {e.filename}: {e.strerror}", err=True)
            sys.exit(2)

    def invoke(self, ctx: click.Context) -> Any:  # noqa: D102
        try:
            return super().invoke(ctx)
        except BrokenPipeError:  # the reader went away (`qlearn ... | head`): stop quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            raise click.exceptions.Exit(0) from None


@click.group(cls=_Root, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="qlearn")
def main() -> None:
    """Q-learning at native speed, checked against the exact optimum."""


for command in (
    train,
    dqn,
    eval_,
    plan,
    route,
    tictactoe_group,
    play_group,
    traffic,
    corridor,
    news,
    webconfig,
    serve,
    sweep,
    bench,
):
    main.add_command(command)
