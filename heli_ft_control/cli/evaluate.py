"""``evaluate BAG [BAG ...] [--out DIR]``: tables, observer accuracy and the paper's figures from bags.

Needs rosbags, numpy and matplotlib only (no rclpy). Exit status: 0 ok, 2 a bag is unusable
(the message says what is missing). A bag that was never closed (its recorder was killed)
is read from its complete records with a warning saying how much was recovered, and its
run is marked "incomplete" in the tables.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from heli_ft_control import topics
from heli_ft_control.analysis.report import comparison, console_table, extended_table, write_tables
from heli_ft_control.bag.read import read_run
from heli_ft_control.errors import BagError
from heli_ft_control.records import RunResult

CHANNELS = ("dF_x", "dF_y", "dF_z", "dM_x", "dM_y", "dM_z")


def observer_accuracy(run: RunResult, band_force: float, band_moment: float) -> dict | None:
    """RMS estimate error per channel and the time after which the error stays within the band."""
    est, tru = run.series.get(topics.ESTIMATE), run.series.get(topics.TRUTH)
    if est is None or tru is None:
        return None
    common, ie, it = np.intersect1d(np.round(est["t"] / run.control_period).astype(np.int64),
                                    np.round(tru["t"] / run.control_period).astype(np.int64), return_indices=True)
    if len(common) == 0:
        return None
    t = common * run.control_period
    err = np.hstack([est["force"][ie] - tru["force"][it], est["moment"][ie] - tru["moment"][it]])
    out = {}
    for j, ch in enumerate(CHANNELS):
        band = band_force if j < 3 else band_moment
        outside = np.nonzero(np.abs(err[:, j]) > band)[0]
        settle = 0.0 if len(outside) == 0 else (float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else None)
        out[ch] = {"rms": float(np.sqrt(np.mean(err[:, j] ** 2))), "max": float(np.max(np.abs(err[:, j]))),
                   "band": band, "settles_at": settle}
    return out


def _settle_text(entry: dict) -> str:
    return "never" if entry["settles_at"] is None else f"{entry['settles_at']:.2f} s"


def format_observer(acc: dict[str, dict]) -> str:
    lines = [f"{'run':<28}" + "".join(f"{c:>12}" for c in CHANNELS)]
    for label, a in acc.items():
        lines.append(f"{label:<28}" + "".join(f"{a[c]['rms']:>12.4f}" for c in CHANNELS) + "   RMS error")
        lines.append(f"{'':<28}" + "".join(f"{_settle_text(a[c]):>12}" for c in CHANNELS)
                     + "   stays within the band from")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="evaluate", description="Evaluate heli_ft_control run bags: comparison table, "
                                 "observer accuracy, the paper's figures.")
    ap.add_argument("bags", nargs="+", help="run folders (rosbag2 MCAP with metadata.yaml) or .mcap files")
    ap.add_argument("--out", default=None, help="output folder (default: evaluation/ beside the first bag)")
    ap.add_argument("--band-force", type=float, default=0.2, help="observer band for dF [m/s^2] (default 0.2)")
    ap.add_argument("--band-moment", type=float, default=2.0, help="observer band for dM [rad/s^2] (default 2.0)")
    ap.add_argument("--no-figures", action="store_true", help="tables only")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes for reading bags and drawing (default 2)")
    args = ap.parse_args(argv)
    for opt, v in (("--band-force", args.band_force), ("--band-moment", args.band_moment)):
        if not (math.isfinite(v) and v > 0):
            ap.error(f"{opt} must be a finite number > 0, got {v}")
    if args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")
    out = Path(args.out) if args.out else Path(args.bags[0]).resolve().parent / "evaluation"
    if out.exists() and not out.is_dir():
        ap.error(f"--out {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        ap.error(f"--out {out}: cannot create the folder: {exc.strerror or exc}")
    t0 = time.perf_counter()
    jobs = max(1, min(args.jobs, len(args.bags)))
    try:
        if jobs == 1:
            runs = [read_run(b) for b in args.bags]
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                runs = list(pool.map(read_run, args.bags))
    except BagError as exc:
        print(f"evaluate: error: {exc}", file=sys.stderr)
        return 2
    t_read = time.perf_counter() - t0
    for run in runs:
        if run.recovery:
            print(f"evaluate: warning: {run.recovery}", file=sys.stderr)
    comp = comparison(runs)
    files = write_tables(comp, out)
    print(console_table(comp))
    print("\nerror norm, settling (band 0.1 m after the switch), effort int u^2 dt, chattering (docs/STUDY.md):")
    print(extended_table(comp))
    acc = {}
    for label, run in zip(comp, runs):
        a = observer_accuracy(run, args.band_force, args.band_moment)
        if a is not None:
            acc[label] = a
    if acc:
        (out / "observer.json").write_text(json.dumps(acc, indent=1))
        files.append(out / "observer.json")
        print("\nobserver accuracy (estimate - truth):")
        print(format_observer(acc))
    print_run_notes(comp)
    if not args.no_figures:
        files += draw_figures(runs, out, args.jobs)
    n_msgs = sum(sum(v for k, v in r.counts.items() if k != topics.CLOCK) for r in runs)
    print(f"\ndecoded {n_msgs} messages (/clock skipped) from {len(runs)} bag(s) in {t_read:.2f} s ({n_msgs / max(t_read, 1e-9):.0f} msg/s); "
          f"total {time.perf_counter() - t0:.2f} s")
    print(f"wrote {len(files)} files to {out}")
    return 0


def print_run_notes(comp: dict) -> None:
    """Per run: how a run that did not finish ended, rejections and guard trips, the real-time
    timing, the limits hit."""
    for label, r in comp.items():
        if r["status"] != "finished":     # timing-invalid: the reason says how the run ended too
            print(f"{label}: {r['status']} at t = {r['end_time']:.3f} s: {r['reason']}")
        if r["rejected_commands"] or r["saturated_steps"] or r["guard_trips"]:
            print(f"{label}: rejected commands {r['rejected_commands']}, saturated steps {r['saturated_steps']}, "
                  f"guard trips {r['guard_trips']}")
    timed = {label: r["timing"] for label, r in comp.items() if r.get("timing")}
    if timed:
        from heli_ft_control.bag.timing import format_timing
        print("real-time timing (docs/GRAPH.md, \"Real-time runs\"):")
        for label, rep in timed.items():
            print(f"  {label:<14} {format_timing(rep)}")
    for label, r in comp.items():        # never a silent clip (docs/MODEL.md, "Actuators")
        lim = r["limits"]
        print(f"limits hit by {label} [steps]: law's command clip {lim['command_clipped_steps']}, servo position "
              f"limit {lim['actuator_saturated_steps']}, servo rate limit {lim['actuator_rate_limited_steps']}")


def draw_figures(runs: list, out: Path, jobs: int) -> list[Path]:
    """The paper's figures of ``runs`` into ``out``, drawn by up to ``jobs`` processes; the files."""
    from heli_ft_control.analysis.figures import FIGURES, draw_all
    draw_jobs = max(1, min(jobs, len(FIGURES)))
    if draw_jobs == 1:
        return draw_all(runs, out)
    files: list[Path] = []
    groups = [set(FIGURES[i::draw_jobs]) for i in range(draw_jobs)]
    with ProcessPoolExecutor(max_workers=draw_jobs) as pool:
        for part in pool.map(draw_all, [runs] * draw_jobs, [out] * draw_jobs, groups):
            files += part
    return files


if __name__ == "__main__":
    sys.exit(main())
