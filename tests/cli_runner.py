"""The qlearn command run in this process (click's runner), answering as
``subprocess.run`` does: ``returncode``, ``stdout``, ``stderr``.

A subprocess costs a Python start and qlearn's imports (about 1.5 s of a core) a
call; in process a call costs only its work. The installed command itself, as a
separate process, is still run by the commands of the README and the documentation
(tests/test_readme.py, tests/docs/test_site.py) and
by the attacks on processes, signals and pipes (tests/attacks/test_processes.py).
A bug's exception is raised here (the test fails with its traceback), as a
subprocess would have printed one.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass

from click.testing import CliRunner

from qlearn.cli import main


@dataclass(frozen=True)
class Completed:
    args: list[str]
    returncode: int
    stdout: str
    stderr: str


@contextlib.contextmanager
def _chdir(folder: object) -> Iterator[None]:  # contextlib.chdir is Python 3.11's
    before = os.getcwd()
    os.chdir(str(folder))
    try:
        yield
    finally:
        os.chdir(before)


def run_cli(*args: object, cwd: object = None) -> Completed:
    """``qlearn ARGS`` in folder ``cwd`` (default: the current one)."""
    argv = [str(a) for a in args]
    with _chdir(cwd or os.getcwd()):
        result = CliRunner().invoke(main, argv, prog_name="qlearn")
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return Completed(argv, result.exit_code, result.stdout, result.stderr)
