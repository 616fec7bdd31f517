"""Speed of the in-process closed loop, now and in the implementation before the fast core.

python benchmarks/bench_simulate.py [--seeds 1000] [--jobs 2] [--old-commit 87b675a] [--old-seeds 10] [--no-old]

Prints, for this tree and for ``--old-commit`` (unpacked with ``git archive`` into a
temporary folder and run from there in the same benchmark run):
  - one 30 s run per controller in process (plant RK4 1 kHz, control 200 Hz), best of 3
    after a warm-up run: wall time and real-time factor;
  - a campaign of N seeds x 3 controllers with K jobs (the old implementation on
    ``--old-seeds`` seeds only, extrapolated to N and labelled so);
  - start-up of ``simulate``: wall time of ``simulate --controller ft_do --duration 0.1``
    as a new process, cold (empty kernel cache) and warm (cache filled by the cold run);
  - start-up of the nodes' core objects (plant, reference, observer, controller built and
    stepped once in a new process), cold and warm;
and the speed-up ratios. Every figure is a wall time on whatever else the machine is doing.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MODES = ("ft_do", "ft", "bs")


# ---------------------------------------------------------------- measured inside one implementation
def measure(seeds: int, jobs: int, repeat: int) -> dict:
    """Single runs and a campaign with whatever heli_ft_control is importable (old or new API)."""
    from heli_ft_control.config import load_run_config
    from heli_ft_control.sim.closed_loop import run
    try:
        from heli_ft_control.sim.campaign import run as campaign_run

        def many(cfg, seed_list, modes, k):
            return campaign_run(cfg, seed_list, modes, k, progress=False)
    except ImportError:                       # before the fast core
        from heli_ft_control.cli.simulate import run_many as many
    cfg = load_run_config()
    out: dict = {"single": {}}
    for mode in MODES:
        run(cfg, mode, record=False)          # warm-up (loads the kernel cache)
        walls, cpus = [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            res = run(cfg, mode, record=False)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        out["single"][mode] = {"wall": min(walls), "cpu": min(cpus), "sim": float(res.t[-1]), "status": getattr(res, "ending", res.status)}
    if seeds:
        t0 = time.perf_counter()
        rows = many(cfg, list(range(seeds)), list(MODES), jobs)
        out["campaign"] = {"seeds": seeds, "runs": len(rows), "wall": time.perf_counter() - t0, "jobs": jobs,
                           "cpu": sum(getattr(r, "cpu_time", 0.0) for r in rows)}
    return out


NODE_CORE = """
import time
t0 = time.perf_counter()
import numpy as np
from heli_ft_control.config import load_run_config
from heli_sim.plant import Plant
from heli_ft_control.control.reference import Reference
from heli_ft_control.control.observer import DisturbanceObserver
cfg = load_run_config()
plant = Plant(cfg.plant, cfg.seed, cfg.duration)
ref = Reference(cfg.reference).sample(0.0)
obs = DisturbanceObserver(cfg.model, cfg.observer)
s = plant.state_arrays()
try:
    from heli_ft_control.control.plugins import load_controller
    from heli_ft_control.records import VehicleState
    est = obs.update_arrays(s["velocity"], s["euler"], s["angular_velocity"], np.zeros(4), cfg.control_period)
    ctrl = load_controller("ft_do")
    ctrl.reset(cfg.model, cfg.controller, cfg.control_period)
    u = ctrl.compute(0.0, VehicleState(s["position"], s["velocity"], s["euler"], s["angular_velocity"]), ref, est)
except ImportError:
    from heli_ft_control.control.controllers import TrackingController
    est = obs.update(s["velocity"], s["euler"], s["angular_velocity"], np.zeros(4), cfg.control_period)
    ctrl = TrackingController(cfg.model, cfg.controller)
    u = ctrl.compute(0.0, s["position"], s["velocity"], s["euler"], s["angular_velocity"], ref, est,
                     cfg.control_period).command
plant.step(u, cfg.control_period)
plant.truth()
print(time.perf_counter() - t0)
"""


def _env(src: Path, cache: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(src), HELI_KERNEL_CACHE=str(cache))


def startup(src: Path, cache: Path) -> dict:
    """Wall time of a new simulate process and of the nodes' core objects, cold then warm cache."""
    out = {}
    shutil.rmtree(cache, ignore_errors=True)
    cache.mkdir(parents=True)
    cmd = [sys.executable, "-m", "heli_ft_control.cli.simulate", "--controller", "ft_do", "--duration", "0.1"]
    for label in ("cold", "warm"):
        t0 = time.perf_counter()
        subprocess.run(cmd, env=_env(src, cache), cwd=src, check=True, capture_output=True)
        out[f"simulate_{label}"] = time.perf_counter() - t0
    shutil.rmtree(cache, ignore_errors=True)
    cache.mkdir(parents=True)
    for label in ("cold", "warm"):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", NODE_CORE], env=_env(src, cache), cwd=src, check=True,
                       capture_output=True)
        out[f"nodes_{label}"] = time.perf_counter() - t0
    return out


def in_subprocess(src: Path, cache: Path, seeds: int, jobs: int, repeat: int) -> dict:
    res = subprocess.run([sys.executable, __file__, "--measure", "--seeds", str(seeds), "--jobs", str(jobs),
                          "--repeat", str(repeat)], env=_env(src, cache), cwd=src, check=True,
                         capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------- report
def report(label: str, m: dict, start: dict, seeds: int) -> None:
    print(f"== {label}")
    for mode, r in m["single"].items():
        print(f"  {mode:<6} one 30 s run: {r['wall']:.3f} s wall = {r['sim'] / r['wall']:.0f}x real time"
              f" (CPU {r.get('cpu', float('nan')):.3f} s)  [{r['status']}]")
    c = m.get("campaign")
    if c:
        if c["seeds"] == seeds:
            print(f"  campaign {c['seeds']} seeds x 3 controllers = {c['runs']} runs, {c['jobs']} jobs: "
                  f"{c['wall']:.1f} s wall")
            if c.get("cpu"):
                print(f"    (CPU of the runs {c['cpu']:.1f} s; / {c['jobs']} jobs = {c['cpu'] / c['jobs']:.1f} s, "
                      "the wall time to expect with the cores to ourselves)")
        else:
            print(f"  campaign {c['seeds']} seeds x 3 controllers, {c['jobs']} jobs: {c['wall']:.1f} s wall; "
                  f"EXTRAPOLATED to {seeds} seeds: {c['wall'] * seeds / c['seeds']:.0f} s")
    print(f"  simulate start-up (--duration 0.1, new process): cold cache {start['simulate_cold']:.2f} s, "
          f"warm {start['simulate_warm']:.2f} s")
    print(f"  nodes' core objects built and stepped once (new process): cold {start['nodes_cold']:.2f} s, "
          f"warm {start['nodes_warm']:.2f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--old-commit", default="87b675a")
    ap.add_argument("--old-seeds", type=int, default=10, help="seeds of the old implementation's campaign")
    ap.add_argument("--no-old", action="store_true")
    ap.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:
        print(json.dumps(measure(args.seeds, args.jobs, args.repeat)))
        return 0
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"load average {os.getloadavg()[0]:.1f} at start (timings are wall times under that load)")
    tmp = Path(tempfile.mkdtemp(prefix="heli-bench-sim-"))
    try:
        start_new = startup(REPO, tmp / "cache-start")
        new = in_subprocess(REPO, tmp / "cache-new", args.seeds, args.jobs, args.repeat)
        report("this tree", new, start_new, args.seeds)
        if args.no_old:
            return 0
        old_src = tmp / "old"
        old_src.mkdir()
        archive = subprocess.run(["git", "-C", str(REPO), "archive", args.old_commit], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old_src)], input=archive, check=True)
        shutil.copy(__file__, old_src / "bench_simulate_new.py")
        start_old = startup(old_src, tmp / "cache-old-start")
        old = json.loads(subprocess.run(
            [sys.executable, str(old_src / "bench_simulate_new.py"), "--measure", "--seeds", str(args.old_seeds),
             "--jobs", str(args.jobs), "--repeat", "1"], env=_env(old_src, tmp / "cache-old"), cwd=old_src,
            check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1])
        report(f"previous implementation ({args.old_commit}; single runs best of 1)", old, start_old, args.seeds)
        print("== speed-up (previous / this tree)")
        for mode in MODES:
            o, n = old["single"][mode], new["single"][mode]
            print(f"  {mode:<6} one run: {o['wall'] / n['wall']:.0f}x wall, {o['cpu'] / n['cpu']:.0f}x CPU")
        if "campaign" in new and "campaign" in old:
            per_old = old["campaign"]["wall"] / old["campaign"]["seeds"]
            per_new = new["campaign"]["wall"] / new["campaign"]["seeds"]
            print(f"  campaign per seed (old extrapolated from {old['campaign']['seeds']} seeds): "
                  f"{per_old / per_new:.0f}x")
        print(f"  simulate start-up: cold {start_old['simulate_cold'] / start_new['simulate_cold']:.2f}x, "
              f"warm {start_old['simulate_warm'] / start_new['simulate_warm']:.2f}x (below 1: slower now)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
