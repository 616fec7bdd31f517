"""``benchmark CONTROLLER... [--suite standard] [--seeds SET] [--jobs K] [--scheduler ADDRESS]``.

No rclpy. Runs each controller (a built-in law, a plugin ``pkg.module:Class`` or a parameter
file) and the built-in baselines over every scenario of a suite on the study machinery,
then writes the scorecard (scorecard.md, scorecard.json, scorecard.png) beside runs.parquet
/ runs.csv. Exit status: 0 done, 2 bad input, 130 interrupted (continue with --resume).
docs/BENCHMARK.md.
"""
from __future__ import annotations

import argparse
import shlex
import sys
import time

from heli_ft_control.study.batch import Batch, run_batch


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="benchmark", description="Score controllers on a scenario suite against the "
                                 "built-in baselines (ft_do, ft, bs) with paired statistics.")
    ap.add_argument("controllers", nargs="+", metavar="CONTROLLER",
                    help="ft_do, ft, bs, a plugin pkg.module:Class, a parameter file (its controller and observer "
                         "sections), or a tuned file of `tune` (tuned/<law>.yaml)")
    ap.add_argument("--suite", default="standard", help="suite name under scenarios/suites/ or a suite file")
    ap.add_argument("--seeds", default="heldout", help="smoke (0-4), tuning (0-99), heldout (100-199), 'A:B' or a "
                    "comma list (default: heldout)")
    ap.add_argument("--base", default=None, metavar="FILE",
                    help="base parameter file of every scenario that names none (default: the suite's 'base:', "
                         "else config/scenario.yaml); e.g. another airframe with its servo limits and sensors")
    ap.add_argument("--out", default=None, help="output folder (default: studies/out/benchmark-<suite>-<seeds>)")
    ap.add_argument("--jobs", type=int, default=1, help="local worker processes (default 1)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on the Dask cluster of this scheduler (tcp://HOST:PORT) instead of local processes")
    ap.add_argument("--resume", action="store_true", help="continue the benchmark in --out: run only what is missing")
    ap.add_argument("--no-figures", action="store_true", help="no scorecard.png")
    ap.add_argument("--force", action="store_true", help="run a plan above the size limits, or more --jobs than cores")
    ap.add_argument("--progress", choices=("auto", "always", "never"), default="auto",
                    help="progress bar on stderr (auto: only on a terminal)")
    return ap


def _benchmark(args: argparse.Namespace, batch: Batch, jobs: int) -> int:
    from heli_ft_control.analysis.benchmark import build, scorecard, write_scorecard
    from heli_ft_control.study.runner import run_study
    from heli_ft_control.study.table import write_tables
    study, suite, named = build(args.controllers, args.suite, args.seeds, base=args.base, jobs=jobs, force=args.force)
    print(study.plan_line, file=sys.stderr, flush=True)
    out = batch.output(args.out, f"benchmark-{suite.name}-{args.seeds}")
    t0 = time.perf_counter()
    rows = run_study(study, out, jobs=jobs, scheduler=args.scheduler, resume=args.resume, progress=args.progress)
    wall = time.perf_counter() - t0
    write_tables(study, rows, out)
    command = "benchmark " + " ".join(shlex.quote(a) for a in args.argv)
    files = write_scorecard(scorecard(study, suite, rows, named), out, command, wall, figures=not args.no_figures)
    n_div = sum(r["diverged"] for r in rows)
    print(f"{len(rows)} runs ({len(suite.scenarios)} scenarios x {len(study.controllers)} controllers x "
          f"{sum(map(len, study.seed_sets.values()))} seeds; {n_div} diverged) in {wall:.1f} s wall; "
          f"scorecard: {files[1]}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = argv if argv is not None else sys.argv[1:]      # the command line, recorded in the scorecard
    return run_batch("benchmark", args, _benchmark)


if __name__ == "__main__":
    sys.exit(main())
