"""The run plan: one graph run's parameters, peers, live feed and expected steps, in one value.

:func:`plan_run` builds a :class:`RunPlan` from a parameter file and the command line's
overrides without writing anything; the launcher writes its parameter file once, when it
starts the run (``run_graph`` adds its status watcher to the plant's peers then).
:func:`run_params` writes one at once, for a graph started without ``run_graph``
(launch/sil.launch.py, the null-graph benchmark).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from heli_ft_control import topics
from heli_ft_control.config import (
    COMMON,
    RunConfig,
    mode_overrides,
    read_param_file,
    resolve,
    run_config_from_sections,
    write_param_file,
)
from heli_ft_control.ros.launcher.external import ExternalNode

PARAMS_FILE = "params.yaml"     # the run's parameter file, in its log folder


def git_commit() -> str:
    """The package's git commit (recorded in the bag), or '' outside a checkout."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def sim_time_overrides() -> dict[str, dict]:
    """use_sim_time of the built-in nodes (docs/GRAPH.md, "Speed of the graph").

    They match their inputs by header stamp and never read ROS time, so sil does not turn
    use_sim_time on for them: the /clock subscription it adds to each (rclpy's TimeSource)
    costs CPU and wall time at every step (``benchmarks/bench_null_graph.py --use-sim-time``;
    docs/PERFORMANCE.md). A config file
    may still set it; the plant, which publishes /clock for the user's use_sim_time nodes,
    never runs on simulated time."""
    return {COMMON: {}, "plant": {"use_sim_time": False}}


def scenario_params(name: str, out: Path) -> Path:
    """The parameter file of scenario ``name`` (its values over its base file), written to
    ``out/scenarios/<name>.yaml``; every node of the run reads it (through the run's file)."""
    from heli_ft_control.scenarios import load_scenario
    scn = load_scenario(name)
    path = out / "scenarios" / f"{scn.name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_param_file(scn.sections(), {}, path)
    return path.resolve()


def run_overrides(mode: str, args, batch: Path, params: Path, label: str | None = None,
                  plugin: str = "") -> dict[str, dict[str, Any]]:
    """The run's values over its parameter file: the law's mode, the recorder's output, and
    ``args``' seed, duration, realtime, timeout and scheduling (rt_priority, rt_policy, cpus)."""
    overrides = {
        **sim_time_overrides(),
        **mode_overrides(mode),        # the law's mode (and the observer it names)
        "recorder": {"output_dir": str(batch), "run_id": label or mode, "controller_mode": label or mode,
                     "git_commit": git_commit() or "unknown"},
    }
    if plugin:
        overrides["controller"]["plugin"] = plugin
    if args.seed is not None:
        overrides[COMMON]["seed"] = int(args.seed)
    if args.duration is not None:
        overrides[COMMON]["duration"] = float(args.duration)
    if args.realtime:
        overrides[COMMON]["realtime"] = True
    if args.timeout:
        overrides["plant"]["command_timeout"] = float(args.timeout)
    # scheduling of the nodes a command waits for (docs/GRAPH.md, "Real-time runs"): each
    # sets it on its own threads at start-up. The reference too: it runs only 2 steps ahead,
    # and a starved reference made FIFO runs late (measured); the recorder keeps the normal
    # scheduler and its niceness (its history holds 4000 steps)
    sched = {}
    if args.rt_priority:
        sched.update(rt_priority=int(args.rt_priority), rt_policy=args.rt_policy)
    if args.cpus:
        sched["cpus"] = args.cpus
    for node in ("plant", "observer", "controller", "reference") if sched else ():
        overrides.setdefault(node, {}).update(sched)
    overrides["recorder"]["config_file"] = str(params)
    return overrides


@dataclass
class RunPlan:
    """One graph run before it starts: what its parameter file will hold and what runs beside it.

    ``sections`` are the run's parameter file as read (its airframe expanded), ``overrides``
    the run's values over them; the file itself is written once, by :meth:`write`.
    """

    label: str                      # the run's name: its bag folder and log folder
    mode: str                       # the built-in law of the run (an external node's run: ft_do)
    bag: Path                       # the run's bag folder
    logs: Path                      # its node logs and its parameter file
    sections: dict[str, dict[str, Any]]
    overrides: dict[str, dict[str, Any]]
    external: ExternalNode | None = None                                  # a user's node in place of its role
    commands: dict[str, list[str]] = field(default_factory=dict)          # a node's command instead of its executable
    extra: dict[str, list[str]] = field(default_factory=dict)             # further processes on the graph's domain
    peers: tuple[str, ...] = ()     # further names the plant waits for on /heli/ready (e.g. the Foxglove bridge)
    live_feed: str | None = None    # the recorder's live-feed socket (live/feed.py), in a folder of its own
    written: bool = False

    @property
    def params(self) -> Path:
        return self.logs / PARAMS_FILE

    def merged(self) -> dict[str, dict[str, Any]]:
        """The sections with the overrides applied (what the file holds, the peers and feed apart)."""
        out = {k: dict(v) for k, v in self.sections.items()}
        for section, values in self.overrides.items():
            out.setdefault(section, {}).update(values)
        return out

    def config(self) -> RunConfig:
        return run_config_from_sections(self.merged(), str(self.params))

    @property
    def steps(self) -> int:
        """Messages per per-step topic in the bag of a finished run (steps 0..N)."""
        return self.config().steps + 1

    def write(self, peers: tuple[str, ...] = ()) -> Path:
        """Write the run's parameter file, once: the plant also waits for ``peers`` (the
        launcher's own) and :attr:`peers`, the recorder serves :attr:`live_feed`."""
        if self.written:
            raise RuntimeError(f"{self.params}: a run's parameter file is written once")
        overrides = {k: dict(v) for k, v in self.overrides.items()}
        wait = list(peers) + list(self.peers)
        if wait:
            base = resolve(self.merged(), "plant")["wait_for"]
            overrides.setdefault("plant", {})["wait_for"] = ",".join([base] + wait)
        if self.live_feed is not None:
            overrides.setdefault("recorder", {})["live_feed"] = self.live_feed
        self.logs.mkdir(parents=True, exist_ok=True)
        write_param_file(self.sections, overrides, self.params)
        self.written = True
        return self.params

    def remove_live_feed(self) -> None:
        if self.live_feed is not None:
            shutil.rmtree(Path(self.live_feed).parent, ignore_errors=True)


def plan_run(mode: str, args, cfg_path: Path, batch: Path, logs: Path, label: str | None = None,
             plugin: str = "") -> RunPlan:
    """The plan of one run of ``mode`` on parameter file ``cfg_path``; its bag lands in ``batch``.

    ``label`` names the run of an external node or plugin (its folder and the bag's
    controller_mode); ``plugin`` is the controller plugin of the run. Without one, the
    parameter file's own controller.plugin is left out of the run's file (the law of ``mode``
    runs, or the plugin an external node is given with ``-p plugin:=``, which a parameter
    file would override)."""
    sections = read_param_file(cfg_path)
    if not plugin:
        for section in ("controller", COMMON):
            sections.get(section, {}).pop("plugin", None)
    overrides = run_overrides(mode, args, batch, logs / PARAMS_FILE, label, plugin)
    return RunPlan(label=label or mode, mode=mode, bag=batch / (label or mode), logs=logs, sections=sections,
                   overrides=overrides)


def run_params(mode: str, args, cfg_path: Path, batch: Path, logs: Path, label: str | None = None,
               plugin: str = "") -> Path:
    """Write the run's merged parameter file (rcl lets a params file win over -p) and return it:
    :func:`plan_run`'s plan, written without peers."""
    return plan_run(mode, args, cfg_path, batch, logs, label, plugin).write()


def live_feed_path() -> str:
    """A Unix socket path for the recorder's live feed to the bridge (live/feed.py): a short
    path in a fresh temporary folder (socket paths are limited to ~100 bytes)."""
    folder = tempfile.mkdtemp(prefix="heli-live-")
    if len(folder) > 90 and os.path.isdir("/tmp"):       # a long $TMPDIR: socket paths must be short
        shutil.rmtree(folder, ignore_errors=True)
        folder = tempfile.mkdtemp(prefix="heli-live-", dir="/tmp")
    return str(Path(folder) / "feed")


def missing_steps(counts: dict[str, int], n: int, warned: tuple[str, ...] = ()) -> str:
    """'' if a finished run's bag holds all ``n`` messages of every per-step topic, else which
    fall short. A topic may be absent altogether if it is optional (a controller's
    diagnostics: docs/CONTRACT.md) or ``warned`` (an external node offered it with a QoS the
    recorder cannot match, which sil has reported)."""
    short = []
    for t in topics.PER_STEP:
        got = counts.get(t, 0)
        if got != n and not ((t in topics.OPTIONAL or t in warned) and got == 0):
            short.append(f"{t} {got} of {n}")
    return ", ".join(short)
