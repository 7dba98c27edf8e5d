"""`python -m qlearn` is the `qlearn` command."""

from qlearn.cli import main

main()
