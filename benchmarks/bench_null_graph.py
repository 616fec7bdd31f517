"""The graph against its transport floor: the null graph and the real graph, interleaved.

python benchmarks/bench_null_graph.py [--controller ft_do|ft|bs] [--duration S] [--repeat N]
                                      [--config FILE] [--use-sim-time] [--swap NODE,...]

The null graph (benchmarks/null_graph/null_node.py) is the real graph without its work:
the same five processes, node names and parameter file (written by the launcher's run_params,
so use_sim_time and every override are the same), topics, types, QoS, raw subscriptions,
events executor and stamp matching, but no math, ready-made CDR messages and a recorder
that only counts. The real graph runs through ``sil`` as benchmarks/bench_graph.py does.
Each repeat runs both, in alternating order (so a change of machine load hits both), and
the script prints, per run and as medians: wall time per lockstep step (the plant's own
loop time from /heli/status), CPU seconds per node during the lockstep loop (from
/proc/<pid>/stat, sampled every 50 ms and interpolated at the loop's start and end), the
messages per topic, and the real/floor ratio. Timings on a shared machine are noisy; the
load average is printed before and after. ``--use-sim-time`` runs both graphs with
``use_sim_time: true`` for every node but the plant (what sil did before; the measurement
behind sil's choice, docs/GRAPH.md "Speed of the graph"). ``--swap recorder,reference``
runs those real nodes inside the null graph (a per-node profile: what each node adds to
the floor; the null plant's all-zero states make no sense to a real plant, so it cannot be
swapped in).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from argparse import Namespace
from dataclasses import dataclass, field
from pathlib import Path

from bench_graph import cpu_seconds

from heli_ft_control import topics
from heli_ft_control.bag.read import read_run
from heli_ft_control.config import load_run_config
from heli_ft_control.param_files import default_config_path, read_param_file, write_param_file
from heli_ft_control.ros.domain import graph_environment, lease_domain
from heli_ft_control.ros.launcher.plan import run_params
from heli_ft_control.ros.launcher.processes import NodeProcesses
from heli_ft_control.ros.launcher.watcher import StatusWatcher
from heli_ft_control.schema import COMMON
from heli_ft_control.topics import NODES as START_ORDER

NODES = ("plant", "reference", "observer", "controller", "recorder")
NULL_NODE = Path(__file__).resolve().parent / "null_graph" / "null_node.py"
FINAL = (1, 2, 3)          # RunStatus FINISHED, DIVERGED, FAILED


@dataclass
class Result:
    graph: str
    ms_per_step: float = 0.0
    loop_wall: float = 0.0
    cpu_loop: dict[str, float] = field(default_factory=dict)
    cpu_total: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)


class Monitor:
    """Follows /heli/status on the graph's domain and samples each node's CPU time."""

    def __init__(self, domain: int) -> None:
        self.watcher = StatusWatcher(domain)
        self.series: dict[str, list[tuple[float, float]]] = {n: [] for n in NODES}
        self.final = None
        self.final_at = 0.0

    def poll(self, pids: dict[str, int]) -> None:
        self.watcher.spin(0.05)
        st = self.watcher.status
        if st is not None and st.state in FINAL and self.final is None:
            self.final, self.final_at = st, time.monotonic()
        now = time.monotonic()
        for name, pid in pids.items():
            c = cpu_seconds(pid)
            if c is not None:
                self.series[name].append((now, c))

    def close(self) -> None:
        self.watcher.close()

    def result(self, graph: str, n_steps: int) -> Result:
        if self.final is None or self.final.state != 1:
            raise SystemExit(f"{graph} graph: the run did not finish (status {self.final})")
        res = Result(graph, self.final.wall_time / n_steps * 1e3, self.final.wall_time)
        t1 = self.final_at
        t0 = t1 - self.final.wall_time
        for name, s in self.series.items():
            if s:
                res.cpu_total[name] = s[-1][1]
                res.cpu_loop[name] = _at(s, t1) - _at(s, t0)
        return res


def _at(series: list[tuple[float, float]], t: float) -> float:
    """CPU seconds at time t, linearly interpolated between samples."""
    prev = series[0]
    for cur in series:
        if cur[0] >= t:
            if cur[0] == prev[0]:
                return cur[1]
            return prev[1] + (cur[1] - prev[1]) * (t - prev[0]) / (cur[0] - prev[0])
        prev = cur
    return series[-1][1]


def _children(ppid: int) -> dict[str, int]:
    """Node name -> pid of the node executables that process ``ppid`` started."""
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text().rsplit(")", 1)[1].split()
            if int(stat[1]) != ppid:
                continue
            cl = (d / "cmdline").read_bytes().split(b"\0")
        except (OSError, IndexError, ValueError):
            continue
        for n in NODES:      # the installed executable, or python -m (ros/launcher/processes.py executable())
            if any(c.endswith(f"/heli_ft_control/{n}".encode()) or c == f"heli_ft_control.ros.{n}_node".encode()
                   for c in cl[:3]):
                out[n] = int(d.name)
    return out


def run_real(controller: str, duration: float, out: Path, n_steps: int, config: Path) -> Result:
    with lease_domain() as lease:
        env = graph_environment(lease.domain_id)
        mon = Monitor(lease.domain_id)
        try:
            cmd = [sys.executable, "-m", "heli_ft_control.cli.sil", "--controller", controller, "--out", str(out),
                   "--progress", "never", "--duration", repr(duration), "--config", str(config)]
            with open(out.with_suffix(".log"), "w") as log:
                proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
                pids: dict[str, int] = {}
                while proc.poll() is None:
                    if len(pids) < len(NODES):
                        pids.update(_children(proc.pid))
                    mon.poll(pids)
            if proc.returncode != 0:
                raise SystemExit(f"sil failed ({proc.returncode}); see {out.with_suffix('.log')}")
            res = mon.result("real", n_steps)
        finally:
            mon.close()
    run = read_run((out / "latest").resolve() / controller)
    res.counts = dict(run.counts)
    return res


def run_null(controller: str, duration: float, out: Path, n_steps: int, config: Path,
             swap: tuple[str, ...] = ()) -> Result:
    args = Namespace(seed=None, duration=duration, realtime=False, timeout=None, rt_priority=0, rt_policy="fifo", cpus="")
    logs = out / "logs"
    params = run_params(controller, args, config, out, logs)
    with lease_domain() as lease:
        env = graph_environment(lease.domain_id)
        mon = Monitor(lease.domain_id)
        nodes = NodeProcesses(logs, env)
        errors = []
        try:
            for name in START_ORDER:
                nodes.start(name, params, None if name in swap else [sys.executable, str(NULL_NODE), name])
            pids = {n: p.pid for n, p in nodes.procs.items()}
            # the null recorder writes counts.json; a real one (--swap recorder) a bag
            counts_file = out / controller / ("metadata.yaml" if "recorder" in swap else "counts.json")
            plant = nodes.procs["plant"]
            while plant.poll() is None:
                mon.poll(pids)
                dead = nodes.dead(exclude=("plant",))
                if dead:
                    raise SystemExit(f"null graph: node {dead[0][0]} died ({dead[0][1]}); logs in {logs}")
            deadline = time.monotonic() + 30
            while (mon.final is None or not counts_file.exists()) and time.monotonic() < deadline:
                mon.poll(pids)
            res = mon.result("floor", n_steps)
            if plant.returncode != 0:
                raise SystemExit(f"null plant exited {plant.returncode}; logs in {logs}")
            res.counts = (dict(read_run(out / controller).counts) if "recorder" in swap
                          else json.loads(counts_file.read_text()))
        finally:
            errors = nodes.stop()
            mon.close()
        if errors:
            raise SystemExit("; ".join(errors))
    return res


def _row(label: str, ms: float, cpu: dict[str, float]) -> str:
    cells = "".join(f"{cpu.get(n, float('nan')):11.2f}" for n in NODES)
    return f"  {label:<14}{ms:8.3f}{cells}{sum(cpu.values()):9.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--controller", default="ft_do", choices=["ft_do", "ft", "bs"])
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the config's)")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved pairs of runs (default 3)")
    ap.add_argument("--config", default=None, help="parameter file for both graphs (default: config/scenario.yaml)")
    ap.add_argument("--use-sim-time", action="store_true",
                    help="use_sim_time: true for every node but the plant, in both graphs")
    ap.add_argument("--swap", default="", help="comma-separated real nodes to run inside the null graph "
                    "(reference, observer, controller, recorder)")
    args = ap.parse_args()
    swap = tuple(n for n in args.swap.split(",") if n)
    bad = [n for n in swap if n not in ("reference", "observer", "controller", "recorder")]
    if bad:
        ap.error(f"--swap: {', '.join(bad)} cannot run in the null graph (choose from reference, observer, "
                 "controller, recorder)")
    config = Path(args.config).resolve() if args.config else default_config_path()
    cfg = load_run_config(config)
    duration = args.duration or cfg.duration
    n_steps = int(round(duration / cfg.control_period))
    root = Path(tempfile.mkdtemp(prefix="heli-bench-null-"))
    if args.use_sim_time:
        sections = read_param_file(config)
        config = root / "sim_time.yaml"
        write_param_file(sections, {COMMON: {"use_sim_time": True}}, config)
    load0 = os.getloadavg()
    print(f"controller {args.controller}: {duration:g} s simulated, {n_steps} lockstep steps, {args.repeat} "
          f"interleaved pairs; use_sim_time {'on' if args.use_sim_time else 'as sil sets it'}; "
          f"{'real ' + ', '.join(swap) + ' inside the null graph; ' if swap else ''}load average "
          f"before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} on {os.cpu_count()} CPUs")
    header = "  " + f"{'':<14}{'ms/step':>8}" + "".join(f"{n:>11}" for n in NODES) + f"{'total':>9}"
    print("CPU seconds per node during the lockstep loop:")
    print(header)
    pairs: list[tuple[Result, Result]] = []
    for i in range(args.repeat):
        order = ("floor", "real") if i % 2 == 0 else ("real", "floor")
        got = {}
        for g in order:
            out = root / f"{g}-{i}"
            out.mkdir()
            if g == "floor":
                got[g] = run_null(args.controller, duration, out, n_steps, config, swap)
            else:
                got[g] = run_real(args.controller, duration, out, n_steps, config)
            print(_row(f"{i + 1} {g}", got[g].ms_per_step, got[g].cpu_loop), flush=True)
        pairs.append((got["floor"], got["real"]))
    load1 = os.getloadavg()

    def med(results: list[Result]) -> tuple[float, dict[str, float]]:
        return (statistics.median(r.ms_per_step for r in results),
                {n: statistics.median(r.cpu_loop.get(n, 0.0) for r in results) for n in NODES})

    floor_ms, floor_cpu = med([f for f, _ in pairs])
    real_ms, real_cpu = med([r for _, r in pairs])
    print("medians:")
    print(header)
    print(_row("floor (null)", floor_ms, floor_cpu))
    print(_row("real", real_ms, real_cpu))
    ratios = [r.ms_per_step / f.ms_per_step for f, r in pairs]
    print(f"real/floor, wall per step: {real_ms / floor_ms:.2f} (median real / median floor); per pair "
          + ", ".join(f"{x:.2f}" for x in ratios) + f" (median {statistics.median(ratios):.2f})")
    print(f"real/floor, CPU of the graph in the loop: {sum(real_cpu.values()) / sum(floor_cpu.values()):.2f}")
    print(f"real graph: {duration / (real_ms * n_steps / 1e3):.2f}x real time; "
          f"floor: {duration / (floor_ms * n_steps / 1e3):.2f}x real time")
    f_counts, r_counts = pairs[-1][0].counts, pairs[-1][1].counts
    print("messages per topic (floor / real): " + ", ".join(
        f"{t} {f_counts.get(t, 0)}/{r_counts.get(t, 0)}" for t in topics.RECORDED if t != topics.GUARD))
    print(f"load average after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; runs under {root}")


if __name__ == "__main__":
    main()
