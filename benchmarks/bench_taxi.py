"""Taxi speed benchmark: `python benchmarks/bench_taxi.py [--json]`, as `qlearn bench taxi`."""

import sys

from qlearn.cli import main

if __name__ == "__main__":
    main(["bench", "taxi", *sys.argv[1:]])
