"""Planning benchmark: `python benchmarks/bench_planning.py [--sizes ...] [--json]`, as
`qlearn bench planning` (needs the bench extra: QuantEcon)."""

import sys

from qlearn.cli import main

if __name__ == "__main__":
    main(["bench", "planning", *sys.argv[1:]])
