"""The graph runner: start node processes on one domain, watch the run, stop them in order.

``sil`` (one graph per controller), ``replay --observer-eval`` (one observer node) and the
tests use these functions; nothing here parses arguments or prints tables. The protocol
the processes follow is in docs/GRAPH.md.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, IO

NODES = ("reference", "observer", "controller", "recorder", "plant")
# plant exit codes (docs/GRAPH.md, "Exit codes")
EXIT_CODES = {0: "finished", 3: "diverged", 4: "failed"}
STOP_TIMEOUT = 15.0     # wall seconds a node gets to exit after SIGINT before it is killed
RESIGNAL = 5.0          # SIGINT again every RESIGNAL s: one that lands during a node's imports can be lost
CLOSE_TIMEOUT = 30.0    # wall seconds the recorder gets to close the bag after the run ends


@dataclass
class RunOutcome:
    """How one graph run ended: status is finished, diverged, failed or interrupted."""

    mode: str
    folder: Path
    status: str = "unknown"
    message: str = ""
    wall: float = 0.0
    sim: float = 0.0
    node_errors: list[str] = field(default_factory=list)


def executable(name: str) -> list[str]:
    """How to start node ``name``: the installed executable (ros2 run layout), else python -m."""
    try:
        from ament_index_python.packages import get_package_prefix
        exe = Path(get_package_prefix("heli_ft_control")) / "lib" / "heli_ft_control" / name
        if exe.is_file():
            return [str(exe)]
    except Exception:  # noqa: BLE001 - no ament index
        pass
    return [sys.executable, "-m", f"heli_ft_control.ros.{name}_node"]


def signal_name(code: int) -> str:
    """'exit code N' or 'killed by signal NAME' for a Popen return code."""
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def last_error_line(log: Path) -> str:
    """The last line of a node log that mentions an error (else its last line)."""
    try:
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    for ln in reversed(lines):
        if "error" in ln.lower():
            return ln[:300]
    return lines[-1][:300] if lines else ""


class NodeProcesses:
    """Node processes of one graph, each with its own log file under ``logs``."""

    def __init__(self, logs: Path, env: dict[str, str]) -> None:
        self.logs = logs
        self.env = env
        self.procs: dict[str, subprocess.Popen] = {}
        self._files: dict[str, IO[str]] = {}
        self.exit_seconds: dict[str, float] = {}

    def start(self, name: str, params: Path, command: list[str] | None = None) -> subprocess.Popen:
        """Start node ``name`` (its executable unless ``command`` is given) with ``params``."""
        self._files[name] = open(self.logs / f"{name}.log", "w", encoding="utf-8")
        cmd = (command or executable(name)) + ["--ros-args", "--params-file", str(params)]
        self.procs[name] = subprocess.Popen(cmd, env=self.env, stdin=subprocess.DEVNULL,
                                            stdout=self._files[name], stderr=subprocess.STDOUT)
        return self.procs[name]

    def log(self, name: str) -> Path:
        return self.logs / f"{name}.log"

    def dead(self, exclude: tuple[str, ...] = ()) -> list[tuple[str, int]]:
        """(name, return code) of the processes that have exited."""
        return [(n, p.returncode) for n, p in self.procs.items() if n not in exclude and p.poll() is not None]

    def stop(self, timeout: float = STOP_TIMEOUT) -> list[str]:
        """SIGINT to every live process, wait, kill what is left; the messages of those killed.

        SIGINT is repeated every RESIGNAL s to a process still alive (docs/GRAPH.md, "Exit and
        shutdown": a SIGINT during a node's imports can be swallowed by Python). How long each
        process took to exit is left in ``exit_seconds``.
        """
        errors = []
        t0 = last = time.monotonic()
        live = {n: p for n, p in self.procs.items() if p.poll() is None}
        for p in live.values():
            p.send_signal(signal.SIGINT)
        while live and time.monotonic() - t0 < timeout:
            time.sleep(0.02)
            for n, p in list(live.items()):
                if p.poll() is not None:
                    self.exit_seconds[n] = time.monotonic() - t0
                    del live[n]
            if live and time.monotonic() - last >= RESIGNAL:
                last = time.monotonic()
                for p in live.values():
                    p.send_signal(signal.SIGINT)
        for name, p in live.items():
            p.kill()
            p.wait()
            errors.append(f"node '{name}' did not stop on SIGINT within {timeout:g} s and was killed")
        for f in self._files.values():
            f.close()
        return errors


class StatusWatcher:
    """A tiny rclpy node on the graph's domain that follows /heli/status."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from heli_msgs.msg import RunStatus
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from heli_ft_control import topics
        from heli_ft_control.ros.qos import LATCHED_QOS
        self.rclpy = rclpy
        self.context = Context()
        # the launcher handles SIGINT/SIGTERM itself (it stops the graph in order)
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("sil_status", context=self.context)
        self.status = None
        self.node.create_subscription(RunStatus, topics.STATUS, self._cb, LATCHED_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _cb(self, msg) -> None:
        self.status = msg

    def spin(self, timeout: float) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def close(self) -> None:
        """Tear the watcher's DDS participant down, bounded in time (ros/shutdown.py close_bounded)."""
        from heli_ft_control.ros.shutdown import close_bounded

        def down() -> None:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            self.rclpy.try_shutdown(context=self.context)
        close_bounded("sil: status watcher", down)


def run_graph(mode: str, params: Path, bag_folder: Path, logs: Path, env: dict[str, str], domain: int,
              interrupted: list, on_progress: Callable[[float, float], None] | None = None,
              commands: dict[str, list[str]] | None = None) -> RunOutcome:
    """Run the five nodes with ``params`` until the plant ends the run; the bag lands in ``bag_folder``.

    ``commands`` replaces a node's executable (name -> command). ``interrupted`` is a list
    that a signal handler appends to. Every process is stopped before this returns.
    """
    out = RunOutcome(mode=mode, folder=bag_folder)
    logs.mkdir(parents=True, exist_ok=True)
    nodes = NodeProcesses(logs, env)
    watcher = None
    st = None
    t0 = time.monotonic()
    try:
        for name in NODES:
            nodes.start(name, params, (commands or {}).get(name))
        watcher = StatusWatcher(domain)
        plant = nodes.procs["plant"]
        plant_code = None
        while True:
            watcher.spin(0.1)
            st = watcher.status
            if st is not None and st.wall_time > 0 and on_progress is not None:
                on_progress(st.sim_time, st.wall_time)
            if interrupted:
                out.status, out.message = "interrupted", "interrupted by the user (Ctrl-C)"
                break
            dead = nodes.dead(exclude=("plant",))
            if dead and plant.poll() is None:
                n, code = dead[0]
                why = last_error_line(nodes.log(n))
                out.status = "failed"
                out.message = f"node '{n}' died ({signal_name(code)}) during the run" + (f": {why}" if why else "")
                break
            plant_code = plant.poll()
            if plant_code is not None:
                break
        if plant_code is not None:
            out.status = EXIT_CODES.get(plant_code, "failed")
            if out.status == "finished":
                out.message = "finished"
            elif out.status == "diverged":
                out.message = st.reason if st is not None and st.reason else last_error_line(nodes.log("plant"))
            else:
                why = (st.reason if st is not None and st.state == 3 and st.reason
                       else last_error_line(nodes.log("plant")))
                out.message = f"node 'plant' ended with {signal_name(plant_code)}" + (f": {why}" if why else "")
            # the recorder closes the bag by itself once the graph is quiet after the final status
            deadline = time.monotonic() + CLOSE_TIMEOUT
            while (not (bag_folder / "metadata.yaml").exists() and nodes.procs["recorder"].poll() is None
                   and time.monotonic() < deadline and not interrupted):
                time.sleep(0.05)
        if st is not None:
            out.sim, out.wall = st.sim_time, st.wall_time
    finally:
        out.node_errors.extend(nodes.stop())
        if watcher is not None:
            watcher.close()
    rec = nodes.procs.get("recorder")
    if rec is not None and rec.returncode not in (0, None):
        out.node_errors.append(f"node 'recorder' ended with {signal_name(rec.returncode)}: "
                               f"{last_error_line(nodes.log('recorder'))}")
    out.wall = out.wall or (time.monotonic() - t0)
    return out
