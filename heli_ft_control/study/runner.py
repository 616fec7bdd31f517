"""Executing a study: one run -> one tidy row (``_execute``, the only place a run is executed),
in local processes or on a Dask scheduler, each finished run saved at once (``store``);
``run_study`` runs what is missing and ``finish`` writes the tables, summary and figures."""
from __future__ import annotations

import re
import sys
import time
from pathlib import Path

from heli_ft_control import __version__
from heli_ft_control.errors import ConfigError
from heli_ft_control.records import RunResult
from heli_ft_control.sim.pool import ignore_sigint, imap
from heli_ft_control.study.spec import Point, Study
from heli_ft_control.study.store import load_runs, prepare_out, save_run
from heli_ft_control.study.table import write_tables


def _execute(point: Point) -> dict:
    """Run one point and return its tidy row (plus '_wall_time'). The only place a run is executed.

    record=True: the effort and chattering metrics need the command history."""
    from heli_ft_control.sim.closed_loop import run
    t0 = time.perf_counter()
    res = run(point.cfg, point.spec or point.controller, record=True)
    row = point_metrics(point, res)
    row["_wall_time"] = time.perf_counter() - t0
    return row


def point_metrics(point: Point, res: RunResult) -> dict:
    """The tidy row of a finished run (``RunResult.extended_metrics`` with the point's band and cutoff)."""
    row = dict(point.ident)
    row["end_time"] = res.end_time
    row.update(res.extended_metrics(point.settle_band, point.chatter_cutoff))
    if res.status == "failed":        # a plugin raised or returned no valid command: counted as diverged
        row["diverged"] = True
        row["divergence_time"] = res.status_sim_time
        row["divergence_reason"] = f"failed: {res.status_reason}"
    return row


def _progress(total: int, initial: int, diverged: int, mode: str):
    from tqdm import tqdm
    disable = {"always": False, "never": True}.get(mode, None)   # auto: only on a terminal
    bar = tqdm(total=total, initial=initial, unit="run", desc="study", disable=disable, file=sys.stderr,
               dynamic_ncols=True, smoothing=0.1)
    bar.set_postfix_str(f"diverged {diverged}")
    return bar


def _iter_local(todo: list[Point], jobs: int):
    """(point, row) as each run finishes: the executor campaigns use (``sim.pool``)."""
    yield from imap(_execute, todo, jobs, ordered=False, initializer=ignore_sigint)


SCHEDULER_RE = re.compile(r"^(tcp|tls|inproc|ucx)://[^\s/:]+(:\d{1,5})?$|^(tcp|tls)://\[[0-9a-fA-F:]+\](:\d{1,5})?$")
#: how long a study waits for its Dask scheduler to have a worker before it gives up [s]
WORKER_WAIT = 60.0


def check_scheduler(address: str) -> None:
    """ConfigError unless ``address`` looks like a Dask scheduler address (tcp://HOST:PORT)."""
    m = SCHEDULER_RE.match(address or "")
    port = address.rsplit(":", 1)[-1] if m and address.count(":") >= 2 else None
    if not m or (port is not None and port.isdigit() and not 1 <= int(port) <= 65535):
        raise ConfigError(f"--scheduler {address!r}: expected a Dask scheduler address tcp://HOST:PORT")


def _wait_for_workers(client, address: str, wait: float) -> None:
    deadline = time.monotonic() + wait
    said = False
    while not client.scheduler_info().get("workers"):
        if not said:
            print(f"study: the Dask scheduler {address} has no worker yet; waiting up to {wait:g} s for one "
                  f"(start one with: dask worker {address} --nworkers auto --nthreads 1)", file=sys.stderr, flush=True)
            said = True
        if time.monotonic() > deadline:
            raise ConfigError(f"--scheduler {address}: no worker connected within {wait:g} s; start workers "
                              f"(dask worker {address}) and continue with --resume")
        time.sleep(0.5)
    if said:
        print(f"study: {len(client.scheduler_info()['workers'])} worker(s) connected", file=sys.stderr, flush=True)


def dask_client(address: str, worker_wait: float | None = None):
    """A Client of the Dask scheduler at ``address`` once it has a worker, every worker running this
    version of the package (ConfigError otherwise: a bad address, no scheduler, no worker in time)."""
    from dask.distributed import Client
    check_scheduler(address)
    try:
        client = Client(address, timeout="30s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"--scheduler {address}: cannot connect to a Dask scheduler: {exc}") from None
    try:
        _wait_for_workers(client, address, WORKER_WAIT if worker_wait is None else worker_wait)
        versions = client.run(_worker_version)
        bad = {w: v for w, v in versions.items() if v != __version__}
        if bad:
            raise ConfigError(f"Dask workers run another heli_ft_control version than this client ({__version__}): {bad}")
    except BaseException:
        client.close()
        raise
    return client


def _iter_dask(todo: list[Point], address: str, worker_wait: float | None = None):
    from dask.distributed import as_completed
    with dask_client(address, worker_wait) as client:
        futs = {}
        for p in todo:
            futs[client.submit(_execute, p, pure=False)] = p
        try:
            for fut in as_completed(futs):
                p = futs.pop(fut)
                yield p, fut.result()
                fut.release()
        finally:
            for fut in futs:
                fut.cancel()


def _worker_version() -> str:
    from heli_ft_control import __version__ as v
    return v


def run_study(study: Study, out: Path, jobs: int = 1, scheduler: str | None = None, resume: bool = False,
              progress: str = "auto", log=print) -> list[dict]:
    """Run what is missing and return every row in plan order."""
    out = Path(out)
    prepare_out(study, out, resume)
    keys = {p.key for p in study.points}
    done = load_runs(out, keys)
    todo = [p for p in study.points if p.key not in done]
    n_div = sum(1 for r in done.values() if r["diverged"])
    where = f"Dask scheduler {scheduler}" if scheduler else f"{jobs} local process(es)"
    log(f"study {study.name}: {len(study.cells)} cell(s) x {sum(map(len, study.seed_sets.values()))} seed(s) x "
        f"{len(study.controllers)} controller(s) = {len(study.points)} runs; {len(done)} on disk, {len(todo)} to run "
        f"on {where}")
    bar = _progress(len(study.points), len(done), n_div, progress)
    try:
        it = _iter_dask(todo, scheduler) if scheduler else _iter_local(todo, jobs)
        for p, row in it:
            save_run(out, p.key, row)
            done[p.key] = row
            n_div += bool(row["diverged"])
            bar.set_postfix_str(f"diverged {n_div}", refresh=False)
            bar.update(1)
    finally:
        bar.close()
    return [done[p.key] for p in study.points]


def finish(study: Study, rows: list[dict], out: Path, figures: bool = True) -> list[Path]:
    """Tables, summary and figures of a complete study."""
    from heli_ft_control.study.report import summarize, write_summary
    files = write_tables(study, rows, out)
    summary = summarize(study, rows)
    files += write_summary(study, summary, out)
    if figures:
        from heli_ft_control.study.figures import draw_figures
        files += draw_figures(study, rows, summary, out)
    return files
