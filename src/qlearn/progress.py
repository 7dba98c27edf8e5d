"""Long work shows a progress bar; short work shows nothing."""

from __future__ import annotations

import time
from collections.abc import Callable

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

# Work estimated to take longer than this gets a bar.
BAR_AFTER_SECONDS = 2.0


def run_in_chunks(
    run: Callable[[int, int], None], total: int, progress: bool | None, label: str
) -> None:
    """Call ``run(lo, hi)`` over [0, total) in chunks; a progress bar when it is long.

    Chunking never changes results: the kernels carry their state across calls.
    With ``progress=None`` the bar appears when the work is estimated past ~2 s.

    Example:
        >>> done = []
        >>> run_in_chunks(lambda lo, hi: done.append((lo, hi)), 10, False, "demo")
        >>> done
        [(0, 1), (1, 10)]
    """
    first = min(total, max(1, total // 100), 2_000)
    t0 = time.perf_counter()
    run(0, first)
    if first == total:
        return
    per_item = (time.perf_counter() - t0) / first
    left = total - first
    if progress is False or (progress is None and per_item * left < BAR_AFTER_SECONDS):
        run(first, total)
        return
    chunk = max(1, int(0.2 / max(per_item, 1e-12)))
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
    with Progress(*columns, TimeRemainingColumn(), transient=True) as bar:
        task = bar.add_task(label, total=total, completed=first)
        lo = first
        while lo < total:
            hi = min(total, lo + chunk)
            run(lo, hi)
            bar.update(task, completed=hi)
            lo = hi
