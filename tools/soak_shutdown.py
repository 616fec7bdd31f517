"""Shutdown soak: run every shutdown path of the graph many times and report hangs and the slowest exit.

Run inside the workspace (``source workspace.bash``):

    python tools/soak_shutdown.py [--cycles 200] [--kinds node,graph,replay,sil] [--busy 1]
                                  [--hang-after 20] [--dumps DIR] [--seed 0]

Cycle kinds (taken round-robin from ``--kinds`` until ``--cycles`` have run; the default
mix, 200 cycles, took 22 minutes on a 2-core machine at a load average of about 20;
``--cycles 120`` keeps it near 13):

- ``node``: one node executable (plant, reference, observer, controller, recorder in turn)
  alone on its own domain, SIGINT after a random 0.2-1.5 s (during start-up, discovery or
  idle spinning); exit time = SIGINT to process end.
- ``graph``: the five nodes started as ``sil`` starts them (heli_ft_control.ros.launcher.processes.NodeProcesses),
  SIGINT to all of them once the run is under way; exit time = SIGINT to the last process end.
- ``replay``: ``test/support/replay_listener.py`` and ``replay --wait-for-subscribers`` as the replay
  test runs them; exit time = the process's final output line to its end (both processes).
- ``sil``: a 0.5 s ``sil --controller ft_do`` run; exit time = sil's last output line to its end
  (the nodes' own exits inside it are counted through the "forced exit" lines of their logs).

"early" counts processes that were SIGINTed before they had started DDS (still importing);
they must end like the others, but any exit status is fine for them.
A process that has not ended ``--hang-after`` seconds after its exit point counts as a hang:
its stacks are dumped with ``py-spy dump --native`` into ``--dumps`` (an excerpt is printed),
and it is killed. ``--busy N`` keeps N CPU-burning processes running during the soak (the
other core busy, as on a loaded CI machine). Exit status 0 if there was no hang and no
failed cycle, else 1. Timings depend on the machine's load: read them as an upper bound.
"""
from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
LISTENER = REPO / "test" / "support" / "replay_listener.py"
NODES = ("plant", "reference", "observer", "controller", "recorder")
FORCED = "forced exit"          # the line ros/shutdown.py logs when the last resort fired
RESIGNAL = 5.0                  # as NodeProcesses.stop: SIGINT again after this many seconds
# 0: a normal stop. A process SIGINTed before it had started DDS (still importing) may also
# end with -2 (KeyboardInterrupt) or 1 (an import interrupted): fine, nothing had started.
OK_CODES = (0,)


def dds_up(pid: int) -> bool:
    """True once the process runs a DDS participant (its threads exist; before rclpy it has 1-2)."""
    try:
        return len(os.listdir(f"/proc/{pid}/task")) >= 10
    except OSError:
        return False

CONFIG = """/**:
  ros__parameters:
    seed: {seed}
    duration: {duration}
    control_period: 0.005
plant:
  ros__parameters:
    servo_lag: 0.01
"""


@dataclass
class Stats:
    runs: int = 0
    hangs: int = 0
    failures: int = 0
    forced: int = 0
    early: int = 0          # processes stopped before they had started DDS (any exit status is fine)
    exits: list[float] = field(default_factory=list)
    slowest_what: str = ""

    def add(self, seconds: float, what: str) -> None:
        if not self.exits or seconds > max(self.exits):
            self.slowest_what = what
        self.exits.append(seconds)


class Soak:
    def __init__(self, args) -> None:
        from heli_ft_control.ros.launcher.processes import executable
        self.args = args
        self.exe = executable
        self.tmp = Path(tempfile.mkdtemp(prefix="heli-soak-"))
        self.dumps = Path(args.dumps) if args.dumps else self.tmp / "dumps"
        self.dumps.mkdir(parents=True, exist_ok=True)
        self.rng = random.Random(args.seed)
        self.stats: dict[str, Stats] = {}
        self.bag: Path | None = None

    # ------------------------------------------------------------------ helpers
    def env(self, lease) -> dict[str, str]:
        from heli_ft_control.ros.domain import graph_environment
        return graph_environment(lease.domain_id)

    def config(self, duration: float, seed: int = 0) -> Path:
        path = self.tmp / f"cfg-{seed}-{duration}.yaml"
        if not path.exists():
            path.write_text(CONFIG.format(seed=seed, duration=duration))
        return path

    def hang(self, kind: str, name: str, proc: subprocess.Popen) -> None:
        """Dump the stacks of a process that did not exit, then kill it."""
        st = self.stats[kind]
        st.hangs += 1
        out = self.dumps / f"hang-{kind}-{name}-{proc.pid}.txt"
        try:
            res = subprocess.run(["py-spy", "dump", "--native", "--pid", str(proc.pid)], capture_output=True,
                                 text=True, timeout=60)
            text = res.stdout + res.stderr
        except (OSError, subprocess.SubprocessError) as exc:
            text = f"py-spy failed: {exc}"
        if shutil.which("gdb"):        # every native thread (py-spy shows only the Python ones)
            try:
                res = subprocess.run(["gdb", "-p", str(proc.pid), "-batch", "-ex", "thread apply all bt"],
                                     capture_output=True, text=True, timeout=120)
                text += "\n==== gdb: thread apply all bt\n" + res.stdout
            except (OSError, subprocess.SubprocessError) as exc:
                text += f"\ngdb failed: {exc}"
        out.write_text(text)
        print(f"soak: HANG {kind}/{name} pid {proc.pid}: not exited "
              f"{self.args.hang_after:g} s after its exit point; stacks in {out}", flush=True)
        print("\n".join("    " + ln for ln in text.splitlines()[:40]), flush=True)
        proc.kill()
        proc.wait()

    def wait_exit(self, kind: str, name: str, proc: subprocess.Popen, t_from: float) -> float | None:
        """Seconds from ``t_from`` until ``proc`` ended, or None (a hang, dumped and killed)."""
        try:
            proc.wait(timeout=max(0.0, t_from + self.args.hang_after - time.monotonic()))
        except subprocess.TimeoutExpired:
            self.hang(kind, name, proc)
            return None
        return time.monotonic() - t_from

    def count_forced(self, kind: str, *logs: Path, code: int | None = None) -> None:
        """Count the last-resort exits: a forced-exit line in a log, or a SIGALRM end (the backstop)."""
        if code == -signal.SIGALRM:
            self.stats[kind].forced += 1
            print(f"soak: {kind}: a process ended by the SIGALRM backstop", flush=True)
        for log in logs:
            try:
                if FORCED in log.read_text(errors="replace"):
                    self.stats[kind].forced += 1
                    print(f"soak: {kind}: last-resort exit used, see {log}", flush=True)
            except OSError:
                pass

    # ------------------------------------------------------------------ cycle kinds
    def cycle_node(self, i: int) -> None:
        from heli_ft_control.ros.domain import lease_domain
        from heli_ft_control.ros.launcher.processes import NodeProcesses
        name = NODES[i % len(NODES)]
        logs = self.tmp / f"node-{i}"
        logs.mkdir()
        params = logs / "params.yaml"
        extra = {"recorder": {"output_dir": str(logs), "run_id": "r"}} if name == "recorder" else {}
        from heli_ft_control.param_files import read_param_file, write_param_file
        write_param_file(read_param_file(self.config(30.0)), {"/**": {"use_sim_time": name != "plant"}, **extra},
                         params)
        with lease_domain() as lease:
            nodes = NodeProcesses(logs, self.env(lease))
            p = nodes.start(name, params)
            time.sleep(self.rng.uniform(0.2, 2.0))    # SIGINT during imports, start-up or idle spinning
            up = dds_up(p.pid)
            t0 = time.monotonic()
            # as NodeProcesses.stop stops it (SIGINT, repeated), but a hang is dumped before the kill
            p.send_signal(signal.SIGINT)
            dt = None
            last = t0
            while p.poll() is None and time.monotonic() - t0 < self.args.hang_after:
                time.sleep(0.02)
                if time.monotonic() - last >= RESIGNAL:
                    last = time.monotonic()
                    p.send_signal(signal.SIGINT)
            if p.poll() is None:
                self.hang("node", name, p)
            else:
                dt = time.monotonic() - t0
            for f in nodes._files.values():
                f.close()
        if dt is not None:
            self.stats["node"].add(dt, f"{name} after SIGINT")
            if not up:
                self.stats["node"].early += 1
            elif p.returncode not in OK_CODES:
                self.stats["node"].failures += 1
                print(f"soak: node {name} ended with {p.returncode}; log {nodes.log(name)}", flush=True)
        self.count_forced("node", nodes.log(name), code=p.returncode)

    def cycle_graph(self, i: int) -> None:
        from heli_ft_control.param_files import read_param_file, write_param_file
        from heli_ft_control.ros.domain import lease_domain
        from heli_ft_control.ros.launcher.processes import NodeProcesses
        from heli_ft_control.topics import NODES as ORDER
        logs = self.tmp / f"graph-{i}"
        logs.mkdir()
        params = logs / "params.yaml"
        write_param_file(read_param_file(self.config(30.0, seed=i)), {
            "/**": {"use_sim_time": True}, "plant": {"use_sim_time": False},
            "recorder": {"output_dir": str(logs), "run_id": "ft_do", "controller_mode": "ft_do"}}, params)
        with lease_domain() as lease:
            nodes = NodeProcesses(logs, self.env(lease))
            for n in ORDER:
                nodes.start(n, params)
            deadline = time.monotonic() + 60
            mcap = logs / "ft_do" / "ft_do_0.mcap"
            target = self.rng.choice([0, 20_000, 150_000])     # SIGINT during start-up, early, mid-run
            while time.monotonic() < deadline and not (mcap.exists() and mcap.stat().st_size >= target):
                if nodes.dead():
                    break
                time.sleep(0.05)
            if target == 0:
                time.sleep(self.rng.uniform(0.0, 1.0))
            up = {n: dds_up(p.pid) for n, p in nodes.procs.items()}
            t0 = time.monotonic()
            for p in nodes.procs.values():
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            worst = 0.0
            for n, p in nodes.procs.items():
                dt = self.wait_exit("graph", n, p, t0)
                if dt is None:
                    continue
                worst = max(worst, dt)
                if not up[n]:
                    self.stats["graph"].early += 1
                elif p.returncode not in OK_CODES:
                    self.stats["graph"].failures += 1
                    print(f"soak: graph node {n} ended with {p.returncode}; log {nodes.log(n)}", flush=True)
            for f in nodes._files.values():
                f.close()
        self.stats["graph"].add(worst, "slowest of the five nodes after SIGINT")
        self.count_forced("graph", *(nodes.log(n) for n in ORDER))
        for p in nodes.procs.values():
            if p.returncode == -signal.SIGALRM:
                self.count_forced("graph", code=p.returncode)

    def _read_lines(self, proc: subprocess.Popen, sink: list) -> threading.Thread:
        """Collect (time, line) of ``proc``'s stdout in a thread."""
        def run() -> None:
            for line in proc.stdout:
                sink.append((time.monotonic(), line))
        t = threading.Thread(target=run, daemon=True)
        t.start()
        return t

    def cycle_replay(self, i: int) -> None:
        from heli_ft_control.ros.domain import lease_domain
        assert self.bag is not None
        with lease_domain() as lease:
            env = self.env(lease)
            lis = subprocess.Popen([sys.executable, str(self.args.listener), "401", "/heli/state", "/replayed/cmd"], env=env,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            rep = subprocess.Popen(self.exe("replay") + [str(self.bag), "--topics", "/heli/state", "/heli/actuator_cmd",
                                                         "--remap", "/heli/actuator_cmd:=/replayed/cmd", "--rate", "10",
                                                         "--wait-for-subscribers"],
                                   env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            lines = {"listener": [], "replay": []}
            readers = [self._read_lines(lis, lines["listener"]), self._read_lines(rep, lines["replay"])]
            t_start = time.monotonic()
            for name, p in (("replay", rep), ("listener", lis)):
                # the exit point: the process's result line (or, if it never prints one, 120 s after start)
                key = "replay: " if name == "replay" else '{"'
                while p.poll() is None and not any(ln.startswith(key) for _, ln in lines[name]) \
                        and time.monotonic() < t_start + 120:
                    time.sleep(0.01)
                done = [t for t, ln in lines[name] if ln.startswith(key)]
                t0 = done[0] if done else time.monotonic()
                dt = self.wait_exit("replay", name, p, t0)
                if dt is not None:
                    self.stats["replay"].add(dt, f"{name} after its result line")
                    if p.returncode != 0 or not done:
                        self.stats["replay"].failures += 1
                        print(f"soak: {name} ended with {p.returncode}:\n"
                              + "".join(ln for _, ln in lines[name])[-1500:], flush=True)
            for t in readers:
                t.join(timeout=5)
            text = "".join(ln for name in lines for _, ln in lines[name])
            if FORCED in text:
                self.stats["replay"].forced += 1
                print(f"soak: replay: last-resort exit used:\n{text[-1500:]}", flush=True)

    def cycle_sil(self, i: int) -> None:
        from heli_ft_control.ros.domain import lease_domain
        out = self.tmp / f"sil-{i}"
        with lease_domain() as lease:
            cmd = self.exe("sil") + ["--progress", "never", "--controller", "ft_do", "--config",
                                     str(self.config(0.5 if i else 2.0, seed=2)), "--out", str(out)]
            p = subprocess.Popen(cmd, env=self.env(lease), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            lines: list = []
            reader = self._read_lines(p, lines)
            t_start = time.monotonic()
            while p.poll() is None and time.monotonic() < t_start + 120:
                time.sleep(0.02)
            reader.join(timeout=1.0 if p.poll() is not None else 0.0)
            t0 = lines[-1][0] if lines else t_start
            dt = self.wait_exit("sil", "sil", p, t0 if p.poll() is not None else time.monotonic())
            reader.join(timeout=5)
        if dt is not None:
            self.stats["sil"].add(dt, "sil after its last output line")
            if p.returncode != 0:
                self.stats["sil"].failures += 1
                print(f"soak: sil ended with {p.returncode}:\n" + "".join(ln for _, ln in lines)[-2000:], flush=True)
        text = "".join(ln for _, ln in lines)
        if "did not stop on SIGINT" in text:
            self.stats["sil"].failures += 1
            print(f"soak: sil had to kill a node:\n{text[-1500:]}", flush=True)
        self.count_forced("sil", *(out / "latest" / "logs" / "ft_do").glob("*.log"))
        if self.bag is None and p.returncode == 0:
            self.bag = (out / "latest").resolve() / "ft_do"

    # ------------------------------------------------------------------ run
    def run(self) -> int:
        kinds = [k.strip() for k in self.args.kinds.split(",") if k.strip()]
        for k in kinds:
            if k not in ("node", "graph", "replay", "sil"):
                raise SystemExit(f"soak_shutdown: error: unknown cycle kind {k!r} (node, graph, replay, sil)")
            self.stats.setdefault(k, Stats())
        if "replay" in kinds:
            self.stats.setdefault("sil", Stats())
            self.cycle_sil(0)                     # the bag the replay cycles play
            self.stats["sil"].runs += 1
            if self.bag is None:
                print("soak_shutdown: error: the first sil run failed; no bag to replay", file=sys.stderr)
                return 1
        hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(self.args.busy)]
        t_all = time.monotonic()
        try:
            done = sum(s.runs for s in self.stats.values())
            i = 0
            while done < self.args.cycles:
                kind = kinds[i % len(kinds)]
                getattr(self, f"cycle_{kind}")(i + 1)
                self.stats[kind].runs += 1
                done += 1
                i += 1
                if done % 10 == 0 or done == self.args.cycles:
                    hangs = sum(s.hangs for s in self.stats.values())
                    print(f"soak: {done}/{self.args.cycles} cycles, hangs {hangs}, "
                          f"{time.monotonic() - t_all:.0f} s", flush=True)
        finally:
            for h in hogs:
                h.kill()
                h.wait()
        return self.report(time.monotonic() - t_all)

    def report(self, wall: float) -> int:
        total = sum(s.runs for s in self.stats.values())
        hangs = sum(s.hangs for s in self.stats.values())
        failures = sum(s.failures for s in self.stats.values())
        print(f"\nshutdown soak: {total} cycles in {wall:.0f} s wall, busy processes {self.args.busy}, "
              f"hang limit {self.args.hang_after:g} s")
        print(f"{'kind':<8} {'cycles':>6} {'exits':>6} {'early':>6} {'hangs':>6} {'forced':>6} {'failed':>6} "
              f"{'median s':>9} {'p95 s':>7} {'slowest s':>10}  slowest exit")
        for k, s in self.stats.items():
            ex = sorted(s.exits)
            med = ex[len(ex) // 2] if ex else float("nan")
            p95 = ex[min(len(ex) - 1, int(0.95 * len(ex)))] if ex else float("nan")
            print(f"{k:<8} {s.runs:>6} {len(ex):>6} {s.early:>6} {s.hangs:>6} {s.forced:>6} {s.failures:>6} {med:>9.2f} "
                  f"{p95:>7.2f} {max(ex) if ex else float('nan'):>10.2f}  {s.slowest_what}")
        all_ex = [e for s in self.stats.values() for e in s.exits]
        print(f"hangs = {hangs}; failed cycles = {failures}; slowest exit {max(all_ex) if all_ex else 0:.2f} s"
              + (f"; stack dumps in {self.dumps}" if hangs else ""))
        return 0 if hangs == 0 and failures == 0 else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="soak_shutdown", description=__doc__.split("\n")[0])
    ap.add_argument("--cycles", type=int, default=200, help="cycles in total (default 200)")
    ap.add_argument("--kinds", default="node,replay,graph,node,sil",
                    help="cycle kinds, round-robin; repeat one to weight it (default: node,replay,graph,node,sil)")
    ap.add_argument("--busy", type=int, default=1, help="CPU-burning processes during the soak (default 1)")
    ap.add_argument("--hang-after", type=float, default=20.0,
                    help="seconds after its exit point a live process counts as hung (default 20)")
    ap.add_argument("--dumps", default=None, help="folder for the stack dumps of hung processes")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random SIGINT times")
    ap.add_argument("--listener", default=str(LISTENER), help="the replay listener script (default: the tests')")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder (logs, bags)")
    args = ap.parse_args(argv)
    if args.cycles < 1 or args.busy < 0 or not args.hang_after > 0:
        ap.error("--cycles >= 1, --busy >= 0, --hang-after > 0")
    if shutil.which("py-spy") is None:
        print("soak_shutdown: warning: py-spy not found; hung processes are killed without a stack dump",
              file=sys.stderr)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))     # clean up (busy processes) on SIGTERM too
    soak = Soak(args)
    try:
        return soak.run()
    finally:
        if not args.keep and not args.dumps:
            hung = any(s.hangs for s in soak.stats.values())
            if hung:
                print(f"soak: keeping {soak.tmp} (stack dumps)")
            else:
                shutil.rmtree(soak.tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
