"""What the batch commands (``study``, ``benchmark``, ``tune``) share, once: ``--jobs`` checked
and capped at the cores unless ``--force``, a ``--scheduler`` reached before any run, the
output folder, and their exits (2: bad input, one line; 130: interrupted, with what is on
disk and where to continue): :func:`run_batch` runs a command's body with all of it."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable

from heli_ft_control.errors import ConfigError


def jobs_and_scheduler(prog: str, jobs: int, force: bool, scheduler: str | None) -> int:
    """The number of local processes to use (a note on stderr when it was lowered), after
    checking that the Dask scheduler, if any, answers; ConfigError otherwise."""
    from heli_ft_control.sim.plan import cap_jobs
    jobs, note = cap_jobs(jobs, force)
    if note:
        print(f"{prog}: {note}", file=sys.stderr)
    if scheduler is not None:
        from heli_ft_control.study.runner import check_scheduler
        check_scheduler(scheduler)
    return jobs


def guarded(prog: str, body: Callable[[], int], interrupted: Callable[[], str]) -> int:
    """``body()``'s exit status; 2 with "prog: error: ..." on a ConfigError, 130 with
    "prog: <interrupted()>" on Ctrl-C (what is on disk and how to continue)."""
    try:
        return body()
    except ConfigError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\n{prog}: {interrupted()}", file=sys.stderr)
        return 130


class Batch:
    """What an interrupt's message says of one batch run: ``stored`` (what is on disk, e.g.
    "finished runs are on disk"), in ``out/<sub>`` once the body has chosen its output folder
    (:meth:`output`), or that the runs are all there while the outputs were being written
    (``writing``, set by the body)."""

    def __init__(self, stored: str, sub: str) -> None:
        self.stored, self.sub = stored, sub
        self.out: Path | None = None
        self.writing = False

    def output(self, given: str | None, name: str) -> Path:
        """The output folder: ``--out`` if given, else studies/out/<name>."""
        self.out = Path(given) if given else Path("studies") / "out" / name
        return self.out

    def interrupted(self) -> str:
        if self.writing:
            return (f"interrupted while writing the tables and figures; every run is on disk in {self.out}/runs; "
                    "write them with --resume (no run is repeated)")
        where = "" if self.out is None else f" in {self.out}/{self.sub}" if self.sub else f" in {self.out}"
        return f"interrupted; {self.stored}{where}; continue with --resume"


def run_batch(prog: str, args: argparse.Namespace, body: Callable[[argparse.Namespace, Batch, int], int],
              stored: str = "finished runs are on disk", sub: str = "runs") -> int:
    """The exit status of ``body(args, batch, jobs)``, ``jobs`` being ``args.jobs`` checked
    (:func:`jobs_and_scheduler` with ``args.force`` and ``args.scheduler``); 2 on a
    ConfigError, 130 on Ctrl-C with the :class:`Batch`'s message (:func:`guarded`)."""
    batch = Batch(stored, sub)

    def run() -> int:
        return body(args, batch, jobs_and_scheduler(prog, args.jobs, args.force, args.scheduler))

    return guarded(prog, run, batch.interrupted)
