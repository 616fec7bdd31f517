"""``tune SPEC.yaml [--out DIR] [--jobs K] [--resume] [--no-heldout]``: the same budget for every law.

No rclpy. For each law of the spec, an optuna study (TPE, seeded) of ``budget`` trials on
the tuning seeds, stored in ``DIR/tune.db`` (sqlite), so that an interrupted tuning
continues with ``--resume`` to the same result; writes ``DIR/tuned/<law>.yaml`` (the best
parameters) and ``DIR/tune.json`` (budget, evaluations, best objective per law), then runs
the held-out study of the tuned laws into ``DIR/heldout/`` when the spec has ``heldout``.
Exit status: 0 done, 2 bad spec or output folder, 130 interrupted (continue with --resume).
Format and the objective: docs/STUDY.md, "Tuning".
"""
from __future__ import annotations

import argparse
import sys
import time

from heli_ft_control.study.batch import Batch, run_batch


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="tune", description="Tune every law of a spec with the same budget of "
                                 "evaluations on a tuning seed set (optuna TPE, seeded, resumable), then a held-out "
                                 "study of the tuned laws.")
    ap.add_argument("spec", help="tune spec (YAML; docs/STUDY.md, \"Tuning\")")
    ap.add_argument("--out", default=None, help="output folder (default: studies/out/<spec name>)")
    ap.add_argument("--jobs", type=int, default=1, help="local worker processes for the runs of a trial (default: 1)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run the trials' runs (and the held-out study) on the Dask cluster of this scheduler "
                         "(tcp://HOST:PORT) instead of local processes")
    ap.add_argument("--resume", action="store_true", help="continue the tuning in --out (complete trials are kept)")
    ap.add_argument("--no-heldout", action="store_true", help="stop after tuning: no held-out study")
    ap.add_argument("--no-figures", action="store_true", help="held-out study: tables and summary only")
    ap.add_argument("--force", action="store_true", help="keep a --jobs above the cores")
    return ap


def _tune(args: argparse.Namespace, batch: Batch, jobs: int) -> int:
    from heli_ft_control.analysis.tune import heldout_spec, run_tune
    from heli_ft_control.analysis.tune_spec import load_tune_spec
    spec = load_tune_spec(args.spec)
    out = batch.output(args.out, spec.name)
    t0 = time.perf_counter()
    meta = run_tune(spec, out, jobs=jobs, resume=args.resume, scheduler=args.scheduler)
    wall = time.perf_counter() - t0
    print(f"{'law':<10} {'budget':>6} {'trials':>6} {'runs':>6} {'best objective':>15}  tuned file")
    for law, rec in meta["laws"].items():
        print(f"{law:<10} {rec['budget']:>6} {rec['complete_trials']:>6} {rec['evaluations']:>6} "
              f"{rec['best_value']:>15.5g}  {rec.get('tuned_file', '')}")
    print(f"tuning: {wall:.1f} s wall in this call; {out / 'tune.json'}")
    held = None if args.no_heldout else heldout_spec(spec, out)
    if held is not None:
        from heli_ft_control.study.runner import finish, run_study
        from heli_ft_control.study.spec import load_spec
        study = load_spec(held)
        rows = run_study(study, out / "heldout", jobs=jobs, scheduler=args.scheduler, resume=True,
                         progress="never")
        files = finish(study, rows, out / "heldout", figures=not args.no_figures)
        print(f"held-out study: {len(rows)} runs ({sum(r['diverged'] for r in rows)} diverged); {len(files)} files; "
              f"summary {out / 'heldout' / 'summary.md'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_batch("tune", build_parser().parse_args(argv), _tune, stored="complete trials are stored", sub="")


if __name__ == "__main__":
    sys.exit(main())
