"""``study SPEC.yaml [--out DIR] [--jobs K] [--scheduler ADDRESS] [--resume]``: sweeps x seeds x controllers.

No rclpy. Runs every point of the spec that is not on disk yet (locally in ``--jobs``
processes, or on a Dask cluster with ``--scheduler tcp://HOST:PORT``), then writes
runs.parquet, runs.csv, summary.md, summary.json and figures to the study folder.
Exit status: 0 done, 2 bad spec or study folder, 130 interrupted (resume with --resume).
Format and definitions: docs/STUDY.md.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

from heli_ft_control.study.batch import Batch, run_batch


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="study", description="Parameter sweeps x seed sets x controllers with paired "
                                 "statistics; resumable; locally or on a Dask cluster.")
    ap.add_argument("spec", help="study spec (YAML; docs/STUDY.md)")
    ap.add_argument("--out", default=None, help="study folder (default: studies/out/<spec name>)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="local worker processes (default: all cores; more only with --force)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on the Dask cluster of this scheduler (tcp://HOST:PORT) instead of local processes")
    ap.add_argument("--resume", action="store_true", help="continue the study in --out: run only what is missing")
    ap.add_argument("--no-figures", action="store_true", help="tables and summary only")
    ap.add_argument("--progress", choices=("auto", "always", "never"), default="auto",
                    help="progress bar on stderr (auto: only on a terminal)")
    ap.add_argument("--force", action="store_true",
                    help="run a plan above the limits (1000000 runs or 2 h of estimated wall time; docs/STUDY.md) "
                         "and keep a --jobs above the cores")
    return ap


def _study(args: argparse.Namespace, batch: Batch, jobs: int) -> int:
    from heli_ft_control.study.runner import finish, run_study
    from heli_ft_control.study.spec import load_spec
    study = load_spec(args.spec, force=args.force, jobs=jobs)
    out = batch.output(args.out, study.name)
    print(study.plan_line, file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    rows = run_study(study, out, jobs=jobs, scheduler=args.scheduler, resume=args.resume, progress=args.progress)
    wall = time.perf_counter() - t0
    batch.writing = True
    files = finish(study, rows, out, figures=not args.no_figures)
    n_div = sum(r["diverged"] for r in rows)
    print(f"{len(rows)} runs ({n_div} diverged); {wall:.1f} s wall for the runs; wrote {len(files)} files to {out}")
    print(f"summary: {out / 'summary.md'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_batch("study", build_parser().parse_args(argv), _study)


if __name__ == "__main__":
    sys.exit(main())
