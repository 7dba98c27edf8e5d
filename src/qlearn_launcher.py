"""The first lines the ``qlearn`` command runs, before anything heavy is imported.

Ctrl-C can come at any moment, also while numba, torch or Gymnasium load: from the
first instruction on it prints one line and exits with code 130, and no command
goes on to report success after it. This module lies outside the ``qlearn``
package on purpose: importing anything inside it imports the package first.
"""

from __future__ import annotations

import os
import signal


def _interrupted(signum: int, frame: object) -> None:
    # os._exit, not an exception: an exception raised inside a C callback (numba's
    # compiler calls back into Python) is swallowed and the command would go on.
    os.write(2, b"qlearn: interrupted\n")
    os._exit(130)


# Installed as this module loads: the earliest moment qlearn's own code runs (the
# interpreter's start-up and the search for this module come before it).
signal.signal(signal.SIGINT, _interrupted)


def main() -> None:
    """The ``qlearn`` command."""
    signal.signal(signal.SIGINT, _interrupted)
    from qlearn.cli import main as cli  # the heavy imports, now interruptible

    cli()
