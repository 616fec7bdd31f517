"""How long a graph takes to end: sil wall time and the tail after the plant's last step.

python benchmarks/bench_run_end.py [--runs 5] [--duration 1.0] [--controller ft] [--sil PATH]

Runs ``sil`` (default: the one on PATH; ``--sil`` another build, e.g. an older checkout's
``install/heli_ft_control/lib/heli_ft_control/sil``) ``--runs`` times on a short run and
prints, per run and as medians: the total wall time, and the "tail" from the plant's
"finished" log line to sil's exit (bag close, stopping the nodes, reading the bag, the
table). Wall-clock figures on a shared machine are noisy: compare medians of the same
machine and moment.
"""
from __future__ import annotations

import argparse
import re
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from heli_ft_control.ros.domain import graph_environment, lease_domain

STAMP = re.compile(r"\[(\d+\.\d+)\]")


def log_time(log: Path, needle: str) -> float | None:
    for line in log.read_text(errors="replace").splitlines():
        m = STAMP.search(line)
        if m and needle in line:
            return float(m.group(1))
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--controller", default="ft")
    ap.add_argument("--sil", default=shutil.which("sil") or "sil")
    args = ap.parse_args()
    totals, tails, closes = [], [], []
    with tempfile.TemporaryDirectory(prefix="heli-bench-end-") as tmp:
        for i in range(args.runs):
            out = Path(tmp) / f"r{i}"
            with lease_domain() as lease:
                env = graph_environment(lease.domain_id)
                t0 = time.time()
                res = subprocess.run([args.sil, "--controller", args.controller, "--duration", repr(args.duration),
                                      "--out", str(out), "--progress", "never"], env=env, capture_output=True,
                                     text=True)
                t1 = time.time()
            if res.returncode != 0:
                print(f"run {i}: sil exit {res.returncode}\n{res.stdout[-500:]}{res.stderr[-500:]}")
                continue
            logs = (out / "latest").resolve() / "logs" / args.controller
            finished = log_time(logs / "plant.log", "finished")
            closed = log_time(logs / "recorder.log", "bag closed")
            totals.append(t1 - t0)
            if finished is not None:
                tails.append(t1 - finished)
            if finished is not None and closed is not None:
                closes.append(closed - finished)
            print(f"run {i}: {t1 - t0:6.2f} s wall; plant finished -> bag closed "
                  f"{(closed - finished) if finished and closed else float('nan'):5.2f} s; "
                  f"plant finished -> sil exit {(t1 - finished) if finished else float('nan'):5.2f} s", flush=True)
    if totals:
        print(f"median over {len(totals)} runs of {args.duration:g} s ({args.sil}): wall {statistics.median(totals):.2f} s"
              + (f", plant finished -> bag closed {statistics.median(closes):.2f} s" if closes else "")
              + (f", plant finished -> sil exit {statistics.median(tails):.2f} s" if tails else ""))


if __name__ == "__main__":
    main()
