"""Batch runs: every (config, seed, controller) of a campaign, on K worker processes
(``sim.pool.imap``, the executor a study's runs go through as well).

``run(configs, seeds, controllers, jobs)`` returns one ``RunSummary`` per run (metrics,
divergence time and reason, timing), in the order configs x seeds x controllers, without
the trajectories unless ``keep_trajectories``. A progress bar with ETA goes to stderr when
it is a terminal (``progress=None``) or when ``progress=True``.
"""
from __future__ import annotations

import sys
import time
from typing import Iterable, Iterator, Sequence

from heli_ft_control.config import RunConfig
from heli_ft_control.records import RunSummary
from heli_ft_control.sim.closed_loop import run as run_one
from heli_ft_control.sim.pool import imap


def _task(task: tuple[RunConfig, int, str, bool]) -> RunSummary:
    cfg, seed, controller, keep = task
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_one(cfg.with_seed(seed), controller, record=keep)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    d = res.diverged
    return RunSummary(seed=int(seed), controller=controller, config=cfg.source, metrics=res.metrics,
                      sim_time=float(res.t[-1]) if len(res.t) else 0.0, wall_time=wall, cpu_time=cpu,
                      diverged_time=None if d is None else float(d.time),
                      diverged_reason=None if d is None else d.reason, result=res if keep else None,
                      limits=res.limit_counts(),
                      failed_reason=res.status_reason if res.status == "failed" else None)


def iterate(configs: RunConfig | Sequence[RunConfig], seeds: Iterable[int], controllers: Sequence[str],
            jobs: int = 1, keep_trajectories: bool = False, progress: bool | None = None,
            total: int | None = None) -> Iterator[RunSummary]:
    """Every combination's RunSummary, in the order configs x seeds x controllers, as each is
    done: the tasks are generated lazily and at most a few per worker are in flight, so memory
    does not grow with the number of runs (``seeds`` may be a ``range`` of any length)."""
    if isinstance(configs, RunConfig):
        configs = [configs]
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    if not isinstance(seeds, range):
        seeds = [int(s) for s in seeds]
    lowest = (seeds[0] if seeds.step > 0 else seeds[-1]) if isinstance(seeds, range) and len(seeds) else \
        min(seeds, default=0)
    if lowest < 0:
        raise ValueError(f"seeds must be >= 0, got {lowest}")
    n = len(configs) * len(seeds) * len(controllers) if total is None else total
    tasks = ((cfg, int(s), c, bool(keep_trajectories)) for cfg in configs for s in seeds for c in controllers)
    show = sys.stderr.isatty() if progress is None else bool(progress)
    from tqdm import tqdm
    bar = tqdm(total=n, desc="runs", unit="run", disable=not show, file=sys.stderr, smoothing=0.1)
    try:
        for _, r in imap(_task, tasks, max(1, min(jobs, n))):
            bar.update(1)
            yield r
    finally:
        bar.close()


def run(configs: RunConfig | Sequence[RunConfig], seeds: Iterable[int], controllers: Sequence[str],
        jobs: int = 1, keep_trajectories: bool = False, progress: bool | None = None) -> list[RunSummary]:
    """Run every combination (``iterate`` into a list); ``controllers`` are registered names or "pkg.module:Class"."""
    return list(iterate(configs, seeds, controllers, jobs, keep_trajectories, progress))
