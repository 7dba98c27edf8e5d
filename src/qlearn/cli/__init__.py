"""The qlearn command: a thin shell over the public API, one module per command group.

The root registers every group: ``train`` (tabular), ``dqn``, ``eval``, ``plan``,
``bench``, and the applications' own (``route``, ``tictactoe``, ``play``). No
algorithm code lives here.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
from typing import Any, NoReturn

import click

import qlearn.apps  # noqa: F401  (declares every application)
from qlearn.application import applications
from qlearn.cli.bench import bench
from qlearn.cli.book import book
from qlearn.cli.dqn import dqn
from qlearn.cli.evaluate import eval_
from qlearn.cli.export import export
from qlearn.cli.plan import plan
from qlearn.cli.serve import serve
from qlearn.cli.sweep import sweep
from qlearn.cli.train import train
from qlearn.errors import UserError

# An OSError with no file name and one of these numbers comes from writing the
# output (stdout or stderr to a full disk, a file too big, a device gone).
_OUTPUT_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO}


def _say(line: str) -> None:
    """One line on stderr, where it can be written (a full stderr loses it)."""
    with contextlib.suppress(OSError):
        click.echo(line, err=True)


def _silence_stdout() -> None:
    """stdout to /dev/null: what is still buffered goes nowhere at exit instead of
    failing again there."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _output_failed(e: OSError) -> NoReturn:
    _silence_stdout()
    _say(f"qlearn: error: cannot write the output: {e.strerror}")
    sys.exit(2)


def _flush_stdout() -> None:
    """Write out what stdout holds now, so that a write error is this command's one
    line and exit code 2, not a message at the interpreter's exit."""
    try:
        if sys.stdout is not None:
            sys.stdout.flush()
    except BrokenPipeError:  # the reader went away: quiet, as in invoke
        _silence_stdout()
    except OSError as e:
        _output_failed(e)


class _Root(click.Group):
    """A user's mistake: one line on stderr and exit code 2. A bug: a traceback."""

    def main(self, *args: Any, **kwargs: Any) -> Any:  # noqa: D102
        try:
            result = super().main(*args, standalone_mode=False, **kwargs)  # type: ignore[call-overload]
            _flush_stdout()
            return result
        except click.exceptions.Exit as e:
            _flush_stdout()
            sys.exit(e.exit_code)
        except (click.exceptions.Abort, KeyboardInterrupt):
            _say("qlearn: interrupted")
            sys.exit(130)
        except click.exceptions.NoArgsIsHelpError as e:  # a group without its command
            with contextlib.suppress(OSError):
                click.echo(e.ctx.get_help() if e.ctx else "")
            _say("qlearn: error: give a command (listed above)")
            sys.exit(2)
        except click.UsageError as e:
            hint = f" (try '{e.ctx.command_path} --help')" if e.ctx else ""
            message = " ".join(e.format_message().split())  # one line, always
            _say(f"qlearn: error: {message}{hint}")
            sys.exit(2)
        except click.ClickException as e:
            _say(f"qlearn: error: {e.format_message()}")
            sys.exit(2)
        except UserError as e:
            _say(f"qlearn: error: {e}")
            sys.exit(2)
        except MemoryError:
            _say(
                "qlearn: error: out of memory: ask for less (fewer episodes, smaller "
                "tables or networks)"
            )
            sys.exit(2)
        except OSError as e:
            if e.filename is None and e.errno in _OUTPUT_ERRNOS:
                _output_failed(e)
            if e.filename is None:  # not about a path the user gave: a bug, or worse
                raise
            _say(f"qlearn: error: {e.filename}: {e.strerror}")
            sys.exit(2)

    def invoke(self, ctx: click.Context) -> Any:  # noqa: D102
        try:
            return super().invoke(ctx)
        except BrokenPipeError:  # the reader went away (`qlearn ... | head`): stop quietly
            _silence_stdout()
            raise click.exceptions.Exit(0) from None


@click.group(cls=_Root, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="qlearn")
def main() -> None:
    """Q-learning at native speed, checked against the exact optimum."""


for command in (train, dqn, eval_, export, plan, serve, sweep, bench, book):
    main.add_command(command)
for app in applications():  # each application's own commands, as it declares them
    for command in app.load_commands():
        main.add_command(command)
