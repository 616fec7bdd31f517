"""One graph's node processes: start each with its log and the run's parameter file, stop in order."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO

from heli_ft_control.ros.launcher.shm import remove_stale_shm, shm_files_of, shm_group
from heli_ft_control.topics import NODES

STOP_TIMEOUT = 15.0     # wall seconds a node gets to exit after SIGINT before it is killed
CLOSE_TIMEOUT = 30.0    # wall seconds the recorder gets to close the bag after the run ends
# the environment variable naming the launcher's pid to the nodes it starts (ros/node.py
# watch_launcher: a node whose launcher died stops itself)
LAUNCHER_PID = "HELI_LAUNCHER_PID"
RESIGNAL = 5.0          # SIGINT again every RESIGNAL s: one that lands during a node's imports can be lost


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


def node_processes(domain: int | str, names=None) -> dict[int, str]:
    """{pid: name} of the installed executables ``names`` (default: the five nodes) running
    on ROS domain ``domain``, from /proc (for the soak tools and the tests' process checks)."""
    targets = {executable(n)[-1]: n for n in (NODES if names is None else names)}
    key = f"ROS_DOMAIN_ID={domain}".encode()
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
            env = (d / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        name = next((targets[c.decode(errors="replace")] for c in cmd[:2] if c.decode(errors="replace") in targets),
                    None)
        if name and key in env:
            out[int(d.name)] = name
    return out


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


def wait_for_bag(nodes: "NodeProcesses", bag_folder: Path, interrupted: list) -> None:
    """Wait (CLOSE_TIMEOUT at most) for the recorder to close the bag in ``bag_folder``, unless
    it has exited or the user interrupts."""
    deadline = time.monotonic() + CLOSE_TIMEOUT
    while (not (bag_folder / "metadata.yaml").exists() and nodes.procs["recorder"].poll() is None
           and time.monotonic() < deadline and not interrupted):
        time.sleep(0.05)


class NodeProcesses:
    """Node processes of one graph, each with its own log file under ``logs``.

    :meth:`note_shm` (called while the graph runs) remembers the shared-memory segments
    each process uses; :meth:`stop` removes those that its processes left behind.
    """

    def __init__(self, logs: Path, env: dict[str, str]) -> None:
        self.logs = logs
        self.env = env
        self.procs: dict[str, subprocess.Popen] = {}
        self._files: dict[str, IO[str]] = {}
        self.groups: set[str] = set()       # started by start_external: signalled as a process group
        self.shm: dict[str, set[str]] = {}          # node -> segment groups it used
        self.shm_removed: list[str] = []
        self._shm_noted = 0.0
        self.exit_seconds: dict[str, float] = {}

    def start(self, name: str, params: Path, command: list[str] | None = None) -> subprocess.Popen:
        """Start node ``name`` (its executable unless ``command`` is given) with ``params``.

        A ``command`` (``sil --node-command``: ``ssh``, ``time``, ``perf stat``, ...) runs in
        its own process group and is signalled as one: a wrapper that ignores SIGINT or dies
        of SIGKILL must not leave the node it started running."""
        self._files[name] = open(self.logs / f"{name}.log", "w", encoding="utf-8")
        cmd = (command or executable(name)) + ["--ros-args", "--params-file", str(params)]
        if command:
            self.groups.add(name)
        self.procs[name] = subprocess.Popen(cmd, env={**self.env, LAUNCHER_PID: str(os.getpid())},
                                            stdin=subprocess.DEVNULL,
                                            stdout=self._files[name], stderr=subprocess.STDOUT,
                                            start_new_session=bool(command))
        return self.procs[name]

    def start_external(self, name: str, words: list[str], env: dict[str, str]) -> subprocess.Popen:
        """Start a user's process for role ``name`` exactly as ``words`` (no ROS arguments added),
        in its own process group (a shell or ``ros2 run`` wrapper is stopped with its children)."""
        self._files[name] = open(self.logs / f"{name}.log", "w", encoding="utf-8")
        self.groups.add(name)
        self.procs[name] = subprocess.Popen(words, env=env, stdin=subprocess.DEVNULL, stdout=self._files[name],
                                            stderr=subprocess.STDOUT, start_new_session=True)
        return self.procs[name]

    def _signal(self, name: str, p: subprocess.Popen, sig: int) -> None:
        if name in self.groups:
            try:
                os.killpg(p.pid, sig)
                return
            except OSError:
                pass
        p.send_signal(sig)

    def log(self, name: str) -> Path:
        return self.logs / f"{name}.log"

    def dead(self, exclude: tuple[str, ...] = ()) -> list[tuple[str, int]]:
        """(name, return code) of the processes that have exited."""
        return [(n, p.returncode) for n, p in self.procs.items() if n not in exclude and p.poll() is not None]

    def note_shm(self, every: float = 0.5) -> None:
        """Remember the /dev/shm segments of the live processes (at most every ``every`` s)."""
        if time.monotonic() - self._shm_noted < every:
            return
        self._shm_noted = time.monotonic()
        for name, p in self.procs.items():
            if p.poll() is None:
                self.shm.setdefault(name, set()).update(shm_group(n) for n in shm_files_of(p.pid))

    def stop(self, timeout: float = STOP_TIMEOUT) -> list[str]:
        """SIGINT to every live process, wait, kill what is left; the messages of those killed.

        SIGINT is repeated every RESIGNAL s to a process still alive (docs/GRAPH.md, "Exit and
        shutdown": a SIGINT during a node's imports can be swallowed by Python). How long each
        process took to exit is left in ``exit_seconds``. Then the shared-memory segments that
        the graph's processes left behind (killed ones cannot remove their own) are removed
        (``shm_removed``), so nothing of the run remains.
        """
        errors = []
        self.note_shm(every=0.0)
        t0 = last = time.monotonic()
        live = {n: p for n, p in self.procs.items() if p.poll() is None}
        for n, p in live.items():
            self._signal(n, p, signal.SIGINT)
        while live and time.monotonic() - t0 < timeout:
            time.sleep(0.02)
            for n, p in list(live.items()):
                if p.poll() is not None:
                    self.exit_seconds[n] = time.monotonic() - t0
                    del live[n]
            if live and time.monotonic() - last >= RESIGNAL:
                last = time.monotonic()
                for n, p in live.items():
                    self._signal(n, p, signal.SIGINT)
        for name, p in live.items():
            self._signal(name, p, signal.SIGKILL)
            p.wait()
            errors.append(f"node '{name}' did not stop on SIGINT within {timeout:g} s and was killed")
        for name in self.groups:        # what a wrapper left behind in the user's process group
            try:
                os.killpg(self.procs[name].pid, 0)
            except OSError:
                continue
            time.sleep(0.5)
            try:
                os.killpg(self.procs[name].pid, signal.SIGKILL)
                errors.append(f"node '{name}': processes of its group outlived it and were killed")
            except OSError:
                pass
        for f in self._files.values():
            f.close()
        self.shm_removed += self.cleanup_shm()
        return errors

    def killed(self) -> list[str]:
        """Names of the processes that ended by a signal (they could not remove their own segments)."""
        return [n for n, p in self.procs.items() if p.poll() is not None and p.returncode < 0]

    def cleanup_shm(self, own_participants_closed: bool = False) -> list[str]:
        """Remove the segments the graph's exited processes used that no live process uses any more.

        These are the segments of its killed processes, and the occasional port segment that
        Fast DDS leaves unused when the last of its users exits normally.
        """
        groups = set().union(*(g for n, g in self.shm.items() if self.procs[n].poll() is not None))
        return remove_stale_shm(groups, ignore_own_participants=own_participants_closed)
