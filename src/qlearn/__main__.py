"""`python -m qlearn` is the `qlearn` command."""

from qlearn_launcher import main

main()
