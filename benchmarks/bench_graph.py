"""Speed of the ROS 2 graph in lockstep: the full 30 s scenario through five processes.

python benchmarks/bench_graph.py [--controller ft_do|ft|bs] [--duration S]
    [--foxglove] [--repeat N]
Prints the real-time factor, wall time per step and each node's CPU share (from
/proc/<pid>/stat, sampled until the node exits).

``--foxglove``: the live view's cost, measured in the same run: the graph without the
bridge, with ``sil --foxglove`` and no client, with a Foxglove WebSocket client
on the layout's Flight tab (state, reference, derived channels, status) and with one on
every channel, N times each, interleaved;
prints the median lockstep loop time per variant and its slow-down against the graph
alone (target: <= 10 %). Timings on a shared machine are noisy.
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
NODES = ("plant", "reference", "observer", "controller", "recorder", "foxglove_bridge")


def cpu_seconds(pid: int) -> float | None:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICK
    except (OSError, IndexError):
        return None


FLIGHT_VIEW = {"/heli/state", "/heli/reference", "/heli/tracking_error", "/tf", "/heli/pose", "/heli/reference_pose",
               "/heli/scene", "/heli/status"}   # the layout's Flight tab


def run_once(controller: str, duration: float, foxglove: int | None = None, client: bool | set = False):
    """One sil run: (lockstep loop wall [s], whole command [s], CPU s per node, bag run, messages the client got)."""
    out = Path(tempfile.mkdtemp(prefix="heli-bench-"))
    cpu: dict[str, float] = {}
    got = [0]
    with lease_domain() as lease:
        env = graph_environment(lease.domain_id)
        cmd = [sys.executable, "-m", "heli_ft_control.cli.sil", "--controller", controller, "--out", str(out),
               "--progress", "never", "--duration", repr(duration)]
        if foxglove is not None:
            cmd += ["--foxglove", str(foxglove)]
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
        if client:
            only = client if isinstance(client, set) else None
            cl_thread = threading.Thread(target=lambda: got.__setitem__(0, subscribe_all(foxglove, proc, only)),
                                         daemon=True)
            cl_thread.start()
        text, _ = proc.communicate()
        stop.set()
        th.join()
        if client:
            cl_thread.join(timeout=30)
        total = time.monotonic() - t0
    if proc.returncode != 0:
        print(text)
        raise SystemExit(f"sil failed ({proc.returncode})")
    run = read_run((out / "latest").resolve() / controller)
    status = next(ln for ln in text.splitlines() if ln.startswith(f"sil: {controller}:") and "simulated" in ln)
    loop_wall = float(status.split(" simulated in ")[1].split(" s wall")[0])
    return loop_wall, total, cpu, run, got[0]


def subscribe_all(port: int, proc, only: set | None = None) -> int:
    """A Foxglove WebSocket client (foxglove.sdk.v1) subscribed to every channel (or those in
    ``only``); messages received."""
    import asyncio
    import json

    import websockets

    async def go() -> int:
        while True:
            try:
                ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"])
                break
            except OSError:
                if proc.poll() is not None:
                    return 0
                await asyncio.sleep(0.05)
        n, sub = 0, 0
        async with ws:
            while True:
                try:
                    m = await asyncio.wait_for(ws.recv(), timeout=0.5)
                except asyncio.TimeoutError:
                    if proc.poll() is not None:
                        return n
                    continue
                except websockets.exceptions.ConnectionClosed:
                    return n
                if isinstance(m, str):
                    d = json.loads(m)
                    if d["op"] == "advertise":
                        subs = []
                        for ch in d["channels"]:
                            if only is not None and ch["topic"] not in only:
                                continue
                            sub += 1
                            subs.append({"id": sub, "channelId": ch["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                else:
                    n += 1
    return asyncio.run(go())


def free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def foxglove_comparison(controller: str, duration: float, steps: int, repeat: int) -> None:
    import statistics
    variants = {"graph alone": (None, False), "--foxglove, no client": (True, False),
                "--foxglove, client on the Flight tab": (True, FLIGHT_VIEW),
                "--foxglove, client on every channel": (True, True)}
    loops: dict[str, list[float]] = {v: [] for v in variants}
    cpu_bridge: dict[str, list[float]] = {v: [] for v in variants}
    received = []
    for _ in range(repeat):
        for name, (fox, client) in variants.items():
            loop, _, cpu, run, got = run_once(controller, duration, free_port() if fox else None, client)
            loops[name].append(loop)
            cpu_bridge[name].append(cpu.get("foxglove_bridge", 0.0))
            if client is True:
                received.append(got)
    base = statistics.median(loops["graph alone"])
    print(f"live view cost, controller {controller}, {duration:g} s simulated ({steps} steps), "
          f"median of {repeat} interleaved runs each (shared machine: noisy)")
    for name in variants:
        med = statistics.median(loops[name])
        print(f"  {name:<36} loop {med:6.2f} s  {med / steps * 1e3:.3f} ms/step  "
              f"{100 * (med / base - 1):+6.1f} %  (runs: {', '.join(f'{x:.2f}' for x in loops[name])}; "
              f"bridge CPU {statistics.median(cpu_bridge[name]):.2f} s)")
    worst = max(statistics.median(v) for v in loops.values()) / base - 1
    print(f"  client on every channel received {statistics.median(received):.0f} messages per run (median)")
    print(f"  worst slow-down {100 * worst:+.1f} % (target <= 10 %): {'met' if worst <= 0.10 else 'NOT met'}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--controller", default="ft_do")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--foxglove", action="store_true", help="measure the live view's cost (see the docstring)")
    ap.add_argument("--repeat", type=int, default=3, help="--foxglove: runs per variant (default 3)")
    args = ap.parse_args()
    cfg = load_run_config()
    duration = args.duration or cfg.duration
    steps = int(round(duration / cfg.control_period))
    if args.foxglove:
        foxglove_comparison(args.controller, duration, steps, args.repeat)
        return
    loop_wall, total, cpu, run, _ = run_once(args.controller, duration)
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
