"""Speed of the in-process closed loop: simulated seconds per wall second, and a campaign.

python benchmarks/bench_simulate.py [--seeds N] [--jobs K]
Prints, per controller, the wall time of the 30 s scenario at the default rates (plant RK4
1 kHz, control 200 Hz) on one core (best of 3), then an N-seed x 3-controller campaign.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

from heli_ft_control.sim.closed_loop import run
from heli_ft_control.config import load_run_config
from heli_ft_control.cli.simulate import run_many


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cfg = load_run_config()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"scenario: {cfg.duration:g} s, control {cfg.control_period * 1e3:g} ms, RK4 {cfg.plant.integration_step * 1e3:g} ms")
    for mode in ("ft_do", "ft", "bs"):
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = run(cfg, mode, record=False)
            walls.append(time.perf_counter() - t0)
        best = min(walls)
        print(f"  {mode:<6} one run: {best:.3f} s wall (best of {args.repeat}) = {res.t[-1] / best:.1f}x real time"
              f"  [{res.status}]")
    t0 = time.perf_counter()
    results = run_many(cfg, list(range(args.seeds)), ["ft_do", "ft", "bs"], args.jobs)
    wall = time.perf_counter() - t0
    sim = sum(r["sim_time"] for r in results)
    print(f"  campaign: {args.seeds} seeds x 3 controllers = {len(results)} runs in {wall:.1f} s wall with "
          f"{args.jobs} jobs ({sim / wall:.1f} simulated s per wall s)")


if __name__ == "__main__":
    main()
