"""A batch of graph runs (``sil``): its folder, a fresh domain for every run, stop requests."""
from __future__ import annotations

import os
import signal
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterator

from heli_ft_control import topics
from heli_ft_control.errors import BagError
from heli_ft_control.ros.domain import DomainLease, lease_domain
from heli_ft_control.ros.launcher.plan import RunPlan, missing_steps
from heli_ft_control.ros.launcher.run import RunOutcome


def batch_folder(root: Path, seed: int) -> Path:
    """The folder of a new batch, ``root/sil-<UTC time>-seed<seed>`` (``-2``, ``-3``, ... if
    that exists); not created yet."""
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    batch = root / f"sil-{stamp}-seed{seed}"
    n = 1
    while batch.exists():
        n += 1
        batch = root / f"sil-{stamp}-seed{seed}-{n}"
    return batch


def make_batch(batch: Path) -> None:
    """Create the batch folder (OSError if it cannot be) and point ``latest`` beside it at it
    (best effort: a folder where no link can be made still takes the runs)."""
    batch.mkdir(parents=True)
    latest = batch.parent / "latest"
    try:
        if latest.is_symlink() or latest.exists():
            latest.unlink()
        latest.symlink_to(batch.name)
    except OSError:
        pass


class Domains:
    """A ROS_DOMAIN_ID for every run of a batch: ROS_DOMAIN_ID if it is set, else a fresh lease.

    The previous run's lease is released only after the next one is taken, so consecutive
    runs never share a domain (and so no Fast DDS state of the last run's participants, e.g.
    in shared-memory ports, can reach them)."""

    def __init__(self) -> None:
        self.lease: DomainLease | None = None

    def next(self) -> int:
        user = os.environ.get("ROS_DOMAIN_ID")
        lease = None if user else lease_domain()
        self.release()
        self.lease = lease
        return int(user) if user else lease.domain_id

    def release(self) -> None:
        if self.lease is not None:
            self.lease.release()
            self.lease = None


@contextmanager
def stop_requests() -> Iterator[list]:
    """A list that SIGINT and SIGTERM append to while the batch runs (``run_graph`` then stops
    its graph in order and the batch ends); SIGINT's previous handler is restored after."""
    interrupted: list[bool] = []
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda *_: interrupted.append(True))
    signal.signal(signal.SIGTERM, lambda *_: interrupted.append(True))
    try:
        yield interrupted
    finally:
        signal.signal(signal.SIGINT, previous)


@dataclass
class Flown:
    """A run of the batch that has ended: its plan, its outcome, and the recovered copy of its
    bag if the recorder left it unclosed."""

    plan: RunPlan
    outcome: RunOutcome
    recovered: Path | None = None


def recover_unclosed(folder: Path) -> tuple[Path | None, str]:
    """If the bag in ``folder`` was left unclosed (its recorder died), write a recovered copy:
    (the copy or None, what was done; '' for a closed bag)."""
    from heli_ft_control.bag.recover import is_unclosed, recover
    if not is_unclosed(folder):
        return None, ""
    try:
        new, scan = recover(folder)
    except BagError as exc:
        return None, f"the recorder did not close the bag, and it cannot be recovered: {exc}"
    return new, (f"the recorder did not close the bag; recovered {scan.summary()} from its complete "
                 f"chunks into {new} (the original is kept as it is)")


def read_bags(flown: list[Flown]) -> tuple[list, list[str], list[str]]:
    """The runs read from their bags (the recovered copy where there is one); what is wrong with
    the bags (a finished run's bag must hold every step); notes on runs that left nothing to read."""
    from heli_ft_control.bag.read import read_run
    runs, errors, notes = [], [], []
    for f in flown:
        oc = f.outcome
        try:
            runs.append(read_run(f.recovered or oc.folder))
            if oc.status == "finished":
                warned = tuple(t for t in topics.PER_STEP if any(t in w for w in oc.warnings))
                short = missing_steps(runs[-1].counts, f.plan.steps, warned)
                if short:
                    errors.append(f"{oc.mode}: the run finished but its bag is incomplete: {short} "
                                  f"(see {oc.folder.parent / 'logs' / oc.mode / 'recorder.log'})")
        except BagError as exc:
            if oc.status == "failed" and oc.sim == 0:     # failed before the first step: nothing to compare
                notes.append(f"{oc.mode}: the bag holds no steps (the run failed before the first one): {exc}")
            else:
                errors.append(f"{oc.mode}: {exc}")
    return runs, errors, notes
