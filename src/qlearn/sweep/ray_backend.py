"""The sweep on a Ray cluster (the ``ray`` extra, imported here only): tabular trials in
batches, one task each (a trial is milliseconds: a task each would be all overhead),
DQN trials one task each; the same function runs a batch as locally, so the numbers
are the same. Plain Ray tasks rather than Ray Tune: a sweep here is a fixed grid whose
trials are independent and whose results land in qlearn's own table, and Tune's
Tuner would add its trial runner, its logging and its own result folder around what
one ``ray.remote`` function does."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from typing import Any

import ray

from qlearn.errors import UserError, shown
from qlearn.sweep.spec import SweepSpec, Trial

Batch = Callable[[SweepSpec, list[Trial]], list[dict[str, Any]]]
START_SECONDS: list[float] = []  # Ray's start-up, reported apart from the sweep


def connect(address: str | None) -> None:
    """Join the cluster at ``address``, or start a local one for this process."""
    if ray.is_initialized():
        return
    t0 = time.perf_counter()
    if address is None:
        ray.init(include_dashboard=False, configure_logging=False, log_to_driver=False)
    else:
        try:
            ray.init(address=address, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as e:
            message = " ".join(str(e).split())
            raise UserError(f"no Ray cluster at {shown(address)}: {shown(message, 200)}") from None
    START_SECONDS.append(time.perf_counter() - t0)


def run_on_ray(
    spec: SweepSpec, batches: list[list[Trial]], address: str | None, run_batch: Batch
) -> Iterator[list[dict[str, Any]]]:
    """Submit every batch as a task (one CPU each); yield each batch's rows as it ends."""
    connect(address)
    remote = ray.remote(num_cpus=1)(run_batch)
    pending = [remote.remote(spec, b) for b in batches]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        yield ray.get(ready[0])
