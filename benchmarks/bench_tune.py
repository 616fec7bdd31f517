"""Speed of ``tune``: evaluations per second, and the tuner's overhead over the bare runs.

python benchmarks/bench_tune.py [--laws ft_do,pid] [--budget 6] [--seeds 4] [--jobs 2] [--duration 30]

For each law: the same runs twice,
  - bare: the budget x seeds runs of the law with its default parameters through the
    tuner's own run function (``analysis.tune.Runner``, the same process pool), timed;
  - tuned: ``run_tune`` with that budget on those seeds (optuna TPE on sqlite in a
    temporary folder), timed;
and prints evaluations (runs) per second of each and the overhead of the tuner,
(tuned - bare) / bare. Every figure is a wall time on whatever else the machine is doing.
"""
from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--laws", default="ft_do,pid", help="comma-separated laws (default: ft_do,pid)")
    ap.add_argument("--budget", type=int, default=6, help="trials per law (default 6)")
    ap.add_argument("--seeds", type=int, default=4, help="tuning seeds 0..N-1 (default 4)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--duration", type=float, default=30.0, help="simulated seconds per run (default 30)")
    args = ap.parse_args()
    from heli_ft_control.analysis.tune import Runner, run_tune, trial_config
    from heli_ft_control.analysis.tune_spec import load_tune_spec
    from heli_ft_control.sim.warm import warm
    warm()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; python {platform.python_version()}")
    print(f"budget {args.budget} trials x {args.seeds} seeds, {args.duration:g} s runs, {args.jobs} job(s)")
    print(f"{'law':<8} {'runs':>5} {'bare s':>8} {'bare runs/s':>12} {'tune s':>8} {'tune runs/s':>12} {'overhead':>9}")
    for law in args.laws.split(","):
        with tempfile.TemporaryDirectory() as tmp:
            spec_path = Path(tmp) / "bench.yaml"
            spec_path.write_text(yaml.safe_dump({
                "name": "bench", "base": str(REPO / "config" / "scenario.yaml"), "duration": args.duration,
                "laws": [law], "seeds": f"0:{args.seeds}", "budget": args.budget,
                "sampler": {"seed": 0, "startup_trials": min(8, args.budget)}}))
            spec = load_tune_spec(spec_path)
            runner = Runner(args.jobs)
            try:
                cfg = trial_config(spec, law, {})
                runner.map([(cfg, law, s, False) for s in spec.seeds])           # pool start-up, outside the timing
                t0 = time.perf_counter()
                for _ in range(args.budget):
                    runner.map([(cfg, law, s, False) for s in spec.seeds])
                bare = time.perf_counter() - t0
            finally:
                runner.close()
            t0 = time.perf_counter()
            run_tune(spec, Path(tmp) / "out", jobs=args.jobs, log=lambda *_: None)
            tuned = time.perf_counter() - t0
        n = args.budget * args.seeds
        print(f"{law:<8} {n:>5} {bare:>8.2f} {n / bare:>12.2f} {tuned:>8.2f} {n / tuned:>12.2f} "
              f"{(tuned - bare) / bare:>8.1%}")


if __name__ == "__main__":
    main()
