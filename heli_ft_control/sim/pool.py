"""The one local executor of batch runs: ``imap(fn, tasks, jobs)`` over K worker processes.

A campaign (``sim.campaign``: configs x seeds x controllers -> RunSummary) and a study
(``study.runner``: the points of a spec -> tidy rows) are the same thing at this level, a
function mapped over run tasks; both stream through here. The tasks are consumed lazily
and at most ``WINDOW_PER_JOB`` per worker are in flight, so memory stays bounded in the
number of runs (a ``range`` of seeds of any length costs nothing until it runs). With one
job the tasks run in this process, in order, with no pool.
"""
from __future__ import annotations

import signal
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Callable, Iterable, Iterator, TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: tasks in flight per worker process (enough to keep a worker busy while the caller saves a result)
WINDOW_PER_JOB = 4


def ignore_sigint() -> None:
    """A worker's initializer: Ctrl-C is left to the parent, which stops after the running tasks."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def imap(fn: Callable[[T], R], tasks: Iterable[T], jobs: int = 1, ordered: bool = True,
         initializer: Callable[[], None] | None = None) -> Iterator[tuple[T, R]]:
    """(task, fn(task)) for every task: in the tasks' order (``ordered``) or as each finishes.

    ``fn`` and the tasks must be picklable when ``jobs`` > 1. A task that raises ends the
    iteration with its exception; leaving the iteration early (an exception, Ctrl-C, ``break``)
    cancels the tasks not yet started and waits for the running ones."""
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    if jobs == 1:
        for t in tasks:
            yield t, fn(t)
        return
    window = WINDOW_PER_JOB * jobs
    with ProcessPoolExecutor(max_workers=jobs, initializer=initializer) as pool:
        inflight: deque[tuple[T, Future]] = deque()
        try:
            for t in tasks:
                inflight.append((t, pool.submit(fn, t)))
                if len(inflight) >= window:
                    yield from _drain(inflight, ordered, everything=False)
            yield from _drain(inflight, ordered, everything=True)
        finally:
            for _, fut in inflight:
                fut.cancel()


def _drain(inflight: deque, ordered: bool, everything: bool) -> Iterator[tuple]:
    """Yield finished tasks from ``inflight``: the oldest (ordered) or any done ones, until one
    slot is free (or, with ``everything``, until none is left)."""
    while inflight:
        if ordered:
            t, fut = inflight.popleft()
            yield t, fut.result()
        else:
            done, _ = wait([f for _, f in inflight], return_when=FIRST_COMPLETED)
            for item in [i for i in inflight if i[1] in done]:
                inflight.remove(item)
                yield item[0], item[1].result()
        if not everything:
            return
