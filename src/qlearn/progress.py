"""Long work shows a progress bar; short work shows nothing."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

# Work estimated to take longer than this gets a bar.
BAR_AFTER_SECONDS = 2.0


def bar_console() -> Console:
    """Where every bar is drawn: standard error, so that what a command prints on
    standard output (its report, its --json) stays the same however long it took
    (rich's own default is standard output, where a finished bar leaves a blank line).

    Examples
    --------
    >>> bar_console().stderr
    True
    """
    return Console(stderr=True)


def run_in_chunks(
    run: Callable[[int, int], None], total: int, progress: bool | None, label: str
) -> None:
    """Call ``run(lo, hi)`` over [0, total) in chunks; a progress bar when it is long.

    Chunking never changes results: the kernels carry their state across calls.
    With ``progress=None`` the bar appears when the work is estimated past ~2 s.

    Examples
    --------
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
    with Progress(*columns, TimeRemainingColumn(), transient=True, console=bar_console()) as bar:
        task = bar.add_task(label, total=total, completed=first)
        lo = first
        while lo < total:
            hi = min(total, lo + chunk)
            run(lo, hi)
            bar.update(task, completed=hi)
            lo = hi


class TrialBar:
    """A bar over a known count of items that finish in batches (a sweep's trials):
    shown once the work so far says the rest will take past ~2 s (or always, or never,
    with ``enabled`` True or False).

    Examples
    --------
    >>> with TrialBar(3, False, "demo") as bar:
    ...     bar.advance(3)
    >>> bar.done
    3
    """

    def __init__(self, total: int, enabled: bool | None, label: str) -> None:
        self.total, self.enabled, self.label = total, enabled, label
        self.done, self.t0 = 0, time.perf_counter()
        self._bar: Progress | None = None
        self._task: Any = None

    def __enter__(self) -> TrialBar:
        if self.enabled:
            self._start()
        return self

    def _start(self) -> None:
        columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
        self._bar = Progress(*columns, TimeRemainingColumn(), transient=True, console=bar_console())
        self._bar.start()
        self._task = self._bar.add_task(self.label, total=self.total, completed=self.done)

    def advance(self, n: int) -> None:
        self.done += n
        if self._bar is None and self.enabled is None and 0 < self.done < self.total:
            spent = time.perf_counter() - self.t0
            if spent / self.done * (self.total - self.done) > BAR_AFTER_SECONDS:
                self._start()
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done)

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._bar is not None:
            self._bar.stop()


class ConvergenceBar:
    """A bar for work that stops at a tolerance rather than a count: shown once the
    work has run past ~2 s (``enabled=None``), always (True) or never (False), its
    length estimated from how fast the residual has fallen so far.

    Examples
    --------
    >>> with ConvergenceBar("value iteration", enabled=False) as bar:
    ...     for sweep, residual in enumerate([1.0, 0.1, 0.01], start=1):
    ...         bar.update(sweep, residual, target=1e-3)
    >>> bar.estimated_total
    4
    """

    def __init__(self, label: str, *, enabled: bool | None = None) -> None:
        self.label, self.enabled = label, enabled
        self.estimated_total = 0
        self._start = time.perf_counter()
        self._first: tuple[int, float] | None = None
        self._bar: Progress | None = None

    def __enter__(self) -> ConvergenceBar:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        if self._bar is not None:
            self._bar.stop()

    def update(self, done: int, residual: float, target: float) -> None:
        """``done`` sweeps so far, the last one's ``residual``; the work stops at ``target``."""
        if self._first is None:
            self._first = (done, residual)
        self.estimated_total = done + self._left(done, residual, target)
        late = time.perf_counter() - self._start > BAR_AFTER_SECONDS
        if self._bar is None and (self.enabled or (self.enabled is None and late)):
            columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn())
            self._bar = Progress(
                *columns, TimeRemainingColumn(), transient=True, console=bar_console()
            )
            self._bar.start()
            self._task = self._bar.add_task(self.label, total=self.estimated_total)
        if self._bar is not None:
            self._bar.update(self._task, completed=done, total=self.estimated_total)

    def _left(self, done: int, residual: float, target: float) -> int:
        """Sweeps still to go if the residual keeps falling at its rate so far."""
        assert self._first is not None
        first_done, first = self._first
        if residual <= target:
            return 0
        if done == first_done or not 0 < residual < first:
            return done  # no rate yet: guess as many again
        rate = (math.log(first) - math.log(residual)) / (done - first_done)
        left = (math.log(residual) - math.log(max(target, 1e-300))) / rate
        return math.ceil(left - 1e-9)  # 2.0000000001 sweeps are 2
