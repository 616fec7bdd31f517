"""Speed of the ROS 2 graph in lockstep: the full 30 s scenario through five processes.

python benchmarks/bench_graph.py [--controller ft_do|ft|bs] [--duration S]
Prints the real-time factor, wall time per step and each node's CPU share (from
/proc/<pid>/stat, sampled until the node exits).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from heli_ft_control.bag.read import read_run
from heli_ft_control.config import load_run_config
from heli_ft_control.ros.domain import graph_environment, lease_domain

TICK = os.sysconf("SC_CLK_TCK")
NODES = ("plant", "reference", "observer", "controller", "recorder")


def cpu_seconds(pid: int) -> float | None:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICK
    except (OSError, IndexError):
        return None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--controller", default="ft_do")
    ap.add_argument("--duration", type=float, default=None)
    args = ap.parse_args()
    cfg = load_run_config()
    duration = args.duration or cfg.duration
    steps = int(round(duration / cfg.control_period))
    out = Path(tempfile.mkdtemp(prefix="heli-bench-"))
    cpu: dict[str, float] = {}
    with lease_domain() as lease:
        env = graph_environment(lease.domain_id)
        cmd = [sys.executable, "-m", "heli_ft_control.cli.sil", "--controller", args.controller, "--out", str(out),
               "--progress", "never", "--duration", repr(duration)]
        t0 = time.monotonic()
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        stop = threading.Event()

        def sample() -> None:
            seen: dict[int, str] = {}
            while not stop.is_set():
                for d in Path("/proc").iterdir():
                    if d.name.isdigit() and int(d.name) not in seen:
                        try:
                            cl = (d / "cmdline").read_bytes().split(b"\0")
                            en = (d / "environ").read_bytes()
                        except OSError:
                            continue
                        if f"ROS_DOMAIN_ID={lease.domain_id}".encode() not in en:
                            continue
                        for n in NODES:
                            if any(c.endswith(f"/heli_ft_control/{n}".encode()) for c in cl[:2]):
                                seen[int(d.name)] = n
                for pid, n in seen.items():
                    c = cpu_seconds(pid)
                    if c is not None:
                        cpu[n] = c
                time.sleep(0.2)

        th = threading.Thread(target=sample, daemon=True)
        th.start()
        text, _ = proc.communicate()
        stop.set()
        th.join()
        total = time.monotonic() - t0
    if proc.returncode != 0:
        print(text)
        raise SystemExit(f"sil failed ({proc.returncode})")
    run = read_run((out / "latest").resolve() / args.controller)
    status = next(ln for ln in text.splitlines() if ln.startswith(f"sil: {args.controller}:") and "simulated" in ln)
    loop_wall = float(status.split(" simulated in ")[1].split(" s wall")[0])
    print(f"controller {args.controller}: {duration:g} s simulated, {steps} lockstep steps")
    print(f"  lockstep loop: {loop_wall:.2f} s wall = {duration / loop_wall:.2f}x real time, "
          f"{loop_wall / steps * 1e3:.3f} ms per step")
    print(f"  whole sil command (start-up, run, bag close, table): {total:.2f} s")
    print(f"  bag: {sum(run.counts.values())} messages, status {run.status}")
    tot = sum(cpu.values()) or 1.0
    print("  CPU seconds per node (share of the graph's CPU):")
    for n in NODES:
        if n in cpu:
            print(f"    {n:<11}{cpu[n]:7.2f} s  {100 * cpu[n] / tot:5.1f} %   ({cpu[n] / loop_wall * 100:5.1f} % of one core)")


if __name__ == "__main__":
    main()
