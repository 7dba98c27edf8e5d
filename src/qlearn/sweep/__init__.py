"""``qlearn sweep``: many settings and seeds at once, on this machine or a Ray cluster.
A surface: spec.py the TOML spec and its trials, trials.py training and measuring
them, run.py the table, resume and summary, ray_backend.py the Ray cluster (the ray
extra), plots.py the pictures."""

from qlearn.sweep.run import SweepResult, bootstrap, summarize, sweep
from qlearn.sweep.spec import SweepSpec, Trial, load_spec, parse_spec

__all__ = [
    "SweepResult",
    "SweepSpec",
    "Trial",
    "bootstrap",
    "load_spec",
    "parse_spec",
    "summarize",
    "sweep",
]
