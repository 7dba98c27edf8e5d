"""TD learning on big models: `python benchmarks/bench_scale.py [--sizes ...] [--json]`, as
`qlearn bench scale` (the kernel on four separate arrays against the packed table)."""

import sys

from qlearn.cli import main

if __name__ == "__main__":
    main(["bench", "scale", *sys.argv[1:]])
